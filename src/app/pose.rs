//! The Pose panel: fit the first frame by hand. The 8 motion parameters as sliders with
//! numeric fields (degrees, within the model's joint limits), the torso placement, the model
//! drawn over every camera image and in the 3D view, live per-part match ratios (eq. 6)
//! against the threshold with each arm's confidence, Refine (the fitter, from the pose
//! shown), Auto (the automatic pose from the frame's hull alone, a worker job) and Mark
//! joints (click each shoulder, elbow and wrist in two or more cameras' images, zoomed one
//! camera at a time; "Pose from the marks" triangulates them and solves the arms by inverse
//! kinematics, [`crate::engine::marks`]; the marks are kept in the project). The pose set here
//! is the project's initial pose for tracking.

use crate::engine::change::Change;
use crate::engine::marks::PoseMarks;
use egui::emath::TSTransform;
use egui::{Color32, Rect};

mod marks;
pub use marks::{MARK_ORDER, joint_label};

use super::Level;
use super::document::Document;
use super::frame_worker::FrameData;
use super::jobs::Job;
use super::shell::{PanelContext, side_column};
use super::views::{self, FrameTextures, MaskView, PART_COLOURS};
use super::volume::VolumePanel;
use crate::engine::fit::{self, FitResult};
use crate::engine::model::{ArmModel, Part};
use crate::engine::pose::PARAM_NAMES;
use crate::engine::project::{InitialPose, Project};
use crate::engine::score::{FrameScorer, HullIndex};
use crate::engine::track::REACQUIRE_BELOW;
use crate::engine::track::frame::{self as frame_pose, FramePoseError, PoseCheck};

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
    /// Find the pose from the current frame's volume alone: the App starts
    /// [`PosePanel::start_auto`] (a job; [`Command::apply`] does nothing with it).
    Auto,
    /// Replace the marked joints (`None`: clear them). `key`: the undo step's name (one per
    /// joint and camera, so each mark is its own step and only a quick re-click of the same
    /// one merges with it).
    SetMarks {
        marks: Option<Box<PoseMarks>>,
        key: String,
    },
    /// Set the pose from the marked joints (triangulation, inverse kinematics).
    PoseFromMarks,
}

