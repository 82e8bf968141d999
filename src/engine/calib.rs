//! Camera calibration from clicked reference points (paper section 2.1).
//!
//! Each correspondence pairs a target point (known world position, cm) with the pixel where
//! the user clicked it. Three solvers:
//! - [`Method::Paper`]: exactly the paper's eq. 5: `C34 = 1`, 11 unknowns, least squares by
//!   the normal equations `c = (A^T A)^-1 A^T R`, raw pixel and cm coordinates. Kept for
//!   comparison: it squares the condition number and minimises an algebraic error.
//! - [`Method::Dlt`] (default): Hartley-normalised homogeneous DLT, solved by SVD.
//! - [`Method::Refined`]: `Dlt`, then Levenberg-Marquardt on the reprojection error in pixels
//!   over `K` (5), rotation (3), translation (3) and optionally radial distortion k1, k2.
//! - [`Method::Pnp`]: the lens known from board images ([`intrinsics`]), the pose alone from
//!   the clicks ([`pnp`]). Chosen for every camera that has intrinsics (unless
//!   `use_intrinsics` is off), whatever `method` says; asked for by name, a camera without
//!   intrinsics is an error.
//!
//! The report gives per-point residuals, RMS and max (px), the condition number of the solved
//! system, the camera centre, and per point the leave-one-out residual: the error that point
//! would have if the camera were solved without it, which exposes mis-clicked points.
//! World frame: right-handed, cm (X front, Y the person's left, Z up); pixels y down.

use glam::{DVec2, DVec3};
use nalgebra::{DMatrix, Matrix3x4};
use serde::{Deserialize, Serialize};

use super::camera::{Camera, CameraError};
use super::target::Target;

pub mod board;
pub mod checks;
pub mod intrinsics;
mod linear;
mod lm;
pub mod pnp;
mod refine;
pub mod subpix;

pub use intrinsics::Intrinsics;
pub use linear::{solve_dlt, solve_paper};
use refine::Free;

/// A DLT needs 6 points: 11 unknowns, 2 equations per point.
pub const MIN_POINTS: usize = 6;

/// Point sets whose thickness (RMS distance to their best plane) is under this share of their
/// extent are "nearly coplanar": click noise then swamps the out-of-plane information and the
/// 3x4 matrix is not determined (a plane only fixes a homography).
pub const NEAR_COPLANAR_REL: f64 = 0.02;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Paper,
    #[default]
    Dlt,
    Refined,
    Pnp,
}

impl Method {
    /// The solvers of cameras without intrinsics (what the method menu offers).
    pub const ALL: [Method; 3] = [Method::Paper, Method::Dlt, Method::Refined];

    pub fn name(self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::Dlt => "dlt",
            Method::Refined => "refined",
            Method::Pnp => "pnp",
        }
    }
}

/// One clicked point: a target point's name and where it was clicked.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Correspondence {
    pub point: String,
    /// Where the solve takes the point: the click, or where it was snapped to.
    pub pixel_px: [f64; 2],
    /// The click as made, when `pixel_px` is snapped to the image feature under it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clicked_px: Option<[f64; 2]>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibConfig {
    pub method: Method,
    /// Estimate radial distortion k1, k2 (only with `refined`; needs 7 points).
    pub distortion: bool,
    /// Compute leave-one-out residuals (one extra solve per point).
    pub leave_one_out: bool,
    /// Place cameras that have board intrinsics by PnP (the pose alone).
    pub use_intrinsics: bool,
    /// The chessboard of the `images.board` pictures.
    pub board: board::BoardSpec,
    /// Snap every new click to the marker centre or corner under it.
    pub snap: bool,
}

