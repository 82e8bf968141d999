//! What several panels show: the cameras' current frame images (with the silhouette mask
//! laid over them) in a grid, and the arm model as a wireframe in world space, projected
//! onto those images.
//!
//! Image space: px, origin top-left, y down; each image is drawn scaled to fit its cell, and
//! the cell's `screen_from_image` transform takes image px to screen points.

use egui::emath::TSTransform;
use egui::{Color32, ColorImage, Rect, Stroke, TextureHandle, TextureOptions, Vec2, pos2, vec2};
use glam::DVec3;

use super::document::Document;
use super::frame_worker::FrameData;
use crate::engine::camera::Camera;
use crate::engine::mask::Mask;
use crate::engine::model::{ArmModel, Part};
use crate::engine::pose::{PARAM_COUNT, TorsoPlacement};

/// Segments of each end ellipse of a drawn cylinder: smooth at the size a forearm has on
/// screen, few enough to project 4 parts x 4 cameras every frame.
const ELLIPSE_SEGMENTS: usize = 16;
/// Lines along a drawn cylinder.
const LENGTHWISE_LINES: usize = 4;
/// Tint of carve-mask pixels over the image.
pub const MASK_TINT: Color32 = Color32::from_rgba_premultiplied(0, 150, 40, 150);
/// Tint of skin-mask pixels (occlusion-aware mode) over the image.
pub const SKIN_TINT: Color32 = Color32::from_rgba_premultiplied(170, 80, 0, 150);
/// Colour of each part's outline, in [`Part::ALL`] order (left warm, right cool).
pub const PART_COLOURS: [Color32; 4] = [
    Color32::from_rgb(255, 200, 40),
    Color32::from_rgb(255, 110, 40),
    Color32::from_rgb(80, 200, 255),
    Color32::from_rgb(120, 120, 255),
];

/// How the camera grid shows each image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MaskView {
    /// The image with the mask laid over it.
    #[default]
    Overlay,
    /// The mask alone (white on black).
    MaskOnly,
    /// The image alone.
    ImageOnly,
}

/// Textures of one processed frame, made once per answer of the frame worker.
pub struct FrameTextures {
    pub generation: u64,
    pub frame: usize,
    pub images: Vec<TextureHandle>,
    pub overlays: Vec<TextureHandle>,
    pub masks_only: Vec<TextureHandle>,
    pub sizes_px: Vec<[usize; 2]>,
    /// Foreground pixels of each camera's carve mask.
    pub mask_pixels: Vec<usize>,
}

impl FrameTextures {
    pub fn new(ctx: &egui::Context, data: &FrameData) -> Self {
        let mut out = Self {
            generation: data.generation,
            frame: data.frame,
            images: Vec::new(),
            overlays: Vec::new(),
            masks_only: Vec::new(),
            sizes_px: Vec::new(),
            mask_pixels: Vec::new(),
        };
        for (c, (image, masks)) in data.images.iter().zip(&data.masks).enumerate() {
            let size = [image.width() as usize, image.height() as usize];
            let colour = ColorImage::from_rgb(size, image.as_raw());
            out.images.push(ctx.load_texture(
                format!("frame_{c}"),
                colour,
                TextureOptions::NEAREST,
            ));
            out.overlays.push(ctx.load_texture(
                format!("overlay_{c}"),
                tint_image(&masks.carve, masks.skin.as_ref()),
                TextureOptions::NEAREST,
            ));
            out.masks_only.push(ctx.load_texture(
                format!("mask_{c}"),
                mask_image(&masks.carve),
                TextureOptions::NEAREST,
            ));
            out.sizes_px.push(size);
            out.mask_pixels.push(masks.carve.count());
        }
        out
    }
}

fn tint_image(carve: &Mask, skin: Option<&Mask>) -> ColorImage {
    let (w, h) = (carve.width(), carve.height());
    let mut pixels = vec![Color32::TRANSPARENT; w * h];
    for y in 0..h {
        for x in 0..w {
            if skin.is_some_and(|s| s.get(x, y)) {
                pixels[y * w + x] = SKIN_TINT;
            } else if carve.get(x, y) {
                pixels[y * w + x] = MASK_TINT;
            }
        }
    }
    ColorImage::new([w, h], pixels)
}

