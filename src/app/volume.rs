//! The Volume panel: the carved voxels of the current frame in 3D (the wgpu viewport), with
//! the grid box, world axes, each camera's frustum and name, the arm model, and colour by
//! height, by skin, or by blame (the voxels each camera removed, as ghosts). The carve
//! settings and the grid are edited here.

use super::shell::PanelContext;
use crate::engine::change::Change;
use std::sync::Arc;

use egui::Color32;
use glam::DVec3;

use super::document::Document;
use super::frame_worker::FrameData;
use super::viewport::{Line, Scene, Viewport, VoxelInstance};
use super::views::{PART_COLOURS, model_wireframe};
use crate::engine::camera::Camera;
use crate::engine::carve::{ArmVolume, CarveConfig, Hull, OutsidePolicy};
use crate::engine::pose::{PARAM_COUNT, TorsoPlacement};
use crate::engine::voxel::Grid;

/// Width of the settings column, points.
const SIDE_WIDTH: f32 = 300.0;
/// Depth at which a camera's frustum is drawn, cm: long enough to point at the volume from
/// 3.5 m, short enough not to clutter it.
const FRUSTUM_DEPTH_CM: f64 = 60.0;
/// Length of the drawn world axes, cm (the calibration cube's edge).
const AXIS_LEN_CM: f32 = 50.0;
/// Opacity of ghost voxels (blame), 0-255: see-through enough to read the hull inside.
const GHOST_ALPHA: u8 = 70;
/// Ghost voxels drawn at most per camera: blame of a bad silhouette can be the whole grid.
const MAX_GHOSTS_PER_CAMERA: usize = 60_000;
/// Opacity of the arm model drawn over the view: the voxels behind it stay readable.
const MODEL_ALPHA: u8 = 220;
/// Opacity of the other tracking run's model.
const MODEL_GHOST_ALPHA: u8 = 120;
/// One colour per camera for blame ghosts and frustums.
pub const CAMERA_COLOURS: [Color32; 8] = [
    Color32::from_rgb(230, 80, 80),
    Color32::from_rgb(80, 200, 90),
    Color32::from_rgb(90, 140, 255),
    Color32::from_rgb(240, 200, 60),
    Color32::from_rgb(200, 90, 230),
    Color32::from_rgb(60, 210, 210),
    Color32::from_rgb(250, 140, 40),
    Color32::from_rgb(180, 180, 180),
];

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ColourBy {
    #[default]
    Height,
    /// Skin voxels (the arm volume of the occlusion-aware mode) against the rest.
    Skin,
    /// The hull plus, per camera, the voxels only it removed, as ghosts.
    Blame,
}

#[must_use]
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    None,
    SetCarve(CarveConfig),
    SetGrid(Grid),
}

impl Command {
    pub fn apply(self, doc: &mut Document) {
        match self {
            Command::None => {}
            Command::SetCarve(c) => doc.edit_as("carve", Change::volume(), |p| p.carve = c),
            Command::SetGrid(g) => doc.edit_as("grid", Change::volume(), |p| p.grid = g),
        }
    }
}

/// What a scene was built from (rebuilt when any of it changes).
#[derive(Clone, Debug, PartialEq)]
struct SceneKey {
    generation: u64,
    frame: usize,
    colour: ColourBy,
    model: Option<(TorsoPlacement, [f64; PARAM_COUNT])>,
    ghost: Option<[f64; PARAM_COUNT]>,
}

pub struct VolumePanel {
    pub colour: ColourBy,
    pub show_model: bool,
    pub viewport: Viewport,
    scene: Arc<Scene>,
    key: Option<SceneKey>,
    framed: bool,
}

impl VolumePanel {
    pub fn new(viewport: Viewport) -> Self {
        Self {
            colour: ColourBy::default(),
            show_model: true,
            viewport,
            scene: Arc::new(empty_scene()),
            key: None,
            framed: false,
        }
    }

