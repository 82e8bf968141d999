//! The Silhouettes panel: mode, thresholds and clean-up, for all cameras at once (linked) or
//! one camera (its overrides), with the four cameras' current frame shown in a grid with the
//! mask laid over it. Every change is a [`Command`] the App applies to the project; the frame
//! worker then cuts the masks again and re-carves in the background.

use super::shell::PanelContext;
use crate::engine::change::Change;
use image::RgbImage;

use super::document::Document;
use super::skin_learn::SkinLearner;
use super::views::{self, FrameTextures, MaskView};
use crate::engine::project::Project;
use crate::engine::silhouette::{
    CleanupConfig, DistanceMetric, SilhouetteConfig, SilhouetteMode, SilhouetteOverrides,
    SkinModel, Threshold,
};

/// Slider ranges of the shadow-aware metric: a shadow darker than 0.05 of the light is
/// black; a highlight past twice the background is no change of light.
const ALPHA_LOW_MIN: f64 = 0.05;
const ALPHA_HIGH_MAX: f64 = 2.0;
/// Width of the settings column, points.
const SIDE_WIDTH: f32 = 330.0;
/// Slider range of the difference threshold, 8-bit levels: the Euclidean distance of two RGB
/// colours reaches 441; a background difference worth keeping is far under a third of it.
const THRESHOLD_MAX_LEVELS: f64 = 150.0;
/// Threshold a manual setting starts from when leaving Auto (a typical auto value for
/// 8-bit cameras with ~2 levels of noise).
const MANUAL_START_LEVELS: f64 = 20.0;
/// Clean-up slider ranges: radii past 6 px eat fingers; blobs past 5000 px are body parts.
const MAX_RADIUS_PX: u8 = 6;
const MAX_MIN_AREA_PX: u32 = 5000;

/// Which cameras an edit applies to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scope {
    /// The shared settings (cameras without overrides follow them).
    #[default]
    Linked,
    /// One camera's own settings.
    Camera(usize),
}

#[must_use]
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    None,
    /// `field` names what changed, so one slider's drag is one undo step while a change of
    /// another setting right after it is a step of its own.
    Set {
        scope: Scope,
        config: SilhouetteConfig,
        field: &'static str,
    },
    /// Drop a camera's overrides so it follows the shared settings again.
    ResetCamera(usize),
}

impl Command {
    pub fn apply(self, doc: &mut Document) {
        match self {
            Command::None => {}
            Command::Set {
                scope,
                config,
                field,
            } => {
                let touched = match scope {
                    Scope::Linked => Change::cut(0..doc.project.cameras.len()),
                    Scope::Camera(c) => Change::cut([c]),
                };
                doc.edit_as(&format!("silhouette {scope:?} {field}"), touched, |p| {
                    set(p, scope, config);
                });
            }
            Command::ResetCamera(c) => doc.edit_as("silhouette reset", Change::cut([c]), |p| {
                if let Some(cam) = p.cameras.get_mut(c) {
                    cam.silhouette = SilhouetteOverrides::default();
                }
            }),
        }
    }
}

fn set(project: &mut Project, scope: Scope, config: SilhouetteConfig) {
    match scope {
        Scope::Linked => project.silhouette = config,
        Scope::Camera(c) => {
            if let Some(cam) = project.cameras.get_mut(c) {
                cam.silhouette = SilhouetteOverrides {
                    mode: Some(config.mode),
                    metric: Some(config.difference.metric),
                    threshold: Some(config.difference.threshold),
                    shadow: Some(config.difference.shadow),
                    skin: Some(config.skin),
                    skin_model: Some(config.skin_model),
                    cleanup: Some(config.cleanup),
                };
            }
        }
    }
}

/// The settings `scope` shows.
pub fn effective(project: &Project, scope: Scope) -> SilhouetteConfig {
    match scope {
        Scope::Linked => project.silhouette,
        Scope::Camera(c) => project.cameras.get(c).map_or(project.silhouette, |cam| {
            project.silhouette.with_overrides(&cam.silhouette)
        }),
    }
}

#[derive(Default)]
pub struct SilhouettesPanel {
    pub scope: Scope,
    pub view: MaskView,
    /// Boxes marked on the images and the skin model learned from them.
    pub skin: SkinLearner,
}

