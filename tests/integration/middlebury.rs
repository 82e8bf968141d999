//! Real data: the Middlebury dino and temple sparse rings (16 calibrated views each, black
//! background). Import the published calibration, cut silhouettes by the data set's own
//! recipe, carve the visual hull with all 16 views, and check it against the published tight
//! bounding box and against the silhouettes it came from. Skips when `../shared/data` is
//! absent. Run with `--nocapture` to see the measured numbers; the hulls are written as PLY
//! under the target's test scratch folder.
//!
//! Two facts of the data shape the checks:
//! - The object leaves the frame in some views (dino 1-3 and 9, at the top). The carver's
//!   default lets a view that does not see a voxel have no say, so space that only such views
//!   see would stay in the hull. A view whose silhouette stays clear of the image border sees
//!   the whole object, so for it a voxel outside the frame is empty: [`frame_bounded`].
//! - All cameras of a ring sit 14-19 degrees above the object: no camera faces its underside,
//!   and the hull goes on below the bottom as far as every ray from there still passes through
//!   the object above (~r tan(elevation)). For a box side that faces no camera the test asserts
//!   instead that the silhouettes do not need that excess: the hull cut at the published side
//!   covers them just as well.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::DVec3;
use voxarm::engine::camera::Camera;
use voxarm::engine::carve::{CameraMasks, CarveConfig, Carver, Hull, OUTSIDE};
use voxarm::engine::hull_export::{self, PlyFormat, PointsConfig};
use voxarm::engine::io::middlebury::{self, SilhouetteRecipe};
use voxarm::engine::mask::Mask;
use voxarm::engine::project::{Project, frame_path};
use voxarm::engine::voxel::{Grid, VoxelSet};

/// Both boxes must agree within this on every side a camera faces (the brief's 5 mm).
const BBOX_TOLERANCE_CM: f64 = 0.5;
/// Free space around the published box: more than the temple's unseen underside (~1.1 cm),
/// so that an excess shows as such instead of being clipped by the grid.
const GRID_MARGIN_CM: f64 = 1.5;
/// 1 mm voxels: a fifth of the tolerance, ~1.3 M voxels for the dino.
const VOXEL_CM: f64 = 0.1;
/// Share of each good silhouette that the re-projected hull must cover.
const MIN_COVERAGE: f64 = 0.97;

struct DataSet {
    folder: &'static str,
    /// The README's tight bounding box of the object, metres.
    bbox_m: [[f64; 3]; 2],
}

const DINO: DataSet = DataSet {
    folder: "dinoSparseRing",
    bbox_m: [
        [-0.061897, -0.018874, -0.057845],
        [0.010897, 0.068227, 0.015495],
    ],
};

const TEMPLE: DataSet = DataSet {
    folder: "templeSparseRing",
    bbox_m: [
        [-0.073568, 0.021728, -0.012445],
        [0.028855, 0.181892, 0.062736],
    ],
};

/// The data set's folder; `None` (the test skips) when it is absent, a failure instead with
/// `REQUIRE_DATA_TESTS=1` (CI).
fn data_dir(set: &DataSet) -> Option<PathBuf> {
    let dir = crate::identifiability::shared_data()?
        .join("middlebury")
        .join(set.folder);
    assert!(
        dir.is_dir(),
        "{} is absent from the shared data",
        dir.display()
    );
    Some(dir)
}

/// One side of the box: axis 0..3, `max` false for the minimum side.
#[derive(Clone, Copy)]
struct Side {
    axis: usize,
    max: bool,
}

impl Side {
    const ALL: [Side; 6] = [
        Side {
            axis: 0,
            max: false,
        },
        Side { axis: 0, max: true },
        Side {
            axis: 1,
            max: false,
        },
        Side { axis: 1, max: true },
        Side {
            axis: 2,
            max: false,
        },
        Side { axis: 2, max: true },
    ];

    fn name(self) -> String {
        format!(
            "{}{}",
            if self.max { "+" } else { "-" },
            ["x", "y", "z"][self.axis]
        )
    }
}

