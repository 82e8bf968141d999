//! Sub-pixel image features from gradients: the corner where edges cross (a chessboard's
//! X-junction, a wire cube's corner) and the centre of a round marker.
//!
//! Both solve a small weighted least-squares problem over a window of image gradients `g_i`
//! at pixel centres `p_i`:
//! - **corner** (Förstner; OpenCV's `cornerSubPix`): every edge through the corner has its
//!   gradient orthogonal to the line from the corner, `g_i . (q - p_i) = 0`, so
//!   `q = (sum w g g^T)^-1 sum w g g^T p_i`;
//! - **centre** (radial symmetry, after Parthasarathy 2012): a round blob's gradients point
//!   along the line through its centre, `n_i x (q - p_i) = 0` with `n_i = g_i / |g_i|`, so
//!   `q = (sum w (I - n n^T))^-1 sum w (I - n n^T) p_i`, weighted by `|g_i|^2`.
//!
//! Each is iterated with the window re-centred on the estimate until it moves less than
//! [`CONVERGED_PX`], and from the second pass on robustly: a gradient line that misses the
//! estimate by `d` counts `1 / (1 + (d / ROBUST_SCALE_PX)^2)` as much (a rod running out of a
//! marker, a shadow edge, another object's edge in the window). Image: pixel (i, j) has its
//! centre at (i + 0.5, j + 0.5).
//!
//! A colour image is read through its colour structure tensor (Di Zenzo): the sum over the
//! channels of `g_c g_c^T`. A yellow marker on a blue wall whose shaded side has the wall's
//! brightness still has a strong edge there, so the shading does not pull the centre toward
//! the lit side (on the grey image it did, by 0.4 px at 3.7 px radius).

use glam::{DMat2, DVec2};
use image::{GrayImage, RgbImage};

/// The picture a feature is looked for in.
#[derive(Clone, Copy)]
pub enum Picture<'a> {
    Gray(&'a GrayImage),
    Rgb(&'a RgbImage),
}

impl Picture<'_> {
    fn size(&self) -> (i64, i64) {
        let (w, h) = match self {
            Picture::Gray(g) => g.dimensions(),
            Picture::Rgb(c) => c.dimensions(),
        };
        (i64::from(w), i64::from(h))
    }

    /// The gradient structure tensor at pixel (x, y) (interior pixels only), central
    /// differences, summed over the channels.
    fn tensor(&self, x: u32, y: u32) -> DMat2 {
        let outer = |g: DVec2| DMat2::from_cols(g * g.x, g * g.y);
        match self {
            Picture::Gray(gray) => {
                let at = |x: u32, y: u32| f64::from(gray.get_pixel(x, y).0[0]);
                outer(DVec2::new(
                    (at(x + 1, y) - at(x - 1, y)) * 0.5,
                    (at(x, y + 1) - at(x, y - 1)) * 0.5,
                ))
            }
            Picture::Rgb(rgb) => (0..3).fold(DMat2::ZERO, |sum, c| {
                let at = |x: u32, y: u32| f64::from(rgb.get_pixel(x, y).0[c]);
                sum + outer(DVec2::new(
                    (at(x + 1, y) - at(x - 1, y)) * 0.5,
                    (at(x, y + 1) - at(x, y - 1)) * 0.5,
                ))
            }),
        }
    }
}

/// The dominant direction (unit) and squared strength of a structure tensor.
fn principal(t: DMat2) -> (DVec2, f64) {
    let (a, b, d) = (t.x_axis.x, t.x_axis.y, t.y_axis.y);
    let half_trace = (a + d) / 2.0;
    let disc = (((a - d) / 2.0).powi(2) + b * b).sqrt();
    let big = half_trace + disc;
    let dir = if b.abs() > 1e-12 {
        DVec2::new(big - d, b)
    } else if a >= d {
        DVec2::X
    } else {
        DVec2::Y
    };
    (dir.normalize_or_zero(), big.max(0.0))
}

const MAX_ITERATIONS: usize = 30;
const ROBUST_SCALE_PX: f64 = 1.0;
pub const CONVERGED_PX: f64 = 0.005;