fn mask_image(mask: &Mask) -> ColorImage {
    let (w, h) = (mask.width(), mask.height());
    let bytes: Vec<u8> = mask
        .bytes()
        .iter()
        .map(|&b| if b != 0 { 255 } else { 0 })
        .collect();
    ColorImage::from_gray([w, h], &bytes)
}

/// Lays out `count` cells of aspect `aspect` (w / h) in a grid filling `rect`; returns each
/// cell's image rectangle.
pub fn grid_cells(rect: Rect, count: usize, aspect: f32) -> Vec<Rect> {
    if count == 0 {
        return Vec::new();
    }
    let cols = (count as f32).sqrt().ceil() as usize;
    let rows = count.div_ceil(cols);
    let cell = vec2(rect.width() / cols as f32, rect.height() / rows as f32);
    (0..count)
        .map(|i| {
            let (col, row) = (i % cols, i / cols);
            let min = rect.min + vec2(col as f32 * cell.x, row as f32 * cell.y);
            let cell_rect = Rect::from_min_size(min, cell).shrink(3.0);
            let mut size = cell_rect.size();
            if size.x / size.y > aspect {
                size.x = size.y * aspect;
            } else {
                size.y = size.x / aspect;
            }
            Rect::from_center_size(cell_rect.center(), size)
        })
        .collect()
}

/// Zoom per point of mouse-wheel scroll (about 1.1x per wheel notch of ~50 points).
pub const ZOOM_PER_SCROLL_POINT: f32 = 0.002;
/// Zoom limits, screen points per image pixel: from a thumbnail to single-pixel clicking.
pub const MIN_ZOOM: f32 = 0.05;
pub const MAX_ZOOM: f32 = 64.0;

/// The transform that shows the whole image centred in `canvas` (screen_from_image).
pub fn fit_view(canvas: Rect, image_size: Vec2) -> TSTransform {
    let scale = (canvas.width() / image_size.x)
        .min(canvas.height() / image_size.y)
        .clamp(MIN_ZOOM, MAX_ZOOM);
    let offset = canvas.center() - image_size * scale / 2.0;
    TSTransform::new(offset.to_vec2(), scale)
}

/// A zoomable image view's `screen_from_image` after this frame's input on `response`: the
/// wheel zooms about the cursor (the pixel under it stays under it), a drag with the right
/// or middle button pans, and so does one with the left when `pan_with_primary`.
pub fn zoom_and_pan(
    ui: &egui::Ui,
    response: &egui::Response,
    mut screen_from_image: TSTransform,
    pan_with_primary: bool,
) -> TSTransform {
    if let Some(cursor) = response.hover_pos() {
        let scroll = ui.input(|i| i.smooth_scroll_delta().y);
        if scroll != 0.0 {
            let factor = (scroll * ZOOM_PER_SCROLL_POINT).exp();
            let new_scale = (screen_from_image.scaling * factor).clamp(MIN_ZOOM, MAX_ZOOM);
            let factor = new_scale / screen_from_image.scaling;
            let about_cursor = TSTransform::from_translation(cursor.to_vec2())
                * TSTransform::from_scaling(factor)
                * TSTransform::from_translation(-cursor.to_vec2());
            screen_from_image = about_cursor * screen_from_image;
        }
    }
    let panning = response.dragged_by(egui::PointerButton::Secondary)
        || response.dragged_by(egui::PointerButton::Middle)
        || (pan_with_primary && response.dragged_by(egui::PointerButton::Primary));
    if panning {
        screen_from_image =
            TSTransform::from_translation(response.drag_delta()) * screen_from_image;
    }
    screen_from_image
}

/// Image px -> screen points for an image of `size_px` drawn into `rect`.
pub fn screen_from_image(rect: Rect, size_px: [usize; 2]) -> TSTransform {
    let scale = rect.width() / size_px[0].max(1) as f32;
    TSTransform::new(rect.min.to_vec2(), scale)
}

