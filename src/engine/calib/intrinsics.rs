//! A camera's lens from images of a flat board (Zhang 2000): one homography per image, the
//! closed-form K from the homographies' orthogonality constraints (zero skew), each image's
//! board pose from K, then Levenberg-Marquardt on the corners' reprojection error over
//! `fx, fy, cx, cy` and every image's pose, then again with `k1, k2` free; the distortion is
//! kept only when it explains the corners significantly better ([`DISTORTION_EVIDENCE`]).
//!
//! Why a board: from a 50 cm cube 3.5 m away, a per-camera DLT cannot tell a camera that
//! slid along its view from one with a matching focal length; a board filling the image at
//! 1 to 2 m, seen from many angles, fixes K (and the lens) to a fraction of a percent, and the
//! cube then only has to give the pose ([`super::pnp`]).

use glam::DVec2;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use super::board::BoardCorner;
use super::lm;
use crate::engine::camera::RadialDistortion;

/// Zhang's closed form needs 3 images in general (2 with zero skew); the refinement is only
/// trustworthy with more, so 3 is the floor and the README asks for 10 or more.
pub const MIN_BOARD_IMAGES: usize = 3;
/// Fewer corners than this in an image do not fix its homography well; the image is skipped.
pub const MIN_BOARD_CORNERS: usize = 12;
/// k1 and k2 are kept when freeing them lowers the corners' squared error by more than this
/// many noise variances. Two free parameters lower it by about 2 on pure noise (chi-square
/// with 2 degrees of freedom); 14 is its 0.1 % tail: a lens whose distortion moves the
/// picture's edge by a tenth of a pixel passes easily, noise fitted as distortion (which
/// trades with the focal length and shifts the camera along its view) does not.
pub const DISTORTION_EVIDENCE: f64 = 14.0;

/// A camera's lens: pinhole K (square pixels not assumed, zero skew) and radial distortion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    #[serde(default)]
    pub k1: f64,
    #[serde(default)]
    pub k2: f64,
    /// RMS reprojection error of the board corners, px.
    pub rms_px: f64,
    /// Board images the solve used.
    pub images: usize,
}

impl Intrinsics {
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    pub fn distortion(&self) -> RadialDistortion {
        RadialDistortion {
            k1: self.k1,
            k2: self.k2,
        }
    }

    /// Undistorted normalised camera coordinates of a pixel.
    pub fn normalised(&self, pixel_px: DVec2) -> DVec2 {
        let d = DVec2::new(
            (pixel_px.x - self.cx) / self.fx,
            (pixel_px.y - self.cy) / self.fy,
        );
        self.distortion().remove(d)
    }

    fn project(&self, camera_point: Vector3<f64>) -> Option<DVec2> {
        if camera_point.z <= 0.0 {
            return None;
        }
        let n = self.distortion().apply(DVec2::new(
            camera_point.x / camera_point.z,
            camera_point.y / camera_point.z,
        ));
        Some(DVec2::new(self.fx * n.x + self.cx, self.fy * n.y + self.cy))
    }
}

/// The corners found in one board image.
#[derive(Clone, Debug, PartialEq)]
pub struct BoardView {
    /// The image's file name (for messages and the per-image report).
    pub name: String,
    pub corners: Vec<BoardCorner>,
}

/// How well one board image fits the solved lens.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ViewReport {
    pub name: String,
    pub corners: usize,
    pub rms_px: f64,
    pub max_px: f64,
    /// Distance of the board from the camera, cm (the board's centre).
    pub distance_cm: f64,
    /// Tilt of the board against the image plane, degrees.
    pub tilt_deg: f64,
    /// Per corner, in the order of [`BoardView::corners`]: the reprojection error, px.
    pub corner_residuals_px: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct IntrinsicsReport {
    pub intrinsics: Intrinsics,
    pub views: Vec<ViewReport>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum IntrinsicsError {
    #[error(
        "camera '{camera}': {got} usable board images, {need} needed; film the board in more places and angles (10 to 20 images, the board tilted 20 to 45 degrees)"
    )]
    TooFewBoards {
        camera: String,
        got: usize,
        need: usize,
    },
    #[error(
        "camera '{camera}': the board images do not fix the lens ({reason}); tilt the board more between images and fill different parts of the picture"
    )]
    Degenerate { camera: String, reason: String },
}