impl Command {
    /// Applies the command; `data` is the current frame (Refine needs its volume). Returns
    /// what Refine did, in words, for the status bar.
    pub fn apply(self, doc: &mut Document, data: Option<&FrameData>) -> Option<String> {
        match self {
            Command::SetPose(pose) => {
                doc.edit_as("pose", Change::pose(), |p| p.initial_pose = Some(pose));
                None
            }
            Command::SetModel(model) => {
                if let Err(e) = model.validate() {
                    return Some(format!("model not changed: {e}"));
                }
                doc.edit_as("model", Change::pose(), |p| p.model = *model);
                None
            }
            Command::Refine => Some(refine(doc, data)),
            Command::SetMarks { marks, key } => {
                // Nothing is computed from the marks until the pose is asked for.
                doc.edit_as(&key, Change::default(), |p| {
                    p.pose_marks = marks.map(|m| *m);
                });
                None
            }
            Command::PoseFromMarks => Some(marks::pose_from_marks(doc)),
            // Auto is a job the panel owns: the App starts it (`PosePanel::start_auto`).
            Command::None | Command::Auto => None,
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
    doc.edit_as("refine", Change::pose(), |p| {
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
    Some(f(&frame_pose::scorer_for(project, hull), project))
}

/// The match of the project's initial pose against the frame's volume.
pub fn current_match(project: &Project, data: Option<&FrameData>) -> Option<FitResult> {
    let pose = project.initial_pose?;
    evaluate(project, data, |scorer, p| {
        fit::evaluate(scorer, &pose.body(), &p.fit)
    })
}

/// What an Auto job found, with what it ran on.
pub struct AutoFound {
    /// The document generation of the project and hull the search ran on.
    pub generation: u64,
    pub pose: InitialPose,
    pub check: PoseCheck,
}

/// What the per-arm confidence shown was computed from: the document generation (pose,
/// model, fit settings) and the frame data's generation and frame (the hull).
type ConfidenceKey = (u64, u64, usize);

pub struct PosePanel {
    pub view: MaskView,
    /// The automatic pose running on a worker, if any.
    pub auto_job: Option<Job<AutoFound>>,
    /// The last per-arm confidence (left, right), recomputed only when its key changes.
    confidence: Option<(ConfidenceKey, [f64; 2])>,
    /// The shown frame's hull index (by the frame data's generation and frame), so a pose
    /// edit only re-scores.
    hull_index: Option<((u64, usize), HullIndex)>,
    /// Marking joints: one camera's image, zoomable, takes the clicks.
    pub marking: bool,
    /// The camera shown while marking.
    pub mark_camera: usize,
    /// The joint the next click marks ([`MARK_ORDER`] index).
    pub mark_joint: usize,
    /// The marking view's egui screen points -> image px, and the camera and canvas it was
    /// fitted to (refitted when either changes).
    pub image_from_screen: TSTransform,
    fitted: Option<(usize, Rect)>,
}

impl Default for PosePanel {
    /// The images without the mask: the model's outline reads best on the plain image.
    fn default() -> Self {
        Self {
            view: MaskView::ImageOnly,
            auto_job: None,
            confidence: None,
            hull_index: None,
            marking: false,
            mark_camera: 0,
            mark_joint: 0,
            image_from_screen: TSTransform::IDENTITY,
            fitted: None,
        }
    }
}

impl PosePanel {
    /// The whole panel: the settings column on the left, the 3D view on the right, the
    /// cameras' images with the model between; returns what the settings asked for.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        ctx: &PanelContext<'_>,
        view: &mut VolumePanel,
    ) -> Command {
        let command = side_column(ui, "pose_side", SIDE_WIDTH, |ui| {
            self.side_ui(ui, ctx.doc, ctx.data, ctx.frame)
        });
        let pose = ctx
            .doc
            .project
            .initial_pose
            .map(|p| (p.placement, p.params_deg));
        egui::Panel::right("pose_view")
            .default_size(ui.available_width() * 0.45)
            .show(ui, |ui| view.view_ui(ui, ctx.doc, ctx.data, pose, None));
        let image_command = if self.marking {
            self.marking_ui(ui, ctx.doc, ctx.textures, ctx.status, ctx.frame)
        } else {
            self.images_ui(ui, ctx.doc, ctx.textures, ctx.status);
            Command::None
        };
        if image_command == Command::None {
            command
        } else {
            image_command
        }
    }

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
            let mut command = Command::None;
            ui.horizontal(|ui| {
                if ui.button("Start from the rest pose").clicked() {
                    command = Command::SetPose(doc.project.rest_pose(frame));
                }
                if self.auto_ui(ui) {
                    command = Command::Auto;
                }
            });
            ui.separator();
            if let Some(c) = self.marks_ui(ui, doc, frame) {
                command = c;
            }
            return command;
        };
        let mut edited = pose;
        ui.horizontal(|ui| {
            ui.label(format!("Initial frame: {}", pose.frame));
            if frame != pose.frame && ui.button(format!("Use frame {frame}")).clicked() {
                edited.frame = frame;
            }
        });
        ui.separator();
        // While marking, the marks come first: the joint list is what the clicks use.
        let mut marks_command = None;
        let marks_first = self.marking;
        if marks_first {
            marks_command = self.marks_ui(ui, doc, frame);
            ui.separator();
        }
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
                if let Some(c) = self.confidence(doc, data) {
                    confidence_ui(ui, c);
                }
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
        ui.horizontal(|ui| {
            if ui
                .button("Refine")
                .on_hover_text("Run the fitter from this pose on the current frame's volume")
                .clicked()
            {
                command = Command::Refine;
            }
            if self.auto_ui(ui) {
                command = Command::Auto;
            }
        });
        if !marks_first {
            ui.separator();
            marks_command = self.marks_ui(ui, doc, frame);
        }
        if let Some(c) = marks_command {
            command = c;
        }
        if edited != pose {
            command = Command::SetPose(edited);
        }
        if model != doc.project.model {
            command = Command::SetModel(Box::new(model));
        }
        command
    }

    /// Drops what belongs to the project that was open (a running Auto job's result, the
    /// cached confidence): generations restart with each project.
    pub fn forget_project(&mut self) {
        self.auto_job = None;
        self.confidence = None;
        self.hull_index = None;
    }

    /// The Auto button, or the running job with Cancel; true when Auto was clicked.
    fn auto_ui(&self, ui: &mut egui::Ui) -> bool {
        if let Some(job) = &self.auto_job {
            ui.spinner();
            ui.label(format!("{}...", job.title));
            if ui.button("Cancel").clicked() {
                job.cancel();
            }
            ui.ctx()
                .request_repaint_after(super::jobs::PROGRESS_REPAINT);
            return false;
        }
        ui.button("Auto")
            .on_hover_text(
                "Find the whole pose (torso and arms) from this frame's volume alone, \
                 with no pose to start from",
            )
            .clicked()
    }

    /// Starts the automatic pose on the current frame's hull; the text for the status bar,
    /// or why it cannot start.
    pub fn start_auto(
        &mut self,
        doc: &Document,
        data: Option<&FrameData>,
        frame: usize,
    ) -> Result<String, String> {
        if self.auto_job.is_some() {
            return Err("the automatic pose is already running".into());
        }
        let Some(data) = data.filter(|d| d.frame == frame && d.generation == doc.frame_generation)
        else {
            return Err(
                "Auto needs the carved volume of this frame: wait for it (status bar)".into(),
            );
        };
        let hull = match &data.hull {
            Ok(hull) => hull.clone(),
            Err(reason) => {
                let reason = reason.clone();
                return Err(FramePoseError::NoHull { frame, reason }.to_string());
            }
        };
        let project = doc.project.clone();
        let generation = doc.generation;
        let title = format!("finding the pose on frame {frame}");
        let text = format!("{title}...");
        self.auto_job = Some(Job::start(title, move |ctx| {
            let (auto, check) = frame_pose::auto_on_hull(&project, &hull, frame, None)
                .map_err(|e| e.to_string())?;
            ctx.progress(1, 1);
            let pose = InitialPose {
                frame,
                placement: auto.result.placement,
                params_deg: auto.result.params_deg,
            };
            Ok(AutoFound {
                generation,
                pose,
                check,
            })
        }));
        Ok(text)
    }

    /// Collects a finished Auto job: its pose becomes the initial pose (one undoable edit).
    /// Returns the status line when one finished.
    pub fn poll(&mut self, doc: &mut Document) -> Option<(Level, String)> {
        let job = self.auto_job.as_mut()?;
        let result = job.take_result()?;
        let cancelled = job.is_cancelled();
        self.auto_job = None;
        if cancelled {
            return Some((Level::Info, "automatic pose cancelled".into()));
        }
        Some(match result {
            Err(e) => (Level::Error, format!("no automatic pose: {e}")),
            Ok(found) if found.generation != doc.generation => (
                Level::Warning,
                "the project changed while the automatic pose ran: not applied; press Auto again"
                    .into(),
            ),
            Ok(found) => {
                doc.edit_as("auto pose", Change::pose(), |p| {
                    p.initial_pose = Some(found.pose);
                });
                let [l, r] = found.check.confidence;
                let level = if l.min(r) < REACQUIRE_BELOW {
                    Level::Warning
                } else {
                    Level::Info
                };
                let doubt = if level == Level::Warning {
                    " (an arm is doubtful: check it over the images)"
                } else {
                    ""
                };
                (
                    level,
                    format!(
                        "auto pose on frame {}: score {:.3}, arm confidence left {l:.2}, right {r:.2}{doubt}",
                        found.pose.frame, found.check.score
                    ),
                )
            }
        })
    }

    /// Per arm, the confidence of the project's initial pose on the frame's hull (cached).
    fn confidence(&mut self, doc: &Document, data: Option<&FrameData>) -> Option<[f64; 2]> {
        let pose = doc.project.initial_pose?;
        let data = data?;
        let hull = data.hull.as_ref().ok()?;
        let key = (doc.generation, data.generation, data.frame);
        if let Some((k, c)) = self.confidence
            && k == key
        {
            return Some(c);
        }
        let hull_key = (data.generation, data.frame);
        let index = match self.hull_index.take() {
            Some((k, index)) if k == hull_key => index,
            _ => HullIndex::new(&hull.grid, &hull.set),
        };
        let c = frame_pose::pose_confidence(&doc.project, hull, &index, &pose.body());
        self.hull_index = Some((hull_key, index));
        self.confidence = Some((key, c));
        Some(c)
    }

    /// The cameras' images with the model's outline.
    pub fn images_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        textures: Option<&FrameTextures>,
        status: &str,
    ) {
        let outline: Vec<_> = doc
            .project
            .initial_pose
            .map(|p| views::model_wireframe(&doc.project.model, &p.placement, &p.params_deg))
            .map(|segments| (segments, OUTLINE_ALPHA))
            .into_iter()
            .collect();
        views::outlined_images_ui(ui, doc, textures, self.view, &outline, status);
    }
}

/// Each arm's confidence, red when doubtful.
fn confidence_ui(ui: &mut egui::Ui, confidence: [f64; 2]) {
    ui.horizontal(|ui| {
        ui.label("arm confidence");
        for (name, c) in ["left", "right"].iter().zip(confidence) {
            let text = format!("{name} {c:.2}");
            if c < REACQUIRE_BELOW {
                ui.colored_label(ui.visuals().error_fg_color, format!("{text} doubtful"));
            } else {
                ui.label(text);
            }
        }
    })
    .response
    .on_hover_text(
        "The arm's two-sided score on the voxels the torso and the other arm leave \
         unexplained: near 1 for an arm lying in its limb, under 0.5 doubtful",
    );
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
