//! What the cameras' views of the hull tell that the hull does not: how much of each view a
//! part covers. Two terms of the two-sided criterion use it: the arms' visibility beside the
//! torso and the other arm ([`super::ScoreWeights::visible`], by default weighed by the rig,
//! [`rig_observability`], [`auto_visible_weight`]) and the torso's own coverage
//! ([`super::ScoreWeights::silhouette`], off by default).
//!
//! A visual hull is the silhouettes' intersection, so it holds ghost volume wherever the
//! cameras' rays leave room: with cameras looking along one line (a walkway filmed from
//! both ends), a body's cross-section comes out long along that line whatever way the
//! person faces, and a trunk turned 90 deg lies inside it as well as the true one. In 3D the
//! two cannot be told apart; in the pictures they can: the camera facing the person sees a
//! torso as wide as the shoulders, and a turned trunk's projection leaves much of that
//! silhouette uncovered. The hull re-projected into a camera is that camera's silhouette of
//! it (every hull voxel projects onto the silhouette, and every silhouette pixel the hull
//! reaches is some hull voxel's), so the terms need no masks: per camera, the share of the
//! cells the hull projects onto that the model's hull voxels project onto too. An arm in the
//! ghost in front of or behind the trunk is, likewise, hidden by the trunk in every view.
//!
//! Cells: square blocks of pixels about as wide as the torso's coarse sample spacing seen
//! at the hull's middle, so that a solid part's samples leave no cell of its projection
//! empty and the coarse and fine lattices compare.

use glam::DVec3;

use crate::engine::camera::Camera;
use crate::engine::voxel::{Grid, VoxelSet};

/// Each hull voxel's cell in every camera, and the cells per camera.
#[derive(Clone, Debug)]
pub struct ViewCells {
    /// Per word of the hull's bit set: the hull voxels in the words before it.
    rank: Vec<u32>,
    /// The hull's words (to finish a voxel's rank inside its word).
    words: Vec<u64>,
    cameras: usize,
    /// Per hull voxel (by rank) and camera: the cell's bit in a coverage bit set, or
    /// [`NO_CELL`] when the voxel's centre does not project into that camera's image.
    cells: Vec<u32>,
    /// Per camera: its first bit (a multiple of 64) and how many cells its view of the hull
    /// holds.
    spans: Vec<(usize, usize)>,
    /// Bits in a coverage set (all cameras).
    bits: usize,
}

const NO_CELL: u32 = u32::MAX;

impl ViewCells {
    /// `spacing_cm`: the distance between the samples whose voxels will be looked up.
    pub fn new(grid: &Grid, hull: &VoxelSet, cameras: &[Camera], spacing_cm: f64) -> Self {
        let words = hull.words().to_vec();
        let mut rank = Vec::with_capacity(words.len());
        let mut total = 0u32;
        for w in &words {
            rank.push(total);
            total += w.count_ones();
        }
        let n = total as usize;
        let centres: Vec<DVec3> = hull.indices().map(|v| grid.center_of_index(v)).collect();
        let middle = centres.iter().copied().sum::<DVec3>() / n.max(1) as f64;
        let mut cells = vec![NO_CELL; n * cameras.len()];
        let mut spans = Vec::with_capacity(cameras.len());
        let mut bits = 0usize;
        for (c, cam) in cameras.iter().enumerate() {
            let cell_px = cell_size_px(cam, middle, spacing_cm);
            let [w, h] = cam.image_size_px.map(|x| x as usize);
            let across = w.div_ceil(cell_px);
            // The cells the hull reaches, numbered in the order first met.
            let mut number = vec![NO_CELL; across * h.div_ceil(cell_px)];
            let mut used = 0u32;
            for (r, &p) in centres.iter().enumerate() {
                let Some(px) = cam.project(p) else {
                    continue;
                };
                if !(px.x >= 0.0 && px.y >= 0.0 && px.x < w as f64 && px.y < h as f64) {
                    continue;
                }
                let cell =
                    &mut number[(px.y as usize / cell_px) * across + px.x as usize / cell_px];
                if *cell == NO_CELL {
                    *cell = used;
                    used += 1;
                }
                cells[r * cameras.len() + c] = bits as u32 + *cell;
            }
            spans.push((bits, used as usize));
            bits += (used as usize).div_ceil(64) * 64;
        }
        Self {
            rank,
            words,
            cameras: cameras.len(),
            cells,
            spans,
            bits,
        }
    }