impl Default for CalibConfig {
    fn default() -> Self {
        Self {
            method: Method::Dlt,
            distortion: false,
            leave_one_out: true,
            use_intrinsics: true,
            board: board::BoardSpec::default(),
            snap: true,
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CalibError {
    #[error("camera '{camera}': {got} points clicked, {need} needed; click more reference points")]
    TooFewPoints {
        camera: String,
        got: usize,
        need: usize,
    },
    #[error(
        "camera '{camera}': the {count} clicked points lie (nearly) on one plane ({thickness_cm:.2} cm off the plane over a spread of {extent_cm:.1} cm); click points off that plane, e.g. on another face of the cube"
    )]
    Coplanar {
        camera: String,
        count: usize,
        thickness_cm: f64,
        extent_cm: f64,
    },
    #[error("camera '{camera}': point '{point}' is clicked twice; delete one of the two clicks")]
    DuplicatePoint { camera: String, point: String },
    #[error(
        "camera '{camera}': the click on '{point}' has a NaN or infinite pixel coordinate; click it again"
    )]
    NonFinitePixel { camera: String, point: String },
    #[error(
        "camera '{camera}': point '{point}' is not in target '{target}'; use a name from the target file"
    )]
    UnknownPoint {
        camera: String,
        point: String,
        target: String,
    },
    #[error(
        "camera '{camera}': after solving, point '{point}' lies behind the camera; check for clicks given to the wrong point or the wrong camera"
    )]
    PointBehindCamera { camera: String, point: String },
    #[error(
        "camera '{camera}': the solve is degenerate ({reason}); click points spread over the whole cube"
    )]
    Degenerate { camera: String, reason: String },
    #[error(
        "camera '{camera}': method 'pnp' needs the camera's lens; run `voxarm intrinsics` on its board images first, or choose another method"
    )]
    NoIntrinsics { camera: String },
}

/// Result for one clicked point.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointReport {
    pub point: String,
    pub clicked_px: [f64; 2],
    pub projected_px: [f64; 2],
    pub residual_px: f64,
    /// Residual of this point when solved without it (`None` with only 6 points).
    pub loo_px: Option<f64>,
}

/// A solved camera and how well it fits its clicks.
#[derive(Clone, Debug)]
pub struct CalibReport {
    pub camera: Camera,
    pub method: Method,
    pub points: Vec<PointReport>,
    pub rms_px: f64,
    pub max_px: f64,
    /// Condition number of the solved linear system: `cond(A^T A)` for `paper` (the matrix it
    /// inverts), `sigma_1 / sigma_11` of the normalised design matrix for `dlt`/`refined`.
    pub condition: f64,
    /// Predicted standard error of the camera centre in cm (click noise estimated from the
    /// residuals, propagated to first order); `None` without redundant points.
    pub center_sigma_cm: Option<f64>,
}

struct Checked {
    names: Vec<String>,
    world: Vec<DVec3>,
    pixels: Vec<DVec2>,
}

/// Solves one camera that has no intrinsics.
pub fn calibrate(
    camera_name: &str,
    image_size_px: [u32; 2],
    target: &Target,
    correspondences: &[Correspondence],
    config: &CalibConfig,
) -> Result<CalibReport, CalibError> {
    calibrate_camera(
        camera_name,
        image_size_px,
        target,
        correspondences,
        config,
        None,
    )
}

/// Solves one camera; with `lens` (and `use_intrinsics`), by PnP.
pub fn calibrate_camera(
    camera_name: &str,
    image_size_px: [u32; 2],
    target: &Target,
    correspondences: &[Correspondence],
    config: &CalibConfig,
    lens: Option<&Intrinsics>,
) -> Result<CalibReport, CalibError> {
    let lens = lens.filter(|_| config.use_intrinsics || config.method == Method::Pnp);
    let method = if lens.is_some() {
        Method::Pnp
    } else if config.method == Method::Pnp {
        return Err(CalibError::NoIntrinsics {
            camera: camera_name.to_string(),
        });
    } else {
        config.method
    };
    let config = &CalibConfig { method, ..*config };
    let solver = Solver { config, lens };
    let checked = check_input(camera_name, target, correspondences, config)?;
    let (camera, condition) = solve(camera_name, image_size_px, &checked, &solver)?;
    let mut points = Vec::with_capacity(checked.names.len());
    for i in 0..checked.names.len() {
        let (projected, depth) = camera.project_with_depth(checked.world[i]);
        if depth <= 0.0 {
            return Err(CalibError::PointBehindCamera {
                camera: camera_name.to_string(),
                point: checked.names[i].clone(),
            });
        }
        points.push(PointReport {
            point: checked.names[i].clone(),
            clicked_px: checked.pixels[i].to_array(),
            projected_px: projected.to_array(),
            residual_px: (projected - checked.pixels[i]).length(),
            loo_px: None,
        });
    }
    if config.leave_one_out {
        for (i, report) in points.iter_mut().enumerate() {
            report.loo_px = leave_one_out(camera_name, image_size_px, &checked, &solver, i);
        }
    }
    let n = points.len() as f64;
    let rms_px = (points.iter().map(|p| p.residual_px.powi(2)).sum::<f64>() / n).sqrt();
    let max_px = points.iter().map(|p| p.residual_px).fold(0.0, f64::max);
    let center_sigma_cm =
        refine::center_sigma_cm(&camera, &checked.world, &checked.pixels, solver.free());
    Ok(CalibReport {
        center_sigma_cm,
        camera,
        method,
        points,
        rms_px,
        max_px,
        condition,
    })
}

