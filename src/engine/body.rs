//! The body around the arms: trunk, neck and head, rigid on the torso, so that their voxels
//! are explained by the model and never taken for an arm.
//!
//! Every part is one of the paper's elliptic cylinders, upright in the torso frame (origin at
//! the waist, X front, Y left, Z up, cm): `radii_cm` = [half depth (X), half width (Y)],
//! centred at `center_xy_cm`, from `z_cm[0]` to `z_cm[1]`. Sizes sit a little inside an
//! average adult's body (chest 36 x 22 cm, waist 29 x 20, head 20 x 16 x 23, see
//! `studio::scene::person`), so that a well-placed part lies inside the visual hull, which is
//! never thinner than the body.
//!
//! The head also carries a *shell*: a cap of space just above its top and a ring around it
//! that a correct torso leaves empty. Hull voxels there count against the pose (the criterion
//! in [`super::score`]): without it a torso that sinks into the legs and a correct one fill
//! the hull equally well, since both lie wholly inside it.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// Whether the tracker follows the torso or keeps the first frame's placement (the paper's
/// 8-DOF model).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TorsoMode {
    /// Position and yaw fixed at the initial pose, no lean: the paper's model.
    Fixed,
    /// Position, yaw and lean are fitted and filtered every frame.
    #[default]
    Tracked,
}

/// One elliptic cylinder of the body in the torso frame: upright, or lying across the body
/// (`across`: its axis along Y, as the shoulder girdle; then `radii_cm` are its half depth
/// (X) and half height (Z), `center_xy_cm` its X and Z, and `z_cm` its span in Y).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyCylinder {
    /// Half depth (X) and half width (Y).
    pub radii_cm: [f64; 2],
    #[serde(default)]
    pub center_xy_cm: [f64; 2],
    /// Bottom and top height above the waist.
    pub z_cm: [f64; 2],
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub across: bool,
}

impl BodyCylinder {
    pub fn length_cm(&self) -> f64 {
        self.z_cm[1] - self.z_cm[0]
    }

    /// A point of the torso frame in the cylinder's own axes (axis along the third).
    fn in_axes(&self, p: DVec3) -> DVec3 {
        if self.across {
            DVec3::new(p.x, p.z, p.y)
        } else {
            p
        }
    }

    /// Samples on a lattice of `spacing_cm` filling the cylinder (torso frame).
    pub fn samples(&self, spacing_cm: f64) -> Vec<DVec3> {
        let [cx, cy] = self.center_xy_cm;
        lattice_in(self.radii_cm, self.z_cm, spacing_cm, |x, y| {
            ellipse(x, y, self.radii_cm) <= 1.0
        })
        .into_iter()
        // The axis swap is its own inverse.
        .map(|p| self.in_axes(p + DVec3::new(cx, cy, 0.0)))
        .collect()
    }

    /// Whether a point of the torso frame lies in the cylinder grown by `margin_cm`.
    pub fn contains(&self, p: DVec3, margin_cm: f64) -> bool {
        let q = self.in_axes(p);
        let [cx, cy] = self.center_xy_cm;
        let r = [self.radii_cm[0] + margin_cm, self.radii_cm[1] + margin_cm];
        q.z >= self.z_cm[0] - margin_cm
            && q.z <= self.z_cm[1] + margin_cm
            && ellipse(q.x - cx, q.y - cy, r) <= 1.0
    }
}

/// `(x/a)^2 + (y/b)^2`.
fn ellipse(x: f64, y: f64, [a, b]: [f64; 2]) -> f64 {
    (x / a).powi(2) + (y / b).powi(2)
}

/// Lattice points (offset from the axis) in the box of half sizes `radii` over `z` that
/// `keep(x, y)` accepts; the lattice is centred on the axis.
fn lattice_in(
    radii: [f64; 2],
    z: [f64; 2],
    spacing_cm: f64,
    keep: impl Fn(f64, f64) -> bool,
) -> Vec<DVec3> {
    let s = spacing_cm.max(0.05);
    let (na, nb) = ((radii[0] / s).ceil() as i64, (radii[1] / s).ceil() as i64);
    let nz = ((z[1] - z[0]) / s).floor().max(0.0) as i64;
    let mut out = Vec::new();
    for k in 0..nz {
        let pz = z[0] + (k as f64 + 0.5) * s;
        for i in -na..=na {
            for j in -nb..=nb {
                let (x, y) = (i as f64 * s, j as f64 * s);
                if keep(x, y) {
                    out.push(DVec3::new(x, y, pz));
                }
            }
        }
    }
    out
}