/// What a feature fit found: the position, and how well the gradients agree with it (the
/// RMS distance of the gradient lines from it, px: small for a clean feature).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feature {
    pub position_px: DVec2,
    pub spread_px: f64,
    /// The smaller eigenvalue of the normal matrix over the larger (0: one edge only, no
    /// position along it; 1: well fixed in every direction).
    pub isotropy: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Corner,
    Centre,
}

/// One weighted solve over the window of `half` pixels around `centre`.
fn solve_once(
    picture: Picture,
    centre: DVec2,
    half: i64,
    kind: Kind,
    robust: bool,
) -> Option<Feature> {
    let (w, h) = picture.size();
    let (cx, cy) = (centre.x.floor() as i64, centre.y.floor() as i64);
    if cx - half < 1 || cy - half < 1 || cx + half >= w - 1 || cy + half >= h - 1 {
        return None;
    }
    let sigma = half as f64 * 0.6 + 0.5;
    let mut a = DMat2::ZERO;
    let mut b = DVec2::ZERO;
    let mut samples = Vec::with_capacity(((2 * half + 1) * (2 * half + 1)) as usize);
    for y in cy - half..=cy + half {
        for x in cx - half..=cx + half {
            let t = picture.tensor(x as u32, y as u32);
            let (n, g2) = principal(t);
            if g2 < 1e-9 {
                continue;
            }
            let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            let d2 = (p - centre).length_squared();
            let mut weight = (-d2 / (2.0 * sigma * sigma)).exp();
            if robust {
                // How far the sample's line misses the current estimate.
                let miss = match kind {
                    Kind::Corner => n.dot(centre - p),
                    Kind::Centre => n.perp_dot(centre - p),
                };
                weight /= 1.0 + (miss / ROBUST_SCALE_PX).powi(2);
            }
            let m = match kind {
                Kind::Corner => t * weight,
                Kind::Centre => {
                    (DMat2::IDENTITY - DMat2::from_cols(n * n.x, n * n.y)) * (weight * g2)
                }
            };
            a += m;
            b += m * p;
            samples.push((p, m));
        }
    }
    let det = a.determinant();
    let trace = a.x_axis.x + a.y_axis.y;
    if !(det > 1e-12 * trace * trace) {
        return None;
    }
    let q = a.inverse() * b;
    let disc = (trace * trace / 4.0 - det).max(0.0).sqrt();
    let (big, small) = (trace / 2.0 + disc, trace / 2.0 - disc);
    let residual: f64 = samples
        .iter()
        .map(|(p, m)| (q - *p).dot(*m * (q - *p)))
        .sum();
    Some(Feature {
        position_px: q,
        spread_px: (residual / trace.max(1e-12)).max(0.0).sqrt(),
        isotropy: small / big.max(1e-12),
    })
}

/// Refines `start` to the feature of `kind` under it, with a window of `half` pixels each
/// side. `None` when the window leaves the image, the gradients do not fix a point, or the
/// estimate runs more than `max_shift_px` from `start`.
pub fn refine(
    picture: Picture,
    start: DVec2,
    half: u32,
    kind: Kind,
    max_shift_px: f64,
) -> Option<Feature> {
    let half = i64::from(half.max(1));
    let mut q = start;
    let mut last = None;
    for iteration in 0..MAX_ITERATIONS {
        let f = solve_once(picture, q, half, kind, iteration > 0)?;
        let moved = (f.position_px - q).length();
        q = f.position_px;
        last = Some(f);
        if (q - start).length() > max_shift_px {
            return None;
        }
        if moved < CONVERGED_PX {
            break;
        }
    }
    last
}

/// Rays cast from a marker's centre estimate to find its rim, and their sampling.
const RIM_RAYS: usize = 48;
const RIM_STEP_PX: f64 = 0.25;
const RIM_PASSES: usize = 3;
/// The rim's centre and the gradient lines' centre differ by a highlight's pull (under a
/// pixel); farther apart, the rim fit latched onto something else.
const RIM_MAX_DISAGREEMENT_PX: f64 = 1.5;

