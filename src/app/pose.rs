//! The Pose panel: fit the first frame by hand. The 8 motion parameters as sliders with
//! numeric fields (degrees, within the model's joint limits), the torso placement, the model
//! drawn over every camera image and in the 3D view, live per-part match ratios (eq. 6)
//! against the threshold, and Refine (the fitter, from the pose shown). The pose set here is
//! the project's initial pose for tracking.

use egui::Color32;

use super::document::Document;
use super::frame_worker::FrameData;
use super::views::{self, FrameTextures, MaskView, PART_COLOURS};
use crate::engine::fit::{self, FitResult};
use crate::engine::model::{ArmModel, Part};
use crate::engine::pose::PARAM_NAMES;
use crate::engine::project::{InitialPose, Project};
use crate::engine::score::FrameScorer;

/// Width of the settings column, points.
pub const SIDE_WIDTH: f32 = 340.0;
/// Opacity of the model outline over the images: visible, yet the arm shows through.
const OUTLINE_ALPHA: u8 = 230;

#[must_use]
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    None,
    SetPose(InitialPose),
    /// The arm model's sizes (skeleton lengths, cylinder radii).
    SetModel(Box<ArmModel>),
    /// Run the fitter from the pose shown, on the current frame's volume.
    Refine,
}

impl Command {
    /// Applies the command; `data` is the current frame (Refine needs its volume). Returns
    /// what Refine did, in words, for the status bar.
    pub fn apply(self, doc: &mut Document, data: Option<&FrameData>) -> Option<String> {
        match self {
            Command::None => None,
            Command::SetPose(pose) => {
                doc.edit("pose", |p| p.initial_pose = Some(pose));
                None
            }
            Command::SetModel(model) => {
                if let Err(e) = model.validate() {
                    return Some(format!("model not changed: {e}"));
                }
                doc.edit("model", |p| p.model = *model);
                None
            }
            Command::Refine => Some(refine(doc, data)),
        }
    }
}

fn refine(doc: &mut Document, data: Option<&FrameData>) -> String {
    let Some(pose) = doc.project.initial_pose else {
        return "Refine needs a pose to start from: set one first".into();
    };
    let Some(result) = evaluate(&doc.project, data, |scorer, project| {
        fit::fit(scorer, &pose.body(), &project.fit)
    }) else {
        return "Refine needs the carved volume of this frame: wait for it or fix the error shown"
            .into();
    };
    let before = evaluate(&doc.project, data, |scorer, project| {
        fit::evaluate(scorer, &pose.body(), &project.fit)
    })
    .map_or(0.0, |r| r.combined);
    let frame = data.map_or(pose.frame, |d| d.frame);
    doc.edit("refine", |p| {
        p.initial_pose = Some(InitialPose {
            frame,
            placement: result.placement,
            params_deg: result.params_deg,
        });
    });
    format!(
        "refined: match {:.1} % -> {:.1} %",
        100.0 * before,
        100.0 * result.combined
    )
}