/// The body's sizes, in the model file (`body`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyShape {
    pub trunk: BodyCylinder,
    /// The shoulder girdle across the top of the trunk, short of the shoulder joints: the
    /// widest part of the upper body, which shows the torso's yaw.
    pub shoulders: BodyCylinder,
    pub neck: BodyCylinder,
    pub head: BodyCylinder,
    /// Gap between the head's cylinder and its shell (cm): the real head reaches about this
    /// far beyond the model's, and the hull a voxel or two beyond that.
    pub shell_gap_cm: f64,
    /// Thickness of the shell (cm).
    pub shell_thickness_cm: f64,
}

impl Default for BodyShape {
    /// An average adult (head top 75 cm above the waist, shoulders at 46): trunk 27 x 17 cm
    /// from 5 cm under the waist to 8 cm under the shoulders (the arms' roots stay free), a
    /// 10 cm thick shoulder girdle 28 cm wide (the joints are 38 cm apart),
    /// neck 9 cm across, head 17 x 13.6 x 17 cm. Shell 6 cm off the head: a 23 cm head
    /// reaches 3 cm above the model's top, hair 1.5 cm more, the hull a voxel beyond that
    /// (with 4 cm the hair of an upright head already touched it and pushed the torso up
    /// 1 to 2 cm); 6 cm thick: several voxels, so noise does not decide it.
    fn default() -> Self {
        Self {
            trunk: BodyCylinder {
                radii_cm: [8.5, 13.5],
                center_xy_cm: [0.0, 0.0],
                z_cm: [-5.0, 38.0],
                across: false,
            },
            shoulders: BodyCylinder {
                radii_cm: [5.0, 5.0],
                center_xy_cm: [-0.5, 42.0],
                z_cm: [-14.0, 14.0],
                across: true,
            },
            neck: BodyCylinder {
                radii_cm: [4.5, 4.5],
                center_xy_cm: [0.5, 0.0],
                z_cm: [40.0, 54.0],
                across: false,
            },
            head: BodyCylinder {
                radii_cm: [8.5, 6.8],
                center_xy_cm: [1.5, 0.0],
                z_cm: [55.0, 72.0],
                across: false,
            },
            shell_gap_cm: 6.0,
            shell_thickness_cm: 6.0,
        }
    }
}

/// Largest body size accepted (cm): no trunk is a metre across.
pub const MAX_BODY_CM: f64 = 100.0;