    /// The scene of the last drawn frame (voxels, lines): what the view shows.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &PanelContext) -> Command {
        let (doc, data, status) = (ctx.doc, ctx.data, ctx.status);
        let pose = doc
            .project
            .initial_pose
            .map(|p| (p.placement, p.params_deg));
        let mut command = Command::None;
        egui::Panel::left("volume_side")
            .default_size(SIDE_WIDTH)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    command = self.side_ui(ui, doc, data, status);
                });
            });
        self.view_ui(ui, doc, data, pose, None);
        command
    }

    /// The 3D view alone (the Pose and Track panels show it too); `ghost` is a second pose
    /// drawn faintly (the other tracking run).
    pub fn view_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        data: Option<&FrameData>,
        pose: Option<(TorsoPlacement, [f64; PARAM_COUNT])>,
        ghost: Option<[f64; PARAM_COUNT]>,
    ) {
        if !self.framed {
            let g = &doc.project.grid;
            let max = g.max_cm();
            self.viewport.frame_box(
                g.origin_cm.map(|v| v as f32),
                [max.x as f32, max.y as f32, max.z as f32],
            );
            self.framed = true;
        }
        let key = SceneKey {
            generation: data.map_or(u64::MAX, |d| d.generation),
            frame: data.map_or(usize::MAX, |d| d.frame),
            colour: self.colour,
            model: pose.filter(|_| self.show_model),
            ghost: ghost.filter(|_| self.show_model),
        };
        if self.key.as_ref() != Some(&key) {
            let generation = self.scene.generation + 1;
            self.scene = Arc::new(build_scene(doc, data, &key, generation));
            self.key = Some(key);
        }
        let response = self.viewport.ui(ui, &self.scene);
        // The model lies inside the carved arm, so its lines would be hidden by the voxels:
        // they are drawn over the view instead (the ghost run first, fainter).
        if let Some((placement, params)) = &key_pose(self.key.as_ref()) {
            let painter = ui.painter_at(response.rect);
            let model = &doc.project.model;
            let draw = |params: &[f64; PARAM_COUNT], alpha: u8, ghost: bool| {
                for (part, a, b) in model_wireframe(model, placement, params) {
                    let to = |p: DVec3| {
                        self.viewport
                            .screen_from_world(response.rect, p.as_vec3().to_array())
                    };
                    let (Some(pa), Some(pb)) = (to(a), to(b)) else {
                        continue;
                    };
                    let c = if ghost {
                        Color32::from_gray(170)
                    } else {
                        PART_COLOURS[part as usize]
                    };
                    let colour = Color32::from_rgba_unmultiplied(c.r(), c.g(), c.b(), alpha);
                    painter.line_segment([pa, pb], egui::Stroke::new(1.5, colour));
                }
            };
            if let Some(g) = self.key.as_ref().and_then(|k| k.ghost) {
                draw(&g, MODEL_GHOST_ALPHA, true);
            }
            draw(params, MODEL_ALPHA, false);
        }
    }

    fn side_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        data: Option<&FrameData>,
        status: &str,
    ) -> Command {
        ui.heading("Volume");
        match data.map(|d| (d, &d.hull)) {
            Some((d, Ok(hull))) => {
                ui.label(format!("Frame {}: {} voxels carved", d.frame, hull.count()));
                if !d.faults.is_empty() {
                    ui.colored_label(
                        ui.visuals().warn_fg_color,
                        format!("left out: {}", super::frame_worker::faults_text(&d.faults)),
                    );
                }
                if let Some(skin) = &hull.skin {
                    ui.label(format!(
                        "{} of them seen as skin (the arm volume)",
                        skin.count()
                    ));
                }
                ui.label(format!(
                    "silhouettes {:.1} ms, carve {:.1} ms",
                    d.silhouette_ms, d.carve_ms
                ));
                ui.label(format!(
                    "{} voxels drawn (the surface)",
                    self.scene.voxels.len()
                ));
            }
            Some((_, Err(e))) => {
                ui.colored_label(Color32::LIGHT_RED, e);
            }
            None => {
                ui.weak(status);
            }
        }
        ui.separator();
        ui.label("Colour by");
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.colour, ColourBy::Height, "Height");
            ui.selectable_value(&mut self.colour, ColourBy::Skin, "Skin");
            ui.selectable_value(&mut self.colour, ColourBy::Blame, "Blame");
        });
        if self.colour == ColourBy::Blame
            && let Some(d) = data
        {
            ui.label("Removed by one camera alone (ghosts):");
            for (c, b) in d.blame.iter().enumerate() {
                ui.colored_label(
                    CAMERA_COLOURS[c % CAMERA_COLOURS.len()],
                    format!("{}: {} voxels", b.camera, b.removed),
                );
            }
        }
        ui.checkbox(&mut self.show_model, "Show the arm model");
        ui.weak("Drag: orbit · right-drag: pan · wheel: zoom · double-click: reset");
        ui.separator();
        let mut command = Command::None;
        let mut carve = doc.project.carve;
        carve_ui(ui, &mut carve);
        if carve != doc.project.carve {
            command = Command::SetCarve(carve);
        }
        ui.separator();
        let mut grid = doc.project.grid;
        grid_ui(ui, &mut grid);
        if grid != doc.project.grid {
            command = Command::SetGrid(grid);
            self.framed = false;
        }
        command
    }
}