/// Solves one camera's lens from its board images; `square_cm` is the board's square size
/// (it scales the poses only, never K).
pub fn solve_intrinsics(
    camera: &str,
    image_size_px: [u32; 2],
    views: &[BoardView],
    square_cm: f64,
) -> Result<IntrinsicsReport, IntrinsicsError> {
    let usable: Vec<&BoardView> = views
        .iter()
        .filter(|v| v.corners.len() >= MIN_BOARD_CORNERS)
        .collect();
    if usable.len() < MIN_BOARD_IMAGES {
        return Err(IntrinsicsError::TooFewBoards {
            camera: camera.to_string(),
            got: usable.len(),
            need: MIN_BOARD_IMAGES,
        });
    }
    let degenerate = |reason: &str| IntrinsicsError::Degenerate {
        camera: camera.to_string(),
        reason: reason.to_string(),
    };
    let plane =
        |c: &BoardCorner| DVec2::new(f64::from(c.grid[0]), f64::from(c.grid[1])) * square_cm;
    let homographies: Vec<Matrix3<f64>> = usable
        .iter()
        .map(|v| {
            let board: Vec<DVec2> = v.corners.iter().map(plane).collect();
            let pixels: Vec<DVec2> = v.corners.iter().map(|c| c.pixel_px).collect();
            homography(&board, &pixels)
        })
        .collect::<Option<_>>()
        .ok_or_else(|| degenerate("a homography could not be solved"))?;
    let k0 = closed_form_k(&homographies, image_size_px)
        .ok_or_else(|| degenerate("the closed-form focal length is imaginary"))?;
    let mut start = vec![k0[(0, 0)], k0[(1, 1)], k0[(0, 2)], k0[(1, 2)], 0.0, 0.0];
    for h in &homographies {
        let (r, t) = pose_from_homography(&k0, h).ok_or_else(|| degenerate("a board pose"))?;
        let rvec = r.scaled_axis();
        start.extend([rvec.x, rvec.y, rvec.z, t.x, t.y, t.z]);
    }
    let problem = Problem {
        views: &usable,
        plane: &plane,
    };
    let rows = problem.rows();
    // The pinhole first (k1 = k2 = 0 held: their Jacobian columns zeroed), then with the lens
    // distortion free from there; the distortion is kept only when it explains the corners
    // significantly better (see [`DISTORTION_EVIDENCE`]).
    let solve = |start: DVector<f64>, distortion: bool| {
        lm::minimise(
            start,
            |p| problem.residuals(p),
            |p| {
                problem.jacobian(p, rows).map(|mut j| {
                    if !distortion {
                        j.column_mut(4).fill(0.0);
                        j.column_mut(5).fill(0.0);
                    }
                    j
                })
            },
        )
    };
    let pinhole = solve(DVector::from_vec(start), false)
        .ok_or_else(|| degenerate("the start has a board behind the camera"))?;
    let cost = |p: &DVector<f64>| problem.residuals(p).map(|r| r.norm_squared());
    let pinhole_cost = cost(&pinhole).ok_or_else(|| degenerate("a board behind the camera"))?;
    let with_lens = solve(pinhole.clone(), true);
    let lens_cost = with_lens.as_ref().and_then(cost);
    // Noise variance per residual from the richer model.
    let dof = rows.saturating_sub(pinhole.len()).max(1) as f64;
    let p = match (with_lens, lens_cost) {
        (Some(p), Some(c)) if pinhole_cost - c > DISTORTION_EVIDENCE * (c / dof) => p,
        _ => pinhole,
    };
    let lens = lens_of(&p, 0.0, usable.len());
    if !(lens.fx > 0.0 && lens.fy > 0.0 && lens.fx.is_finite() && lens.fy.is_finite()) {
        return Err(degenerate("the focal length came out negative"));
    }
    let residuals = problem
        .residuals(&p)
        .ok_or_else(|| degenerate("a board ended behind the camera"))?;
    let mut views_out = Vec::with_capacity(usable.len());
    let mut offset = 0;
    for (i, v) in usable.iter().enumerate() {
        let errors: Vec<f64> = (0..v.corners.len())
            .map(|c| {
                let k = offset + 2 * c;
                residuals[k].hypot(residuals[k + 1])
            })
            .collect();
        offset += 2 * v.corners.len();
        let (r, t) = pose_of(&p, i);
        let centre = mean_plane(v, &plane);
        let centre_cam = r * Vector3::new(centre.x, centre.y, 0.0) + t;
        let normal = r * Vector3::z();
        views_out.push(ViewReport {
            name: v.name.clone(),
            corners: v.corners.len(),
            rms_px: rms(&errors),
            max_px: errors.iter().copied().fold(0.0, f64::max),
            distance_cm: centre_cam.norm(),
            tilt_deg: normal.z.abs().clamp(0.0, 1.0).acos().to_degrees(),
            corner_residuals_px: errors,
        });
    }
    let all: Vec<f64> = views_out
        .iter()
        .flat_map(|v| v.corner_residuals_px.iter().copied())
        .collect();
    Ok(IntrinsicsReport {
        intrinsics: lens_of(&p, rms(&all), usable.len()),
        views: views_out,
    })
}

