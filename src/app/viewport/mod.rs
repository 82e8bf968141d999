//! A reusable 3D view of a [`Scene`]: voxels, lines and labels in world coordinates, drawn
//! with wgpu through an `egui_wgpu` paint callback and looked at with an orbit camera.
//!
//! World frame: right-handed, X the person's front, Y the person's left, Z up, centimetres.
//! Screen: points, origin top-left, y down. Clip space is wgpu's (depth 0..1).
//!
//! Mouse: left drag orbits about the target, right/middle drag (or shift + left drag) pans,
//! the wheel (or a pinch) zooms about the point under the cursor, a double click frames the
//! last box given to [`Viewport::frame_box`] again.
//!
//! Without a wgpu adapter ([`Viewport::new`] given `None`, as in kittest without `.wgpu()` or
//! on a GL-less machine) the view shows "3D view unavailable" instead.

mod faces;
mod gpu;
mod pipelines;

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use egui::{Color32, PointerButton, Sense, Vec2};
use glam::{Mat4, Vec3, Vec4Swizzles as _};

/// One occupied voxel: grid coordinates and colour (RGBA8, r in the low byte; alpha < 255
/// makes a translucent "ghost" voxel).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct VoxelInstance {
    pub ijk: [u32; 3],
    pub rgba: u32,
}

/// A line segment in world cm (RGBA8 colour, r in the low byte).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub a_cm: [f32; 3],
    pub b_cm: [f32; 3],
    pub rgba: u32,
}

/// Packs a colour as the scene stores it (r in the low byte).
#[must_use]
pub const fn rgba(r: u8, g: u8, b: u8, a: u8) -> u32 {
    u32::from_le_bytes([r, g, b, a])
}

/// What a [`Viewport`] draws; shared through an `Arc` so a frame copies nothing.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// World position of voxel (0,0,0)'s min corner.
    pub origin_cm: [f32; 3],
    pub voxel_cm: f32,
    pub voxels: Vec<VoxelInstance>,
    /// Grid box, axes, camera frustums, model outline...
    pub lines: Vec<Line>,
    /// Text at a world point (camera names), painted by egui over the 3D image.
    pub labels: Vec<([f32; 3], String)>,
    /// Must change whenever `voxels` or `lines` change: the GPU buffers are re-uploaded only
    /// then.
    pub generation: u64,
}

/// The message shown instead of the 3D image when there is no GPU.
pub const UNAVAILABLE_NO_ADAPTER: &str = "3D view unavailable: no wgpu adapter";

/// Vertical field of view: a normal lens, little perspective distortion of the volume.
const FOV_Y_RAD: f32 = 45.0 * std::f32::consts::PI / 180.0;
/// Stops just short of straight up/down, where the Z-up orbit's right vector vanishes.
const MAX_PITCH_RAD: f32 = 89.0 * std::f32::consts::PI / 180.0;
/// A 300-point drag turns the view by about 180 degrees.
const ORBIT_RAD_PER_PT: f32 = 0.01;
/// One wheel notch (egui: ~50 points) zooms by ~16 %.
const ZOOM_PER_SCROLL_PT: f32 = 0.003;
/// Closest and farthest orbit distances: a few voxels to a large room.
const MIN_DISTANCE_CM: f32 = 1.0;
const MAX_DISTANCE_CM: f32 = 1.0e5;
/// Near plane as a share of the orbit distance (depth precision), and far plane as a
/// multiple of it (a framed box ends well inside it).
const NEAR_PER_DISTANCE: f32 = 0.01;
const FAR_PER_DISTANCE: f32 = 50.0;
/// Room left around a framed box (1.0 = the bounding sphere touches the view's edges).
const FRAME_MARGIN: f32 = 1.1;
/// Smallest view drawn, points: below it a 3D image says nothing.
const MIN_SIZE_PT: f32 = 32.0;
/// Labels: size and colour (light, to read against the dark background).
const LABEL_SIZE_PT: f32 = 12.0;
const LABEL_COLOUR: Color32 = Color32::from_rgb(230, 230, 200);
/// Camera before anything is framed: looking at the waist from 3 m, front-left, above.
const DEFAULT_TARGET_CM: [f32; 3] = [0.0, 0.0, 30.0];
const DEFAULT_DISTANCE_CM: f32 = 300.0;
const DEFAULT_YAW_RAD: f32 = 0.5;
const DEFAULT_PITCH_RAD: f32 = 0.35;

/// Ids of views in the shared GPU resources.
static NEXT_VIEW_ID: AtomicU64 = AtomicU64::new(1);