fn carve_ui(ui: &mut egui::Ui, carve: &mut CarveConfig) {
    ui.label("Carving");
    ui.horizontal(|ui| {
        ui.selectable_value(
            &mut carve.volume,
            ArmVolume::OcclusionAware,
            "Occlusion-aware",
        );
        ui.selectable_value(
            &mut carve.volume,
            ArmVolume::Silhouette,
            "Silhouette (paper)",
        );
    });
    if carve.volume == ArmVolume::OcclusionAware {
        ui.add(
            egui::Slider::new(&mut carve.min_skin_views, 1..=4).text("Views that must see skin"),
        );
    }
    ui.add(egui::Slider::new(&mut carve.max_rejections, 0..=2).text("Cameras allowed to reject"));
    ui.horizontal(|ui| {
        ui.label("Outside a camera's image:");
        ui.selectable_value(&mut carve.outside, OutsidePolicy::Ignore, "no say");
        ui.selectable_value(&mut carve.outside, OutsidePolicy::Reject, "reject");
    });
}

fn grid_ui(ui: &mut egui::Ui, grid: &mut Grid) {
    ui.label("Grid (world cm)");
    egui::Grid::new("grid_fields").show(ui, |ui| {
        let label = ui.label("origin");
        for v in &mut grid.origin_cm {
            ui.add(egui::DragValue::new(v).speed(1.0))
                .labelled_by(label.id);
        }
        ui.end_row();
        let label = ui.label("voxels");
        for n in &mut grid.dims {
            ui.add(egui::DragValue::new(n).range(1..=1000))
                .labelled_by(label.id);
        }
        ui.end_row();
        let label = ui.label("voxel size");
        ui.add(
            egui::DragValue::new(&mut grid.voxel_cm)
                .range(0.1..=10.0)
                .speed(0.05)
                .suffix(" cm"),
        )
        .labelled_by(label.id);
        ui.end_row();
    });
    if ui.button("Paper's grid (1 cm, 150 x 150 x 100)").clicked() {
        *grid = Grid::default();
    }
}

fn key_pose(key: Option<&SceneKey>) -> Option<(TorsoPlacement, [f64; PARAM_COUNT])> {
    key?.model
}

fn empty_scene() -> Scene {
    Scene {
        origin_cm: [0.0; 3],
        voxel_cm: 1.0,
        voxels: Vec::new(),
        lines: Vec::new(),
        labels: Vec::new(),
        generation: 0,
    }
}

fn rgba(c: Color32, alpha: u8) -> u32 {
    u32::from_le_bytes([c.r(), c.g(), c.b(), alpha])
}

/// Height colour ramp: blue at the grid's bottom to warm at its top.
fn height_colour(t: f32) -> Color32 {
    let t = t.clamp(0.0, 1.0);
    Color32::from_rgb(
        (60.0 + 180.0 * t) as u8,
        (110.0 + 90.0 * (1.0 - (2.0 * t - 1.0).abs())) as u8,
        (230.0 - 170.0 * t) as u8,
    )
}

