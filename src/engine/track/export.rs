//! Tracking results for other tools: CSV (spreadsheets), JSON, and BVH (Blender plays it).
//!
//! BVH uses its own convention, Y up and the character facing +Z, in centimetres: BVH
//! `(x, y, z)` = world `(Y, Z, X)` (a right-handed relabelling). The skeleton: a root `Torso`
//! at the waist (position, then yaw, forward and sideways lean as BVH `Yrotation Xrotation
//! Zrotation` = world `Rz(yaw) Ry(lean_forward) Rx(-lean_side)`), `LeftUpperArm`/`RightUpperArm` at the shoulders with the
//! shoulder rotation `Ry(-flexion) Rx(+-abduction) Rz(+-twist)` written as BVH channels
//! `Xrotation Zrotation Yrotation`, and `LeftForearm`/`RightForearm` at the elbows with
//! `Xrotation` = -elbow; end sites at the wrists.
//!
//! The CSV has, after the arm angles, the torso's 6 parameters (`torso_x_cm` ...
//! `torso_lean_side_deg`, [`crate::engine::pose::TORSO_PARAM_NAMES`]), the head's tilt and
//! each shoulder's offset in the torso frame (the filtered pose, as the arm angles).
//!
//! Per arm, the confidence and whether the arm was re-acquired on that frame
//! (`left_confidence`, ..., `right_reacquired`; [`super`]). A frame's faults (cameras left out
//! of its carve) are the last CSV column, `faults`
//! ([`fault::list_cell`], empty on a clean frame), and `faults: [{"camera", "kind"}]` in
//! JSON; BVH has no place for them.

use std::borrow::Cow;
use std::fmt::Write as _;

use glam::DVec3;

use std::path::Path;

use super::{DEFAULT_FPS, TrackFrame, TrackRun};
use crate::engine::bvh::{Bvh, Channel, Joint};
use crate::engine::fault;
use crate::engine::fsutil::{self, FsError};
use crate::engine::model::ArmModel;
use crate::engine::pose::{PARAM_NAMES, Side, TORSO_PARAM_NAMES};
use crate::engine::project::Project;

/// The file formats a run is exported in: what `voxarm track --out`, `--summary` and the
/// Track panel's Export buttons write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// One row per frame ([`csv`]).
    Csv,
    /// The runs as a JSON array of [`TrackRun`].
    Json,
    /// The motion for Blender and other animation tools ([`bvh`]).
    Bvh,
    /// Per frame the ratios and flags ([`summary_csv`]).
    SummaryCsv,
}

impl Format {
    pub fn extension(self) -> &'static str {
        match self {
            Format::Csv | Format::SummaryCsv => "csv",
            Format::Json => "json",
            Format::Bvh => "bvh",
        }
    }

    /// The pose format a file name asks for (`.csv`, `.json`, `.bvh`, any case).
    pub fn of_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_string_lossy().to_lowercase();
        match ext.as_str() {
            "csv" => Some(Format::Csv),
            "json" => Some(Format::Json),
            "bvh" => Some(Format::Bvh),
            _ => None,
        }
    }

    /// The text of `runs` in this format. JSON holds every run; the other formats hold one
    /// run each, so they take the first (write the others to files of their own).
    pub fn text(self, runs: &[TrackRun], project: &Project) -> String {
        let Some(run) = runs.first() else {
            return String::new();
        };
        match self {
            // Serialising plain numbers and strings cannot fail.
            Format::Json => serde_json::to_string_pretty(runs).unwrap_or_default(),
            Format::Csv => csv(run),
            Format::SummaryCsv => summary_csv(run),
            Format::Bvh => bvh(run, &project.model, project.fps.unwrap_or(DEFAULT_FPS)).write(),
        }
    }
}

/// Writes `runs` in `format` to `path` atomically (a temporary file, then a rename).
pub fn write(
    runs: &[TrackRun],
    project: &Project,
    format: Format,
    path: &Path,
) -> Result<(), FsError> {
    fsutil::write_atomic(path, format.text(runs, project).as_bytes())
}

const PART_NAMES: [&str; 4] = [
    "left_upper_arm",
    "left_forearm",
    "right_upper_arm",
    "right_forearm",
];
const JOINT_NAMES: [&str; 3] = ["shoulder", "elbow", "wrist"];