/// What one data set measured.
struct Measured {
    /// Per side (in [`Side::ALL`] order): hull bound minus published bound, cm.
    diff_cm: [f64; 6],
    /// Per side: does any camera centre lie outside the box on that side (face it)?
    faced: [bool; 6],
    /// Per camera: name, share of its silhouette covered by the hull, and by the hull cut at
    /// the sides that face no camera.
    coverage: Vec<(String, f64, f64)>,
    good: Option<Vec<String>>,
    touches_grid: bool,
}

/// Import through a saved project, silhouettes by the README recipe, carve, measure.
fn carve_data_set(set: &DataSet, dir: &Path) -> Measured {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("middlebury")
        .join(set.folder);
    std::fs::create_dir_all(&out).unwrap();
    let project_path = out.join("project.json");
    middlebury::import_dir(dir, &project_path)
        .unwrap()
        .save(&project_path)
        .unwrap();
    let project = Project::load(&project_path).unwrap();
    assert_eq!(project.cameras.len(), 16);
    // The import's working volume (the box most cameras see) holds the object.
    let suggested = project.grid;
    let box_cm = set.bbox_m.map(|corner| corner.map(|v| v * 100.0));
    assert!(
        (0..3).all(
            |a| suggested.origin_cm[a] <= box_cm[0][a] && suggested.max_cm()[a] >= box_cm[1][a]
        ),
        "the imported grid {suggested:?} misses the object"
    );
    println!(
        "  imported grid: origin {:.2?} cm, {:?} voxels of {:.3} cm",
        suggested.origin_cm, suggested.dims, suggested.voxel_cm
    );
    let cameras = project.solved_cameras().unwrap();

    let recipe = SilhouetteRecipe::default();
    let masks: Vec<Mask> = project
        .cameras
        .iter()
        .map(|c| {
            let pattern = c.images.frames.as_deref().unwrap();
            let path = Project::resolve(&project_path, Path::new(&frame_path(pattern, 0)));
            let image = image::open(&path).unwrap().to_rgb8();
            middlebury::silhouette(&image, &recipe)
        })
        .collect();

    let grid = Grid {
        origin_cm: box_cm[0].map(|v| v - GRID_MARGIN_CM),
        voxel_cm: VOXEL_CM,
        dims: [0, 1, 2].map(|a| {
            ((box_cm[1][a] - box_cm[0][a] + 2.0 * GRID_MARGIN_CM) / VOXEL_CM).ceil() as usize
        }),
    };
    let faced = Side::ALL.map(|s| {
        let bound = box_cm[usize::from(s.max)][s.axis];
        cameras.iter().any(|c| {
            let v = c.center_in_world()[s.axis];
            if s.max { v > bound } else { v < bound }
        })
    });
    let carver = Carver::new(grid, cameras.clone()).unwrap();
    let camera_masks: Vec<CameraMasks<'_>> = masks
        .iter()
        .map(|m| CameraMasks {
            carve: m,
            skin: None,
        })
        .collect();
    let carved = carver
        .carve(&camera_masks, &CarveConfig::default())
        .unwrap();
    let hull = frame_bounded(&carver, &carved, &masks);
    let bbox = hull.bbox_cm().unwrap();
    let diff_cm = Side::ALL.map(|s| {
        let m = usize::from(s.max);
        bbox[m][s.axis] - box_cm[m][s.axis]
    });

    // Cut the hull at the unfaced sides, past the recipe's net silhouette growth and one
    // voxel of quantisation.
    let slack_cm = silhouette_growth_cm(&cameras, &box_cm, &recipe) + VOXEL_CM;
    let cut = keep(&hull, |p| {
        Side::ALL.iter().zip(faced).all(|(s, f)| {
            let bound = box_cm[usize::from(s.max)][s.axis];
            f || if s.max {
                p[s.axis] <= bound + slack_cm
            } else {
                p[s.axis] >= bound - slack_cm
            }
        })
    });
    let coverage = project
        .cameras
        .iter()
        .enumerate()
        .map(|(c, pc)| {
            let full = carver.coverage(&hull, c, &masks[c]);
            (pc.name.clone(), full, carver.coverage(&cut, c, &masks[c]))
        })
        .collect();
    let touches_grid = (0..3).any(|a| {
        (bbox[0][a] - grid.origin_cm[a]).abs() < VOXEL_CM / 2.0
            || (grid.max_cm()[a] - bbox[1][a]).abs() < VOXEL_CM / 2.0
    });
    println!(
        "{}: grid {:?} voxels of {} cm; carved {} voxels, {} inside every fully framed view",
        set.folder,
        grid.dims,
        grid.voxel_cm,
        carved.count(),
        hull.count()
    );
    export_hull(&out, &hull);
    Measured {
        diff_cm,
        faced,
        coverage,
        good: middlebury::good_silhouettes(dir).unwrap(),
        touches_grid,
    }
}

