//! The command line as a new user meets it, by the built binary: the README's `set` example,
//! a rejected setting, argument mistakes under `--json`, `import pmatrix` with frame folders,
//! the paths `new` stores, and what `carve` shows headless (`--masks`, the skin-coloured PLY).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;

use serde_json::Value;
use voxarm::engine::hull_export::{NOT_SKIN_RGB, SKIN_RGB};
use voxarm::engine::project::Project;
use voxarm::engine::studio::{self, StudioConfig};

use crate::calib_formats::voxarm;
use crate::track::calibrate;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxarm-test-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A copy of the hand-written four-camera example (cameras front, above, right_front,
/// left_front).
fn example_project(dir: &Path) -> PathBuf {
    let path = dir.join("project.json");
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/examples/four_cameras");
    std::fs::copy(example.join("project.json"), &path).unwrap();
    path
}

/// The `KEY=VALUE` examples the README's command table gives for `voxarm set`.
fn readme_set_examples() -> Vec<String> {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let row = readme
        .lines()
        .find(|l| l.starts_with("| `voxarm set PROJECT"))
        .expect("the README's command table has a row for voxarm set");
    row.split('`')
        .skip(1)
        .step_by(2)
        .filter(|code| code.contains('=') && !code.starts_with("voxarm"))
        .map(str::to_string)
        .collect()
}

/// The value at a dotted key, list items by name, as `set` reads keys.
fn at<'a>(root: &'a Value, key: &str) -> &'a Value {
    key.split('.').fold(root, |node, seg| match node {
        Value::Array(items) => items
            .iter()
            .find(|i| i["name"] == seg)
            .unwrap_or_else(|| panic!("no item {seg} in {key}")),
        other => &other[seg],
    })
}

/// Equal JSON, numbers compared by value (`40` and `40.0` are one number).
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(a, b)| same(a, b))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
        }
        _ => a == b,
    }
}