    /// A hull voxel's rank among the hull's voxels.
    #[inline]
    fn rank_of(&self, v: usize) -> usize {
        let w = v / 64;
        let below = self.words[w] & ((1u64 << (v % 64)) - 1);
        self.rank[w] as usize + below.count_ones() as usize
    }

    /// An empty coverage set for [`Self::mark`].
    pub fn empty(&self) -> Vec<u64> {
        vec![0; self.bits / 64]
    }

    /// Marks the cells of hull voxel `v` (which must be in the hull) in every camera.
    #[inline]
    pub fn mark(&self, covered: &mut [u64], v: usize) {
        let r = self.rank_of(v) * self.cameras;
        for &b in &self.cells[r..r + self.cameras] {
            if b != NO_CELL {
                covered[b as usize / 64] |= 1 << (b % 64);
            }
        }
    }

    /// Marks the cells of hull voxel `v` in `new` that `base` does not hold.
    #[inline]
    pub fn mark_new(&self, new: &mut [u64], base: &[u64], v: usize) {
        let r = self.rank_of(v) * self.cameras;
        for &b in &self.cells[r..r + self.cameras] {
            if b != NO_CELL && (base[b as usize / 64] >> (b % 64)) & 1 == 0 {
                new[b as usize / 64] |= 1 << (b % 64);
            }
        }
    }

    /// The mean share, over the cameras where `own` has cells, of `own`'s cells that `new`
    /// holds too (0 where no camera has any).
    pub fn mean_share(&self, own: &[u64], new: &[u64]) -> f64 {
        let count = |set: &[u64], first: usize, n: usize| -> u32 {
            set[first / 64..(first + n).div_ceil(64)]
                .iter()
                .map(|w| w.count_ones())
                .sum()
        };
        let shares: Vec<f64> = self
            .spans
            .iter()
            .filter(|&&(_, n)| n > 0)
            .filter_map(|&(first, n)| {
                let o = count(own, first, n);
                (o > 0).then(|| f64::from(count(new, first, n)) / f64::from(o))
            })
            .collect();
        if shares.is_empty() {
            0.0
        } else {
            shares.iter().sum::<f64>() / shares.len() as f64
        }
    }

    /// The mean over the cameras that see the hull of the share of their cells `covered`
    /// holds.
    pub fn coverage(&self, covered: &[u64]) -> f64 {
        let mut sum = 0.0;
        let mut seen = 0usize;
        for &(first, count) in &self.spans {
            if count == 0 {
                continue;
            }
            let words = &covered[first / 64..(first + count).div_ceil(64)];
            let hit: u32 = words.iter().map(|w| w.count_ones()).sum();
            sum += f64::from(hit) / count as f64;
            seen += 1;
        }
        if seen == 0 { 0.0 } else { sum / seen as f64 }
    }
}

/// How well the worst-seen horizontal direction at `at` is seen: over every horizontal
/// direction `d` (the world's z is up, the floor at z = 0), the best camera's `sin` of the
/// angle between `d` and its line of sight (a displacement along `d` moves that camera's
/// picture by this share of its length), and of those the smallest. A standing body's
/// ghost volume lies in its horizontal cross-sections (limbs beside the trunk, the trunk's
/// depth); every camera at about the body's height sees the vertical square on. 1: a camera
/// looking down on the person sees every horizontal direction square on; `sin 45 deg`:
/// three cameras at the same height 45 and 90 deg apart leave one seen at 45 deg at best;
/// lower: the rig looks along one line, and the hull stretches along it. Directions every
/// degree.
pub fn rig_observability(cameras: &[Camera], at: DVec3) -> f64 {
    let rays: Vec<DVec3> = cameras
        .iter()
        .filter_map(|c| (at - c.center_in_world()).try_normalize())
        .collect();
    if rays.is_empty() {
        return 0.0;
    }
    (0..180)
        .map(|az| {
            let (s, c) = f64::from(az).to_radians().sin_cos();
            let d = DVec3::new(c, s, 0.0);
            rays.iter()
                .map(|r| (1.0 - d.dot(*r).powi(2)).max(0.0).sqrt())
                .fold(0.0, f64::max)
        })
        .fold(1.0, f64::min)
}

