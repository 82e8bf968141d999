//! Tests of the BVH parser, writer, kinematics and units (CMU clips when present).

use super::*;
use approx::assert_relative_eq;

/// The shared data (`VOXARM_DATA_DIR`, else `../shared/data` seen from the crate root);
/// `None`, after printing why, when it is absent, and a failure then when
/// `REQUIRE_DATA_TESTS=1` (`.ci/run` sets it whenever the data is there).
pub(crate) fn shared_data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("VOXARM_DATA_DIR").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")),
        PathBuf::from,
    );
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var("REQUIRE_DATA_TESTS").as_deref() != Ok("1"),
        "REQUIRE_DATA_TESTS=1 but {} is absent",
        dir.display()
    );
    println!("SKIPPED: {} absent", dir.display());
    None
}

/// The three CMU clips of subject 131 as (file stem, clip), sorted by name.
pub(crate) fn cmu_clips() -> Option<Vec<(String, Bvh)>> {
    let dir = shared_data_dir()?.join("mocap/cmu_131");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|entry| Some(entry.ok()?.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
        .collect();
    paths.sort();
    assert_eq!(
        paths.len(),
        3,
        "expected 131_01..03.bvh in {}",
        dir.display()
    );
    let load = |p: &PathBuf| {
        let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned());
        (
            stem.unwrap_or_default(),
            Bvh::load(p).unwrap_or_else(|e| panic!("{e}")),
        )
    };
    Some(paths.iter().map(load).collect())
}

/// Two joints, two frames; line 17 is the second frame.
const SMALL: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 0 10
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 0 5
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 0 0 0 0 0 0
1 2 3 90 90 0 0 0 0
";

#[test]
fn small_file_parses_with_intrinsic_rotations() {
    let bvh = parse(SMALL).unwrap();
    assert_eq!(bvh.joints.len(), 2);
    assert_eq!(bvh.joints[1].parent, Some(0));
    assert_eq!(bvh.joints[1].end_site, Some(DVec3::new(0.0, 0.0, 5.0)));
    assert_eq!(bvh.channel_count(), 9);
    assert_relative_eq!(bvh.duration_secs(), 1.0);
    let rest = bvh.global_positions(0);
    assert_relative_eq!(rest[1], DVec3::new(1.0, 2.0, 13.0), epsilon = 1e-12);
    // Intrinsic Z then X: after turning 90 about Z, the new X axis is the old Y, and
    // turning 90 about the old Y takes the chest's +Z offset to +X. (Extrinsic order
    // would take it to -Y instead.)
    let turned = bvh.global_transforms(1);
    assert_relative_eq!(
        turned[1].position,
        DVec3::new(11.0, 2.0, 3.0),
        epsilon = 1e-12
    );
    assert_relative_eq!(turned[1].rotation * DVec3::Z, DVec3::X, epsilon = 1e-12);
    // Past the end: the rest pose rather than a panic.
    assert_eq!(bvh.global_positions(7)[1], DVec3::new(0.0, 0.0, 10.0));
}

