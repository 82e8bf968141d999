//! The Silhouettes panel's skin model: drag boxes on skin (and on background) over the
//! camera images, then learn a Gaussian (Cb, Cr) model from them
//! ([`crate::engine::silhouette::learn_skin_model_from`]). The learned model reaches the
//! project as an ordinary settings edit (undoable); the boxes and the last rates are UI state.
//!
//! Image space: px, origin top-left, y down; each camera cell maps it to the screen with its
//! `screen_from_image` transform ([`views::screen_from_image`]).

use egui::emath::TSTransform;
use egui::{Color32, Pos2, Rect, Sense, Stroke, StrokeKind, pos2};
use image::RgbImage;

use super::views;
use crate::engine::silhouette::{
    GaussianSkin, MarkedImage, PixelRect, SilhouetteConfig, SkinModel, SkinRates,
    learn_skin_model_from, skin_rates,
};

/// Outline colours of the marked boxes: warm for skin, cool for background.
const SKIN_BOX: Color32 = Color32::from_rgb(255, 140, 40);
const BACKGROUND_BOX: Color32 = Color32::from_rgb(60, 200, 255);
/// A drag shorter than this (image px, either side) is a click, not a box.
const MIN_BOX_PX: u32 = 3;

/// What a drag over the images marks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Marking {
    /// Drags do nothing (the images only show).
    #[default]
    Off,
    Skin,
    Background,
}

/// A box the user dragged, on one camera's image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MarkedBox {
    pub camera: usize,
    pub rect: PixelRect,
    pub background: bool,
}

/// The outcome of the last "Learn skin model": the new model's rates and the old one's.
#[derive(Clone, Debug, PartialEq)]
pub struct Learned {
    pub rates: SkinRates,
    pub before: SkinRates,
}

#[derive(Default)]
pub struct SkinLearner {
    pub marking: Marking,
    pub boxes: Vec<MarkedBox>,
    pub learned: Option<Result<Learned, String>>,
    /// Each camera's image rectangle in the last grid drawn (screen points; for tests).
    pub cells: Vec<Rect>,
    /// The drag in progress: camera, start and current corner (image px).
    drag: Option<(usize, Pos2, Pos2)>,
}