/// The hull less every voxel outside the frame of a view whose silhouette stays clear of the
/// image border (such a view sees the whole object).
fn frame_bounded(carver: &Carver, hull: &Hull, masks: &[Mask]) -> Hull {
    let framed: Vec<usize> = (0..masks.len())
        .filter(|&c| !touches_border(&masks[c]))
        .collect();
    println!(
        "  views that frame the whole object: {:?}",
        framed.iter().map(|c| c + 1).collect::<Vec<_>>()
    );
    let occupied: Vec<u32> = hull
        .occupied
        .iter()
        .copied()
        .filter(|&v| {
            framed
                .iter()
                .all(|&c| carver.pixel_of(c, v as usize) != OUTSIDE)
        })
        .collect();
    Hull {
        grid: hull.grid,
        set: VoxelSet::from_indices(hull.grid.len(), &occupied),
        occupied,
        skin: None,
    }
}

fn keep(hull: &Hull, f: impl Fn(DVec3) -> bool) -> Hull {
    let occupied: Vec<u32> = hull
        .occupied
        .iter()
        .copied()
        .filter(|&v| f(hull.grid.center_of_index(v as usize)))
        .collect();
    Hull {
        grid: hull.grid,
        set: VoxelSet::from_indices(hull.grid.len(), &occupied),
        occupied,
        skin: None,
    }
}

fn touches_border(m: &Mask) -> bool {
    let (w, h) = (m.width(), m.height());
    (0..w).any(|x| m.get(x, 0) || m.get(x, h - 1)) || (0..h).any(|y| m.get(0, y) || m.get(w - 1, y))
}

/// How far the recipe's net dilation moves a silhouette's edge, back-projected to the box
/// centre, in the coarsest view.
fn silhouette_growth_cm(
    cameras: &[Camera],
    box_cm: &[[f64; 3]; 2],
    recipe: &SilhouetteRecipe,
) -> f64 {
    let centre = (DVec3::from(box_cm[0]) + DVec3::from(box_cm[1])) / 2.0;
    let grow_px = f64::from(recipe.dilate_px.saturating_sub(recipe.erode_px));
    cameras
        .iter()
        .map(|c| grow_px * c.depth_cm(centre) / c.decomposition().k[(0, 0)])
        .fold(0.0, f64::max)
}

/// Writes the hull as PLY points and mesh and checks that the mesh closes on real data.
fn export_hull(out: &Path, hull: &Hull) {
    let points = out.join("hull_points.ply");
    let n = hull_export::write_points_ply(&points, &hull.grid, &hull.set, &PointsConfig::default())
        .unwrap();
    assert_eq!(n, hull.count());
    let mesh = hull_export::surface_mesh(&hull.grid, &hull.set);
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for &[a, b, c] in &mesh.triangles {
        for e in [(a, b), (b, c), (c, a)] {
            *edges.entry(e).or_default() += 1;
        }
    }
    assert!(
        edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1)),
        "the hull's mesh is not closed and consistently wound"
    );
    let voxel_volume = hull.count() as f64 * hull.grid.voxel_cm.powi(3);
    let mesh_volume = mesh.enclosed_volume_cm3();
    assert!(mesh_volume > 0.0);
    let mesh_path = out.join("hull_mesh.ply");
    hull_export::write_mesh_ply(&mesh_path, &mesh, PlyFormat::BinaryLittleEndian).unwrap();
    println!(
        "  wrote {} and {}: {} triangles enclosing {mesh_volume:.1} cm^3 ({voxel_volume:.1} cm^3 of voxels)",
        points.display(),
        mesh_path.display(),
        mesh.triangles.len()
    );
}