#[test]
fn the_readme_set_example_works_as_written() {
    let dir = scratch("readme-set");
    let project = example_project(&dir);
    let examples = readme_set_examples();
    assert!(
        examples
            .iter()
            .any(|e| e.starts_with("cameras.front.silhouette.threshold=")),
        "{examples:?}"
    );
    let mut args = vec!["set", s(&project)];
    args.extend(examples.iter().map(String::as_str));
    let (code, json) = voxarm(&args);
    assert_eq!(code, Some(0), "{json}");
    let saved: Value = serde_json::from_str(&std::fs::read_to_string(&project).unwrap()).unwrap();
    for example in &examples {
        let (key, text) = example.split_once('=').unwrap();
        let typed: Value =
            serde_json::from_str(text).unwrap_or_else(|_| Value::String(text.into()));
        let want = if key.ends_with("threshold") && typed.is_number() {
            serde_json::json!({ "levels": typed })
        } else {
            typed
        };
        let got = at(&saved, key);
        assert!(same(got, &want), "{example}: saved {got}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_rejected_setting_is_named_and_the_project_left_as_it_was() {
    let dir = scratch("set-rejected");
    let project = example_project(&dir);
    let before = std::fs::read(&project).unwrap();
    let (code, json) = voxarm(&[
        "set",
        s(&project),
        "grid.voxel_cm=0.5",
        "cameras.front.silhouette.threshold=lots",
    ]);
    assert_eq!(code, Some(1));
    let message = json["error"].as_str().unwrap();
    assert!(
        message.contains("cameras.front.silhouette.threshold=lots is rejected")
            && message.contains("unknown variant `lots`")
            && message.contains("was not changed"),
        "{message}"
    );
    assert!(
        !message.contains("not a valid project file") && !message.contains("restore"),
        "{message}"
    );
    assert_eq!(std::fs::read(&project).unwrap(), before);
    assert!(!dir.join("project.json.bak").exists(), "nothing was saved");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn argument_mistakes_under_json_are_one_error_object_and_exit_1() {
    let cases: [&[&str]; 7] = [
        &["carve", "p.json", "--no-such-flag"],
        &["carve", "p.json", "--frame"],
        &["carve", "p.json", "--frame", "seven"],
        &["carve"],
        &["no-such-command"],
        &["import"],
        &["import", "pmatrix", "--out", "p.json"],
    ];
    for args in cases {
        let output = Command::new(env!("CARGO_BIN_EXE_voxarm"))
            .args(args)
            .arg("--json")
            .output()
            .unwrap();
        let stdout = String::from_utf8(output.stdout).unwrap();
        assert_eq!(output.status.code(), Some(1), "{args:?}: {stdout}");
        assert_eq!(stdout.lines().count(), 1, "{args:?}: {stdout}");
        let json: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
        let object = json.as_object().unwrap();
        assert_eq!(object.len(), 1, "{json}");
        assert!(!json["error"].as_str().unwrap().is_empty(), "{json}");
    }
    // Without --json the mistake is text for people, with the same exit code.
    let output = Command::new(env!("CARGO_BIN_EXE_voxarm"))
        .args(["carve", "p.json", "--no-such-flag"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    assert!(output.stdout.is_empty());
    assert!(String::from_utf8_lossy(&output.stderr).contains("--no-such-flag"));
}

/// A folder of `count` numbered 40x30 frames.
fn frame_folder(dir: &Path, count: usize) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    for n in 0..count {
        image::RgbImage::new(40, 30)
            .save(dir.join(format!("img_{n:04}.png")))
            .unwrap();
    }
    dir.to_path_buf()
}

#[test]
fn import_pmatrix_takes_frame_folders_and_makes_the_out_folder() {
    let dir = scratch("pmatrix-footage");
    let matrix = dir.join("m.txt");
    std::fs::write(&matrix, "500 0 20 0\n0 500 15 0\n0 0 1 300\n").unwrap();
    let front = frame_folder(&dir.join("footage/front"), 5);
    let side = frame_folder(&dir.join("footage/side"), 5);
    let out = dir.join("new/sub/p.json");
    let cam = |name: &str, folder: &Path| format!("--camera={name}={}:{}", s(&matrix), s(folder));
    let (code, json) = voxarm(&[
        "import",
        "pmatrix",
        &cam("front", &front),
        &cam("side", &side),
        "--out",
        s(&out),
    ]);
    assert_eq!(code, Some(0), "{json}");
    assert_eq!(json["frame_count"], 5);
    let project = Project::load(&out).unwrap();
    assert_eq!(project.frame_count, 5);
    let frames = project.cameras[0].images.frames.as_deref().unwrap();
    assert_eq!(frames, "../../footage/front/img_%04d.png");
    assert_eq!(project.cameras[1].image_size_px, [40, 30]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn new_stores_paths_relative_to_the_project_file() {
    let dir = scratch("new-relative");
    let inside = frame_folder(&dir.join("take/front"), 3);
    let beside = frame_folder(&dir.join("footage/side"), 3);
    let still = dir.join("footage/side_empty.png");
    image::RgbImage::new(40, 30).save(&still).unwrap();
    let out = dir.join("take/project.json");
    let (code, json) = voxarm(&[
        "new",
        "--out",
        s(&out),
        &format!("--camera=front={}", s(&inside)),
        &format!("--camera=side={}", s(&beside)),
        &format!("--background=side={}", s(&still)),
    ]);
    assert_eq!(code, Some(0), "{json}");
    let project = Project::load(&out).unwrap();
    let images = |c: usize| &project.cameras[c].images;
    assert_eq!(images(0).frames.as_deref(), Some("front/img_%04d.png"));
    assert_eq!(
        images(1).frames.as_deref(),
        Some("../footage/side/img_%04d.png")
    );
    assert_eq!(
        images(1).background.as_deref(),
        Some(Path::new("../footage/side_empty.png"))
    );
    // The project moves with its footage: copied elsewhere, it still finds every frame.
    let moved = scratch("new-relative-moved");
    for sub in ["take/front", "footage/side"] {
        std::fs::create_dir_all(moved.join(sub)).unwrap();
        for entry in std::fs::read_dir(dir.join(sub)).unwrap() {
            let entry = entry.unwrap();
            std::fs::copy(entry.path(), moved.join(sub).join(entry.file_name())).unwrap();
        }
    }
    std::fs::copy(&still, moved.join("footage/side_empty.png")).unwrap();
    std::fs::copy(&out, moved.join("take/project.json")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let moved_path = moved.join("take/project.json");
    let project = Project::load(&moved_path).unwrap();
    for cam in &project.cameras {
        let frame = voxarm::engine::pipeline::load_camera_image(
            &moved_path,
            cam,
            voxarm::engine::pipeline::CameraImage::Frame(2),
        );
        assert!(matches!(frame, Ok(Some(_))), "{}: {frame:?}", cam.name);
    }
    std::fs::remove_dir_all(&moved).unwrap();
}

#[test]
fn carve_writes_the_masks_and_a_skin_coloured_hull() {
    let dir = scratch("carve-masks");
    let config = StudioConfig {
        frames: 2,
        ..StudioConfig::default()
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join("project.json");
    let project = calibrate(&path);
    let masks = dir.join("masks/frame1");
    let ply = dir.join("hull.ply");
    let (code, json) = voxarm(&[
        "carve",
        s(&path),
        "--frame",
        "1",
        "--masks",
        s(&masks),
        "--out",
        s(&ply),
    ]);
    assert_eq!(code, Some(0), "{json}");
    assert_eq!(json["ply_colour"], "skin");
    let [w, h] = project.cameras[0].image_size_px;
    assert_eq!(
        json["masks"].as_array().unwrap().len(),
        2 * project.cameras.len()
    );
    for cam in &project.cameras {
        let read = |kind: &str| {
            let png = image::open(masks.join(format!("{}_{kind}.png", cam.name)))
                .unwrap()
                .to_luma8();
            assert_eq!(png.dimensions(), (w, h));
            png
        };
        let (fg, skin) = (read("foreground"), read("skin"));
        let on = |p: &image::Luma<u8>| p.0[0] == 255;
        let fg_px = fg.pixels().filter(|p| on(p)).count();
        let skin_px = skin.pixels().filter(|p| on(p)).count();
        assert!(
            fg_px > skin_px && skin_px > 0,
            "{}: {fg_px} {skin_px}",
            cam.name
        );
        assert!(
            fg.pixels().zip(skin.pixels()).all(|(f, s)| on(f) || !on(s)),
            "{}: skin outside the foreground",
            cam.name
        );
    }
    // Binary PLY: x, y, z as f32, then red, green, blue.
    let bytes = std::fs::read(&ply).unwrap();
    let end = b"end_header\n";
    let body = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
    let colours: Vec<[u8; 3]> = bytes[body..]
        .chunks_exact(15)
        .map(|v| [v[12], v[13], v[14]])
        .collect();
    assert_eq!(colours.len() as u64, json["occupied"].as_u64().unwrap());
    let skin = colours.iter().filter(|&&c| c == SKIN_RGB).count();
    let other = colours.iter().filter(|&&c| c == NOT_SKIN_RGB).count();
    assert_eq!(skin as u64, json["skin"].as_u64().unwrap());
    assert_eq!(skin + other, colours.len());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_reader_that_closes_the_pipe_early_gets_no_panic() {
    // `voxarm ... | head -c 1`: the reader is gone before voxarm writes. `print!` panics
    // ("failed printing to stdout: Broken pipe") and exits 101; voxarm drops the rest and
    // keeps its own exit code.
    let dir = scratch("pipe");
    let project = example_project(&dir);
    for (args, code) in [
        (vec!["set", s(&project), "fit.step_deg=1", "--json"], 0),
        (vec!["carve", "/no/such/project.json", "--json"], 1),
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_voxarm"))
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let output = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!stderr.contains("panicked"), "voxarm {args:?}: {stderr}");
        assert_eq!(
            output.status.code(),
            Some(code),
            "voxarm {args:?}: {stderr}"
        );
    }
}

#[test]
fn background_makes_the_plate_again_after_the_old_one_was_deleted() {
    // A user who deleted the backgrounds to start over: `voxarm background` must not need
    // the files it is about to replace. The studio's own empty-room pictures are the truth.
    // The person walks (131_01, followed), so every pixel is free in some frames; a person who
    // stands still through the take is the background as far as any plate can tell.
    let Some(data) = crate::identifiability::shared_data() else {
        return;
    };
    let dir = scratch("plate-again");
    let config = StudioConfig {
        board_views: 0,
        ..crate::identifiability::clip_config(&data.join("mocap/cmu_131/131_01.bvh"), 150)
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join("project.json");
    let project = calibrate(&path);
    let mut truth = Vec::new();
    for cam in &project.cameras {
        let file = Project::resolve(&path, cam.images.background.as_deref().unwrap());
        truth.push(image::open(&file).unwrap().to_rgb8());
        std::fs::remove_file(&file).unwrap();
    }
    let (code, json) = voxarm(&["background", s(&path), "--frames", "12"]);
    assert_eq!(code, Some(0), "{json}");
    let after = Project::load(&path).unwrap();
    for (cam, truth) in after.cameras.iter().zip(&truth) {
        let file = Project::resolve(&path, cam.images.background.as_deref().unwrap());
        let plate = image::open(&file).unwrap().to_rgba8();
        let (mut known, mut close) = (0usize, 0usize);
        for (p, t) in plate.pixels().zip(truth.pixels()) {
            if p[3] == 0 {
                continue; // never seen free: the cutter takes it as foreground
            }
            known += 1;
            let off = (0..3).map(|c| p[c].abs_diff(t[c])).max().unwrap();
            close += usize::from(off <= PLATE_LEVELS);
        }
        let share = close as f64 / known.max(1) as f64;
        let total = f64::from(plate.width() * plate.height());
        println!(
            "{}: {:.2} % of the plate within {PLATE_LEVELS} levels of the empty room, {:.2} % never free",
            cam.name,
            100.0 * share,
            100.0 * (1.0 - known as f64 / total)
        );
        assert!(share > 0.99, "{}: {share:.4}", cam.name);
    }
}

/// A plate pixel agrees with the empty room within this (8-bit levels): the studio's noise
/// (sigma 2 levels) over a median of at least a few free frames, well under the difference
/// threshold a person must pass.
const PLATE_LEVELS: u8 = 8;
