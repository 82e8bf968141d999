//! Checks of a calibration beyond each camera's reprojection error, which a wrong solution
//! can pass (a mirrored camera, clicks given to the wrong points in a symmetric cube, a camera
//! that slid along its view):
//! - **geometry**: the target points triangulated from every camera that clicked them; each
//!   target edge's length against the target file (cm);
//! - **agreement**: each camera's reprojection error of those triangulated points (px): a
//!   camera that disagrees with the others stands out although its own fit is good;
//! - **up**: the world's up direction as each camera sees it (up in the image, unless the
//!   camera looks along it);
//! - **in_front**: the camera outside the target's box and every clicked point in front;
//! - **mirror**: the solved rotation's handedness (a mirrored solution has det R = -1 and
//!   puts the scene behind a mirror).

use glam::{DVec2, DVec3};
use nalgebra::{DMatrix, Vector4};
use serde::Serialize;

use super::Correspondence;
use crate::engine::camera::Camera;
use crate::engine::target::Target;

/// An edge of the triangulated target off by more than this (cm) is reported: twice what the
/// 1 cm camera target allows at the cube.
pub const EDGE_TOLERANCE_CM: f64 = 1.0;
/// A camera whose reprojection of the triangulated points is this much worse (px, RMS) than
/// its own fit disagrees with the others.
pub const AGREEMENT_TOLERANCE_PX: f64 = 2.0;
/// Cameras looking within this angle of straight up or down skip the up check.
const UP_CHECK_MIN_ANGLE_DEG: f64 = 25.0;
/// A camera held with the world's up more than this from its image's up is upside down or
/// rolled onto its side (cameras are mounted level; a rolled one is allowed to 60 deg).
const UP_MAX_DEVIATION_DEG: f64 = 60.0;

/// One check's outcome.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    pub check: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<String>,
    pub ok: bool,
    /// The measured figure (cm, px or degrees, as `message` says).
    pub value: f64,
    pub message: String,
}

/// A solved camera and the clicks it was solved from.
pub struct Solved<'a> {
    pub camera: &'a Camera,
    pub clicks: &'a [Correspondence],
}

/// Linear triangulation (DLT) of one point from undistorted pixels in two or more cameras.
pub fn triangulate(views: &[(&Camera, DVec2)]) -> Option<DVec3> {
    if views.len() < 2 {
        return None;
    }
    let mut a = DMatrix::<f64>::zeros(2 * views.len(), 4);
    for (i, (cam, px)) in views.iter().enumerate() {
        // The pixel with the lens distortion removed: a point on its ray, through the
        // pinhole matrix.
        let m = cam.image_from_world();
        let on_ray = cam.ray_through(*px).at(100.0);
        let x = m * Vector4::new(on_ray.x, on_ray.y, on_ray.z, 1.0);
        let undistorted = DVec2::new(x.x / x.z, x.y / x.z);
        for c in 0..4 {
            a[(2 * i, c)] = undistorted.x * m[(2, c)] - m[(0, c)];
            a[(2 * i + 1, c)] = undistorted.y * m[(2, c)] - m[(1, c)];
        }
    }
    let x = super::intrinsics::smallest_singular_vector(a)?;
    (x[3].abs() > 1e-12).then(|| DVec3::new(x[0] / x[3], x[1] / x[3], x[2] / x[3]))
}