/// Runs `f` with a scorer over the frame's arm volume (skin voxels, or all carved voxels).
fn evaluate(
    project: &Project,
    data: Option<&FrameData>,
    f: impl FnOnce(&FrameScorer<'_>, &Project) -> FitResult,
) -> Option<FitResult> {
    let hull = data?.hull.as_ref().ok()?;
    let target = hull.skin.as_ref().unwrap_or(&hull.set);
    let scorer = FrameScorer::new(&project.model, hull.grid, &hull.set, target)
        .with_weights(project.fit.weights);
    Some(f(&scorer, project))
}

/// The match of the project's initial pose against the frame's volume.
pub fn current_match(project: &Project, data: Option<&FrameData>) -> Option<FitResult> {
    let pose = project.initial_pose?;
    evaluate(project, data, |scorer, p| {
        fit::evaluate(scorer, &pose.body(), &p.fit)
    })
}

pub struct PosePanel {
    pub view: MaskView,
}

impl Default for PosePanel {
    /// The images without the mask: the model's outline reads best on the plain image.
    fn default() -> Self {
        Self {
            view: MaskView::ImageOnly,
        }
    }
}

impl PosePanel {
    /// Settings column and camera images; the App draws the 3D view in `view_rect`.
    pub fn side_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        data: Option<&FrameData>,
        frame: usize,
    ) -> Command {
        ui.heading("Pose (first frame by hand)");
        let Some(pose) = doc.project.initial_pose else {
            ui.label("The project has no initial pose yet.");
            if ui.button("Start from the rest pose").clicked() {
                return Command::SetPose(doc.project.rest_pose(frame));
            }
            return Command::None;
        };
        let mut edited = pose;
        ui.horizontal(|ui| {
            ui.label(format!("Initial frame: {}", pose.frame));
            if frame != pose.frame && ui.button(format!("Use frame {frame}")).clicked() {
                edited.frame = frame;
            }
        });
        ui.separator();
        ui.label("Torso (world cm, yaw in degrees)");
        ui.horizontal(|ui| {
            for (axis, v) in ["x", "y", "z"]
                .iter()
                .zip(&mut edited.placement.position_cm)
            {
                let label = ui.label(format!("torso {axis}"));
                ui.add(egui::DragValue::new(v).speed(0.5).suffix(" cm"))
                    .labelled_by(label.id);
            }
        });
        ui.add(egui::Slider::new(&mut edited.placement.yaw_deg, -180.0..=180.0).text("yaw"));
        let model = &doc.project.model;
        let lean = model.lean_limits_deg;
        ui.add(
            egui::Slider::new(
                &mut edited.placement.lean_forward_deg,
                lean.forward[0]..=lean.forward[1],
            )
            .text("lean forward"),
        );
        ui.add(
            egui::Slider::new(
                &mut edited.placement.lean_side_deg,
                lean.side[0]..=lean.side[1],
            )
            .text("lean to the left"),
        );
        for (side, range) in [("Left arm", 0..4), ("Right arm", 4..8)] {
            ui.separator();
            ui.label(side);
            for i in range {
                let [lo, hi] = model.limits_deg.of_param(i);
                ui.add(
                    egui::Slider::new(&mut edited.params_deg[i], lo..=hi)
                        .text(param_label(i))
                        .suffix("°")
                        .clamping(egui::SliderClamping::Always),
                );
            }
        }
        ui.separator();
        let threshold = doc.project.fit.threshold;
        ui.label(format!("Match ratio per part (threshold {threshold:.2})"));
        match current_match(&doc.project, data) {
            Some(result) => {
                for part in Part::ALL {
                    let r = result.ratios[part as usize];
                    let ok = r >= threshold;
                    ui.horizontal(|ui| {
                        ui.colored_label(PART_COLOURS[part as usize], part.name());
                        ui.add(
                            egui::ProgressBar::new(r as f32)
                                .text(format!(
                                    "{:.1} %{}",
                                    100.0 * r,
                                    if ok { "" } else { "  below threshold" }
                                ))
                                .fill(if ok {
                                    Color32::from_rgb(40, 140, 60)
                                } else {
                                    Color32::from_rgb(170, 50, 40)
                                }),
                        );
                    });
                }
                ui.label(format!("combined {:.1} %", 100.0 * result.combined));
            }
            None => {
                ui.weak("(waiting for the carved volume of this frame)");
            }
        }
        let mut model = doc.project.model.clone();
        model_ui(ui, &mut model);
        ui.horizontal(|ui| {
            ui.label("Images");
            ui.selectable_value(&mut self.view, MaskView::ImageOnly, "plain");
            ui.selectable_value(&mut self.view, MaskView::Overlay, "with the mask");
        });
        let mut command = Command::None;
        if ui
            .button("Refine")
            .on_hover_text("Run the fitter from this pose on the current frame's volume")
            .clicked()
        {
            command = Command::Refine;
        }
        if edited != pose {
            command = Command::SetPose(edited);
        }
        if model != doc.project.model {
            command = Command::SetModel(Box::new(model));
        }
        command
    }

    /// The cameras' images with the model's outline.
    pub fn images_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        textures: Option<&FrameTextures>,
        status: &str,
    ) {
        let Some(t) = textures else {
            ui.label(status);
            return;
        };
        let names: Vec<String> = doc.project.cameras.iter().map(|c| c.name.clone()).collect();
        let segments = doc
            .project
            .initial_pose
            .map(|p| views::model_wireframe(&doc.project.model, &p.placement, &p.params_deg));
        let cameras: Vec<_> = doc
            .project
            .cameras
            .iter()
            .map(|c| c.camera().ok())
            .collect();
        views::camera_grid_ui(ui, t, &names, self.view, |painter, c, screen_from_image| {
            if let (Some(seg), Some(Some(cam))) = (&segments, cameras.get(c)) {
                views::draw_projected(painter, cam, screen_from_image, seg, OUTLINE_ALPHA);
            }
        });
    }
}

/// Model sizes: the skeleton and each part's elliptic cross-section (cm), both arms alike.
fn model_ui(ui: &mut egui::Ui, model: &mut ArmModel) {
    egui::CollapsingHeader::new("Arm model (cm)").show(ui, |ui| {
        let sk = &mut model.skeleton;
        let field =
            |ui: &mut egui::Ui, name: &str, v: &mut f64, range: std::ops::RangeInclusive<f64>| {
                ui.add(egui::Slider::new(v, range).text(name));
            };
        field(ui, "upper arm length", &mut sk.upper_arm_cm, 10.0..=50.0);
        field(ui, "forearm length", &mut sk.forearm_cm, 10.0..=45.0);
        field(
            ui,
            "shoulder height",
            &mut sk.left_shoulder_in_torso_cm[2],
            20.0..=80.0,
        );
        field(
            ui,
            "half shoulder width",
            &mut sk.left_shoulder_in_torso_cm[1],
            5.0..=35.0,
        );
        for (name, radii) in [
            ("upper arm", &mut model.upper_arm_radii_cm),
            ("forearm", &mut model.forearm_radii_cm),
        ] {
            field(ui, &format!("{name} radius a"), &mut radii[0], 1.0..=12.0);
            field(ui, &format!("{name} radius b"), &mut radii[1], 1.0..=12.0);
        }
    });
}

/// A parameter's slider label: "L shoulder flexion" for `left_shoulder_flexion`.
pub fn param_label(i: usize) -> String {
    let name = PARAM_NAMES[i];
    let (side, rest) = name.split_once('_').unwrap_or(("", name));
    format!(
        "{} {}",
        if side == "left" { "L" } else { "R" },
        rest.replace('_', " ")
    )
}