impl SilhouettesPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &PanelContext) -> Command {
        let (doc, textures, status) = (ctx.doc, ctx.textures, ctx.status);
        let images = ctx.data.map(|d| d.images.as_slice());
        let mut command = Command::None;
        egui::Panel::left("silhouettes_side")
            .default_size(SIDE_WIDTH)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    command = self.side_ui(ui, doc, textures, images, status);
                });
            });
        let names: Vec<String> = doc.project.cameras.iter().map(|c| c.name.clone()).collect();
        match textures {
            Some(t) => {
                let rect = ui.available_rect_before_wrap();
                let skin = &self.skin;
                let cells = views::camera_grid_ui(ui, t, &names, self.view, |painter, c, at| {
                    skin.draw(painter, c, at);
                });
                self.skin.drag_ui(ui, rect, &cells, &t.sizes_px);
            }
            None => {
                ui.label(status);
            }
        }
        command
    }

    fn side_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        textures: Option<&FrameTextures>,
        images: Option<&[RgbImage]>,
        status: &str,
    ) -> Command {
        let cameras = &doc.project.cameras;
        if let Scope::Camera(c) = self.scope
            && c >= cameras.len()
        {
            self.scope = Scope::Linked;
        }
        ui.heading("Silhouettes");
        egui::ComboBox::from_label("Applies to")
            .selected_text(match self.scope {
                Scope::Linked => "All cameras (linked)".to_string(),
                Scope::Camera(c) => format!("{} only", cameras[c].name),
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut self.scope, Scope::Linked, "All cameras (linked)");
                for (c, cam) in cameras.iter().enumerate() {
                    ui.selectable_value(
                        &mut self.scope,
                        Scope::Camera(c),
                        format!("{} only", cam.name),
                    );
                }
            });
        let mut command = Command::None;
        match self.scope {
            Scope::Linked => {
                let own: Vec<&str> = cameras
                    .iter()
                    .filter(|c| c.silhouette != SilhouetteOverrides::default())
                    .map(|c| c.name.as_str())
                    .collect();
                if !own.is_empty() {
                    ui.weak(format!("Own settings (not linked): {}", own.join(", ")));
                }
            }
            Scope::Camera(c) => {
                if cameras[c].silhouette != SilhouetteOverrides::default()
                    && ui.button("Follow the shared settings again").clicked()
                {
                    command = Command::ResetCamera(c);
                }
            }
        }
        let before = effective(&doc.project, self.scope);
        let mut config = before;
        ui.separator();
        config_ui(ui, &mut config);
        if uses_skin(config.mode) {
            ui.separator();
            let on: Vec<usize> = match self.scope {
                Scope::Linked => (0..cameras.len()).collect(),
                Scope::Camera(c) => vec![c],
            };
            if let Some(model) = self.skin.side_ui(ui, &config, images, &on) {
                config.skin_model = model;
            }
        }
        if config != before {
            command = Command::Set {
                scope: self.scope,
                config,
                field: changed_field(&before, &config),
            };
        }
        ui.separator();
        ui.horizontal(|ui| {
            ui.label("Show");
            ui.selectable_value(&mut self.view, MaskView::Overlay, "Image + mask");
            ui.selectable_value(&mut self.view, MaskView::MaskOnly, "Mask");
            ui.selectable_value(&mut self.view, MaskView::ImageOnly, "Image");
        });
        if let Some(t) = textures {
            ui.label(format!("Frame {}", t.frame));
            for (cam, n) in cameras.iter().zip(&t.mask_pixels) {
                ui.label(format!("{}: {n} px in the mask", cam.name));
            }
        }
        ui.weak(status);
        command
    }
}