/// The arms' visibility weight for a rig of observability `o` ([`rig_observability`]), for
/// voxels of `voxel_cm` and a trunk `width_cm` wide: 1 at `sin 45 deg` and under, 0 from
/// `o_none = 1 / (1 + voxel_cm / width_cm)` up, linear between. Over `o_none` the ghost a
/// body of that width gets along its worst direction (`width * (1 / o - 1)`) is under a
/// voxel, so there is nothing for the term to find (and its cost, the view cells of every
/// frame, buys nothing). Measured on the BAR clips (three renders, 8 clips, Kalman on):
/// with the studio's camera looking down (o = 0.98 to 1 as the person moves) a weight of 1
/// lost 128 frames against 86 with none: where the hull is tight, a real arm in front of the
/// belly is hidden in most views and the term only pulls it away. Without that camera (o =
/// 0.71, the first render) it lost 161 against 255: the hull's ghost volume beside the trunk
/// takes arms that the pictures show elsewhere. The real take's rig (o = 0.67) needs it the
/// same way (README, worked example).
pub fn auto_visible_weight(o: f64, voxel_cm: f64, width_cm: f64) -> f64 {
    let none = 1.0 / (1.0 + voxel_cm / width_cm.max(voxel_cm));
    let full = std::f64::consts::FRAC_1_SQRT_2;
    if o >= none {
        0.0
    } else if none <= full {
        1.0
    } else {
        ((none - o) / (none - full)).clamp(0.0, 1.0)
    }
}

