//! Tests of the studio person: arms on the truth, ids, sizes, the tilting head.

use super::super::Scene;
use super::*;
use crate::engine::camera::Ray;
use std::collections::HashSet;

use approx::assert_relative_eq;

#[test]
fn person_arms_follow_forward_kinematics_and_ids_are_unique() {
    let shape = PersonShape::default();
    let params = [40.0, 20.0, 10.0, 80.0, 100.0, 5.0, -20.0, 30.0];
    let prims = person_primitives(&shape, &params);
    let ids: HashSet<u32> = prims.iter().map(|p| p.id).collect();
    assert_eq!(ids.len(), prims.len());
    let scene = Scene {
        objects: prims,
        ..Scene::default()
    };
    for side in Side::BOTH {
        let arm = pose::arm_in_world(&shape.skeleton, &shape.placement, &params, side);
        // A ray at the elbow from 1 m out along the elbow's hinge axis (the arm's local
        // Y, outward) meets the upper arm's tangent cone where it ends, at the axial
        // distance rb / cos(phi) from the elbow.
        let out = arm.upper_arm_rotation * (DVec3::Y * side.mirror());
        let eye = arm.elbow_cm + out * 100.0;
        let hit = scene
            .first_hit(&Ray {
                origin_in_world: eye,
                dir_in_world: -out,
            })
            .expect("hit");
        assert_eq!(hit.label, Label::Skin);
        let [upper, fore, _] = PersonPart::arm(side);
        assert!(hit.primitive_id == upper.id() || hit.primitive_id == fore.id());
        let [ra, rb] = shape.upper_arm_radii_cm;
        let sin_phi = (ra - rb) / shape.skeleton.upper_arm_cm;
        let expected = 100.0 - rb / (1.0 - sin_phi * sin_phi).sqrt();
        assert!(
            (hit.distance_cm - expected).abs() < 1e-9,
            "{}",
            hit.distance_cm
        );
    }
}

#[test]
fn person_spans_floor_to_head_top() {
    let shape = PersonShape::default();
    let prims = person_primitives(&shape, &[0.0; 8]);
    let lo = prims
        .iter()
        .map(|p| p.aabb().min_cm.z)
        .fold(f64::INFINITY, f64::min);
    let hi = prims
        .iter()
        .map(|p| p.aabb().max_cm.z)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (lo - FLOOR_Z_CM).abs() < 1e-9,
        "feet on the floor, got {lo}"
    );
    assert!(
        hi > shape.head_top_cm && hi < shape.head_top_cm + 3.0,
        "hair just above the head"
    );
    let width = prims
        .iter()
        .filter(|p| p.id == PersonPart::Chest.id())
        .map(|p| p.aabb().max_cm.y - p.aabb().min_cm.y)
        .sum::<f64>();
    assert!((width - 2.0 * shape.chest_half_width_cm).abs() < 1e-9);
}

fn part_center(prims: &[Primitive], part: PersonPart) -> DVec3 {
    let p = prims.iter().find(|p| p.id == part.id()).expect("part");
    let b = p.aabb();
    (b.min_cm + b.max_cm) / 2.0
}

#[test]
fn the_head_tilts_about_the_neck_base_and_the_feet_stay_on_the_floor() {
    let upright = PersonShape::default();
    let tilt = 30f64.to_radians();
    let nodding = PersonShape {
        head_dir_in_torso: [tilt.sin(), 0.0, tilt.cos()],
        ..upright
    };
    let base = upright.neck_base_in_torso();
    for shape in [upright, nodding] {
        let prims = person_primitives(&shape, &[0.0; 8]);
        // The head's ellipsoid is centred where the truth says.
        let center = part_center(&prims, PersonPart::Head);
        assert_relative_eq!(center, shape.head_center_in_world(), epsilon = 1e-9);
    }
    let (a, b) = (
        upright.head_center_in_world(),
        nodding.head_center_in_world(),
    );
    // Turned by 30 deg about the neck base: same distance from it, forward and lower.
    assert_relative_eq!((a - base).length(), (b - base).length(), epsilon = 1e-9);
    assert_relative_eq!((a - base).angle_between(b - base), tilt, epsilon = 1e-9);
    assert!(b.x > a.x + 5.0 && b.z < a.z, "{a} -> {b}");
    assert!(nodding.head_top_in_world().x > upright.head_top_in_world().x + 10.0);
    // Bending over: the torso leans, the feet stay flat on the floor.
    let bent = PersonShape {
        placement: TorsoPlacement {
            lean_forward_deg: 60.0,
            ..TorsoPlacement::default()
        },
        ..upright
    };
    let prims = person_primitives(&bent, &[0.0; 8]);
    let lowest = prims
        .iter()
        .map(|p| p.aabb().min_cm.z)
        .fold(f64::INFINITY, f64::min);
    assert_relative_eq!(lowest, FLOOR_Z_CM, epsilon = 1e-9);
    assert!(bent.head_center_in_world().x > 40.0);
}