/// The radially-oriented edge strength at a sub-pixel position (bilinear between pixel
/// centres): the structure tensor's component along `radial`.
fn radial_strength(picture: Picture, p: DVec2, radial: DVec2) -> Option<f64> {
    let (w, h) = picture.size();
    let (fx, fy) = (p.x - 0.5, p.y - 0.5);
    let (x0, y0) = (fx.floor() as i64, fy.floor() as i64);
    if x0 < 1 || y0 < 1 || x0 + 2 >= w || y0 + 2 >= h {
        return None;
    }
    let (ax, ay) = (fx - x0 as f64, fy - y0 as f64);
    let at = |x: i64, y: i64| {
        let t = picture.tensor(x as u32, y as u32);
        radial.dot(t * radial)
    };
    Some(
        at(x0, y0) * (1.0 - ax) * (1.0 - ay)
            + at(x0 + 1, y0) * ax * (1.0 - ay)
            + at(x0, y0 + 1) * (1.0 - ax) * ay
            + at(x0 + 1, y0 + 1) * ax * ay,
    )
}

/// A round marker's centre from its rim: along rays from `start`, the radius of the
/// strongest radial edge (parabola-refined), then a circle fitted to those rim points
/// (algebraic; rays whose radius is far from the median, into a rod or an occluder, left
/// out), re-cast from the new centre.
/// Unlike the gradient-line fit it is not pulled toward a lit marker's highlight.
fn rim_circle(picture: Picture, start: DVec2, max_radius_px: f64) -> Option<Feature> {
    let mut centre = start;
    let mut last = None;
    for _ in 0..RIM_PASSES {
        let mut rim = Vec::with_capacity(RIM_RAYS);
        for k in 0..RIM_RAYS {
            let angle = k as f64 * std::f64::consts::TAU / RIM_RAYS as f64;
            let dir = DVec2::new(angle.cos(), angle.sin());
            let steps = (max_radius_px / RIM_STEP_PX) as usize;
            let samples: Vec<f64> = (1..=steps)
                .map(|i| radial_strength(picture, centre + dir * (i as f64 * RIM_STEP_PX), dir))
                .collect::<Option<_>>()?;
            let (best, &peak) = samples
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))?;
            if peak <= 0.0 {
                continue;
            }
            let offset = if best > 0 && best + 1 < samples.len() {
                let (a, b, c) = (samples[best - 1], peak, samples[best + 1]);
                let den = a - 2.0 * b + c;
                if den < 0.0 { 0.5 * (a - c) / den } else { 0.0 }
            } else {
                0.0
            };
            let r = (best as f64 + 1.0 + offset) * RIM_STEP_PX;
            rim.push((centre + dir * r, peak));
        }
        // Rays that ran into a rod or a neighbour: radii far from the median.
        let mut radii: Vec<f64> = rim.iter().map(|(p, _)| (*p - centre).length()).collect();
        radii.sort_by(f64::total_cmp);
        let median = *radii.get(radii.len() / 2)?;
        let keep: Vec<(DVec2, f64)> = rim
            .iter()
            .copied()
            .filter(|(p, _)| ((*p - centre).length() - median).abs() <= (0.2 * median).max(0.75))
            .collect();
        let (c, r) = fit_circle(&keep)?;
        let rms = (keep
            .iter()
            .map(|(p, _)| ((*p - c).length() - r).powi(2))
            .sum::<f64>()
            / keep.len() as f64)
            .sqrt();
        centre = c;
        last = Some(Feature {
            position_px: c,
            spread_px: rms,
            isotropy: 1.0,
        });
        if !(r > 0.5 && r < max_radius_px) {
            return None;
        }
    }
    last
}

/// Least-squares circle through weighted points (Kasa): `x^2 + y^2 + D x + E y + F = 0`.
fn fit_circle(points: &[(DVec2, f64)]) -> Option<(DVec2, f64)> {
    if points.len() < 5 {
        return None;
    }
    let origin = points.iter().map(|(p, _)| *p).sum::<DVec2>() / points.len() as f64;
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for (p, _) in points {
        let q = *p - origin;
        let row = nalgebra::Vector3::new(q.x, q.y, 1.0);
        let rhs = -(q.x * q.x + q.y * q.y);
        a += row * row.transpose();
        b += row * rhs;
    }
    let x = a.lu().solve(&b)?;
    let c = DVec2::new(-x[0] / 2.0, -x[1] / 2.0);
    let r2 = c.length_squared() - x[2];
    (r2 > 0.0).then(|| (origin + c, r2.sqrt()))
}

