//! `voxarm studio --out DIR`: render the synthetic studio (a complete project plus truth).

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use serde_json::json;

use super::{OnOff, Outcome};
use crate::engine::calib::board::BoardSpec;
use crate::engine::motion::RootMode;
use crate::engine::studio::{self, StudioConfig};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder (created; existing files of a previous run are overwritten).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of frames.
    #[arg(long, default_value_t = StudioConfig::default().frames)]
    pub frames: usize,
    /// Frame rate.
    #[arg(long, default_value_t = StudioConfig::default().fps)]
    pub fps: f64,
    /// Seed of every random choice (noise, clicks, gesture variation).
    #[arg(long, default_value_t = StudioConfig::default().seed)]
    pub seed: u64,
    /// Drive the person from a BVH clip's shoulder and elbow rotations.
    #[arg(long)]
    pub bvh: Option<PathBuf>,
    /// With --bvh: how much of the clip's upper body to follow: fixed (the paper's person,
    /// upright at the origin), yaw (the torso turns and leans, shoulders and head move), or
    /// full (yaw plus the hips' path, centred on the origin; cameras move back if needed).
    #[arg(long, default_value = "fixed", value_parser = parse_root)]
    pub bvh_root: RootMode,
    /// Number of cameras (the paper's 4 first, then a ring).
    #[arg(long, default_value_t = StudioConfig::default().cameras)]
    pub cameras: usize,
    #[arg(long, default_value_t = StudioConfig::default().width)]
    pub width: u32,
    #[arg(long, default_value_t = StudioConfig::default().height)]
    pub height: u32,
    /// Radial lens distortion k1 of every camera.
    #[arg(long, default_value_t = 0.0)]
    pub k1: f64,
    /// Sensor noise (standard deviation, 8-bit levels).
    #[arg(long, default_value_t = StudioConfig::default().noise_sigma)]
    pub noise: f64,
    /// Calibration click noise (standard deviation, px).
    #[arg(long, default_value_t = StudioConfig::default().click_noise_px)]
    pub click_noise: f64,
    /// Chessboard pictures per camera for `voxarm intrinsics` (0: none).
    #[arg(long, default_value_t = StudioConfig::default().board_views)]
    pub board_views: usize,
    /// The board in those pictures: `chessboard` (9 x 6 inner corners, 3 cm squares) or
    /// `charuco` (the same with OpenCV's DICT_4X4_50 markers, 70 % of a square).
    #[arg(long, default_value = "chessboard", value_parser = parse_board)]
    pub board: BoardSpec,
    /// A box hides the left forearm from one camera for ~10 frames.
    #[arg(long, default_value = "on")]
    pub occlusion: OnOff,
    /// Number of black (dropped) frames, at random cameras and frames.
    #[arg(long, default_value_t = 0)]
    pub dropped_frames: usize,
    /// The light dims for 8 frames.
    #[arg(long, default_value = "off")]
    pub lighting_change: OnOff,
    /// The sensor noise rises fourfold for 8 frames.
    #[arg(long, default_value = "off")]
    pub noise_burst: OnOff,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_board(s: &str) -> Result<BoardSpec, String> {
    match s {
        "chessboard" => Ok(BoardSpec::default()),
        "charuco" => Ok(BoardSpec::charuco()),
        _ => Err(format!("unknown board '{s}': use chessboard or charuco")),
    }
}

fn parse_root(s: &str) -> Result<RootMode, String> {
    match s {
        "fixed" => Ok(RootMode::Fixed),
        "yaw" => Ok(RootMode::Yaw),
        "full" => Ok(RootMode::Full),
        _ => Err(format!("unknown root mode '{s}': use fixed, yaw or full")),
    }
}

impl Args {
    pub fn config(&self) -> StudioConfig {
        let mut config = StudioConfig {
            frames: self.frames,
            fps: self.fps,
            seed: self.seed,
            bvh: self.bvh.clone(),
            bvh_root: self.bvh_root,
            cameras: self.cameras,
            width: self.width,
            height: self.height,
            k1: self.k1,
            noise_sigma: self.noise,
            click_noise_px: self.click_noise,
            board_views: self.board_views,
            board: self.board,
            ..StudioConfig::default()
        };
        config.disturbances.occlusion = self.occlusion.is_on();
        config.disturbances.dropped_frames = self.dropped_frames;
        config.disturbances.lighting_change = self.lighting_change.is_on();
        config.disturbances.noise_burst = self.noise_burst.is_on();
        config
    }
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let config = args.config();
    let cancel = AtomicBool::new(false);
    let show_progress = !args.json;
    let progress = |done: usize, total: usize| {
        if show_progress && (done.is_multiple_of(50) || done == total) {
            eprint!("\rrendering {done}/{total} images");
            let _ = std::io::stderr().flush();
        }
    };
    let summary = studio::generate(&config, &args.out, &progress, &cancel)?;
    if show_progress {
        eprintln!();
    }
    let mut text = format!(
        "wrote {} ({} frames x {} cameras, {} images, {} clicks) in {:.2} s\n",
        summary.out_dir.display(),
        summary.frames,
        summary.cameras,
        summary.images,
        summary.clicks,
        summary.seconds
    );
    if summary
        .camera_distance_scales
        .iter()
        .any(|(_, s)| *s != 1.0)
    {
        let moved: Vec<String> = summary
            .camera_distance_scales
            .iter()
            .map(|(name, s)| format!("{name} x{s:.2}"))
            .collect();
        text.push_str(&format!(
            "cameras moved back to keep the person in view: {}\n",
            moved.join(", ")
        ));
    }
    Ok(Outcome {
        json: json!({
            "out": summary.out_dir,
            "frames": summary.frames,
            "cameras": summary.cameras,
            "images": summary.images,
            "clicks": summary.clicks,
            "camera_distance_scales": summary.camera_distance_scales,
            "seconds": summary.seconds,
            "disturbances": summary.disturbances,
        }),
        text,
        exit_code: 0,
    })
}