fn rms(values: &[f64]) -> f64 {
    (values.iter().map(|e| e * e).sum::<f64>() / values.len().max(1) as f64).sqrt()
}

fn mean_plane(view: &BoardView, plane: &dyn Fn(&BoardCorner) -> DVec2) -> DVec2 {
    view.corners.iter().map(plane).sum::<DVec2>() / view.corners.len().max(1) as f64
}

fn lens_of(p: &DVector<f64>, rms_px: f64, images: usize) -> Intrinsics {
    Intrinsics {
        fx: p[0],
        fy: p[1],
        cx: p[2],
        cy: p[3],
        k1: p[4],
        k2: p[5],
        rms_px,
        images,
    }
}

const LENS_PARAMS: usize = 6;

fn pose_of(p: &DVector<f64>, view: usize) -> (Rotation3<f64>, Vector3<f64>) {
    let o = LENS_PARAMS + 6 * view;
    (
        Rotation3::from_scaled_axis(Vector3::new(p[o], p[o + 1], p[o + 2])),
        Vector3::new(p[o + 3], p[o + 4], p[o + 5]),
    )
}

struct Problem<'a> {
    views: &'a [&'a BoardView],
    plane: &'a dyn Fn(&BoardCorner) -> DVec2,
}

impl Problem<'_> {
    fn rows(&self) -> usize {
        2 * self.views.iter().map(|v| v.corners.len()).sum::<usize>()
    }

    /// The residuals of one image (x, y per corner).
    fn view_residuals(&self, p: &DVector<f64>, view: usize, out: &mut [f64]) -> Option<()> {
        let lens = lens_of(p, 0.0, 0);
        let (r, t) = pose_of(p, view);
        for (k, c) in self.views[view].corners.iter().enumerate() {
            let b = (self.plane)(c);
            let proj = lens.project(r * Vector3::new(b.x, b.y, 0.0) + t)?;
            out[2 * k] = proj.x - c.pixel_px.x;
            out[2 * k + 1] = proj.y - c.pixel_px.y;
        }
        Some(())
    }

    fn residuals(&self, p: &DVector<f64>) -> Option<DVector<f64>> {
        let mut out = DVector::zeros(self.rows());
        let mut offset = 0;
        for (v, view) in self.views.iter().enumerate() {
            let n = 2 * view.corners.len();
            self.view_residuals(p, v, &mut out.as_mut_slice()[offset..offset + n])?;
            offset += n;
        }
        Some(out)
    }

    /// Central differences; an image's pose only moves that image's rows, so each pose
    /// column costs one image, not all of them.
    fn jacobian(&self, p: &DVector<f64>, rows: usize) -> Option<DMatrix<f64>> {
        let mut j = DMatrix::zeros(rows, p.len());
        for c in 0..LENS_PARAMS {
            let h = lm::step(p[c]);
            let (mut plus, mut minus) = (p.clone(), p.clone());
            plus[c] += h;
            minus[c] -= h;
            let d = (self.residuals(&plus)? - self.residuals(&minus)?) / (2.0 * h);
            j.set_column(c, &d);
        }
        let mut offset = 0;
        for (v, view) in self.views.iter().enumerate() {
            let n = 2 * view.corners.len();
            let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
            for q in 0..6 {
                let c = LENS_PARAMS + 6 * v + q;
                let h = lm::step(p[c]);
                let (mut plus, mut minus) = (p.clone(), p.clone());
                plus[c] += h;
                minus[c] -= h;
                self.view_residuals(&plus, v, &mut a)?;
                self.view_residuals(&minus, v, &mut b)?;
                for k in 0..n {
                    j[(offset + k, c)] = (a[k] - b[k]) / (2.0 * h);
                }
            }
            offset += n;
        }
        Some(j)
    }
}