/// Every check of a set of solved cameras.
pub fn run(target: &Target, solved: &[Solved]) -> Vec<Check> {
    let mut out = Vec::new();
    // Triangulated target points.
    let points: Vec<Option<DVec3>> = target
        .points
        .iter()
        .map(|p| {
            let views: Vec<(&Camera, DVec2)> = solved
                .iter()
                .filter_map(|s| {
                    let c = s.clicks.iter().find(|c| c.point == p.name)?;
                    Some((s.camera, DVec2::from(c.pixel_px)))
                })
                .collect();
            triangulate(&views)
        })
        .collect();
    let mut worst: Option<(f64, usize)> = None;
    for (k, &(i, j)) in target.edges.iter().enumerate() {
        let (Some(Some(a)), Some(Some(b))) = (points.get(i), points.get(j)) else {
            continue;
        };
        let want = (target.points[i].in_world_cm - target.points[j].in_world_cm).length();
        let err = ((*a - *b).length() - want).abs();
        if worst.is_none_or(|(w, _)| err > w) {
            worst = Some((err, k));
        }
    }
    if let Some((err, k)) = worst {
        let (i, j) = target.edges[k];
        let ok = err <= EDGE_TOLERANCE_CM;
        out.push(Check {
            check: "geometry",
            camera: None,
            ok,
            value: err,
            message: if ok {
                format!("the triangulated target's edges are within {err:.2} cm of their lengths")
            } else {
                format!(
                    "the triangulated edge {}-{} is {err:.2} cm off its length; a camera is off, or a point is clicked under the wrong name",
                    target.points[i].name, target.points[j].name
                )
            },
        });
    }
    for s in solved {
        let name = Some(s.camera.name.clone());
        // Agreement with the others.
        let errors: Vec<f64> = s
            .clicks
            .iter()
            .filter_map(|c| {
                let i = target.points.iter().position(|p| p.name == c.point)?;
                let p = points[i]?;
                let px = s.camera.project(p)?;
                Some((px - DVec2::from(c.pixel_px)).length())
            })
            .collect();
        if !errors.is_empty() {
            let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
            let ok = rms <= AGREEMENT_TOLERANCE_PX;
            out.push(Check {
                check: "agreement",
                camera: name.clone(),
                ok,
                value: rms,
                message: if ok {
                    format!("agrees with the other cameras: the triangulated points reproject {rms:.2} px from its clicks")
                } else {
                    format!("disagrees with the other cameras: the points they triangulate reproject {rms:.2} px from its clicks; check its clicks and its image")
                },
            });
        }
        // Handedness.
        let det = s
            .camera
            .decomposition()
            .camera_from_world_rotation
            .determinant();
        out.push(Check {
            check: "mirror",
            camera: name.clone(),
            ok: det > 0.0,
            value: det,
            message: if det > 0.0 {
                "a proper rotation (not mirrored)".to_string()
            } else {
                "a mirrored solution (the rotation's determinant is negative): the clicks are probably left-right swapped, e.g. two points' names exchanged".to_string()
            },
        });
        // In front.
        let centre = s.camera.center_in_world();
        let (lo, hi) = target.points.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p.in_world_cm), hi.max(p.in_world_cm)),
        );
        let inside = centre.cmpge(lo).all() && centre.cmple(hi).all();
        let behind = s.clicks.iter().filter(|c| {
            target
                .point(&c.point)
                .is_some_and(|p| s.camera.depth_cm(p.in_world_cm) <= 0.0)
        });
        let behind = behind.count();
        let nearest = target
            .points
            .iter()
            .map(|p| s.camera.depth_cm(p.in_world_cm))
            .fold(f64::INFINITY, f64::min);
        let ok = !inside && behind == 0;
        out.push(Check {
            check: "in_front",
            camera: name.clone(),
            ok,
            value: nearest,
            message: if ok {
                format!("in front of the target, its nearest point {nearest:.0} cm away")
            } else if inside {
                "the camera centre lies inside the target: the solution is wrong".to_string()
            } else {
                format!("{behind} clicked points lie behind the camera: a mirrored solution (clicks left-right swapped, or the target's axes mirrored), or clicks given to the wrong camera")
            },
        });
        // World up in the image.
        let look = {
            let r = s.camera.decomposition().camera_from_world_rotation;
            DVec3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)])
        };
        let tilt = look.dot(DVec3::Z).abs().clamp(0.0, 1.0).acos().to_degrees();
        if tilt >= UP_CHECK_MIN_ANGLE_DEG {
            let mid = (lo + hi) / 2.0;
            let size = (hi - lo).length().max(1.0);
            if let (Some(a), Some(b)) = (
                s.camera.project(mid),
                s.camera.project(mid + DVec3::Z * size * 0.25),
            ) {
                // The angle between the image's up (-y) and the world's up.
                let up = (b - a).normalize_or_zero();
                let deviation = (-up.y).clamp(-1.0, 1.0).acos().to_degrees();
                let ok = deviation <= UP_MAX_DEVIATION_DEG;
                out.push(Check {
                    check: "up",
                    camera: name.clone(),
                    ok,
                    value: deviation,
                    message: if ok {
                        format!("the world's up is {deviation:.0} deg from the image's up")
                    } else {
                        format!("the world's up points {deviation:.0} deg away from the image's up: the camera is upside down, or the target's axes are wrong")
                    },
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::camera::RadialDistortion;
    use crate::engine::studio::rig;

    fn clicks(camera: &Camera, target: &Target) -> Vec<Correspondence> {
        target
            .points
            .iter()
            .filter_map(|p| {
                Some(Correspondence {
                    point: p.name.clone(),
                    pixel_px: camera.project(p.in_world_cm)?.to_array(),
                    clicked_px: None,
                })
            })
            .collect()
    }

    fn failed(checks: &[Check]) -> Vec<(&'static str, Option<String>)> {
        checks
            .iter()
            .filter(|c| !c.ok)
            .map(|c| (c.check, c.camera.clone()))
            .collect()
    }

    #[test]
    fn true_cameras_pass_and_swapped_names_or_a_mirror_or_a_flipped_camera_are_caught() {
        let target = Target::cube50();
        let cams = rig::cameras(4, 640, 480, RadialDistortion::default()).unwrap();
        let all: Vec<Vec<Correspondence>> = cams.iter().map(|c| clicks(c, &target)).collect();
        let solved = |cams: &[Camera], all: &[Vec<Correspondence>]| {
            let s: Vec<Solved> = cams
                .iter()
                .zip(all)
                .map(|(camera, clicks)| Solved { camera, clicks })
                .collect();
            run(&target, &s)
        };
        let good = solved(&cams, &all);
        assert!(failed(&good).is_empty(), "{good:?}");
        assert!(good.iter().any(|c| c.check == "up"));

        // Two points' names exchanged in one camera: its own fit would still be good.
        let mut swapped = all.clone();
        let (a, b) = (swapped[2][0].pixel_px, swapped[2][5].pixel_px);
        swapped[2][0].pixel_px = b;
        swapped[2][5].pixel_px = a;
        let f = failed(&solved(&cams, &swapped));
        assert!(f.contains(&("geometry", None)), "{f:?}");
        assert!(
            f.contains(&("agreement", Some(cams[2].name.clone()))),
            "{f:?}"
        );

        // A mirrored camera: image x flipped (K's first row negated, then moved back).
        let m = cams[0].image_from_world();
        let mut flipped = *m;
        for c in 0..4 {
            flipped[(0, c)] = 640.0 * m[(2, c)] - m[(0, c)];
        }
        let mirrored = Camera::new("front", [640, 480], flipped).unwrap();
        let mut rig2 = cams.clone();
        rig2[0] = mirrored;
        // (A camera matrix keeps its points in front or its rotation proper, not both.)
        let f = failed(&solved(&rig2, &all));
        let front = Some("front".to_string());
        assert!(
            f.contains(&("mirror", front.clone())) || f.contains(&("in_front", front.clone())),
            "{f:?}"
        );

        // A camera rolled upside down (image rotated 180 degrees).
        let mut upside = *m;
        for c in 0..4 {
            upside[(0, c)] = 640.0 * m[(2, c)] - m[(0, c)];
            upside[(1, c)] = 480.0 * m[(2, c)] - m[(1, c)];
        }
        let mut rig3 = cams.clone();
        rig3[0] = Camera::new("front", [640, 480], upside).unwrap();
        let f = failed(&solved(&rig3, &all));
        assert!(f.contains(&("up", Some("front".into()))), "{f:?}");
    }
}