/// A click moved onto the feature under it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snap {
    pub position_px: DVec2,
    pub kind: Kind,
    /// How well the gradients agree on the point (px; see [`Feature::spread_px`]).
    pub spread_px: f64,
}

/// Window half side of a snap: a marker of 3 to 6 px radius (a 1.6 cm ball at 2 to 4 m) or a
/// corner's edges over a dozen pixels.
const SNAP_HALF_PX: u32 = 6;
/// A fit whose gradient lines miss its point by more than this (RMS) found no feature.
const SNAP_MAX_SPREAD_PX: f64 = 0.8;
/// Fits fixed in one direction only (an edge, not a corner or a marker) are refused.
const SNAP_MIN_ISOTROPY: f64 = 0.25;

/// Snaps a click to the marker centre or corner under it, whichever the gradients agree on
/// better; `None` when there is neither within `max_shift_px` (the click stays as made).
pub fn snap(picture: Picture, click_px: DVec2, max_shift_px: f64) -> Option<Snap> {
    [Kind::Centre, Kind::Corner]
        .into_iter()
        .filter_map(|kind| {
            let mut f = refine(picture, click_px, SNAP_HALF_PX, kind, max_shift_px)?;
            if kind == Kind::Centre {
                let start = f.position_px;
                f = rim_circle(picture, start, f64::from(SNAP_HALF_PX) + 2.0).filter(|r| {
                    (r.position_px - click_px).length() <= max_shift_px
                        && (r.position_px - start).length() <= RIM_MAX_DISAGREEMENT_PX
                })?;
            }
            (f.spread_px <= SNAP_MAX_SPREAD_PX && f.isotropy >= SNAP_MIN_ISOTROPY).then_some(Snap {
                position_px: f.position_px,
                kind,
                spread_px: f.spread_px,
            })
        })
        .min_by(|a, b| a.spread_px.total_cmp(&b.spread_px))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An anti-aliased image from a coverage function (16 x 16 samples a pixel).
    fn render(w: u32, h: u32, inside: impl Fn(f64, f64) -> bool) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let mut n = 0;
            for i in 0..16 {
                for j in 0..16 {
                    let (u, v) = (
                        f64::from(x) + (f64::from(i) + 0.5) / 16.0,
                        f64::from(y) + (f64::from(j) + 0.5) / 16.0,
                    );
                    n += u32::from(inside(u, v));
                }
            }
            image::Luma([(30 + n * 190 / 256) as u8])
        })
    }

    #[test]
    fn finds_a_chessboard_corner_and_a_disc_centre_to_hundredths_of_a_pixel() {
        let corner = DVec2::new(20.37, 18.81);
        let (c, s) = (0.4f64.cos(), 0.4f64.sin());
        let img = render(40, 40, |u, v| {
            let (du, dv) = (u - corner.x, v - corner.y);
            ((c * du + s * dv) > 0.0) ^ ((-s * du + c * dv) > 0.0)
        });
        let f = refine(
            Picture::Gray(&img),
            corner + DVec2::new(1.6, -1.2),
            5,
            Kind::Corner,
            4.0,
        )
        .unwrap();
        assert!((f.position_px - corner).length() < 0.05, "{f:?}");
        assert!(f.isotropy > 0.5, "{f:?}");

        let centre = DVec2::new(21.62, 19.28);
        let disc = render(40, 40, |u, v| (DVec2::new(u, v) - centre).length() < 5.5);
        let f = refine(
            Picture::Gray(&disc),
            centre + DVec2::new(-1.5, 1.1),
            8,
            Kind::Centre,
            4.0,
        )
        .unwrap();
        assert!((f.position_px - centre).length() < 0.03, "{f:?}");
        // The corner fit on a disc has no point where all edges cross.
        let straight = render(40, 40, |u, _| u > 20.3);
        assert!(
            refine(
                Picture::Gray(&straight),
                DVec2::new(20.0, 20.0),
                5,
                Kind::Corner,
                4.0
            )
            .is_none()
        );
    }
}