/// Pixels across a square cell: how far `spacing_cm` across the line of sight at `middle`
/// moves in the image (at least 1).
fn cell_size_px(cam: &Camera, middle: DVec3, spacing_cm: f64) -> usize {
    let ray = (middle - cam.center_in_world()).normalize_or_zero();
    let across = ray.any_orthonormal_vector();
    match (
        cam.project(middle),
        cam.project(middle + across * spacing_cm),
    ) {
        (Some(a), Some(b)) => (a.distance(b).floor() as usize).max(1),
        _ => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera_at(eye: DVec3) -> Camera {
        Camera::look_at("c", [640, 480], 600.0, eye, DVec3::ZERO, DVec3::Z).unwrap()
    }

    /// Cameras `distance` cm from `target` at these azimuths (deg), at `target`'s height plus
    /// `rise`, looking at it.
    fn ring(azimuths: &[f64], distance: f64, rise: f64, target: DVec3) -> Vec<Camera> {
        azimuths
            .iter()
            .map(|a| {
                let (s, c) = a.to_radians().sin_cos();
                let eye = target + DVec3::new(distance * c, distance * s, rise);
                Camera::look_at("c", [640, 480], 600.0, eye, target, DVec3::Z).unwrap()
            })
            .collect()
    }

    /// A box of voxels `half` voxels each way in x and y around the grid's middle, 10 tall.
    fn slab(grid: &Grid, half: [i64; 2]) -> VoxelSet {
        let mut set = VoxelSet::new(grid.len());
        let [nx, ny, nz] = grid.dims;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let (x, y) = (i as i64 - nx as i64 / 2, j as i64 - ny as i64 / 2);
                    if x.abs() <= half[0] && y.abs() <= half[1] && (k as i64 - 10).abs() < 5 {
                        set.insert(grid.index(i, j, k));
                    }
                }
            }
        }
        set
    }

    fn grid() -> Grid {
        Grid {
            origin_cm: [-20.0, -20.0, -10.0],
            voxel_cm: 1.0,
            dims: [40, 40, 20],
        }
    }

    #[test]
    fn the_whole_hull_covers_every_cell_and_a_part_of_it_less() {
        let g = grid();
        let hull = slab(&g, [15, 4]);
        let cams = [
            camera_at(DVec3::new(300.0, 0.0, 0.0)),
            camera_at(DVec3::new(0.0, -300.0, 50.0)),
        ];
        let views = ViewCells::new(&g, &hull, &cams, 1.0);
        let mut all = views.empty();
        for v in hull.indices() {
            views.mark(&mut all, v);
        }
        assert!((views.coverage(&all) - 1.0).abs() < 1e-12);
        // Half the slab along x: the camera on the x axis still sees all of it (the same
        // cross-section), the one on the y axis about half.
        let mut half = views.empty();
        for v in hull.indices().filter(|&v| g.coords(v)[0] < 20) {
            views.mark(&mut half, v);
        }
        let c = views.coverage(&half);
        assert!(c > 0.65 && c < 0.85, "coverage {c}");
        assert_eq!(views.coverage(&views.empty()), 0.0);
    }

    #[test]
    fn a_camera_looking_down_sees_every_direction_and_a_ring_leaves_a_ghost() {
        let at = DVec3::new(0.0, 0.0, 100.0);
        let ring = |azimuths: &[f64]| ring(azimuths, 300.0, 0.0, at);
        // Three cameras at the same height, 45 and 90 deg apart: the direction half way
        // across the widest gap is seen at 45 deg at best.
        let three = ring(&[0.0, 45.0, 135.0]);
        let o = rig_observability(&three, at);
        assert!((o - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.02, "o {o}");
        assert_eq!(auto_visible_weight(o, 1.0, 27.0), 1.0);
        // Two cameras along one line: the direction along it is not seen at all.
        assert!(rig_observability(&ring(&[0.0, 180.0]), at) < 0.05);
        assert_eq!(auto_visible_weight(0.0, 1.0, 27.0), 1.0);
        // A ghost under a voxel on the trunk's width: nothing to find.
        assert_eq!(auto_visible_weight(0.97, 1.0, 27.0), 0.0);
        let half = auto_visible_weight(0.835, 1.0, 27.0);
        assert!((half - 0.5).abs() < 0.02, "{half}");
        // A camera above: every horizontal direction square on, the vertical by the others.
        let mut with_top = three;
        with_top.push(
            Camera::look_at(
                "top",
                [640, 480],
                600.0,
                DVec3::new(0.0, 0.1, 400.0),
                at,
                DVec3::Y,
            )
            .unwrap(),
        );
        let o = rig_observability(&with_top, at);
        assert!(o > 0.99, "o {o}");
        assert_eq!(auto_visible_weight(o, 1.0, 27.0), 0.0);
    }

    #[test]
    fn a_part_hidden_by_the_base_in_one_view_shows_in_the_other() {
        let g = grid();
        let hull = slab(&g, [15, 4]);
        let cams = [
            camera_at(DVec3::new(300.0, 0.0, 0.0)),
            camera_at(DVec3::new(0.0, -300.0, 0.0)),
        ];
        let views = ViewCells::new(&g, &hull, &cams, 1.0);
        let mark = |keep: &dyn Fn(usize) -> bool| {
            let mut set = views.empty();
            for v in hull.indices().filter(|&v| keep(g.coords(v)[0])) {
                views.mark(&mut set, v);
            }
            set
        };
        // The base: the half of the slab at x < 20.
        let base = mark(&|i| i < 20);
        let share = |keep: &dyn Fn(usize) -> bool| {
            let (mut own, mut new) = (views.empty(), views.empty());
            for v in hull.indices().filter(|&v| keep(g.coords(v)[0])) {
                views.mark(&mut own, v);
                views.mark_new(&mut new, &base, v);
            }
            views.mean_share(&own, &new)
        };
        // Inside the base: hidden in both views.
        assert_eq!(share(&|i| (8..12).contains(&i)), 0.0);
        // Beyond it along x: the camera on the x axis sees it over the base (0), the one on
        // the y axis beside it (about 1).
        let s = share(&|i| (26..30).contains(&i));
        assert!((s - 0.5).abs() < 0.1, "share {s}");
    }

    /// A left forearm beside the body and one across the belly, both inside the hull (the
    /// ghost volume a rig looking along one line leaves in front of the trunk), scored for
    /// visibility by a three-camera ring and by the same ring with a camera above.
    #[test]
    fn a_forearm_in_ghost_volume_before_the_trunk_shows_less_than_one_beside_it() {
        use crate::engine::model::{ArmModel, Part};
        use crate::engine::pose::{PARAM_COUNT, TorsoPlacement};
        use crate::engine::score::FrameScorer;

        let g = Grid {
            origin_cm: [-60.0, -60.0, 60.0],
            voxel_cm: 1.0,
            dims: [120, 120, 120],
        };
        let model = ArmModel::default();
        let placement = TorsoPlacement::upright([0.0, 0.0, 100.0], 0.0);
        let pose_of = |arm: [f64; 4]| {
            let mut p = [0.0; PARAM_COUNT];
            p[..4].copy_from_slice(&arm);
            model.part_poses(&placement, &p)[Part::LeftForearm as usize]
        };
        let beside = pose_of([0.0, 25.0, 0.0, 10.0]);
        // The twist that brings a bent forearm round in front of the belly.
        let across = [-90.0, 90.0]
            .map(|t| pose_of([0.0, 0.0, t, 90.0]))
            .into_iter()
            .min_by(|a, b| {
                let mid = |p: &crate::engine::model::PartPose| {
                    // Parts run along their own -z from the joint.
                    (p.origin_cm + p.rotation * DVec3::new(0.0, 0.0, -13.0))
                        .y
                        .abs()
                };
                mid(a).total_cmp(&mid(b))
            })
            .unwrap();
        let full = VoxelSet::from_indices(g.len(), &(0..g.len() as u32).collect::<Vec<_>>());
        let torso = FrameScorer::new(&model, g, &full, &full).torso_explained(&placement);
        let mut hull = torso.clone();
        for pose in [&beside, &across] {
            for v in 0..g.len() {
                if model.part_contains(Part::LeftForearm, pose, g.center_of_index(v)) {
                    hull.insert(v);
                }
            }
        }
        let three = ring(
            &[0.0, 45.0, -45.0],
            400.0,
            10.0,
            DVec3::new(0.0, 0.0, 110.0),
        );
        let scorer = FrameScorer::new(&model, g, &hull, &hull).with_views(&three);
        assert!(scorer.visible_weight() > 0.9, "{}", scorer.visible_weight());
        let base = scorer.cover_base(&torso).unwrap();
        let reward = |p| scorer.part_cover_reward(Part::LeftForearm, p, &base, false);
        let n = scorer.sample_count(Part::LeftForearm) as f64;
        let (b, a) = (reward(&beside) / n, reward(&across) / n);
        assert!(b > a + 0.3, "beside {b}, across {a}");
        // With a camera above, the hull has no such ghost and the term is left out.
        let mut four = three;
        four.push(
            Camera::look_at(
                "top",
                [640, 480],
                600.0,
                DVec3::new(0.0, 0.1, 450.0),
                DVec3::new(0.0, 0.0, 100.0),
                DVec3::Y,
            )
            .unwrap(),
        );
        let scorer = FrameScorer::new(&model, g, &hull, &hull).with_views(&four);
        assert!(
            scorer.visible_weight() < 0.05,
            "{}",
            scorer.visible_weight()
        );
    }

    #[test]
    fn a_part_turned_across_the_view_covers_less_of_the_face_on_camera() {
        // A hull long along x (the ghost volume of cameras looking along x). Two parts of
        // equal volume inside it: one wide across y (the true trunk, seen face on from the
        // camera on the y axis), one turned to lie along y.
        let g = grid();
        let hull = slab(&g, [15, 8]);
        let cams = [camera_at(DVec3::new(0.0, -300.0, 0.0))];
        let views = ViewCells::new(&g, &hull, &cams, 1.0);
        let cover = |keep: &dyn Fn([usize; 3]) -> bool| {
            let mut set = views.empty();
            for v in hull.indices().filter(|&v| keep(g.coords(v))) {
                views.mark(&mut set, v);
            }
            views.coverage(&set)
        };
        let across = cover(&|[i, j, _]| (i as i64 - 20).abs() <= 8 && (j as i64 - 20).abs() <= 3);
        let along = cover(&|[i, j, _]| (i as i64 - 20).abs() <= 3 && (j as i64 - 20).abs() <= 8);
        assert!(across > along + 0.25, "across {across}, along {along}");
    }
}

#[cfg(test)]
mod studio_rig {
    use super::*;
    use crate::engine::camera::RadialDistortion;
    use crate::engine::studio::rig;

    /// The studio's rig (the paper's four cameras, one of them above the person): every
    /// horizontal direction seen square on, so the arms' visibility term is left out and the
    /// studio tracks as before it; without the camera above, the weight is full.
    #[test]
    fn the_studio_rig_leaves_no_ghost_and_without_its_camera_above_it_does() {
        let cameras = rig::cameras(4, 640, 480, RadialDistortion::default()).unwrap();
        let at = DVec3::new(0.0, 0.0, 110.0);
        let o = rig_observability(&cameras, at);
        assert!(o > 0.999, "{o}");
        assert_eq!(auto_visible_weight(o, 1.0, 27.0), 0.0);
        let level: Vec<Camera> = cameras.into_iter().filter(|c| c.name != "above").collect();
        let o = rig_observability(&level, at);
        assert!(auto_visible_weight(o, 1.0, 27.0) > 0.95, "{o}");
    }
}