/// How a camera is solved: the configuration and, for [`Method::Pnp`], the lens.
struct Solver<'a> {
    config: &'a CalibConfig,
    lens: Option<&'a Intrinsics>,
}

impl Solver<'_> {
    /// What the refinement (and the centre's uncertainty) moves.
    fn free(&self) -> Free {
        match (self.lens, self.config.method) {
            (Some(lens), _) => pnp::pose_only(lens),
            (None, Method::Refined) => Free::All {
                distortion: self.config.distortion,
            },
            (None, _) => Free::All { distortion: false },
        }
    }
}

fn leave_one_out(
    camera_name: &str,
    image_size_px: [u32; 2],
    checked: &Checked,
    solver: &Solver,
    left_out: usize,
) -> Option<f64> {
    let config = solver.config;
    let rest = Checked {
        names: without(&checked.names, left_out),
        world: without(&checked.world, left_out),
        pixels: without(&checked.pixels, left_out),
    };
    if rest.names.len() < need_points(config) || coplanarity(&rest.world).0 {
        return None;
    }
    let (camera, _) = solve(camera_name, image_size_px, &rest, solver).ok()?;
    let projected = camera.project(checked.world[left_out])?;
    Some((projected - checked.pixels[left_out]).length())
}

fn without<T: Clone>(items: &[T], index: usize) -> Vec<T> {
    let mut out = items.to_vec();
    out.remove(index);
    out
}

fn need_points(config: &CalibConfig) -> usize {
    if config.method == Method::Refined && config.distortion {
        MIN_POINTS + 1
    } else {
        MIN_POINTS
    }
}

fn check_input(
    camera: &str,
    target: &Target,
    correspondences: &[Correspondence],
    config: &CalibConfig,
) -> Result<Checked, CalibError> {
    let camera_s = || camera.to_string();
    let mut checked = Checked {
        names: Vec::new(),
        world: Vec::new(),
        pixels: Vec::new(),
    };
    for c in correspondences {
        if checked.names.contains(&c.point) {
            return Err(CalibError::DuplicatePoint {
                camera: camera_s(),
                point: c.point.clone(),
            });
        }
        let Some(p) = target.point(&c.point) else {
            return Err(CalibError::UnknownPoint {
                camera: camera_s(),
                point: c.point.clone(),
                target: target.name.clone(),
            });
        };
        if !c.pixel_px.iter().all(|v| v.is_finite()) {
            return Err(CalibError::NonFinitePixel {
                camera: camera_s(),
                point: c.point.clone(),
            });
        }
        checked.names.push(c.point.clone());
        checked.world.push(p.in_world_cm);
        checked.pixels.push(DVec2::from(c.pixel_px));
    }
    let need = need_points(config);
    if checked.names.len() < need {
        return Err(CalibError::TooFewPoints {
            camera: camera_s(),
            got: checked.names.len(),
            need,
        });
    }
    let (flat, thickness_cm, extent_cm) = coplanarity(&checked.world);
    if flat {
        return Err(CalibError::Coplanar {
            camera: camera_s(),
            count: checked.names.len(),
            thickness_cm,
            extent_cm,
        });
    }
    Ok(checked)
}