/// An orbit-camera 3D view (see the module doc).
pub struct Viewport {
    id: u64,
    /// Kept to free this view's GPU resources on drop; None = no GPU.
    render_state: Option<egui_wgpu::RenderState>,
    /// Why there is no 3D image (None when there is one).
    unavailable: Option<String>,
    target_cm: Vec3,
    /// Azimuth of the eye about the target, from +X towards +Y.
    yaw_rad: f32,
    /// Elevation of the eye above the target's horizontal plane.
    pitch_rad: f32,
    distance_cm: f32,
    /// The last framed box (double click frames it again).
    home_cm: Option<([f32; 3], [f32; 3])>,
    /// Width / height of the last drawn view; None before the first.
    aspect: Option<f32>,
    /// A box was framed before the view's shape was known: frame it again at the first draw.
    reframe_pending: bool,
    last_frame_ms: f32,
}

impl Viewport {
    /// Installs the pipelines into `render_state.renderer.write().callback_resources`.
    /// None = no GPU: [`Self::ui`] then shows [`UNAVAILABLE_NO_ADAPTER`].
    #[must_use]
    pub fn new(render_state: Option<&egui_wgpu::RenderState>) -> Self {
        let (render_state, unavailable) = match render_state {
            None => (None, Some(UNAVAILABLE_NO_ADAPTER.to_owned())),
            Some(state) => match gpu::install(state) {
                Ok(()) => (Some(state.clone()), None),
                Err(error) => (None, Some(format!("3D view unavailable: {error}"))),
            },
        };
        Self {
            id: NEXT_VIEW_ID.fetch_add(1, Ordering::Relaxed),
            render_state,
            unavailable,
            target_cm: Vec3::from_array(DEFAULT_TARGET_CM),
            yaw_rad: DEFAULT_YAW_RAD,
            pitch_rad: DEFAULT_PITCH_RAD,
            distance_cm: DEFAULT_DISTANCE_CM,
            home_cm: None,
            aspect: None,
            reframe_pending: false,
            last_frame_ms: 0.0,
        }
    }

    /// Whether the view draws 3D (a wgpu device and working pipelines).
    #[must_use]
    pub fn available(&self) -> bool {
        self.render_state.is_some()
    }

    /// Time between the last two frames that drew this view, ms (meaningful while the app
    /// repaints continuously, e.g. during a drag or playback).
    #[must_use]
    pub fn last_frame_ms(&self) -> f32 {
        self.last_frame_ms
    }

    /// Points the camera at the centre of a box (world cm) from a distance at which all of it
    /// shows, keeping the viewing direction; remembered for double click.
    pub fn frame_box(&mut self, min_cm: [f32; 3], max_cm: [f32; 3]) {
        let (min, max) = (Vec3::from_array(min_cm), Vec3::from_array(max_cm));
        if !(min.is_finite() && max.is_finite()) {
            return;
        }
        self.home_cm = Some((min_cm, max_cm));
        self.reframe_pending = self.aspect.is_none();
        self.target_cm = (min + max) * 0.5;
        let radius_cm = (max - min).length() * 0.5;
        let aspect = self.aspect.unwrap_or(1.0);
        let half_fov_x = ((FOV_Y_RAD * 0.5).tan() * aspect).atan();
        let half_fov = (FOV_Y_RAD * 0.5).min(half_fov_x);
        self.distance_cm =
            (radius_cm / half_fov.sin() * FRAME_MARGIN).clamp(MIN_DISTANCE_CM, MAX_DISTANCE_CM);
    }

    /// Orbit camera state: target (world cm), yaw and pitch (rad), distance (cm).
    #[must_use]
    pub fn camera(&self) -> ([f32; 3], f32, f32, f32) {
        (
            self.target_cm.to_array(),
            self.yaw_rad,
            self.pitch_rad,
            self.distance_cm,
        )
    }

    /// The eye's position, world cm.
    #[must_use]
    pub fn eye_cm(&self) -> Vec3 {
        let (sin_yaw, cos_yaw) = self.yaw_rad.sin_cos();
        let (sin_pitch, cos_pitch) = self.pitch_rad.sin_cos();
        self.target_cm
            + self.distance_cm * Vec3::new(cos_pitch * cos_yaw, cos_pitch * sin_yaw, sin_pitch)
    }

