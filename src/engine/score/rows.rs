//! The hull voxels inside a body part, found along the grid's rows instead of voxel by voxel.
//!
//! Every part is a convex elliptic cylinder, so each row of voxels along the grid's x axis
//! meets it in one run of voxels: the ellipse's quadratic and the caps' two planes give the
//! run's ends, the exact test of a point settles the voxels at the ends, and the hull's bits
//! over the run are copied a 64-bit word at a time. The work grows with the part's
//! cross-section in rows (an upper arm at 1 cm: a few hundred), not with the hull's voxels
//! (tens of thousands, each tested before).

use glam::{DMat3, DVec3};

use crate::engine::body::BodyCylinder;
use crate::engine::model::{ArmModel, Part, PartPose};
use crate::engine::voxel::{Grid, VoxelSet};

/// An elliptic cylinder placed in the world, as the rows see it: an arm part at its pose, or
/// a part of the body (grown by a margin) at a placement.
#[derive(Clone, Copy)]
pub(super) struct Cylinder {
    /// The cylinder's frame from world: `local = rotation_t * (p - origin)`, its axis along
    /// local z.
    rotation_t: DMat3,
    origin: DVec3,
    /// Squared inverse radii (x, y) and the span along the axis.
    inv_a2: f64,
    inv_b2: f64,
    z: [f64; 2],
    /// The world bounding box.
    lo: DVec3,
    hi: DVec3,
}

impl Cylinder {
    /// `world = origin + rotation * local`; radii along local x and y, spanning `z` along
    /// local z.
    pub(super) fn new(origin: DVec3, rotation: DMat3, [a, b]: [f64; 2], z: [f64; 2]) -> Self {
        let ends = z.map(|z| origin + rotation * DVec3::new(0.0, 0.0, z));
        // Half extent of the elliptic disc along each world axis.
        let r = rotation;
        let half = DVec3::new(
            (r.x_axis.x * a).hypot(r.y_axis.x * b),
            (r.x_axis.y * a).hypot(r.y_axis.y * b),
            (r.x_axis.z * a).hypot(r.y_axis.z * b),
        );
        Self {
            rotation_t: r.transpose(),
            origin,
            inv_a2: 1.0 / (a * a),
            inv_b2: 1.0 / (b * b),
            z,
            lo: ends[0].min(ends[1]) - half,
            hi: ends[0].max(ends[1]) + half,
        }
    }

    /// An arm part at its pose (its axis along -z from the joint).
    pub(super) fn arm(model: &ArmModel, part: Part, pose: &PartPose) -> Self {
        Self::new(
            pose.origin_cm,
            pose.rotation,
            model.radii_cm(part),
            [-model.length_cm(part), 0.0],
        )
    }

    /// A body part grown by `margin_cm`, in the frame `world = origin + rotation * p` of the
    /// torso (or of the tipped head).
    pub(super) fn body(c: &BodyCylinder, origin: DVec3, rotation: DMat3, margin_cm: f64) -> Self {
        // The cylinder's own axes in that frame: the axis swap of one lying across.
        let axes = if c.across {
            DMat3::from_cols(DVec3::X, DVec3::Z, DVec3::Y)
        } else {
            DMat3::IDENTITY
        };
        let r = rotation * axes;
        let [cx, cy] = c.center_xy_cm;
        Self::new(
            origin + r * DVec3::new(cx, cy, 0.0),
            r,
            c.radii_cm.map(|v| v + margin_cm),
            [c.z_cm[0] - margin_cm, c.z_cm[1] + margin_cm],
        )
    }

    /// The interval of `t` where `start + t * step` (both in the part's frame) lies in the
    /// part, if any.
    #[inline]
    fn interval(&self, start: DVec3, step: DVec3) -> Option<(f64, f64)> {
        // The ellipse: a t^2 + b t + c <= 0.
        let qa = step.x * step.x * self.inv_a2 + step.y * step.y * self.inv_b2;
        let qb = 2.0 * (start.x * step.x * self.inv_a2 + start.y * step.y * self.inv_b2);
        let qc = start.x * start.x * self.inv_a2 + start.y * start.y * self.inv_b2 - 1.0;
        // Any row not parallel to the axis (a tiny `qa` only puts the roots far out).
        let (mut t0, mut t1) = if qa > 0.0 {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc <= 0.0 {
                return None;
            }
            let root = disc.sqrt();
            ((-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa))
        } else if qc <= 0.0 {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            return None;
        };
        // The caps.
        let [z0, z1] = self.z;
        if step.z != 0.0 {
            let (za, zb) = ((z0 - start.z) / step.z, (z1 - start.z) / step.z);
            t0 = t0.max(za.min(zb));
            t1 = t1.min(za.max(zb));
        } else if start.z < z0 || start.z > z1 {
            return None;
        }
        (t1 > t0).then_some((t0, t1))
    }
}