/// (nearly coplanar?, RMS distance to the best plane, RMS spread along the main axis).
fn coplanarity(world: &[DVec3]) -> (bool, f64, f64) {
    let n = world.len() as f64;
    let mean: DVec3 = world.iter().copied().sum::<DVec3>() / n;
    let m = DMatrix::from_fn(world.len(), 3, |r, c| (world[r] - mean)[c]);
    let s = m.singular_values();
    let max = s.max();
    let min = s.min();
    let thickness = min / n.sqrt();
    let extent = max / n.sqrt();
    // Written so that NaN (a degenerate set) also counts as flat.
    let thick_enough = min > NEAR_COPLANAR_REL * max;
    (!thick_enough, thickness, extent)
}

fn solve(
    camera_name: &str,
    image_size_px: [u32; 2],
    checked: &Checked,
    solver: &Solver,
) -> Result<(Camera, f64), CalibError> {
    let config = solver.config;
    let degenerate = |reason: String| CalibError::Degenerate {
        camera: camera_name.to_string(),
        reason,
    };
    let to_camera = |m: Matrix3x4<f64>| {
        Camera::new(camera_name, image_size_px, m).map_err(|e| match e {
            CameraError::NonFinite { .. } => degenerate("the matrix has NaN entries".into()),
            CameraError::Singular { .. } => degenerate("the matrix is singular".into()),
            CameraError::EmptyImage { .. } => degenerate(e.to_string()),
        })
    };
    match config.method {
        Method::Paper => {
            let (m, cond) = solve_paper(&checked.world, &checked.pixels)
                .ok_or_else(|| degenerate("the normal equations are singular".into()))?;
            Ok((to_camera(m)?, cond))
        }
        Method::Dlt => {
            let (m, cond) = solve_dlt(&checked.world, &checked.pixels)
                .ok_or_else(|| degenerate("the SVD did not converge".into()))?;
            Ok((to_camera(m)?, cond))
        }
        Method::Refined => {
            let (m, cond) = solve_dlt(&checked.world, &checked.pixels)
                .ok_or_else(|| degenerate("the SVD did not converge".into()))?;
            let initial = to_camera(m)?;
            let refined = refine::refine(&initial, &checked.world, &checked.pixels, solver.free())
                .ok_or_else(|| degenerate("Levenberg-Marquardt failed".into()))?;
            Ok((refined, cond))
        }
        Method::Pnp => {
            let lens = solver.lens.ok_or_else(|| CalibError::NoIntrinsics {
                camera: camera_name.to_string(),
            })?;
            pnp::place(
                camera_name,
                image_size_px,
                lens,
                &checked.world,
                &checked.pixels,
            )
            .ok_or_else(|| degenerate("the pose from the known lens did not converge".into()))
        }
    }
}

/// How far apart two cameras put points of a working volume, in pixels: (mean, max) over a
/// `steps^3` lattice of the box `lo..hi`, counting the points `reference` sees in its image.
/// This, not the centre error, is what carving needs: a camera whose centre slid along its
/// viewing direction (with a matching focal length) still projects the volume correctly.
pub fn volume_error_px(
    solved: &Camera,
    reference: &Camera,
    lo: DVec3,
    hi: DVec3,
    steps: usize,
) -> Option<(f64, f64)> {
    let steps = steps.max(2);
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for i in 0..steps {
        for j in 0..steps {
            for k in 0..steps {
                let t = DVec3::new(i as f64, j as f64, k as f64) / (steps - 1) as f64;
                let p = lo + (hi - lo) * t;
                let Some(want) = reference.project(p).filter(|px| reference.in_image(*px)) else {
                    continue;
                };
                let Some(got) = solved.project(p) else {
                    continue;
                };
                let e = (got - want).length();
                sum += e;
                max = max.max(e);
                n += 1;
            }
        }
    }
    (n > 0).then(|| (sum / n as f64, max))
}