    /// World cm -> clip space of the current view for a viewport of `aspect` (width /
    /// height); wgpu conventions (depth 0..1, y up).
    #[must_use]
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let near_cm = self.distance_cm * NEAR_PER_DISTANCE;
        let far_cm = self.distance_cm * FAR_PER_DISTANCE;
        let clip_from_view =
            glam::camera::rh::proj::directx::perspective(FOV_Y_RAD, aspect, near_cm, far_cm);
        let view_from_world =
            glam::camera::rh::view::look_at_mat4(self.eye_cm(), self.target_cm, Vec3::Z);
        clip_from_view * view_from_world
    }

    /// Where a world point lands in `rect` (points), if it is in front of the eye.
    #[must_use]
    pub fn screen_from_world(&self, rect: egui::Rect, point_cm: [f32; 3]) -> Option<egui::Pos2> {
        let clip =
            self.clip_from_world(rect.aspect_ratio()) * Vec3::from_array(point_cm).extend(1.0);
        if !(clip.w > 0.0) {
            return None;
        }
        let ndc = clip.xyz() / clip.w;
        Some(egui::pos2(
            rect.min.x + (ndc.x + 1.0) * 0.5 * rect.width(),
            rect.min.y + (1.0 - ndc.y) * 0.5 * rect.height(),
        ))
    }

    /// Draws the scene in all the remaining space and handles the mouse (see the module doc).
    pub fn ui(&mut self, ui: &mut egui::Ui, scene: &Arc<Scene>) -> egui::Response {
        let size = ui.available_size();
        self.ui_sized(ui, scene, size)
    }

    /// [`Self::ui`] in a view of `size` points.
    pub fn ui_sized(
        &mut self,
        ui: &mut egui::Ui,
        scene: &Arc<Scene>,
        size: Vec2,
    ) -> egui::Response {
        let size = size.max(Vec2::splat(MIN_SIZE_PT));
        let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
        let aspect = rect.aspect_ratio();
        self.aspect = Some(aspect);
        if self.reframe_pending
            && let Some((min_cm, max_cm)) = self.home_cm
        {
            self.frame_box(min_cm, max_cm);
        }
        if let Some(message) = &self.unavailable {
            ui.painter()
                .rect_filled(rect, 0.0, ui.visuals().extreme_bg_color);
            ui.put(rect, egui::Label::new(message.as_str()));
            return response;
        }
        self.handle_input(ui, &response);
        self.last_frame_ms = ui.input(|i| i.stable_dt) * 1000.0;

        let callback = gpu::ViewCallback {
            view_id: self.id,
            scene: Arc::clone(scene),
            clip_from_world: self.clip_from_world(aspect),
            eye_cm: self.eye_cm(),
            rect,
        };
        let painter = ui.painter_at(rect);
        painter.add(egui_wgpu::Callback::new_paint_callback(rect, callback));
        for (point_cm, text) in &scene.labels {
            if let Some(pos) = self.screen_from_world(rect, *point_cm)
                && rect.contains(pos)
            {
                painter.text(
                    pos,
                    egui::Align2::LEFT_BOTTOM,
                    text,
                    egui::FontId::proportional(LABEL_SIZE_PT),
                    LABEL_COLOUR,
                );
            }
        }
        response
    }

    fn handle_input(&mut self, ui: &egui::Ui, response: &egui::Response) {
        let shift = ui.input(|i| i.modifiers.shift);
        let delta = response.drag_delta();
        let panning = response.dragged_by(PointerButton::Secondary)
            || response.dragged_by(PointerButton::Middle)
            || (shift && response.dragged_by(PointerButton::Primary));
        if panning {
            self.pan(delta, response.rect.height());
        } else if response.dragged_by(PointerButton::Primary) {
            self.yaw_rad -= delta.x * ORBIT_RAD_PER_PT;
            self.pitch_rad =
                (self.pitch_rad + delta.y * ORBIT_RAD_PER_PT).clamp(-MAX_PITCH_RAD, MAX_PITCH_RAD);
        }
        if response.hovered() {
            let (scroll_pt, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            let factor = (-scroll_pt * ZOOM_PER_SCROLL_PT).exp() / pinch;
            if factor.is_finite() && factor > 0.0 && (factor - 1.0).abs() > f32::EPSILON {
                // Taken here, so an enclosing scroll area does not scroll as well.
                ui.ctx().input_mut(|i| i.smooth_scroll_delta.y = 0.0);
                let cursor = response.hover_pos().unwrap_or(response.rect.center());
                self.zoom_about(
                    factor,
                    cursor - response.rect.center(),
                    response.rect.height(),
                );
            }
        }
        if response.double_clicked() {
            if let Some((min_cm, max_cm)) = self.home_cm {
                self.frame_box(min_cm, max_cm);
            } else {
                self.target_cm = Vec3::from_array(DEFAULT_TARGET_CM);
                self.distance_cm = DEFAULT_DISTANCE_CM;
            }
        }
    }

    /// The camera's right and up directions in the world.
    fn right_up(&self) -> (Vec3, Vec3) {
        let forward = (self.target_cm - self.eye_cm()).normalize_or_zero();
        let right = forward.cross(Vec3::Z).normalize_or_zero();
        (right, right.cross(forward))
    }

    /// World cm per screen point at the target's depth.
    fn cm_per_pt(&self, height_pt: f32) -> f32 {
        2.0 * self.distance_cm * (FOV_Y_RAD * 0.5).tan() / height_pt.max(1.0)
    }

    /// Moves the target so the scene follows a drag of `delta` points.
    fn pan(&mut self, delta: Vec2, height_pt: f32) {
        let (right, up) = self.right_up();
        let scale = self.cm_per_pt(height_pt);
        self.target_cm += (-right * delta.x + up * delta.y) * scale;
    }

    /// Scales the distance by `factor`, keeping the point under the cursor (`offset` points
    /// from the view's centre, on the target's depth plane) where it is on screen.
    fn zoom_about(&mut self, factor: f32, offset: Vec2, height_pt: f32) {
        let new_distance = (self.distance_cm * factor).clamp(MIN_DISTANCE_CM, MAX_DISTANCE_CM);
        let factor = new_distance / self.distance_cm;
        let (right, up) = self.right_up();
        let scale = self.cm_per_pt(height_pt);
        let under_cursor = self.target_cm + (right * offset.x - up * offset.y) * scale;
        self.target_cm = under_cursor + (self.target_cm - under_cursor) * factor;
        self.distance_cm = new_distance;
    }
}