impl SkinLearner {
    /// The skin-model section of the side panel for the settings `config` of the panel's
    /// scope; `cameras` are the images the boxes are on and may be used (the scope's own
    /// camera, or all). Returns the model to set, if one was learned or reset.
    pub fn side_ui(
        &mut self,
        ui: &mut egui::Ui,
        config: &SilhouetteConfig,
        images: Option<&[RgbImage]>,
        cameras: &[usize],
    ) -> Option<SkinModel> {
        let mut set = None;
        match &config.skin_model {
            SkinModel::Box {} => {
                ui.label("Skin model: the YCbCr box");
            }
            SkinModel::Gaussian(g) => {
                ui.label(gaussian_text(g));
                if ui.button("Use the box again").clicked() {
                    set = Some(SkinModel::Box {});
                }
            }
        }
        ui.horizontal(|ui| {
            ui.label("Drag a box on");
            ui.selectable_value(&mut self.marking, Marking::Skin, "skin");
            ui.selectable_value(&mut self.marking, Marking::Background, "background");
            ui.selectable_value(&mut self.marking, Marking::Off, "off");
        });
        let used = self
            .boxes
            .iter()
            .filter(|b| cameras.contains(&b.camera))
            .count();
        let skin = self
            .boxes
            .iter()
            .filter(|b| cameras.contains(&b.camera) && !b.background)
            .count();
        ui.horizontal(|ui| {
            ui.label(format!(
                "{skin} box(es) on skin, {} on background",
                used - skin
            ));
            if !self.boxes.is_empty() && ui.button("Clear boxes").clicked() {
                self.boxes.clear();
                self.learned = None;
            }
        });
        if used < self.boxes.len() {
            ui.weak("boxes on other cameras are left out of this camera's model");
        }
        let can_learn = skin > 0 && images.is_some();
        let button = ui.add_enabled(can_learn, egui::Button::new("Learn skin model"));
        if button.clicked()
            && let Some(images) = images
        {
            match self.learn(config, images, cameras) {
                Ok((model, learned)) => {
                    self.learned = Some(Ok(learned));
                    set = Some(SkinModel::Gaussian(model));
                }
                Err(e) => self.learned = Some(Err(e)),
            }
        }
        match &self.learned {
            Some(Ok(l)) => {
                ui.label(format!("learned: {}", rates_text(&l.rates)));
                ui.weak(format!("before: {}", rates_text(&l.before)));
            }
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().error_fg_color, e);
            }
            None => {}
        }
        set
    }

    fn learn(
        &self,
        config: &SilhouetteConfig,
        images: &[RgbImage],
        cameras: &[usize],
    ) -> Result<(GaussianSkin, Learned), String> {
        let mut per_camera: Vec<(usize, Vec<PixelRect>, Vec<PixelRect>)> = Vec::new();
        for &c in cameras {
            let of = |background: bool| -> Vec<PixelRect> {
                self.boxes
                    .iter()
                    .filter(|b| b.camera == c && b.background == background)
                    .map(|b| b.rect)
                    .collect()
            };
            let (skin, background) = (of(false), of(true));
            if !(skin.is_empty() && background.is_empty()) {
                per_camera.push((c, skin, background));
            }
        }
        let mut marked = Vec::new();
        for (c, skin, background) in &per_camera {
            let Some(image) = images.get(*c) else {
                return Err(format!("camera {c} has no image this frame"));
            };
            marked.push(MarkedImage {
                image,
                skin,
                background,
            });
        }
        let before =
            skin_rates(&config.skin, &config.skin_model, &marked).map_err(|e| e.to_string())?;
        let learned = learn_skin_model_from(&marked).map_err(|e| e.to_string())?;
        Ok((
            learned.model,
            Learned {
                rates: learned.rates,
                before,
            },
        ))
    }

    /// Draws camera `camera`'s boxes (and the one being dragged) over its image.
    pub fn draw(&self, painter: &egui::Painter, camera: usize, screen_from_image: TSTransform) {
        let outline = |rect: Rect, colour: Color32| {
            painter.rect_stroke(
                screen_from_image * rect,
                0.0,
                Stroke::new(2.0, colour),
                StrokeKind::Outside,
            );
        };
        for b in self.boxes.iter().filter(|b| b.camera == camera) {
            let r = b.rect;
            let rect = Rect::from_min_size(
                pos2(r.x as f32, r.y as f32),
                egui::vec2(r.w as f32, r.h as f32),
            );
            outline(
                rect,
                if b.background {
                    BACKGROUND_BOX
                } else {
                    SKIN_BOX
                },
            );
        }
        if let Some((c, a, b)) = self.drag
            && c == camera
        {
            let colour = if self.marking == Marking::Background {
                BACKGROUND_BOX
            } else {
                SKIN_BOX
            };
            outline(Rect::from_two_pos(a, b), colour);
        }
    }

    /// Turns left drags over the camera cells into boxes while marking is on. `rect` is the
    /// grid's area, `cells` and `sizes_px` each camera's image rectangle and size.
    pub fn drag_ui(&mut self, ui: &egui::Ui, rect: Rect, cells: &[Rect], sizes_px: &[[usize; 2]]) {
        self.cells = cells.to_vec();
        if self.marking == Marking::Off {
            self.drag = None;
            return;
        }
        let response = ui.interact(rect, ui.scope_id().with("skin_boxes"), Sense::drag());
        let image_at = |c: usize, pos: Pos2| {
            let size = sizes_px[c];
            let p = views::screen_from_image(cells[c], size).inverse() * pos;
            pos2(
                p.x.clamp(0.0, size[0] as f32),
                p.y.clamp(0.0, size[1] as f32),
            )
        };
        if response.drag_started_by(egui::PointerButton::Primary)
            && let Some(press) = response.interact_pointer_pos()
        {
            self.drag = cells
                .iter()
                .position(|cell| cell.contains(press))
                .map(|c| (c, image_at(c, press), image_at(c, press)));
        }
        if let (Some((c, _, end)), Some(pos)) = (&mut self.drag, response.interact_pointer_pos()) {
            *end = image_at(*c, pos);
        }
        if response.drag_stopped()
            && let Some((camera, a, b)) = self.drag.take()
        {
            let corner = |p: Pos2| [p.x.round() as u32, p.y.round() as u32];
            let rect = PixelRect::from_corners(corner(a), corner(b));
            if rect.w >= MIN_BOX_PX && rect.h >= MIN_BOX_PX {
                self.boxes.push(MarkedBox {
                    camera,
                    rect,
                    background: self.marking == Marking::Background,
                });
            }
        }
    }
}

fn gaussian_text(g: &GaussianSkin) -> String {
    format!(
        "Skin model: learned Gaussian, Cb {:.1} ± {:.1}, Cr {:.1} ± {:.1}, within {:.2} (Mahalanobis), Y >= {:.0}",
        g.mean[0],
        g.cov[0][0].sqrt(),
        g.mean[1],
        g.cov[1][1].sqrt(),
        g.max_mahalanobis,
        g.y_min
    )
}

fn rates_text(rates: &SkinRates) -> String {
    let mut text = format!("keeps {:.1} % of the marked skin", 100.0 * rates.skin_kept);
    if let Some(r) = rates.background_rejected {
        text += &format!(", rejects {:.1} % of the background", 100.0 * r);
    }
    text
}