impl BodyShape {
    /// `Err(what)` names the first size that is not a positive finite length.
    pub fn validate(&self) -> Result<(), &'static str> {
        for (what, c) in [
            ("trunk", &self.trunk),
            ("shoulders", &self.shoulders),
            ("neck", &self.neck),
            ("head", &self.head),
        ] {
            let sizes = [c.radii_cm[0], c.radii_cm[1], c.length_cm()];
            let positions = [c.center_xy_cm[0], c.center_xy_cm[1], c.z_cm[0], c.z_cm[1]];
            if !sizes
                .iter()
                .all(|v| v.is_finite() && *v > 0.0 && *v <= MAX_BODY_CM)
                || !positions
                    .iter()
                    .all(|v| v.is_finite() && v.abs() <= 2.0 * MAX_BODY_CM)
            {
                return Err(what);
            }
        }
        for (what, v) in [
            ("shell gap", self.shell_gap_cm),
            ("shell thickness", self.shell_thickness_cm),
        ] {
            if !(v.is_finite() && (0.0..=MAX_BODY_CM).contains(&v)) {
                return Err(what);
            }
        }
        Ok(())
    }

    /// Samples of the trunk and the shoulder girdle (torso frame).
    pub fn trunk_samples(&self, spacing_cm: f64) -> Vec<DVec3> {
        let mut out = self.trunk.samples(spacing_cm);
        out.extend(self.shoulders.samples(spacing_cm));
        out
    }

    /// Samples of the neck and head, upright (torso frame; [`Self::tilted`] tips them).
    pub fn head_samples(&self, spacing_cm: f64) -> Vec<DVec3> {
        let mut out = self.neck.samples(spacing_cm);
        out.extend(self.head.samples(spacing_cm));
        out
    }

    /// Samples of the whole body upright: [`Self::trunk_samples`] then
    /// [`Self::head_samples`].
    pub fn samples(&self, spacing_cm: f64) -> Vec<DVec3> {
        let mut out = self.trunk_samples(spacing_cm);
        out.extend(self.head_samples(spacing_cm));
        out
    }

    /// The point the neck and head tilt about: the centre of the neck's base (torso frame).
    pub fn head_pivot(&self) -> DVec3 {
        let n = &self.neck;
        DVec3::new(n.center_xy_cm[0], n.center_xy_cm[1], n.z_cm[0])
    }

    /// A point of the upright neck or head where `head_rotation` (in the torso frame, about
    /// [`Self::head_pivot`]) puts it.
    pub fn tilted(&self, point: DVec3, head_rotation: &DMat3) -> DVec3 {
        let pivot = self.head_pivot();
        pivot + *head_rotation * (point - pivot)
    }

    /// Samples of the shell around the head: a cap above it and a ring around its upper
    /// part (torso frame, upright: it tilts with the head).
    pub fn shell_samples(&self, spacing_cm: f64) -> Vec<DVec3> {
        let h = &self.head;
        let [cx, cy] = h.center_xy_cm;
        let (g, t) = (self.shell_gap_cm, self.shell_thickness_cm);
        let outer = [h.radii_cm[0] + g + t, h.radii_cm[1] + g + t];
        let inner = [h.radii_cm[0] + g, h.radii_cm[1] + g];
        let top = h.z_cm[1] + g;
        let mut out = lattice_in(outer, [top, top + t], spacing_cm, |x, y| {
            ellipse(x, y, outer) <= 1.0
        });
        // The ring covers the head's upper half: lower down, hands at the face and the
        // shoulders are normal company.
        let ring_z = [0.5 * (h.z_cm[0] + h.z_cm[1]), top];
        out.extend(lattice_in(outer, ring_z, spacing_cm, |x, y| {
            ellipse(x, y, outer) <= 1.0 && ellipse(x, y, inner) > 1.0
        }));
        for p in &mut out {
            *p += DVec3::new(cx, cy, 0.0);
        }
        out
    }

    /// Whether a point of the torso frame lies in the trunk, neck or head grown by
    /// `margin_cm` (the voxels a torso explains), the neck and head tipped by
    /// `head_rotation` ([`crate::engine::pose::TorsoPlacement::head_rotation`]).
    pub fn contains(&self, p: DVec3, margin_cm: f64, head_rotation: &DMat3) -> bool {
        if self.trunk.contains(p, margin_cm) || self.shoulders.contains(p, margin_cm) {
            return true;
        }
        let pivot = self.head_pivot();
        let upright = pivot + head_rotation.transpose() * (p - pivot);
        self.neck.contains(upright, margin_cm) || self.head.contains(upright, margin_cm)
    }

    /// The head's centre in the torso frame.
    pub fn head_center_in_torso(&self) -> DVec3 {
        let h = &self.head;
        DVec3::new(
            h.center_xy_cm[0],
            h.center_xy_cm[1],
            0.5 * (h.z_cm[0] + h.z_cm[1]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_fill_each_cylinder() {
        let b = BodyShape::default();
        for c in [b.trunk, b.shoulders, b.neck, b.head] {
            let volume = std::f64::consts::PI * c.radii_cm[0] * c.radii_cm[1] * c.length_cm();
            let n = c.samples(0.5).len() as f64 * 0.125;
            assert!((n - volume).abs() / volume < 0.06, "{n} vs {volume}");
        }
    }

    #[test]
    fn the_shell_stays_clear_of_the_grown_body() {
        let b = BodyShape::default();
        let shell = b.shell_samples(1.0);
        assert!(shell.len() > 200, "{}", shell.len());
        // Every shell point is at least the gap away from the head.
        let margin = 0.9 * b.shell_gap_cm;
        assert!(
            shell
                .iter()
                .all(|&p| !b.contains(p, margin, &DMat3::IDENTITY))
        );
    }

    #[test]
    fn a_tilted_head_contains_its_own_samples_and_leaves_its_old_place() {
        let b = BodyShape::default();
        let tilt = DMat3::from_rotation_y(40f64.to_radians());
        let top = b.head_center_in_torso();
        assert!(b.contains(b.tilted(top, &tilt), 0.0, &tilt));
        assert!(!b.contains(top, 0.0, &tilt));
        // Looking down moves the head's centre forward by more than its half depth.
        assert!(b.tilted(top, &tilt).x - top.x > b.head.radii_cm[0]);
    }

    #[test]
    fn bad_sizes_are_named() {
        let mut b = BodyShape::default();
        assert_eq!(b.validate(), Ok(()));
        b.neck.z_cm = [50.0, 40.0];
        assert_eq!(b.validate(), Err("neck"));
    }
}
