//! The synthetic studio: films a person moving their arms with calibrated virtual cameras,
//! as the paper's rig did (section 5), and writes a complete project plus the exact truth.
//!
//! Output layout of `generate(.., DIR)`:
//! - `DIR/project.json`: cameras with image sizes but no matrices, the simulated clicks on the
//!   calibration cube (true projections + Gaussian click noise), image paths;
//! - `DIR/target.json`: the calibration target the clicks refer to (the 50 cm cube);
//! - `DIR/truth.json`: true matrices and centres, per frame the 8 motion parameters, the
//!   torso's placement (lean and shoulder offsets included), the joint and head positions,
//!   the disturbances ([`truth`]);
//! - `DIR/images/<camera>/background.png`, `calibration.png`, `frame_000000.png`, ...
//!   (8-bit RGB PNG).
//!
//! A BVH clip that moves the torso ([`RootMode::Yaw`], [`RootMode::Full`]) is filmed by the
//! paper's rig with each camera moved back as far as needed to keep the person in view
//! ([`framing`]); the voxel grid is grown to the whole motion (arms, torso and head).
//!
//! Rendering is CPU ray casting of analytic shapes ([`render`]), deterministic for a seed.
//! World: cm, X the person's front, Y the person's left, Z up, origin at the waist.

pub mod boards;
pub mod disturb;
pub mod framing;
pub mod noise;
pub mod render;
pub mod rig;
pub mod room;
pub mod scene;
pub mod shapes;
pub mod truth;
mod write;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

use crate::engine::bvh::{Bvh, BvhError};
use crate::engine::calib::Correspondence;
use crate::engine::calib::board::BoardSpec;
use crate::engine::camera::{Camera, CameraError, RadialDistortion};
use crate::engine::motion::{self, MotionClip, MotionError, RootMode};
use crate::engine::pose;
use crate::engine::target::{CUBE50_JSON, Target};

use disturb::{DisturbanceConfig, Schedule};
use render::{CameraRenderer, RenderSettings};
use room::{Lighting, Room};
use scene::{PersonShape, Scene};

/// Markers closer than this to the image border are not clicked (a person would not trust
/// a half-visible marker).
const CLICK_BORDER_PX: f64 = 4.0;
/// A marker is clicked when at least this share of its disc is visible.
const CLICK_MIN_VISIBLE: f64 = 0.6;

/// Everything a studio run depends on; `Default` is the built-in demo.
#[derive(Clone, Debug, PartialEq)]
pub struct StudioConfig {
    pub frames: usize,
    pub fps: f64,
    pub seed: u64,
    /// Drive the person from a BVH clip instead of the procedural gestures.
    pub bvh: Option<PathBuf>,
    pub bvh_root: RootMode,
    pub cameras: usize,
    pub width: u32,
    pub height: u32,
    /// Radial lens distortion of every camera (0 = pinhole).
    pub k1: f64,
    /// Sensor noise, 8-bit levels.
    pub noise_sigma: f64,
    /// Standard deviation of the simulated calibration clicks, px.
    pub click_noise_px: f64,
    /// Chessboard images per camera for the lens calibration (0: none).
    pub board_views: usize,
    /// The board in those images: a chessboard, or a ChArUco board.
    pub board: BoardSpec,
    pub disturbances: DisturbanceConfig,
}

