//! The Pose panel's Mark joints: the joint list in the side column, one camera's image to
//! click them in (zoomable), and the pose from the marks ([`crate::engine::marks`]).

use egui::emath::TSTransform;
use egui::{Color32, Pos2, Rect, Sense, Stroke, pos2, vec2};

use super::{Command, OUTLINE_ALPHA, PosePanel};
use crate::app::document::Document;
use crate::app::views::{self, FrameTextures};
use crate::engine::camera::Camera;
use crate::engine::change::Change;
use crate::engine::marks::{Joint, PoseMarks};
use crate::engine::pose::Side;
use crate::engine::project::InitialPose;
use crate::engine::track::frame as frame_pose;

/// The joints in the order they are marked (after a click the next one unmarked in that
/// camera is chosen).
pub const MARK_ORDER: [(Side, Joint); 6] = [
    (Side::Left, Joint::Shoulder),
    (Side::Left, Joint::Elbow),
    (Side::Left, Joint::Wrist),
    (Side::Right, Joint::Shoulder),
    (Side::Right, Joint::Elbow),
    (Side::Right, Joint::Wrist),
];
/// Half the size of a mark's cross, screen points.
const MARK_CROSS: f32 = 6.0;
/// Radius of the circle at a joint's triangulated position, screen points.
const TRIANGULATED_RADIUS: f32 = 4.0;

/// The initial pose from the project's marks; the text for the status bar.
pub(super) fn pose_from_marks(doc: &mut Document) -> String {
    let Some(marks) = doc.project.pose_marks.clone() else {
        return "no marks yet: mark each joint in two or more cameras first".into();
    };
    let cameras = match doc.project.solved_cameras() {
        Ok(c) => c,
        Err(e) => return format!("the marks are triangulated with the calibration: {e}"),
    };
    let triangulated = match marks.triangulate(&cameras) {
        Ok(t) => t,
        Err(e) => return format!("no pose from the marks: {e}"),
    };
    let frame = marks.frame.unwrap_or(0);
    let previous = doc
        .project
        .initial_pose
        .unwrap_or_else(|| doc.project.rest_pose(frame))
        .body();
    let fit = frame_pose::pose_from_joints(&doc.project.model, &triangulated.joints_cm, &previous);
    doc.edit_as("pose from marks", Change::pose(), |p| {
        p.initial_pose = Some(InitialPose {
            frame,
            placement: fit.pose.placement,
            params_deg: fit.pose.params_deg,
        });
    });
    let worst = |v: &[[f64; 3]; 2]| v.iter().flatten().copied().fold(0.0, f64::max);
    format!(
        "pose from the marks on frame {frame}: joints within {:.1} cm of the marked ones, marks within {:.0} px of their triangulation",
        worst(&fit.residual_cm),
        worst(&triangulated.marks_px)
    )
}

/// The project's marks when they belong to `frame` (or name no frame).
fn marks_on(doc: &Document, frame: usize) -> Option<&PoseMarks> {
    doc.project
        .pose_marks
        .as_ref()
        .filter(|m| m.frame.is_none_or(|f| f == frame))
}

