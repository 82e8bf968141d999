//! What the Calibrate panel paints over the image: the solve (the target's edges and the
//! world axes as the camera sees them) and the magnifier loupe.

use egui::emath::TSTransform;
use egui::{Color32, Pos2, Rect, Stroke, Vec2, pos2, vec2};
use glam::{DVec2, DVec3};

use super::LoadedProject;
use crate::engine::calib::CalibReport;

/// Length of the drawn world axes, cm (the cube's edge, so they read against it).
const AXIS_LEN_CM: f64 = 50.0;
/// Magnification of the loupe, screen points per image pixel on top of nothing: at 8 one
/// image pixel is a clear square, and the 21 px around the cursor fill the loupe.
const LOUPE_ZOOM: f32 = 8.0;
/// Side of the loupe, screen points.
const LOUPE_SIZE: f32 = 168.0;

/// The target's edges and the world axes, through the solved camera.
pub(super) fn draw_solve(
    painter: &egui::Painter,
    screen_from_image: &TSTransform,
    loaded: &LoadedProject,
    report: &CalibReport,
) {
    let project = |p: DVec3| {
        report
            .camera
            .project(p)
            .map(|px| *screen_from_image * to_pos(px))
    };
    let edge = Stroke::new(1.5, Color32::from_rgb(0, 220, 255));
    let points = &loaded.target.points;
    for &(a, b) in &loaded.target.edges {
        let (Some(pa), Some(pb)) = (points.get(a), points.get(b)) else {
            continue;
        };
        if let (Some(sa), Some(sb)) = (project(pa.in_world_cm), project(pb.in_world_cm)) {
            painter.line_segment([sa, sb], edge);
        }
    }
    let Some(origin) = project(DVec3::ZERO) else {
        return;
    };
    for (axis, color) in [
        (DVec3::X, Color32::RED),
        (DVec3::Y, Color32::GREEN),
        (DVec3::Z, Color32::from_rgb(40, 80, 255)),
    ] {
        if let Some(tip) = project(axis * AXIS_LEN_CM) {
            painter.line_segment([origin, tip], Stroke::new(3.0, color));
        }
    }
}

pub(super) fn to_pos(px: DVec2) -> Pos2 {
    pos2(px.x as f32, px.y as f32)
}

/// The magnifier: the image around `at_px` enlarged [`LOUPE_ZOOM`] times in a square next to
/// the cursor (kept inside the canvas), with a crosshair on the pixel under the cursor.
pub(super) fn draw_loupe(
    painter: &egui::Painter,
    canvas: Rect,
    texture: egui::TextureId,
    image_size: Vec2,
    at_px: Pos2,
    cursor: Pos2,
) {
    let half_px = LOUPE_SIZE / LOUPE_ZOOM / 2.0;
    let uv = Rect::from_min_max(
        pos2(
            (at_px.x - half_px) / image_size.x,
            (at_px.y - half_px) / image_size.y,
        ),
        pos2(
            (at_px.x + half_px) / image_size.x,
            (at_px.y + half_px) / image_size.y,
        ),
    );
    let gap = vec2(24.0, -24.0 - LOUPE_SIZE);
    let mut min = cursor + gap;
    if min.x + LOUPE_SIZE > canvas.max.x {
        min.x = cursor.x - 24.0 - LOUPE_SIZE;
    }
    if min.y < canvas.min.y {
        min.y = cursor.y + 24.0;
    }
    let rect = Rect::from_min_size(min, Vec2::splat(LOUPE_SIZE));
    painter.rect_filled(rect, 0.0, Color32::from_gray(20));
    painter.image(texture, rect, uv, Color32::WHITE);
    let c = rect.center();
    let cross = Stroke::new(1.0, Color32::from_rgb(255, 60, 60));
    painter.line_segment([pos2(rect.min.x, c.y), pos2(c.x - 4.0, c.y)], cross);
    painter.line_segment([pos2(c.x + 4.0, c.y), pos2(rect.max.x, c.y)], cross);
    painter.line_segment([pos2(c.x, rect.min.y), pos2(c.x, c.y - 4.0)], cross);
    painter.line_segment([pos2(c.x, c.y + 4.0), pos2(c.x, rect.max.y)], cross);
    painter.rect_stroke(
        rect,
        0.0,
        Stroke::new(1.5, Color32::WHITE),
        egui::StrokeKind::Outside,
    );
    painter.text(
        rect.left_bottom() + vec2(4.0, -4.0),
        egui::Align2::LEFT_BOTTOM,
        format!("{:.1}, {:.1} px", at_px.x, at_px.y),
        egui::FontId::monospace(11.0),
        Color32::WHITE,
    );
}