/// The homography from board-plane coordinates to pixels (Hartley-normalised DLT).
pub fn homography(board: &[DVec2], pixels: &[DVec2]) -> Option<Matrix3<f64>> {
    let t_board = super::linear::similarity_2d(board);
    let t_image = super::linear::similarity_2d(pixels);
    let mut a = DMatrix::<f64>::zeros(2 * board.len(), 9);
    for (i, (b, p)) in board.iter().zip(pixels).enumerate() {
        let bn = t_board * Vector3::new(b.x, b.y, 1.0);
        let pn = t_image * Vector3::new(p.x, p.y, 1.0);
        for c in 0..3 {
            a[(2 * i, c)] = bn[c];
            a[(2 * i, 6 + c)] = -pn.x * bn[c];
            a[(2 * i + 1, 3 + c)] = bn[c];
            a[(2 * i + 1, 6 + c)] = -pn.y * bn[c];
        }
    }
    let h_n = smallest_singular_vector(a)?;
    let h_n = Matrix3::from_fn(|r, c| h_n[3 * r + c]);
    let h = t_image.try_inverse()? * h_n * t_board;
    h.iter().all(|v| v.is_finite()).then_some(h)
}

/// The right singular vector of the smallest singular value.
pub(super) fn smallest_singular_vector(a: DMatrix<f64>) -> Option<DVector<f64>> {
    let svd = a.svd(false, true);
    let v_t = svd.v_t?;
    let (smallest, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    Some(v_t.row(smallest).transpose())
}

/// Zhang's closed form with zero skew, on pixels normalised to the image size (so that
/// `B`'s entries are of one magnitude).
fn closed_form_k(homographies: &[Matrix3<f64>], image_size_px: [u32; 2]) -> Option<Matrix3<f64>> {
    let (w, h) = (f64::from(image_size_px[0]), f64::from(image_size_px[1]));
    let s = 2.0 / (w + h);
    let n = Matrix3::new(s, 0.0, -s * w / 2.0, 0.0, s, -s * h / 2.0, 0.0, 0.0, 1.0);
    let mut a = DMatrix::<f64>::zeros(2 * homographies.len() + 1, 6);
    let v = |h: &Matrix3<f64>, i: usize, j: usize| {
        [
            h[(0, i)] * h[(0, j)],
            h[(0, i)] * h[(1, j)] + h[(1, i)] * h[(0, j)],
            h[(1, i)] * h[(1, j)],
            h[(2, i)] * h[(0, j)] + h[(0, i)] * h[(2, j)],
            h[(2, i)] * h[(1, j)] + h[(1, i)] * h[(2, j)],
            h[(2, i)] * h[(2, j)],
        ]
    };
    for (k, hm) in homographies.iter().enumerate() {
        let hn = n * hm;
        let hn = hn / hn.norm();
        let (v12, v11, v22) = (v(&hn, 0, 1), v(&hn, 0, 0), v(&hn, 1, 1));
        for c in 0..6 {
            a[(2 * k, c)] = v12[c];
            a[(2 * k + 1, c)] = v11[c] - v22[c];
        }
    }
    // Zero skew: B12 = 0, weighted like one image's constraints.
    a[(2 * homographies.len(), 1)] = 1.0;
    let b = smallest_singular_vector(a)?;
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda * b11 / den;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return None;
    }
    let (alpha, beta) = (alpha2.sqrt(), beta2.sqrt());
    let u0 = -b13 * alpha2 / lambda;
    let k_n = Matrix3::new(alpha, 0.0, u0, 0.0, beta, v0, 0.0, 0.0, 1.0);
    let k = n.try_inverse()? * k_n;
    let k = k / k[(2, 2)];
    k.iter().all(|x| x.is_finite()).then_some(k)
}