/// Adds to `set` the voxels of `hull` whose centres lie in `cyl`, as `contains` (the exact
/// test of a world point, which the rows stand in for) tells: the rows give each row's span,
/// and `contains` settles the voxels at its two ends (the span is an interval: the cylinder is
/// convex), so the set is the one testing every voxel would give.
pub(super) fn insert_inside(
    grid: &Grid,
    hull: &VoxelSet,
    cyl: &Cylinder,
    contains: impl Fn(DVec3) -> bool,
    set: &mut VoxelSet,
) {
    let s = grid.voxel_cm;
    let [nx, ny, nz] = grid.dims;
    if nx == 0 {
        return;
    }
    let origin = DVec3::from(grid.origin_cm);
    let rel_lo = cyl.lo - origin;
    let rel_hi = cyl.hi - origin;
    let range = |lo: f64, hi: f64, n: usize| {
        let first = ((lo / s).floor() - 1.0).max(0.0) as usize;
        let last = (((hi / s).ceil() + 1.0).max(0.0) as usize).min(n);
        first..last
    };
    let step = cyl.rotation_t * DVec3::new(s, 0.0, 0.0);
    let last_i = nx as i64 - 1;
    for k in range(rel_lo.z, rel_hi.z, nz) {
        for j in range(rel_lo.y, rel_hi.y, ny) {
            let world = origin + DVec3::new(0.0, (j as f64 + 0.5) * s, (k as f64 + 0.5) * s);
            let Some((t0, t1)) = cyl.interval(cyl.rotation_t * (world - cyl.origin), step) else {
                continue;
            };
            // Voxel i's centre is at t = i + 0.5.
            let mut lo = ((t0 - 0.5).ceil() as i64).clamp(0, last_i);
            let mut hi = ((t1 - 0.5).floor() as i64).clamp(0, last_i);
            let inside = |i: i64| contains(grid.center_cm(i as usize, j, k));
            while lo > 0 && inside(lo - 1) {
                lo -= 1;
            }
            while lo <= hi && !inside(lo) {
                lo += 1;
            }
            while hi < last_i && inside(hi + 1) {
                hi += 1;
            }
            while hi >= lo && !inside(hi) {
                hi -= 1;
            }
            if lo <= hi {
                let row = nx * (j + ny * k);
                set.insert_from_range(hull, row + lo as usize, row + hi as usize);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::pose::{PARAM_COUNT, TorsoPlacement};

    fn grid() -> Grid {
        Grid {
            origin_cm: [-60.0, -60.0, -20.0],
            voxel_cm: 1.0,
            dims: [120, 120, 110],
        }
    }

    /// A hull of slabs and stripes, so that runs start and end inside words.
    fn hull(grid: &Grid) -> VoxelSet {
        let n = grid.dims.iter().product();
        let mut set = VoxelSet::new(n);
        for i in (0..n).filter(|&i| (i % 7) < 4 || (i / 120) % 3 == 0) {
            set.insert(i);
        }
        set
    }

    /// Every voxel of `hull` tested one by one.
    fn brute(grid: &Grid, hull: &VoxelSet, contains: impl Fn(DVec3) -> bool) -> VoxelSet {
        let mut set = VoxelSet::new(hull.len());
        for i in (0..hull.len()).filter(|&i| hull.contains(i)) {
            if contains(grid.center_of_index(i)) {
                set.insert(i);
            }
        }
        set
    }

    #[test]
    fn the_rows_find_the_voxels_a_test_of_each_finds() {
        let g = grid();
        let h = hull(&g);
        let model = ArmModel::default();
        for (flexion, abduction, twist, elbow) in [
            (37.0, 21.0, 0.0, 55.0),
            (90.0, 0.0, 0.0, 0.0),
            (-20.0, 80.0, 40.0, 120.0),
        ] {
            let mut params = [0.0; PARAM_COUNT];
            params[..4].copy_from_slice(&[flexion, abduction, twist, elbow]);
            let poses = model.part_poses(&TorsoPlacement::default(), &params);
            for part in [Part::LeftUpperArm, Part::LeftForearm] {
                let pose = &poses[part as usize];
                let contains = |c: DVec3| model.part_contains(part, pose, c);
                let mut set = VoxelSet::new(h.len());
                insert_inside(
                    &g,
                    &h,
                    &Cylinder::arm(&model, part, pose),
                    contains,
                    &mut set,
                );
                let expected = brute(&g, &h, contains);
                assert!(expected.count() > 100, "the part lies in the hull's grid");
                assert_eq!(set, expected, "{part:?} at {params:?}");
            }
        }
    }

    #[test]
    fn a_body_cylinder_across_and_grown_is_found_as_its_own_test_finds_it() {
        let g = grid();
        let h = hull(&g);
        let body = crate::engine::body::BodyShape::default();
        let o = DVec3::new(3.0, -2.0, 1.5);
        let r = DMat3::from_rotation_z(0.4) * DMat3::from_rotation_y(0.2);
        for c in [&body.trunk, &body.shoulders, &body.head] {
            let contains = |w: DVec3| c.contains(r.transpose() * (w - o), 3.0);
            let mut set = VoxelSet::new(h.len());
            insert_inside(&g, &h, &Cylinder::body(c, o, r, 3.0), contains, &mut set);
            let expected = brute(&g, &h, contains);
            assert!(expected.count() > 100);
            assert_eq!(set, expected, "{c:?}");
        }
    }

    #[test]
    fn a_part_past_the_grid_keeps_only_its_voxels_inside() {
        let g = grid();
        let h = hull(&g);
        let model = ArmModel::default();
        // Turned -90 deg about y, the part's -z axis points along +x: out of the grid past 2 cm.
        let pose = PartPose {
            origin_cm: DVec3::new(58.0, 0.0, 40.0),
            rotation: DMat3::from_rotation_y(-std::f64::consts::FRAC_PI_2),
        };
        let part = Part::LeftUpperArm;
        let contains = |c: DVec3| model.part_contains(part, &pose, c);
        let mut set = VoxelSet::new(h.len());
        insert_inside(
            &g,
            &h,
            &Cylinder::arm(&model, part, &pose),
            contains,
            &mut set,
        );
        let expected = brute(&g, &h, contains);
        assert!(expected.count() > 0);
        assert_eq!(set, expected);
    }
}