fn config_ui(ui: &mut egui::Ui, config: &mut SilhouetteConfig) {
    egui::ComboBox::from_label("Mode")
        .selected_text(mode_name(config.mode))
        .show_ui(ui, |ui| {
            for mode in [
                SilhouetteMode::Difference,
                SilhouetteMode::Skin,
                SilhouetteMode::SkinAndForeground,
                SilhouetteMode::Backdrop,
            ] {
                ui.selectable_value(&mut config.mode, mode, mode_name(mode));
            }
        });
    let backdrop = config.mode == SilhouetteMode::Backdrop;
    if config.mode.needs_background() || backdrop {
        ui.label(if backdrop {
            "Difference to the backdrop's colour (from the image border)"
        } else {
            "Difference to the background image"
        });
        let d = &mut config.difference;
        ui.horizontal(|ui| {
            ui.selectable_value(&mut d.metric, DistanceMetric::Euclidean, "Euclidean");
            ui.selectable_value(&mut d.metric, DistanceMetric::MaxChannel, "Max channel");
            ui.selectable_value(&mut d.metric, DistanceMetric::ShadowAware, "Shadow-aware")
                .on_hover_text(
                    "Euclidean, but a pixel that is its background darker (a shadow) or a \
                     little brighter, same chroma, stays background (Horprasert et al.)",
                );
        });
        if d.metric == DistanceMetric::ShadowAware {
            let s = &mut d.shadow;
            ui.add(
                egui::Slider::new(&mut s.alpha_low, ALPHA_LOW_MIN..=1.0)
                    .text("Darkest shadow (x background)"),
            );
            ui.add(
                egui::Slider::new(&mut s.alpha_high, 1.0..=ALPHA_HIGH_MAX)
                    .text("Brightest highlight (x background)"),
            );
        }
        let mut auto = d.threshold == Threshold::Auto;
        if ui
            .checkbox(
                &mut auto,
                if backdrop {
                    "Threshold from the border's spread (auto)"
                } else {
                    "Threshold from the image noise (auto)"
                },
            )
            .changed()
        {
            d.threshold = if auto {
                Threshold::Auto
            } else {
                Threshold::Levels(MANUAL_START_LEVELS)
            };
        }
        if let Threshold::Levels(levels) = &mut d.threshold {
            ui.add(
                egui::Slider::new(levels, 0.0..=THRESHOLD_MAX_LEVELS).text("Threshold (levels)"),
            );
        }
        if !backdrop {
            ui.checkbox(
                &mut d.skin_on_skin,
                "Skin over skin-coloured background is foreground",
            )
            .on_hover_text(
                "Where the background itself has skin colour the difference cannot see bare \
                     skin in front of it; the skin key decides there. For a background \
                     estimated from the take (it holds the person's own colour where they \
                     stood; `voxarm background` turns this on), not for a shot of a room with \
                     beige walls",
            );
        }
    }
    if uses_skin(config.mode) && config.skin_model == SkinModel::default() {
        ui.label("Skin key (YCbCr, 8-bit levels)");
        let k = &mut config.skin;
        ui.add(egui::Slider::new(&mut k.y_min, 0.0..=255.0).text("Y min"));
        ui.add(egui::Slider::new(&mut k.cb_min, 0.0..=255.0).text("Cb min"));
        ui.add(egui::Slider::new(&mut k.cb_max, 0.0..=255.0).text("Cb max"));
        ui.add(egui::Slider::new(&mut k.cr_min, 0.0..=255.0).text("Cr min"));
        ui.add(egui::Slider::new(&mut k.cr_max, 0.0..=255.0).text("Cr max"));
        // Keep each range ordered while a bound is dragged past the other.
        k.cb_max = k.cb_max.max(k.cb_min);
        k.cr_max = k.cr_max.max(k.cr_min);
    }
    ui.label("Clean-up");
    let c: &mut CleanupConfig = &mut config.cleanup;
    ui.add(egui::Slider::new(&mut c.radius_px, 0..=MAX_RADIUS_PX).text("Open/close radius (px)"));
    ui.add(
        egui::Slider::new(&mut c.min_area_px, 0..=MAX_MIN_AREA_PX)
            .text("Min blob area (px)")
            .logarithmic(true),
    );
    if ui.button("Defaults").clicked() {
        *config = SilhouetteConfig::default();
    }
}

/// Which setting differs between two configs (the first found).
fn changed_field(a: &SilhouetteConfig, b: &SilhouetteConfig) -> &'static str {
    if a.mode != b.mode {
        "mode"
    } else if a.difference.metric != b.difference.metric {
        "metric"
    } else if a.difference.threshold != b.difference.threshold {
        match (a.difference.threshold, b.difference.threshold) {
            (Threshold::Levels(_), Threshold::Levels(_)) => "threshold",
            _ => "auto threshold",
        }
    } else if a.difference.shadow != b.difference.shadow {
        "shadow"
    } else if a.difference.skin_on_skin != b.difference.skin_on_skin {
        "skin over skin"
    } else if a.skin_model != b.skin_model {
        "skin model"
    } else if a.skin != b.skin {
        "skin"
    } else {
        "cleanup"
    }
}

fn mode_name(mode: SilhouetteMode) -> &'static str {
    match mode {
        SilhouetteMode::Difference => "Background difference",
        SilhouetteMode::Skin => "Skin colour",
        SilhouetteMode::SkinAndForeground => "Skin AND foreground (paper)",
        SilhouetteMode::Backdrop => "Backdrop key (plain backdrop, no background image)",
    }
}

fn uses_skin(mode: SilhouetteMode) -> bool {
    matches!(
        mode,
        SilhouetteMode::Skin | SilhouetteMode::SkinAndForeground
    )
}