fn hull_voxels(hull: &Hull, colour: ColourBy) -> Vec<VoxelInstance> {
    let grid = &hull.grid;
    let surface = hull.surface();
    let nz = grid.dims[2].max(2) as f32 - 1.0;
    surface
        .iter()
        .map(|&v| {
            let [i, j, k] = grid.coords(v as usize);
            let c = match colour {
                ColourBy::Skin => {
                    if hull.skin.as_ref().is_some_and(|s| s.contains(v as usize)) {
                        Color32::from_rgb(240, 150, 90)
                    } else {
                        Color32::from_rgb(120, 130, 150)
                    }
                }
                ColourBy::Blame => Color32::from_rgb(200, 200, 200),
                ColourBy::Height => height_colour(k as f32 / nz),
            };
            VoxelInstance {
                ijk: [i as u32, j as u32, k as u32],
                rgba: rgba(c, 255),
            }
        })
        .collect()
}

fn line(a: DVec3, b: DVec3, c: Color32) -> Line {
    Line {
        a_cm: a.as_vec3().to_array(),
        b_cm: b.as_vec3().to_array(),
        rgba: rgba(c, 255),
    }
}

fn box_lines(min: DVec3, max: DVec3, c: Color32) -> Vec<Line> {
    let corner = |i: usize| {
        DVec3::new(
            if i & 1 == 0 { min.x } else { max.x },
            if i & 2 == 0 { min.y } else { max.y },
            if i & 4 == 0 { min.z } else { max.z },
        )
    };
    let mut out = Vec::new();
    for i in 0..8 {
        for bit in [1, 2, 4] {
            if i & bit == 0 {
                out.push(line(corner(i), corner(i | bit), c));
            }
        }
    }
    out
}

/// The frustum of a camera: its centre joined to its image corners at [`FRUSTUM_DEPTH_CM`].
fn frustum_lines(camera: &Camera, c: Color32) -> Vec<Line> {
    let [w, h] = camera.image_size_px.map(f64::from);
    let centre = camera.center_in_world();
    let corners = [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]].map(|[u, v]| {
        let ray = camera.ray_through(glam::DVec2::new(u, v));
        ray.at(FRUSTUM_DEPTH_CM)
    });
    let mut out: Vec<Line> = corners.iter().map(|&p| line(centre, p, c)).collect();
    for i in 0..4 {
        out.push(line(corners[i], corners[(i + 1) % 4], c));
    }
    out
}

fn build_scene(doc: &Document, data: Option<&FrameData>, key: &SceneKey, generation: u64) -> Scene {
    let grid = data
        .and_then(|d| d.hull.as_ref().ok())
        .map_or(doc.project.grid, |h| h.grid);
    let mut voxels = Vec::new();
    if let Some(d) = data
        && let Ok(hull) = &d.hull
    {
        voxels = hull_voxels(hull, key.colour);
        if key.colour == ColourBy::Blame {
            for (c, blame) in d.blame.iter().enumerate() {
                let colour = CAMERA_COLOURS[c % CAMERA_COLOURS.len()];
                voxels.extend(blame.voxels.iter().take(MAX_GHOSTS_PER_CAMERA).map(|&v| {
                    let [i, j, k] = grid.coords(v as usize);
                    VoxelInstance {
                        ijk: [i as u32, j as u32, k as u32],
                        rgba: rgba(colour, GHOST_ALPHA),
                    }
                }));
            }
        }
    }
    let min = DVec3::from(grid.origin_cm);
    let mut lines = box_lines(min, grid.max_cm(), Color32::from_gray(140));
    for (axis, colour) in [
        (DVec3::X, Color32::from_rgb(230, 60, 60)),
        (DVec3::Y, Color32::from_rgb(60, 200, 60)),
        (DVec3::Z, Color32::from_rgb(70, 120, 255)),
    ] {
        lines.push(line(DVec3::ZERO, axis * f64::from(AXIS_LEN_CM), colour));
    }
    let mut labels = Vec::new();
    for (c, cam) in doc.project.cameras.iter().enumerate() {
        let Ok(camera) = cam.camera() else {
            continue;
        };
        lines.extend(frustum_lines(
            &camera,
            CAMERA_COLOURS[c % CAMERA_COLOURS.len()],
        ));
        labels.push((
            camera.center_in_world().as_vec3().to_array(),
            cam.name.clone(),
        ));
    }
    Scene {
        origin_cm: grid.origin_cm.map(|v| v as f32),
        voxel_cm: grid.voxel_cm as f32,
        voxels,
        lines,
        labels,
        generation,
    }
}