#[test]
fn malformed_files_give_the_right_error() {
    let before_motion = &SMALL[..SMALL.find("MOTION").unwrap()];
    assert!(matches!(
        parse(before_motion),
        Err(BvhError::Truncated { .. })
    ));
    let unclosed = SMALL.replacen("\t}\n}\n", "\t}\n", 1);
    let unclosed = &unclosed[..unclosed.find("MOTION").unwrap()];
    assert!(matches!(parse(unclosed), Err(BvhError::Truncated { .. })));
    let one_frame = &SMALL[..SMALL.find("1 2 3 90").unwrap()];
    assert!(matches!(
        parse(one_frame),
        Err(BvhError::TooFewFrames {
            declared: 2,
            found: 1,
            ..
        })
    ));
    let short_line = SMALL.replace("1 2 3 90 90 0 0 0 0", "1 2 3 90 90 0 0 0");
    assert!(matches!(
        parse(&short_line),
        Err(BvhError::WrongChannelCount {
            line: 20,
            frame: 1,
            found: 8,
            expected: 9
        })
    ));
    let text_value = SMALL.replace("1 2 3 90", "1 2 x 90");
    assert!(matches!(
        parse(&text_value),
        Err(BvhError::NotANumber { line: 20, .. })
    ));
    let nan = SMALL.replace("1 2 3 90", "1 2 NaN 90");
    assert!(matches!(parse(&nan), Err(BvhError::NotANumber { .. })));
    let bad_channel = SMALL.replace(
        "Xrotation Yrotation\n\tJOINT",
        "Xrotation Wrotation\n\tJOINT",
    );
    assert!(matches!(
        parse(&bad_channel),
        Err(BvhError::UnknownChannel { line: 5, .. })
    ));
    let zero = SMALL.replace("Frames: 2", "Frames: 0");
    assert!(matches!(
        parse(&zero),
        Err(BvhError::ZeroFrames { line: 17 })
    ));
    let negative = SMALL.replace("Frame Time: 0.5", "Frame Time: -0.5");
    assert!(matches!(
        parse(&negative),
        Err(BvhError::BadFrameTime { line: 18, .. })
    ));
    let extra = format!("{SMALL}1 2 3 0 0 0 0 0 0\n");
    assert!(matches!(
        parse(&extra),
        Err(BvhError::TooManyFrames { line: 21, .. })
    ));
    let no_hierarchy = SMALL.replace("HIERARCHY", "HIERARCHX");
    assert!(matches!(
        parse(&no_hierarchy),
        Err(BvhError::Unexpected { line: 1, .. })
    ));
}

#[test]
fn no_input_makes_the_parser_panic() {
    // Every prefix, then many random corruptions of a valid file.
    for end in (0..=SMALL.len()).filter(|&i| SMALL.is_char_boundary(i)) {
        let _ = parse(&SMALL[..end]);
    }
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let pieces = [
        "{",
        "}",
        " ",
        "\n",
        "-",
        "1e999",
        "nan",
        "JOINT",
        "End",
        "é",
        "99999999999999999999",
    ];
    for _ in 0..2000 {
        let mut text = SMALL.to_owned();
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(0..text.len());
            if text.is_char_boundary(at) && text.is_char_boundary(at + 1) {
                text.replace_range(at..at + 1, pieces[rng.random_range(0..pieces.len())]);
            }
        }
        if let Ok(bvh) = parse(&text) {
            let _ = bvh.global_positions(0);
            let _ = parse(&bvh.write());
        }
    }
}

#[test]
fn deep_hierarchies_need_no_deep_stack() {
    let depth = 20_000;
    let mut text = String::from("HIERARCHY\nROOT j\n{\nCHANNELS 1 Zrotation\n");
    text.push_str(&"JOINT j { OFFSET 0 1 0\n".repeat(depth));
    text.push_str(&"}\n".repeat(depth + 1));
    text.push_str("MOTION\nFrames: 1\nFrame Time: 0.1\n90\n");
    let bvh = parse(&text).unwrap();
    assert_eq!(bvh.joints.len(), depth + 1);
    let tip = bvh.global_positions(0)[depth];
    assert_relative_eq!(tip, DVec3::new(-(depth as f64), 0.0, 0.0), epsilon = 1e-6);
    assert_eq!(parse(&bvh.write()).unwrap(), bvh);
}