/// Draws the cameras' images in a grid; `overlay(painter, camera, screen_from_image)` draws
/// on top of each. Returns the cells (for tests and clicks).
pub fn camera_grid_ui(
    ui: &mut egui::Ui,
    textures: &FrameTextures,
    names: &[String],
    view: MaskView,
    mut overlay: impl FnMut(&egui::Painter, usize, TSTransform),
) -> Vec<Rect> {
    let rect = ui.available_rect_before_wrap();
    ui.allocate_rect(rect, egui::Sense::hover());
    let aspect = textures
        .sizes_px
        .first()
        .map_or(4.0 / 3.0, |s| s[0] as f32 / s[1].max(1) as f32);
    let cells = grid_cells(rect, textures.images.len(), aspect);
    let painter = ui.painter_at(rect);
    let uv = Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0));
    for (c, cell) in cells.iter().enumerate() {
        match view {
            MaskView::Overlay | MaskView::ImageOnly => {
                painter.image(textures.images[c].id(), *cell, uv, Color32::WHITE);
                if view == MaskView::Overlay {
                    painter.image(textures.overlays[c].id(), *cell, uv, Color32::WHITE);
                }
            }
            MaskView::MaskOnly => {
                painter.image(textures.masks_only[c].id(), *cell, uv, Color32::WHITE);
            }
        }
        overlay(&painter, c, screen_from_image(*cell, textures.sizes_px[c]));
        let name = names.get(c).map_or("", String::as_str);
        painter.text(
            cell.left_top() + vec2(6.0, 4.0),
            egui::Align2::LEFT_TOP,
            format!("{name}   {} px in the mask", textures.mask_pixels[c]),
            egui::FontId::proportional(13.0),
            Color32::WHITE,
        );
    }
    cells
}

/// The model's outline: per segment its part and its two ends (world cm).
pub type Wireframe = Vec<(Part, DVec3, DVec3)>;

/// The arm model at a pose as world-space segments, per part: each elliptic cylinder's two
/// end ellipses and [`LENGTHWISE_LINES`] lines along it.
pub fn model_wireframe(
    model: &ArmModel,
    placement: &TorsoPlacement,
    params_deg: &[f64; PARAM_COUNT],
) -> Wireframe {
    let poses = model.part_poses(placement, params_deg);
    let mut out = Vec::new();
    for part in Part::ALL {
        let pose = &poses[part as usize];
        let [a, b] = model.radii_cm(part);
        let length = model.length_cm(part);
        let at = |angle: f64, z: f64| {
            pose.origin_cm + pose.rotation * DVec3::new(a * angle.cos(), b * angle.sin(), z)
        };
        let angle = |i: usize, n: usize| i as f64 / n as f64 * std::f64::consts::TAU;
        for z in [0.0, -length] {
            for i in 0..ELLIPSE_SEGMENTS {
                out.push((
                    part,
                    at(angle(i, ELLIPSE_SEGMENTS), z),
                    at(angle(i + 1, ELLIPSE_SEGMENTS), z),
                ));
            }
        }
        for i in 0..LENGTHWISE_LINES {
            let t = angle(i, LENGTHWISE_LINES);
            out.push((part, at(t, 0.0), at(t, -length)));
        }
    }
    out
}

/// Draws world segments projected by `camera` (segments behind it are left out).
pub fn draw_projected(
    painter: &egui::Painter,
    camera: &Camera,
    screen_from_image: TSTransform,
    segments: &[(Part, DVec3, DVec3)],
    alpha: u8,
) {
    for (part, a, b) in segments {
        let (Some(pa), Some(pb)) = (camera.project(*a), camera.project(*b)) else {
            continue;
        };
        let c = PART_COLOURS[*part as usize];
        let colour = Color32::from_rgba_unmultiplied(c.r(), c.g(), c.b(), alpha);
        painter.line_segment(
            [
                screen_from_image * pos2(pa.x as f32, pa.y as f32),
                screen_from_image * pos2(pb.x as f32, pb.y as f32),
            ],
            Stroke::new(1.5, colour),
        );
    }
}

/// The cameras' images (`view`) with model outlines drawn over them, each `(segments, alpha)`
/// in turn (a ghost first, then the solid one); `status` where no frame is there yet.
pub fn outlined_images_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    textures: Option<&FrameTextures>,
    view: MaskView,
    outlines: &[(Wireframe, u8)],
    status: &str,
) {
    let Some(t) = textures else {
        ui.label(status);
        return;
    };
    let names: Vec<String> = doc.project.cameras.iter().map(|c| c.name.clone()).collect();
    let cameras: Vec<_> = doc
        .project
        .cameras
        .iter()
        .map(|c| c.camera().ok())
        .collect();
    camera_grid_ui(ui, t, &names, view, |painter, c, screen_from_image| {
        if let Some(Some(cam)) = cameras.get(c) {
            for (segments, alpha) in outlines {
                draw_projected(painter, cam, screen_from_image, segments, *alpha);
            }
        }
    });
}