/// A CSV field: quoted (RFC 4180) when it holds a comma, a quote or a line break.
fn csv_field(text: &str) -> Cow<'_, str> {
    if text.contains([',', '"', '\n', '\r']) {
        Cow::Owned(format!("\"{}\"", text.replace('"', "\"\"")))
    } else {
        Cow::Borrowed(text)
    }
}

/// One row per frame: parameters, ratios, flags, joint positions, faults.
pub fn csv(run: &TrackRun) -> String {
    let mut out = String::from("frame");
    for p in PARAM_NAMES {
        let _ = write!(out, ",{p}_deg");
    }
    for (i, p) in TORSO_PARAM_NAMES.iter().enumerate() {
        let _ = write!(out, ",{p}_{}", if i < 3 { "cm" } else { "deg" });
    }
    out += ",head_tilt_forward_deg,head_tilt_side_deg";
    for side in Side::BOTH {
        for axis in ["x", "y", "z"] {
            let _ = write!(out, ",{}_shoulder_offset_{axis}_cm", side.name());
        }
    }
    for p in PART_NAMES {
        let _ = write!(out, ",{p}_ratio");
    }
    out += ",combined_ratio,low_match,used_prediction";
    out += ",left_confidence,right_confidence,left_reacquired,right_reacquired";
    for side in Side::BOTH {
        for j in JOINT_NAMES {
            for axis in ["x", "y", "z"] {
                let _ = write!(out, ",{}_{j}_{axis}_cm", side.name());
            }
        }
    }
    out += ",faults\n";
    for f in &run.frames {
        row(&mut out, f);
    }
    out
}

fn row(out: &mut String, f: &TrackFrame) {
    let _ = write!(out, "{}", f.index);
    for v in f.params_deg {
        let _ = write!(out, ",{v:.4}");
    }
    let p = &f.placement;
    for v in p.params().iter().chain(&p.head_tilt_deg) {
        let _ = write!(out, ",{v:.4}");
    }
    for v in p.shoulder_offset_cm.iter().flatten() {
        let _ = write!(out, ",{v:.3}");
    }
    for r in f.ratios {
        let _ = write!(out, ",{r:.4}");
    }
    let _ = write!(
        out,
        ",{:.4},{},{}",
        f.combined,
        u8::from(f.low_match),
        u8::from(f.used_prediction)
    );
    let _ = write!(
        out,
        ",{:.4},{:.4},{},{}",
        f.confidence[0],
        f.confidence[1],
        u8::from(f.reacquired[0]),
        u8::from(f.reacquired[1])
    );
    for side in f.joints_cm {
        for joint in side {
            for v in joint {
                let _ = write!(out, ",{v:.3}");
            }
        }
    }
    let _ = writeln!(out, ",{}", csv_field(&fault::list_cell(&f.faults)));
}

/// The per-frame summary for spreadsheets: frame, ratios, low-match, prediction used, faults.
pub fn summary_csv(run: &TrackRun) -> String {
    let mut out = format!(
        "frame,{},combined_ratio,low_match,used_prediction,faults\n",
        PART_NAMES.join(",")
    );
    for f in &run.frames {
        let ratios: Vec<String> = f.ratios.iter().map(|r| format!("{r:.4}")).collect();
        let _ = writeln!(
            out,
            "{},{},{:.4},{},{},{}",
            f.index,
            ratios.join(","),
            f.combined,
            u8::from(f.low_match),
            u8::from(f.used_prediction),
            csv_field(&fault::list_cell(&f.faults))
        );
    }
    out
}

/// World (X front, Y left, Z up) to BVH (x, y, z) = (Y, Z, X).
pub fn to_bvh_axes(v: DVec3) -> DVec3 {
    DVec3::new(v.y, v.z, v.x)
}