impl PosePanel {
    /// The Mark joints section: the switch, the joints with their views, and the pose from
    /// the marks.
    pub(super) fn marks_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        frame: usize,
    ) -> Option<Command> {
        let mut command = None;
        ui.checkbox(&mut self.marking, "Mark joints in the images")
            .on_hover_text(
                "Click each shoulder, elbow and wrist in two or more cameras; the pose follows \
                 by triangulation and inverse kinematics",
            );
        let marks = doc.project.pose_marks.as_ref();
        let here = marks_on(doc, frame);
        if let Some(f) = marks.and_then(|m| m.frame).filter(|&f| f != frame) {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                format!(
                    "The marks are of frame {f}; a click here starts new ones on frame {frame}"
                ),
            );
        }
        if self.marking {
            ui.label("The next click marks:");
            for (i, (side, joint)) in MARK_ORDER.iter().enumerate() {
                let views = here.map_or(0, |m| m.arm(*side).joint(*joint).len());
                let text = format!("{}  ({views} views)", joint_label(*side, *joint));
                if ui.selectable_label(self.mark_joint == i, text).clicked() {
                    self.mark_joint = i;
                }
            }
            ui.weak("Wheel: zoom · right or middle drag: pan · a click again moves a mark");
        }
        ui.horizontal(|ui| {
            let complete = here.is_some_and(PoseMarks::complete);
            if ui
                .add_enabled(complete, egui::Button::new("Pose from the marks"))
                .on_hover_text("Triangulate the marked joints and set the arms and torso to them")
                .on_disabled_hover_text("Mark every joint in two or more cameras first")
                .clicked()
            {
                command = Some(Command::PoseFromMarks);
            }
            if ui
                .add_enabled(marks.is_some(), egui::Button::new("Clear marks"))
                .clicked()
            {
                command = Some(Command::SetMarks {
                    marks: None,
                    key: "clear marks".into(),
                });
            }
        });
        command
    }

    /// One camera's image, zoomable, with the model, the marks and the joints' triangulated
    /// positions; a click marks the chosen joint there.
    pub(super) fn marking_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        textures: Option<&FrameTextures>,
        status: &str,
        frame: usize,
    ) -> Command {
        let cams = &doc.project.cameras;
        let Some(t) = textures.filter(|t| !t.images.is_empty() && !cams.is_empty()) else {
            ui.label(status);
            return Command::None;
        };
        self.mark_camera = self
            .mark_camera
            .min(cams.len().min(t.images.len()).saturating_sub(1));
        let marks = marks_on(doc, frame);
        ui.horizontal(|ui| {
            ui.label("Camera");
            for (c, cam) in cams.iter().enumerate().take(t.images.len()) {
                if ui
                    .selectable_value(&mut self.mark_camera, c, cam.name.as_str())
                    .clicked()
                {
                    // In another camera, start with the first joint it has no mark of.
                    let unmarked = MARK_ORDER.iter().position(|&(s, j)| {
                        !marks.is_some_and(|m| m.arm(s).joint(j).contains_key(&cam.name))
                    });
                    if let Some(k) = unmarked {
                        self.mark_joint = k;
                    }
                }
            }
        });
        let c = self.mark_camera;
        let size = t.sizes_px[c];
        let image_size = vec2(size[0] as f32, size[1] as f32);
        let (response, painter) = ui.allocate_painter(ui.available_size(), Sense::click_and_drag());
        let canvas = response.rect;
        if self.fitted != Some((c, canvas)) {
            self.image_from_screen = views::fit_view(canvas, image_size).inverse();
            self.fitted = Some((c, canvas));
        }
        let screen_from_image =
            views::zoom_and_pan(ui, &response, self.image_from_screen.inverse(), false);
        self.image_from_screen = screen_from_image.inverse();
        let painter = painter.with_clip_rect(canvas);
        painter.image(
            t.images[c].id(),
            screen_from_image * Rect::from_min_size(Pos2::ZERO, image_size),
            Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
            Color32::WHITE,
        );
        // The calibrated cameras (the marks are triangulated with them) and the one shown.
        let solved: Vec<Camera> = cams.iter().filter_map(|c| c.camera().ok()).collect();
        let shown = solved.iter().find(|s| s.name == cams[c].name);
        if let (Some(cam), Some(p)) = (shown, doc.project.initial_pose) {
            let segments = views::model_wireframe(&doc.project.model, &p.placement, &p.params_deg);
            views::draw_projected(&painter, cam, screen_from_image, &segments, OUTLINE_ALPHA);
        }
        if let Some(marks) = marks {
            self.draw_marks(
                &painter,
                screen_from_image,
                marks,
                &solved,
                shown,
                &cams[c].name,
            );
        }
        painter.text(
            canvas.left_top() + vec2(6.0, 4.0),
            egui::Align2::LEFT_TOP,
            format!(
                "{}: click the {}",
                cams[c].name,
                joint_label(MARK_ORDER[self.mark_joint].0, MARK_ORDER[self.mark_joint].1)
            ),
            egui::FontId::proportional(14.0),
            Color32::WHITE,
        );
        if !response.clicked() {
            return Command::None;
        }
        let Some(pos) = response.interact_pointer_pos() else {
            return Command::None;
        };
        let px = self.image_from_screen * pos;
        if !(0.0..=image_size.x).contains(&px.x) || !(0.0..=image_size.y).contains(&px.y) {
            return Command::None;
        }
        // Marks of another frame are replaced by the ones started here.
        let mut edited = marks.cloned().unwrap_or_default();
        edited.frame = Some(frame);
        let (side, joint) = MARK_ORDER[self.mark_joint];
        edited
            .arm_mut(side)
            .joint_mut(joint)
            .insert(cams[c].name.clone(), [f64::from(px.x), f64::from(px.y)]);
        // On to the next joint this camera has no mark of.
        if let Some(next) = (1..MARK_ORDER.len())
            .map(|k| (self.mark_joint + k) % MARK_ORDER.len())
            .find(|&k| {
                let (s, j) = MARK_ORDER[k];
                !edited.arm(s).joint(j).contains_key(&cams[c].name)
            })
        {
            self.mark_joint = next;
        }
        Command::SetMarks {
            marks: Some(Box::new(edited)),
            key: format!("mark {} in {}", joint_label(side, joint), cams[c].name),
        }
    }

    /// Each joint's mark in camera `name` (a cross, labelled), and where its triangulation
    /// from all its marks in `solved` projects into `shown` (a circle): apart, the marks
    /// disagree.
    fn draw_marks(
        &self,
        painter: &egui::Painter,
        screen_from_image: TSTransform,
        marks: &PoseMarks,
        solved: &[Camera],
        shown: Option<&Camera>,
        name: &str,
    ) {
        for (i, (side, joint)) in MARK_ORDER.iter().enumerate() {
            let colour = if i == self.mark_joint {
                Color32::YELLOW
            } else if *side == Side::Left {
                Color32::from_rgb(255, 140, 60)
            } else {
                Color32::from_rgb(90, 170, 255)
            };
            let stroke = Stroke::new(2.0, colour);
            if let Some(px) = marks.arm(*side).joint(*joint).get(name) {
                let at = screen_from_image * pos2(px[0] as f32, px[1] as f32);
                painter.line_segment(
                    [at - vec2(MARK_CROSS, 0.0), at + vec2(MARK_CROSS, 0.0)],
                    stroke,
                );
                painter.line_segment(
                    [at - vec2(0.0, MARK_CROSS), at + vec2(0.0, MARK_CROSS)],
                    stroke,
                );
                painter.text(
                    at + vec2(MARK_CROSS + 2.0, -MARK_CROSS - 2.0),
                    egui::Align2::LEFT_BOTTOM,
                    joint_label(*side, *joint),
                    egui::FontId::proportional(12.0),
                    colour,
                );
            }
            if let (Ok(Some((point, _))), Some(cam)) =
                (marks.joint_point(solved, *side, *joint), shown)
                && let Some(p) = cam.project(glam::DVec3::from(point))
            {
                let at = screen_from_image * pos2(p.x as f32, p.y as f32);
                painter.circle_stroke(at, TRIANGULATED_RADIUS, Stroke::new(1.5, colour));
            }
        }
    }
}

/// A joint's label: "L elbow".
pub fn joint_label(side: Side, joint: Joint) -> String {
    format!(
        "{} {}",
        if side == Side::Left { "L" } else { "R" },
        joint.name()
    )
}