fn print_measured(m: &Measured) {
    for (i, s) in Side::ALL.iter().enumerate() {
        println!(
            "  side {}: hull - published = {:+.2} cm{}",
            s.name(),
            m.diff_cm[i],
            if m.faced[i] { "" } else { " (faces no camera)" }
        );
    }
    for (name, full, cut) in &m.coverage {
        let good = m.good.as_ref().map_or("", |g| {
            if g.contains(name) {
                " good"
            } else {
                " not listed as good"
            }
        });
        println!(
            "  coverage {name}: {:.2} % (hull cut at the unfaced sides: {:.2} %){good}",
            full * 100.0,
            cut * 100.0
        );
    }
}

#[test]
fn dino_hull_fits_the_published_box_and_its_silhouettes() {
    let Some(dir) = data_dir(&DINO) else {
        return;
    };
    let m = carve_data_set(&DINO, &dir);
    print_measured(&m);
    assert!(
        !m.touches_grid,
        "the hull reaches the grid's edge: its box is clipped"
    );
    for (i, s) in Side::ALL.iter().enumerate() {
        let d = m.diff_cm[i];
        if m.faced[i] {
            assert!(
                d.abs() <= BBOX_TOLERANCE_CM,
                "side {}: boxes differ by {d:.2} cm",
                s.name()
            );
        } else {
            // A visual hull contains the object: it may only stick out on an unfaced side.
            let out = if s.max { d } else { -d };
            assert!(
                out >= -BBOX_TOLERANCE_CM,
                "side {}: the hull stops {d:.2} cm short",
                s.name()
            );
        }
    }
    let good = m
        .good
        .as_ref()
        .expect("the dino lists its good silhouettes");
    assert_eq!(good.len(), 15);
    for (name, full, cut) in &m.coverage {
        if good.contains(name) {
            assert!(
                *full >= MIN_COVERAGE,
                "{name}: the hull covers {:.2} %",
                full * 100.0
            );
            assert!(
                *cut >= MIN_COVERAGE,
                "{name}: cut at the unfaced sides, the hull covers {:.2} %: the silhouettes ask for matter outside the published box",
                cut * 100.0
            );
        }
    }
}

/// The temple has no list of good silhouettes, and its recipe silhouettes take in folds of
/// the background cloth (views 1, 2, 11, 14): only what any visual hull guarantees is
/// asserted, that it contains the object's box; the rest is reported.
#[test]
fn temple_hull_contains_the_published_box() {
    let Some(dir) = data_dir(&TEMPLE) else {
        return;
    };
    let m = carve_data_set(&TEMPLE, &dir);
    print_measured(&m);
    assert!(
        !m.touches_grid,
        "the hull reaches the grid's edge: its box is clipped"
    );
    for (i, s) in Side::ALL.iter().enumerate() {
        let d = m.diff_cm[i];
        let out = if s.max { d } else { -d };
        assert!(
            out >= -BBOX_TOLERANCE_CM,
            "side {}: the hull stops {d:.2} cm short",
            s.name()
        );
    }
}

#[test]
fn cli_import_prints_one_json_object_and_keeps_an_existing_project() {
    let Some(dir) = data_dir(&DINO) else {
        return;
    };
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("middlebury-cli");
    std::fs::create_dir_all(&out).unwrap();
    let project = out.join("dino.json");
    let run = |extra: &[&str]| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_voxarm"));
        cmd.args(["import", "middlebury"])
            .arg(&dir)
            .arg("--out")
            .arg(&project);
        cmd.args(extra).arg("--json");
        let output = cmd.output().unwrap();
        let stdout = String::from_utf8(output.stdout).unwrap();
        let json: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
        (output.status.code(), json)
    };
    let (code, json) = run(&["--force"]);
    assert_eq!(code, Some(0), "{json}");
    assert_eq!(json["project"], project.display().to_string());
    assert_eq!(json["cameras"].as_array().map(Vec::len), Some(16));
    assert_eq!(json["cameras"][0]["name"], "dinoSR0001");
    assert_eq!(Project::load(&project).unwrap().cameras.len(), 16);
    let (code, json) = run(&[]);
    assert_eq!(code, Some(1));
    assert!(
        json["error"].as_str().unwrap().contains("--force"),
        "{json}"
    );
}