/// A board's pose from its homography and K: `[r1 r2 t] = lambda K^-1 H`, `r3 = r1 x r2`, the
/// nearest rotation by SVD; the sign puts the board in front of the camera.
fn pose_from_homography(
    k: &Matrix3<f64>,
    h: &Matrix3<f64>,
) -> Option<(Rotation3<f64>, Vector3<f64>)> {
    let m = k.try_inverse()? * h;
    let (c1, c2, c3) = (m.column(0), m.column(1), m.column(2));
    let mut lambda = 2.0 / (c1.norm() + c2.norm());
    if c3.z * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1 = c1 * lambda;
    let r2 = c2 * lambda;
    let r3 = r1.cross(&r2);
    let q = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = q.svd(true, true);
    let r = svd.u? * svd.v_t?;
    let r = if r.determinant() < 0.0 { -r } else { r };
    Some((Rotation3::from_matrix_unchecked(r), c3 * lambda))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Corners of a 9 x 6 board seen by a known lens from several poses.
    fn synthetic_views(truth: &Intrinsics, noise_px: f64) -> Vec<BoardView> {
        let mut views = Vec::new();
        let mut seed = 12345u64;
        let mut noise = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * noise_px
        };
        for i in 0..12 {
            let a = f64::from(i) * 0.5;
            let r = Rotation3::from_euler_angles(0.5 * a.sin(), 0.45 * a.cos(), 0.2 * a);
            let t = Vector3::new(
                -15.0 + 3.0 * a.cos(),
                -10.0 + 2.0 * a.sin(),
                90.0 + 6.0 * f64::from(i),
            );
            let mut corners = Vec::new();
            for gy in 0..6 {
                for gx in 0..9 {
                    let b = Vector3::new(f64::from(gx) * 4.0, f64::from(gy) * 4.0, 0.0);
                    let px = truth.project(r * b + t).unwrap();
                    corners.push(BoardCorner {
                        grid: [gx, gy],
                        pixel_px: px + DVec2::new(noise(), noise()),
                    });
                }
            }
            views.push(BoardView {
                name: format!("board_{i:03}.png"),
                corners,
            });
        }
        views
    }

    #[test]
    fn recovers_a_known_lens_keeps_distortion_only_when_there_is_some_and_refuses_too_few_images() {
        let truth = Intrinsics {
            fx: 812.0,
            fy: 806.0,
            cx: 326.0,
            cy: 236.0,
            k1: -0.08,
            k2: 0.02,
            rms_px: 0.0,
            images: 0,
        };
        let views = synthetic_views(&truth, 0.2);
        let report = solve_intrinsics("front", [640, 480], &views, 4.0).unwrap();
        let got = report.intrinsics;
        assert!((got.fx - truth.fx).abs() < 2.0, "{got:?}");
        assert!((got.fy - truth.fy).abs() < 2.0, "{got:?}");
        assert!(
            (got.cx - truth.cx).abs() < 2.0 && (got.cy - truth.cy).abs() < 2.0,
            "{got:?}"
        );
        assert!(
            !got.distortion().is_zero() && (got.k1 - truth.k1).abs() < 0.02,
            "{got:?}"
        );
        // Uniform noise of +-0.2 px: 0.115 px RMS per axis, 0.16 px per corner.
        assert!(got.rms_px < 0.25 && got.rms_px > 0.05, "{got:?}");
        assert_eq!(report.views.len(), 12);
        // A pinhole lens: the distortion is not kept (it would only fit the noise).
        let pinhole = Intrinsics {
            k1: 0.0,
            k2: 0.0,
            ..truth
        };
        let got = solve_intrinsics("front", [640, 480], &synthetic_views(&pinhole, 0.2), 4.0)
            .unwrap()
            .intrinsics;
        assert!(got.distortion().is_zero(), "{got:?}");
        assert!((got.fx - truth.fx).abs() < 2.0, "{got:?}");
        let err = solve_intrinsics("front", [640, 480], &views[..2], 4.0).unwrap_err();
        assert!(
            matches!(err, IntrinsicsError::TooFewBoards { got: 2, .. }),
            "{err}"
        );
    }
}