impl Drop for Viewport {
    fn drop(&mut self) {
        if let Some(render_state) = &self.render_state {
            gpu::forget_view(render_state, self.id);
        }
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;

    use super::*;

    /// f32 round trips through a 4x4 projection at ~1000 px keep ~1e-3 px.
    const PX_TOL: f32 = 1e-2;

    fn rect() -> egui::Rect {
        egui::Rect::from_min_size(egui::pos2(10.0, 20.0), egui::vec2(800.0, 600.0))
    }

    #[test]
    fn the_target_projects_to_the_view_centre() {
        let mut view = Viewport::new(None);
        view.frame_box([-10.0, -20.0, 0.0], [30.0, 40.0, 50.0]);
        let centre = view.screen_from_world(rect(), [10.0, 10.0, 25.0]);
        let Some(centre) = centre else {
            panic!("the target is in front of the eye");
        };
        assert_relative_eq!(centre.x, rect().center().x, epsilon = PX_TOL);
        assert_relative_eq!(centre.y, rect().center().y, epsilon = PX_TOL);
    }

    #[test]
    fn up_is_up_and_the_framed_box_fits() {
        let mut view = Viewport::new(None);
        view.aspect = Some(rect().aspect_ratio());
        let (min, max) = ([-50.0, -50.0, 0.0], [50.0, 50.0, 100.0]);
        view.frame_box(min, max);
        let (Some(low), Some(high)) = (
            view.screen_from_world(rect(), [0.0, 0.0, 0.0]),
            view.screen_from_world(rect(), [0.0, 0.0, 100.0]),
        ) else {
            panic!("both points are in front of the eye");
        };
        assert!(high.y < low.y, "+Z is drawn above");
        for n in 0..8 {
            let corner = [0, 1, 2].map(|a| if n & (1 << a) == 0 { min[a] } else { max[a] });
            let pos = view.screen_from_world(rect(), corner);
            assert!(
                pos.is_some_and(|p| rect().contains(p)),
                "corner {corner:?} shows"
            );
        }
    }

    #[test]
    fn zooming_keeps_the_point_under_the_cursor() {
        let mut view = Viewport::new(None);
        let offset = egui::vec2(120.0, -80.0);
        let cursor = rect().center() + offset;
        let (right, up) = view.right_up();
        let scale = view.cm_per_pt(rect().height());
        let under = view.target_cm + (right * offset.x - up * offset.y) * scale;
        view.zoom_about(0.5, offset, rect().height());
        let Some(after) = view.screen_from_world(rect(), under.to_array()) else {
            panic!("the point stays in front of the eye");
        };
        assert_relative_eq!(after.x, cursor.x, epsilon = PX_TOL);
        assert_relative_eq!(after.y, cursor.y, epsilon = PX_TOL);
    }
}