impl Default for StudioConfig {
    /// 150 frames at 30 fps (5 s of mixed gestures), the paper's 4 cameras at 640x480, sensor
    /// noise of 2 levels (a well-lit CCD), 0.5 px click noise (a careful person with a
    /// magnifier), one 10-frame occlusion of the left forearm.
    fn default() -> Self {
        Self {
            frames: 150,
            fps: 30.0,
            seed: 1,
            bvh: None,
            bvh_root: RootMode::Fixed,
            cameras: 4,
            width: 640,
            height: 480,
            k1: 0.0,
            noise_sigma: 2.0,
            click_noise_px: 0.5,
            board_views: boards::DEFAULT_BOARD_VIEWS,
            board: BoardSpec::default(),
            disturbances: DisturbanceConfig {
                occlusion: true,
                dropped_frames: 0,
                lighting_change: false,
                noise_burst: false,
            },
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum StudioError {
    #[error("studio setting {name} = {value} is out of range: {hint}")]
    Config {
        name: &'static str,
        value: String,
        hint: &'static str,
    },
    #[error(transparent)]
    Bvh(#[from] BvhError),
    #[error(transparent)]
    Motion(#[from] MotionError),
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("cannot write {path}: {message}; check the output folder and free disk space")]
    Write { path: PathBuf, message: String },
    /// Even `max_scale` times farther back, `camera` would not see `part` in `frame`.
    #[error(
        "the person leaves camera {camera}'s view in frame {frame} ({part}) even with the camera {max_scale} times farther back; film fewer frames, or use --bvh-root yaw to keep the person at the origin"
    )]
    OutOfView {
        camera: String,
        frame: usize,
        part: &'static str,
        max_scale: f64,
    },
    #[error("cancelled")]
    Cancelled,
}

/// What a run produced.
#[derive(Clone, Debug, PartialEq)]
pub struct StudioSummary {
    pub out_dir: PathBuf,
    pub frames: usize,
    pub cameras: usize,
    pub images: usize,
    pub clicks: usize,
    /// Per camera, how far it was moved back from the paper's rig to keep the person in
    /// view (1 = not moved; see [`framing`]).
    pub camera_distance_scales: Vec<(String, f64)>,
    pub seconds: f64,
    pub disturbances: Vec<serde_json::Value>,
}

fn check(config: &StudioConfig) -> Result<(), StudioError> {
    let bad = |name, value: String, hint| Err(StudioError::Config { name, value, hint });
    if config.frames == 0 || config.frames > 100_000 {
        return bad("frames", config.frames.to_string(), "use 1 to 100000");
    }
    if !(config.fps > 0.0 && config.fps <= 1000.0) {
        return bad(
            "fps",
            config.fps.to_string(),
            "use a rate above 0 and up to 1000",
        );
    }
    if config.cameras == 0 || config.cameras > 32 {
        return bad("cameras", config.cameras.to_string(), "use 1 to 32 cameras");
    }
    for (name, v) in [("width", config.width), ("height", config.height)] {
        if !(32..=8192).contains(&v) {
            return bad(name, v.to_string(), "use 32 to 8192 pixels");
        }
    }
    if !(config.k1.is_finite() && config.k1.abs() <= 0.5) {
        return bad(
            "k1",
            config.k1.to_string(),
            "use a distortion between -0.5 and 0.5",
        );
    }
    if !(config.noise_sigma.is_finite() && (0.0..=64.0).contains(&config.noise_sigma)) {
        return bad(
            "noise",
            config.noise_sigma.to_string(),
            "use 0 to 64 levels",
        );
    }
    if config.board_views > 200 {
        return bad(
            "board views",
            config.board_views.to_string(),
            "use 0 to 200 board images per camera",
        );
    }
    if !(config.click_noise_px.is_finite() && (0.0..=20.0).contains(&config.click_noise_px)) {
        return bad(
            "click noise",
            config.click_noise_px.to_string(),
            "use 0 to 20 px",
        );
    }
    Ok(())
}

/// The motion the studio films.
pub fn motion_clip(config: &StudioConfig) -> Result<MotionClip, StudioError> {
    Ok(match &config.bvh {
        None => motion::procedural(config.frames, config.fps, config.seed),
        Some(path) => {
            let bvh = Bvh::load(path)?;
            motion::retarget_bvh(&bvh, config.fps, Some(config.frames), config.bvh_root)?
        }
    })
}

/// The paper's rig of the studio's cameras (true calibration); [`generate`] moves them back
/// for a clip that would leave their view ([`framing::framed_cameras`]).
pub fn cameras(config: &StudioConfig) -> Result<Vec<Camera>, StudioError> {
    let distortion = RadialDistortion {
        k1: config.k1,
        k2: 0.0,
    };
    Ok(rig::cameras(
        config.cameras,
        config.width,
        config.height,
        distortion,
    )?)
}

/// The person in a frame of the clip.
pub fn person_at(clip: &MotionClip, frame: usize) -> (PersonShape, [f64; pose::PARAM_COUNT]) {
    let f = &clip.frames[frame];
    let shape = PersonShape {
        placement: f.placement,
        head_dir_in_torso: f.head_dir_in_torso,
        ..PersonShape::default()
    };
    (shape, f.params_deg)
}

/// Everything in the room for one frame: the person and any occluder.
pub fn frame_objects(
    clip: &MotionClip,
    schedule: &Schedule,
    frame: usize,
) -> Vec<shapes::Primitive> {
    let (shape, params) = person_at(clip, frame);
    let mut objects = scene::person_primitives(&shape, &params);
    if let Some(occluder) = schedule.occluder_at(frame) {
        objects.push(occluder.primitive(0));
    }
    objects
}

/// Renders the whole studio into `out_dir`. `progress(done, total)` is called from worker
/// threads; setting `cancel` stops the run at the next image.
pub fn generate(
    config: &StudioConfig,
    out_dir: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<StudioSummary, StudioError> {
    let started = Instant::now();
    check(config)?;
    let clip = motion_clip(config)?;
    let (cameras, camera_distance_scales) = framing::framed_cameras(config, &clip)?;
    let frames = clip.frames.len();
    let shape = PersonShape::default();
    let schedule = disturb::plan(&config.disturbances, &cameras, &clip, &shape, config.seed);
    let target = Target::cube50();
    let room = Room::default();
    let lighting = Lighting::default();
    let renderers: Vec<CameraRenderer> = cameras
        .par_iter()
        .map(|c| CameraRenderer::new(c, &room, &lighting))
        .collect();
    write::prepare_dirs(out_dir, &cameras)?;

    let board_spec = config.board;
    let board_jobs: Vec<(usize, usize, render::PlacedBoard)> = cameras
        .iter()
        .enumerate()
        .flat_map(|(c, cam)| {
            boards::board_poses(cam, &board_spec, config.board_views, config.seed, c)
                .into_iter()
                .enumerate()
                .map(move |(k, b)| (c, k, b))
        })
        .collect();
    let total = cameras.len() * (frames + 2) + board_jobs.len();
    let done = AtomicUsize::new(0);
    let tick = || progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
    let settings = |camera: usize, stream: u64, noise_factor: f64, gain: f64| RenderSettings {
        noise_sigma: config.noise_sigma * noise_factor,
        gain,
        seed: config.seed,
        stream: (camera as u64) * 1_000_000 + stream,
    };

    // Empty room and calibration cube, per camera.
    let points: Vec<_> = target.points.iter().map(|p| p.in_world_cm).collect();
    let cube = scene::cube_frame_primitives(&points, &target.edges);
    let fixed: Vec<(usize, &str, Vec<shapes::Primitive>, u64)> = (0..cameras.len())
        .flat_map(|c| {
            [
                (c, "background", Vec::new(), 999_998),
                (c, "calibration", cube.clone(), 999_999),
            ]
        })
        .collect();
    fixed
        .par_iter()
        .try_for_each(|(c, name, objects, stream)| {
            if cancel.load(Ordering::Relaxed) {
                return Err(StudioError::Cancelled);
            }
            let img = renderers[*c].render(objects, &settings(*c, *stream, 1.0, 1.0));
            write::png(
                &out_dir.join(write::image_rel(&cameras[*c], name)),
                &img.rgb,
            )?;
            tick();
            Ok(())
        })?;

    // The chessboard held in front of each camera, for its lens.
    board_jobs.par_iter().try_for_each(|(c, k, board)| {
        if cancel.load(Ordering::Relaxed) {
            return Err(StudioError::Cancelled);
        }
        let s = settings(*c, BOARD_STREAM + *k as u64, 1.0, 1.0);
        let rgb = renderers[*c].render_board(board, &s);
        write::png(&out_dir.join(write::board_rel(&cameras[*c], *k)), &rgb)?;
        tick();
        Ok(())
    })?;

    // Motion frames.
    let jobs: Vec<(usize, usize)> = (0..frames)
        .flat_map(|f| (0..cameras.len()).map(move |c| (f, c)))
        .collect();
    jobs.par_iter().try_for_each(|&(f, c)| {
        if cancel.load(Ordering::Relaxed) {
            return Err(StudioError::Cancelled);
        }
        let path = out_dir.join(write::frame_rel(&cameras[c], f));
        let rgb = if schedule.is_dropped(c, f) {
            image::RgbImage::new(config.width, config.height)
        } else {
            let objects = frame_objects(&clip, &schedule, f);
            let s = settings(
                c,
                f as u64,
                schedule.noise_factor_at(f),
                schedule.gain_at(f),
            );
            renderers[c].render(&objects, &s).rgb
        };
        write::png(&path, &rgb)?;
        tick();
        Ok(())
    })?;

    let cube_scene = Scene {
        objects: cube,
        room,
        lighting,
    };
    let clicks = simulate_clicks(&cameras, &target, &cube_scene, config);
    let click_count = clicks.iter().map(Vec::len).sum();
    write::project(out_dir, config, &cameras, clicks, &clip, &board_spec)?;
    let disturbances = schedule.describe(&cameras);
    write::truth(
        out_dir,
        &cameras,
        &clip,
        &shape,
        &schedule,
        disturbances.clone(),
    )?;
    Ok(StudioSummary {
        out_dir: out_dir.to_path_buf(),
        frames,
        cameras: cameras.len(),
        images: total,
        clicks: click_count,
        camera_distance_scales: cameras
            .iter()
            .map(|c| c.name.clone())
            .zip(camera_distance_scales)
            .collect(),
        seconds: started.elapsed().as_secs_f64(),
        disturbances,
    })
}

/// Noise streams of the board images (frames use their index, the room and cube 999_998/9).
const BOARD_STREAM: u64 = 990_000;

/// The clicks a careful person makes on the calibration image: every marker that is mostly
/// visible and inside the image, at its true projection plus Gaussian noise.
pub fn simulate_clicks(
    cameras: &[Camera],
    target: &Target,
    cube_scene: &Scene,
    config: &StudioConfig,
) -> Vec<Vec<Correspondence>> {
    cameras
        .iter()
        .enumerate()
        .map(|(c, cam)| {
            let mut rng = ChaCha8Rng::seed_from_u64(config.seed.wrapping_mul(7919) + c as u64);
            let normal = Normal::new(0.0, config.click_noise_px.max(f64::MIN_POSITIVE)).ok();
            let mut out = Vec::new();
            for (i, p) in target.points.iter().enumerate() {
                let Some(px) = cam.project(p.in_world_cm) else {
                    continue;
                };
                let [w, h] = cam.image_size_px;
                let inside = px.x > CLICK_BORDER_PX
                    && px.y > CLICK_BORDER_PX
                    && px.x < f64::from(w) - CLICK_BORDER_PX
                    && px.y < f64::from(h) - CLICK_BORDER_PX;
                let visible = cube_scene.visible_fraction(
                    cam.center_in_world(),
                    p.in_world_cm,
                    scene::MARKER_RADIUS_CM,
                    scene::marker_primitive_id(i),
                );
                if !inside || visible < CLICK_MIN_VISIBLE {
                    continue;
                }
                let (dx, dy) = match (&normal, config.click_noise_px > 0.0) {
                    (Some(n), true) => (n.sample(&mut rng), n.sample(&mut rng)),
                    _ => (0.0, 0.0),
                };
                out.push(Correspondence {
                    point: p.name.clone(),
                    pixel_px: [px.x + dx, px.y + dy],
                    clicked_px: None,
                });
            }
            out
        })
        .collect()
}

/// The built-in target's JSON, written beside a studio project.
pub fn target_json() -> &'static str {
    CUBE50_JSON
}