#[test]
fn load_errors_name_the_file() {
    let missing = Path::new("/nonexistent/voxarm/clip.bvh");
    let err = Bvh::load(missing).unwrap_err();
    assert!(matches!(err, BvhError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/voxarm/clip.bvh"));
    let path = std::env::temp_dir().join(format!("voxarm_bvh_test_{}.bvh", std::process::id()));
    std::fs::write(&path, SMALL.replace("Frames: 2", "Frames: 3")).unwrap();
    let err = Bvh::load(&path).unwrap_err();
    std::fs::remove_file(&path).ok();
    let message = err.to_string();
    assert!(message.contains(&*path.to_string_lossy()) && message.contains("truncated"));
}

fn assert_same_clip(a: &Bvh, b: &Bvh) {
    assert_eq!(a.joints.len(), b.joints.len());
    for (ja, jb) in a.joints.iter().zip(&b.joints) {
        assert_eq!(
            (&ja.name, ja.parent, &ja.channels),
            (&jb.name, jb.parent, &jb.channels)
        );
        assert_relative_eq!(ja.offset, jb.offset, epsilon = 1e-6);
        assert_eq!(ja.end_site.is_some(), jb.end_site.is_some());
    }
    assert_relative_eq!(a.frame_time_secs, b.frame_time_secs, max_relative = 1e-6);
    assert_eq!(a.frames.len(), b.frames.len());
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        assert_eq!(fa.len(), fb.len());
        for (va, vb) in fa.iter().zip(fb) {
            assert_relative_eq!(va, vb, epsilon = 1e-6);
        }
    }
}

#[test]
fn write_then_parse_gives_the_clip_back() {
    let small = parse(SMALL).unwrap();
    assert_same_clip(&small, &parse(&small.write()).unwrap());
    let Some(clips) = cmu_clips() else { return };
    for (_, bvh) in &clips {
        assert_same_clip(bvh, &parse(&bvh.write()).unwrap());
    }
}

#[test]
fn cmu_clips_parse_with_rigid_bones() {
    let Some(clips) = cmu_clips() else { return };
    for (name, bvh) in &clips {
        assert_eq!(bvh.joints.len(), 31, "{name}");
        assert_eq!(bvh.channel_count(), 96, "{name}");
        assert!(
            bvh.frames.len() > 900,
            "{name}: {} frames",
            bvh.frames.len()
        );
        // `.0083333` is 1/120 s written with 5 significant digits.
        assert_relative_eq!(bvh.frame_time_secs, 1.0 / 120.0, max_relative = 1e-4);
        // Rigid bones: rotations keep lengths, so only rounding (~1e-14) may change them.
        let rest = bvh.global_positions(0);
        for frame in 0..bvh.frames.len() {
            let now = bvh.global_positions(frame);
            for (i, joint) in bvh.joints.iter().enumerate() {
                let Some(p) = joint.parent else { continue };
                let length = (now[i] - now[p]).length();
                let rest_length = (rest[i] - rest[p]).length();
                assert_relative_eq!(length, rest_length, max_relative = 1e-6, epsilon = 1e-9);
            }
        }
    }
}

#[test]
fn cmu_length_unit_is_found_from_the_upper_arm() {
    let Some(clips) = cmu_clips() else { return };
    for (name, bvh) in &clips {
        let positions = bvh.global_positions(0);
        for (shoulder, elbow) in [
            ("LeftShoulder", "LeftElbow"),
            ("RightShoulder", "RightElbow"),
        ] {
            let (Some(s), Some(e)) = (bvh.joint_index(shoulder), bvh.joint_index(elbow)) else {
                panic!("{name}: no {shoulder} -> {elbow}");
            };
            let length = (positions[e] - positions[s]).length();
            let unit = LengthUnit::from_upper_arm(length);
            println!(
                "{name}: {shoulder} -> {elbow} = {length:.5} units = {:.4} m",
                length * LengthUnit::CmuAsf.metres()
            );
            assert_eq!(unit, Some(LengthUnit::CmuAsf), "{name}: {length}");
            for other in [LengthUnit::Metre, LengthUnit::Centimetre, LengthUnit::Inch] {
                let metres = length * other.metres();
                assert!(!(PLAUSIBLE_UPPER_ARM_M[0]..=PLAUSIBLE_UPPER_ARM_M[1]).contains(&metres));
            }
        }
    }
}

#[test]
fn length_units_are_told_apart() {
    for unit in LengthUnit::ALL {
        assert_eq!(LengthUnit::from_upper_arm(0.31 / unit.metres()), Some(unit));
    }
    assert_eq!(LengthUnit::from_upper_arm(0.0), None);
    assert_eq!(LengthUnit::from_upper_arm(f64::NAN), None);
}
