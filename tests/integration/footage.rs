//! Someone's own footage, end to end by the command line: the studio's PNG folders taken as
//! if they were a user's recordings (no truth, no matrices) go through `voxarm new`, clicks
//! from CSV, `voxarm set`, `voxarm pose`, `voxarm calibrate`, `carve` and `track`; the result
//! is checked against the studio's truth, which the project itself never sees.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;

use serde_json::Value;
use voxarm::engine::project::Project;
use voxarm::engine::studio::truth::Truth;
use voxarm::engine::studio::{self, StudioConfig};
use voxarm::engine::track::{self, metrics};

use super::track::track_runs;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxarm-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `voxarm ARGS --json`; returns (exit code, the JSON it printed).
fn voxarm(args: &[&str]) -> (i32, Value) {
    let out = Command::new(env!("CARGO_BIN_EXE_voxarm"))
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "voxarm {args:?} printed no JSON ({e}): {stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code().unwrap_or(-1), json)
}

fn ok(args: &[&str]) -> Value {
    let (code, json) = voxarm(args);
    assert_eq!(code, 0, "voxarm {args:?}: {json}");
    json
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn a_project_from_plain_image_folders_calibrates_carves_and_tracks_like_the_demo() {
    let dir = temp_dir("footage");
    let studio_dir = dir.join("studio");
    let config = StudioConfig {
        frames: 60,
        ..StudioConfig::default()
    };
    studio::generate(&config, &studio_dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let studio_path = studio_dir.join("project.json");
    let studio_project = Project::load(&studio_path).unwrap();

    // The footage: one folder per camera with its frames, plus a background and a cube shot,
    // and a folder of chessboard pictures for the lens.
    let mut args: Vec<String> = vec!["new".into(), "--out".into(), s(&dir.join("mine"))];
    for cam in &studio_project.cameras {
        let folder = studio_dir.join("images").join(&cam.name);
        let boards = folder.join("boards");
        args.push(format!("--camera={}={}", cam.name, s(&folder)));
        args.push(format!("--board={}={}", cam.name, s(&boards)));
        args.push(format!(
            "--background={}={}",
            cam.name,
            s(&folder.join("background.png"))
        ));
        args.push(format!(
            "--calibration={}={}",
            cam.name,
            s(&folder.join("calibration.png"))
        ));
    }
    args.extend(["--target".into(), s(&studio_dir.join("target.json"))]);
    args.extend(["--fps".into(), "30".into()]);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let made = ok(&argv);
    assert_eq!(made["frames"], 60);
    assert_eq!(made["first_number"], 0);
    let mine = dir.join("mine/project.json");
    let fresh = Project::load(&mine).unwrap();
    assert!(
        fresh.initial_pose.is_none() && fresh.cameras.iter().all(|c| c.image_from_world.is_none())
    );
    assert!(fresh.cameras.iter().all(|c| c.correspondences.is_empty()));
    assert!(!dir.join("mine/truth.json").exists());

    // Not calibrated yet: carving says what to do.
    let (code, err) = voxarm(&["carve", &s(&mine)]);
    assert_eq!(code, 1);
    assert!(
        err["error"].as_str().unwrap().contains("voxarm calibrate"),
        "{err}"
    );

    // Clicks by CSV (the studio's simulated clicks), then calibrate.
    let csv = dir.join("clicks.csv");
    ok(&["points", "export", &s(&studio_path), "--out", &s(&csv)]);
    let imported = ok(&["points", "import", &s(&mine), &s(&csv)]);
    let clicks: usize = studio_project
        .cameras
        .iter()
        .map(|c| c.correspondences.len())
        .sum();
    assert_eq!(imported["imported"], clicks);
    let lenses = ok(&["intrinsics", &s(&mine)]);
    assert_eq!(lenses["cameras"].as_array().unwrap().len(), 4, "{lenses}");
    let solved = ok(&["calibrate", &s(&mine)]);
    for cam in solved["cameras"].as_array().unwrap() {
        assert_eq!(cam["method"], "pnp", "{cam}");
    }

    // The voxel space around the person, and the first frame's pose, by script.
    let grid = serde_json::to_string(&studio_project.grid).unwrap();
    ok(&["set", &s(&mine), &format!("grid={grid}")]);
    let pose_file = dir.join("pose.json");
    std::fs::write(
        &pose_file,
        serde_json::to_string(&studio_project.initial_pose).unwrap(),
    )
    .unwrap();
    ok(&["pose", &s(&mine), "--from", &s(&pose_file)]);

    let carved = ok(&["carve", &s(&mine), "--frame", "5"]);
    assert!(carved["occupied"].as_u64().unwrap() > 1000, "{carved}");
    let poses = dir.join("poses.csv");
    ok(&["track", &s(&mine), "--kalman", "on", "--out", &s(&poses)]);
    let rows = std::fs::read_to_string(&poses).unwrap().lines().count();
    assert_eq!(rows, 61, "a header and one row per frame");

    // Checked against the truth the project never saw.
    let project = Project::load(&mine).unwrap();
    let voxel = project.grid.voxel_cm;
    let runs = track_runs(project, &mine, track::KalmanRuns::On).unwrap();
    let truth = Truth::load(&studio_dir.join("truth.json")).unwrap();
    let m = metrics::evaluate(&runs[0], &truth, &metrics::shared_low_match(&runs));
    println!("footage project, kalman on: {m:?}");
    // The demo's targets, in voxels (tests/integration/track.rs says why).
    assert!(
        m.elbow_err_cm.mean <= 2.0 * voxel,
        "elbow {:?}",
        m.elbow_err_cm
    );
    assert!(
        m.wrist_err_cm.mean <= 3.0 * voxel,
        "wrist {:?}",
        m.wrist_err_cm
    );
    assert!(m.angle_rmse_deg <= 5.0, "angle RMSE {}", m.angle_rmse_deg);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn footage_mistakes_are_named_by_file() {
    let dir = temp_dir("footage-bad");
    let a = dir.join("a");
    let b = dir.join("b");
    for (folder, numbers) in [(&a, 0..5), (&b, 0..5)] {
        std::fs::create_dir_all(folder).unwrap();
        for n in numbers {
            image::RgbImage::new(8, 6)
                .save(folder.join(format!("f_{n:03}.png")))
                .unwrap();
        }
    }
    std::fs::remove_file(b.join("f_002.png")).unwrap();
    let out = s(&dir.join("p"));
    let cam_a = format!("--camera=a={}", s(&a));
    let cam_b = format!("--camera=b={}", s(&b));
    let (code, err) = voxarm(&["new", "--out", &out, &cam_a, &cam_b]);
    assert_eq!(code, 1);
    let message = err["error"].as_str().unwrap();
    assert!(
        message.contains("f_002.png") && message.contains("missing"),
        "{message}"
    );

    image::RgbImage::new(8, 6)
        .save(b.join("f_002.png"))
        .unwrap();
    std::fs::write(a.join("f_003.png"), b"not a png").unwrap();
    let (_, err) = voxarm(&["new", "--out", &out, &cam_a, &cam_b]);
    assert!(
        err["error"].as_str().unwrap().contains("f_003.png"),
        "{err}"
    );

    image::RgbImage::new(8, 6)
        .save(a.join("f_003.png"))
        .unwrap();
    // Board pictures must be a folder (of chessboard pictures).
    let board = format!("--board=a={}", s(&a.join("f_000.png")));
    let (code, err) = voxarm(&["new", "--out", &out, &cam_a, &cam_b, &board]);
    assert_eq!(code, 1);
    assert!(
        err["error"].as_str().unwrap().contains("not a folder"),
        "{err}"
    );
    let made = ok(&["new", "--out", &out, &cam_a, &cam_b]);
    assert_eq!(made["frames"], 5);
    let (code, err) = voxarm(&["new", "--out", &out, &cam_a, &cam_b]);
    assert_eq!(
        code, 1,
        "an existing project is not replaced without --force"
    );
    assert!(err["error"].as_str().unwrap().contains("--force"), "{err}");

    // A video with no ffmpeg to decode it: the message names the program and the way out.
    std::fs::write(dir.join("clip.mp4"), b"\0\0\0\x18ftypmp42").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_voxarm"))
        .args([
            "new",
            "--out",
            &s(&dir.join("v")),
            &format!("--camera=a={}", s(&dir.join("clip.mp4"))),
            "--json",
        ])
        .env("VOXARM_FFMPEG", dir.join("no-such-ffmpeg"))
        .output()
        .unwrap();
    let err: Value = serde_json::from_slice(&out.stdout).unwrap();
    let message = err["error"].as_str().unwrap();
    assert!(
        message.contains("no-such-ffmpeg") && message.contains("install"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

pub(crate) fn have_ffmpeg() -> bool {
    let found = Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        assert!(
            std::env::var("REQUIRE_FFMPEG_TESTS").as_deref() != Ok("1"),
            "REQUIRE_FFMPEG_TESTS=1 but there is no ffmpeg"
        );
        println!("SKIPPED: no ffmpeg on the PATH");
    }
    found
}

#[test]
fn a_video_is_decoded_once_into_the_frame_cache() {
    if !have_ffmpeg() {
        return;
    }
    let dir = temp_dir("footage-video");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let picture = |n: u32| {
        image::RgbImage::from_fn(64, 48, |x, y| {
            let inside =
                (i64::from(x) - 4 * i64::from(n)).abs() < 8 && (i64::from(y) - 24).abs() < 8;
            if inside {
                image::Rgb([230, 40, 40])
            } else {
                image::Rgb([(x * 3) as u8, (y * 4) as u8, 90])
            }
        })
    };
    for n in 0..12 {
        picture(n)
            .save(frames.join(format!("f_{n:03}.png")))
            .unwrap();
    }
    // Lossless RGB video, so the cache can be compared with the pictures.
    let status = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-framerate", "25", "-i"])
        .arg(frames.join("f_%03d.png"))
        .args(["-c:v", "ffv1", "-pix_fmt", "bgr0"])
        .arg(dir.join("clip.mkv"))
        .status()
        .unwrap();
    assert!(status.success());
    let project_dir = dir.join("p");
    let camera = format!("--camera=side={}", s(&dir.join("clip.mkv")));
    let made = ok(&["new", "--out", &s(&project_dir), &camera]);
    assert_eq!(made["frames"], 12);
    assert_eq!(made["fps"], 25.0);
    let path = project_dir.join("project.json");
    let project = Project::load(&path).unwrap();
    assert_eq!(
        project.cameras[0].images.frames.as_deref(),
        Some("cache/side/frame_%06d.jpg")
    );
    let pipeline_project = project.clone();
    for n in [0usize, 5, 11] {
        let cam = &pipeline_project.cameras[0];
        let got = voxarm::engine::pipeline::load_camera_image(
            &path,
            cam,
            voxarm::engine::pipeline::CameraImage::Frame(n),
        )
        .unwrap()
        .unwrap();
        let want = picture(n as u32);
        let diff: f64 = got
            .as_raw()
            .iter()
            .zip(want.as_raw())
            .map(|(a, b)| f64::from(a.abs_diff(*b)))
            .sum::<f64>()
            / want.as_raw().len() as f64;
        // JPEG at quality 2 of 31 with 4:2:0 chroma: a few levels on average.
        assert!(diff < 8.0, "frame {n} differs by {diff} levels on average");
    }
    // Made again from the same video: the cache is reused, not decoded again.
    let first = project_dir.join("cache/side/frame_000000.jpg");
    let stamp = std::fs::metadata(&first).unwrap().modified().unwrap();
    ok(&["new", "--out", &s(&project_dir), &camera, "--force"]);
    assert_eq!(
        std::fs::metadata(&first).unwrap().modified().unwrap(),
        stamp
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