/// The run as a BVH clip at `fps`.
pub fn bvh(run: &TrackRun, model: &ArmModel, fps: f64) -> Bvh {
    let rot3 = vec![Channel::Xrotation, Channel::Zrotation, Channel::Yrotation];
    let down_upper = to_bvh_axes(DVec3::new(0.0, 0.0, -model.skeleton.upper_arm_cm));
    let down_fore = to_bvh_axes(DVec3::new(0.0, 0.0, -model.skeleton.forearm_cm));
    let mut joints = vec![Joint {
        name: "Torso".into(),
        parent: None,
        offset: DVec3::ZERO,
        channels: vec![
            Channel::Xposition,
            Channel::Yposition,
            Channel::Zposition,
            Channel::Yrotation,
            Channel::Xrotation,
            Channel::Zrotation,
        ],
        end_site: None,
    }];
    for side in Side::BOTH {
        let upper = joints.len();
        let prefix = if side == Side::Left { "Left" } else { "Right" };
        joints.push(Joint {
            name: format!("{prefix}UpperArm"),
            parent: Some(0),
            offset: to_bvh_axes(model.skeleton.shoulder_in_torso(side)),
            channels: rot3.clone(),
            end_site: None,
        });
        joints.push(Joint {
            name: format!("{prefix}Forearm"),
            parent: Some(upper),
            offset: down_upper,
            channels: vec![Channel::Xrotation],
            end_site: Some(down_fore),
        });
    }
    let frames = run
        .frames
        .iter()
        .map(|f| {
            let t = &f.placement;
            let root = to_bvh_axes(DVec3::from(t.position_cm));
            let mut values = vec![
                root.x,
                root.y,
                root.z,
                t.yaw_deg,
                t.lean_forward_deg,
                -t.lean_side_deg,
            ];
            for side in Side::BOTH {
                let o = side.offset();
                let m = side.mirror();
                let p = &f.params_deg;
                // World Ry -> BVH X, world Rx -> BVH Z, world Rz -> BVH Y.
                values.extend([-p[o], m * p[o + 1], m * p[o + 2], -p[o + 3]]);
            }
            values
        })
        .collect();
    Bvh {
        joints,
        frame_time_secs: 1.0 / fps,
        frames,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::fault::{Fault, FaultKind};
    use crate::engine::pose::TorsoPlacement;
    use crate::engine::pose::arm_in_world;

    /// A clean frame of pose `p`.
    fn frame(
        model: &ArmModel,
        placement: &TorsoPlacement,
        index: usize,
        p: &[f64; crate::engine::pose::PARAM_COUNT],
    ) -> TrackFrame {
        TrackFrame {
            index,
            placement: *placement,
            params_deg: *p,
            measured_deg: *p,
            measured_placement: *placement,
            start_deg: *p,
            ratios: [1.0; 4],
            combined: 1.0,
            score: 1.0,
            low_match: false,
            used_prediction: false,
            global_search: [false; 2],
            reacquired: [false; 2],
            confidence: [1.0; 2],
            joints_cm: super::super::joints_of(model, placement, p),
            faults: Vec::new(),
        }
    }

    fn run_of(frames: Vec<TrackFrame>) -> TrackRun {
        TrackRun {
            kalman: true,
            frames,
            fit_ms: 0.0,
            filter_ms: 0.0,
            pipeline_ms: 0.0,
        }
    }

    /// The `faults` column of every row of a CSV export (the last column; these camera names
    /// need no quoting).
    fn faults_column(text: &str) -> Vec<Vec<Fault>> {
        let mut lines = text.lines();
        let header = lines.next().unwrap_or_default();
        assert!(header.ends_with(",faults"), "{header}");
        lines
            .map(|l| {
                let cell = l.rsplit_once(',').map_or("", |(_, cell)| cell);
                fault::parse_list_cell(cell).unwrap()
            })
            .collect()
    }

    #[test]
    fn the_csv_carries_the_torso_the_head_tilt_and_the_shoulder_offsets() {
        let model = ArmModel::default();
        let placement = TorsoPlacement {
            lean_forward_deg: 12.5,
            head_tilt_deg: [20.0, -5.0],
            shoulder_offset_cm: [[1.0, 0.0, 2.0], [0.0, -1.5, 0.0]],
            ..TorsoPlacement::upright([3.0, -2.0, 1.0], 30.0)
        };
        let run = run_of(vec![frame(&model, &placement, 0, &[0.0; 8])]);
        let text = csv(&run);
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let row: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header.len(), row.len());
        let cell = |name: &str| -> f64 {
            let i = header
                .iter()
                .position(|h| *h == name)
                .unwrap_or_else(|| panic!("{name}"));
            row[i].parse().unwrap()
        };
        assert_eq!(cell("torso_x_cm"), 3.0);
        assert_eq!(cell("torso_yaw_deg"), 30.0);
        assert_eq!(cell("torso_lean_forward_deg"), 12.5);
        assert_eq!(cell("head_tilt_forward_deg"), 20.0);
        assert_eq!(cell("head_tilt_side_deg"), -5.0);
        assert_eq!(cell("left_shoulder_offset_z_cm"), 2.0);
        assert_eq!(cell("right_shoulder_offset_y_cm"), -1.5);
    }

    #[test]
    fn faults_round_trip_through_the_csv_and_json_exports() {
        let model = ArmModel::default();
        let placement = TorsoPlacement::upright([0.0; 3], 0.0);
        let pose = [10.0, 20.0, -30.0, 45.0, 80.0, 10.0, 25.0, 90.0];
        let faults = [
            vec![],
            vec![
                Fault::new("front", FaultKind::Black),
                Fault::new("above", FaultKind::EmptySilhouette),
            ],
            vec![
                Fault::new("front", FaultKind::Missing),
                Fault::new("left", FaultKind::Unreadable),
                Fault::new("right", FaultKind::FullSilhouette),
                Fault::too_few_views(),
            ],
        ];
        let frames = faults
            .iter()
            .enumerate()
            .map(|(i, f)| TrackFrame {
                faults: f.clone(),
                ..frame(&model, &placement, i, &pose)
            })
            .collect();
        let run = run_of(frames);
        let text = csv(&run);
        assert!(
            text.contains(",front:black;above:empty_silhouette\n"),
            "{text}"
        );
        assert_eq!(faults_column(&text), faults);
        assert_eq!(faults_column(&summary_csv(&run)), faults);
        let json = serde_json::to_value(&run).unwrap();
        assert_eq!(json["frames"][1]["faults"][0]["kind"], "black");
        assert_eq!(json["frames"][1]["faults"][0]["camera"], "front");
        for (i, want) in faults.iter().enumerate() {
            let back: Vec<Fault> =
                serde_json::from_value(json["frames"][i]["faults"].clone()).unwrap();
            assert_eq!(&back, want);
        }
        // A camera name with a comma is quoted, so the row keeps its columns.
        let quoted = run_of(vec![TrackFrame {
            faults: vec![Fault::new("a,b", FaultKind::Black)],
            ..frame(&model, &placement, 0, &pose)
        }]);
        assert!(csv(&quoted).ends_with(",\"a,b:black\"\n"));
    }

    #[test]
    fn bvh_export_reads_back_to_the_same_joints() {
        let model = ArmModel::default();
        let placement = TorsoPlacement {
            lean_forward_deg: 15.0,
            lean_side_deg: -10.0,
            ..TorsoPlacement::upright([3.0, -2.0, 1.0], 20.0)
        };
        let poses = [
            [10.0, 20.0, -30.0, 45.0, 80.0, 10.0, 25.0, 90.0],
            [120.0, -10.0, 40.0, 5.0, -20.0, 60.0, -45.0, 130.0],
        ];
        let frames = poses
            .iter()
            .enumerate()
            .map(|(index, p)| frame(&model, &placement, index, p))
            .collect();
        let run = run_of(frames);
        let text = bvh(&run, &model, 30.0).write();
        let back = crate::engine::bvh::parse(&text).unwrap();
        for (i, p) in poses.iter().enumerate() {
            let positions = back.global_positions(i);
            let rotations = back.global_rotations(i);
            for side in Side::BOTH {
                let truth = arm_in_world(&model.skeleton, &placement, p, side);
                let name = if side == Side::Left { "Left" } else { "Right" };
                let fore = back.joint_index(&format!("{name}Forearm")).unwrap();
                let elbow = positions[fore];
                let wrist = positions[fore]
                    + rotations[fore]
                        * to_bvh_axes(DVec3::new(0.0, 0.0, -model.skeleton.forearm_cm));
                assert!(
                    (elbow - to_bvh_axes(truth.elbow_cm)).length() < 1e-6,
                    "{side:?} elbow"
                );
                assert!(
                    (wrist - to_bvh_axes(truth.wrist_cm)).length() < 1e-6,
                    "{side:?} wrist"
                );
            }
        }
    }
}