/// What a new user does: `voxarm import middlebury DIR --out P`, then `voxarm carve P`, with
/// nothing set by hand (the import keys the black backdrop). The hull holds the object: the
/// object touches every side of its published tight box, so the hull's voxels inside that box
/// (grown by [`BBOX_TOLERANCE_CM`]) reach each side within the tolerance (outside the box the
/// hull may go on: views that do not see a voxel have no say in the CLI's carve); and it
/// re-projects onto every good silhouette.
#[test]
fn import_then_carve_just_works_on_the_dino() {
    let Some(dir) = data_dir(&DINO) else {
        return;
    };
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("middlebury-import-carve");
    let _ = std::fs::remove_dir_all(&out);
    // A folder that does not exist yet: the import makes it.
    let project = out.join("dino/project.json");
    let voxarm = |args: &[&std::ffi::OsStr]| {
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_voxarm"))
            .args(args)
            .arg("--json")
            .output()
            .unwrap();
        let stdout = String::from_utf8(output.stdout).unwrap();
        let json: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
        assert_eq!(output.status.code(), Some(0), "{args:?}: {json}");
        json
    };
    voxarm(&[
        "import".as_ref(),
        "middlebury".as_ref(),
        dir.as_os_str(),
        "--out".as_ref(),
        project.as_os_str(),
    ]);
    let ply = out.join("hull.ply");
    let carved = voxarm(&[
        "carve".as_ref(),
        project.as_os_str(),
        "--out".as_ref(),
        ply.as_os_str(),
    ]);
    println!("import + carve: {carved}");
    let box_cm = DINO.bbox_m.map(|corner| corner.map(|v| v * 100.0));
    let near_box = |p: &[f64; 3]| {
        (0..3).all(|a| {
            p[a] >= box_cm[0][a] - BBOX_TOLERANCE_CM && p[a] <= box_cm[1][a] + BBOX_TOLERANCE_CM
        })
    };
    let mut reach = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
    for p in ply_points(&std::fs::read(&ply).unwrap())
        .iter()
        .filter(|p| near_box(p))
    {
        for a in 0..3 {
            reach[0][a] = reach[0][a].min(p[a]);
            reach[1][a] = reach[1][a].max(p[a]);
        }
    }
    println!("  hull near the box: {reach:.2?} cm, published {box_cm:.2?} cm");
    for a in 0..3 {
        for m in 0..2 {
            assert!(
                (reach[m][a] - box_cm[m][a]).abs() <= BBOX_TOLERANCE_CM,
                "axis {a}: the hull's voxels near the box reach {reach:?}, the box is {box_cm:?}"
            );
        }
    }
    let good = middlebury::good_silhouettes(&dir).unwrap().unwrap();
    let names = Project::load(&project).unwrap().cameras;
    let coverage: Vec<f64> = serde_json::from_value(carved["coverage"].clone()).unwrap();
    assert_eq!(coverage.len(), names.len());
    for (cam, share) in names.iter().zip(&coverage) {
        if good.contains(&cam.name) {
            assert!(
                *share >= MIN_COVERAGE,
                "{}: the hull covers {:.2} % of its silhouette",
                cam.name,
                share * 100.0
            );
        }
    }
}

/// The points of a binary little-endian PLY that `voxarm carve --out` wrote: x, y, z as f32,
/// then 3 colour bytes when the header has them.
fn ply_points(bytes: &[u8]) -> Vec<[f64; 3]> {
    let end = b"end_header\n";
    let body = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
    let header = String::from_utf8_lossy(&bytes[..body]);
    let stride = 12
        + if header.contains("property uchar red") {
            3
        } else {
            0
        };
    bytes[body..]
        .chunks_exact(stride)
        .map(|v| {
            let f = |i: usize| f64::from(f32::from_le_bytes([v[i], v[i + 1], v[i + 2], v[i + 3]]));
            [f(0), f(4), f(8)]
        })
        .collect()
}
