//! Scoring a body pose against one carved volume.
//!
//! Two criteria ([`Criterion`]):
//! - `paper` (eq. 6): per part, the share of its volume that is carved (any carved voxel:
//!   with the whole person carved, a sleeve is carved but not skin, and an upper arm in its
//!   sleeve is no more occluded than a bare one). One-sided: any pose
//!   inside the hull scores about 1, so an arm sunk in the trunk, or lying in the other arm,
//!   scores as well as the true one. Always reported (the ratios, and the paper's low-match
//!   threshold), and selectable for the search to reproduce the paper.
//! - `two_sided` (default): the model must lie in the hull *and* explain it,
//!   `E = miss_weight * |M \ H| + |H \ M|` over the region the model is responsible for,
//!   evaluated part by part:
//!   - torso (trunk, neck, head; the neck and head tipped by the placement's head tilt):
//!     +1 per sample in the hull, `-miss_weight` per sample outside it, `-shell_weight` per
//!     sample of the head's shell ([`super::body`], tipped with the head) that is in the hull
//!     (voxels a correct head would leave unexplained above and around it);
//!   - arms: +1 per sample in an *unexplained* arm voxel (skin in occlusion-aware carving,
//!     else any carved voxel) — one that the torso (grown by [`EXPLAINED_MARGIN_CM`]) and the
//!     other arm do not already account for — and `-miss_weight` per sample outside the hull.
//!     An arm lying inside the trunk or head therefore earns nothing, and one in free space
//!     pays; only the real arm's voxels pay off.
//!
//!   Scores are divided by the parts' sample counts, so they lie in `[-miss_weight, 1]` and
//!   the coarse and fine lattices compare.
//!
//! Parts are sampled on lattices in their own frames (at the voxel size, and twice that for
//! the coarse levels of a search); a sample falls in the voxel that contains it. Samples
//! outside the grid count neither way: nothing is known there. A part with less than
//! [`MIN_INSIDE_SHARE`] of its samples inside the grid cannot be judged and counts as
//! unmatched.

use std::borrow::Cow;
use std::sync::{Arc, Mutex};

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::camera::Camera;
use super::memo::Memo;
use super::model::{ArmModel, Part, PartPose};
use super::pose::{PARAM_COUNT, Side, TorsoPlacement};
use super::voxel::{Grid, VoxelSet};

mod explained;
mod index;
mod rows;
mod views;

pub use index::HullIndex;
pub use views::{ViewCells, auto_visible_weight, rig_observability};

/// A part with less than this share of its volume inside the grid cannot be judged.
pub const MIN_INSIDE_SHARE: f64 = 0.3;

/// Hull voxels within this distance of the trunk, neck or head count as the torso's: the
/// model sits about 2 cm inside an average body and the hull adds a voxel or so of
/// silhouette blur around it.
pub const EXPLAINED_MARGIN_CM: f64 = 3.0;

/// Which criterion the search maximises.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// Eq. 6: the share of each part's volume that is carved.
    Paper,
    /// Model in the hull and hull explained by the model (module docs).
    #[default]
    TwoSided,
}

/// Weights of the two-sided criterion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreWeights {
    /// Cost of a model sample outside the hull, per explained sample.
    pub miss: f64,
    /// Cost of a hull voxel in the head's shell.
    pub shell: f64,
    /// Share of a torso hit's reward that depends on its depth in the hull (0: every hit
    /// earns 1; 1: a surface voxel earns 1/[`DEPTH_LEVELS`]).
    pub depth: f64,
    /// Reward per unit of the torso's view coverage ([`views`]: the mean over the cameras of
    /// the share of the hull's projection that the trunk's and head's projection covers),
    /// added to the torso's per-sample score. 0 leaves it out (no cameras needed).
    pub silhouette: f64,
    /// Reward per arm sample of the part's visibility beside the torso and the other arm
    /// ([`FrameScorer::part_cover_reward`]): a number (0 leaves it out), or `"auto"`: from
    /// how much ghost volume the rig leaves ([`views::auto_visible_weight`]).
    pub visible: ViewWeight,
}

/// A weight given, or derived from the cameras: `"auto"` or a number >= 0 in the project.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ViewWeight {
    #[default]
    Auto,
    #[serde(untagged)]
    Fixed(f64),
}

impl<'de> Deserialize<'de> for ViewWeight {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(f64),
            Text(String),
        }
        const WANT: &str = "\"auto\" (from the cameras) or a weight >= 0 (0 leaves the term out)";
        match Raw::deserialize(d).map_err(|_| D::Error::custom(format!("expected {WANT}")))? {
            Raw::Number(w) if w.is_finite() && w >= 0.0 => Ok(Self::Fixed(w)),
            Raw::Text(t) if t == "auto" => Ok(Self::Auto),
            Raw::Number(w) => Err(D::Error::custom(format!("expected {WANT}, not {w}"))),
            Raw::Text(t) => Err(D::Error::custom(format!("expected {WANT}, not \"{t}\""))),
        }
    }
}

impl Default for ScoreWeights {
    /// Equal weights: a voxel of model outside the hull costs what a voxel of hull left
    /// unexplained does (the symmetric difference, 1 - IoU up to scale).
    fn default() -> Self {
        Self {
            miss: 1.0,
            shell: 1.0,
            depth: 1.0,
            silhouette: 0.0,
            visible: ViewWeight::Auto,
        }
    }
}

/// Sample counts of a part (or a group of parts) at a pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Samples inside the grid.
    pub inside: usize,
    /// Samples in a carved voxel (eq. 6's numerator).
    pub matched: usize,
    /// Samples in an unexplained arm voxel (the two-sided reward).
    pub explained_new: usize,
    /// Samples inside the grid but outside the hull.
    pub missed: usize,
    /// All samples of the part.
    pub total: usize,
}

impl Counts {
    pub fn add(&mut self, other: Counts) {
        self.inside += other.inside;
        self.matched += other.matched;
        self.explained_new += other.explained_new;
        self.missed += other.missed;
        self.total += other.total;
    }

    /// Eq. 6.
    pub fn ratio(&self) -> f64 {
        if self.inside == 0 {
            0.0
        } else {
            self.matched as f64 / self.inside as f64
        }
    }

    /// The two-sided arm score per sample.
    pub fn two_sided(&self, weights: &ScoreWeights) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        (self.explained_new as f64 - weights.miss * self.missed as f64) / self.total as f64
    }
}

/// Sample counts of the torso at a placement.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TorsoCounts {
    /// Samples of the trunk, neck and head.
    pub body: usize,
    /// Of those, in the hull and outside it (inside the grid).
    pub hit: usize,
    pub miss: usize,
    /// Shell samples in the hull.
    pub shell: usize,
    /// Sum over the hits of their depth in the hull (1 on its surface, up to
    /// [`DEPTH_LEVELS`]).
    pub depth: usize,
    /// The trunk's and head's view coverage ([`views`]), 0 without cameras.
    pub cover: f64,
}

/// A torso sample in the hull earns its depth (1 on the hull's surface, 2 one voxel in, 3
/// deeper) over this: the trunk is smaller than the body it stands for, so without it every
/// placement with the model inside the hull ties and the trunk wanders over a plateau two
/// centimetres wide; with it the trunk settles where it is deepest, in the body's middle.
pub const DEPTH_LEVELS: usize = 3;

/// Parts sampled at the voxel size and twice it.
struct Lattices {
    fine: Vec<DVec3>,
    coarse: Vec<DVec3>,
}

impl Lattices {
    fn get(&self, coarse: bool) -> &[DVec3] {
        if coarse { &self.coarse } else { &self.fine }
    }
}

/// Scores poses against one carved volume.
pub struct FrameScorer<'a> {
    pub model: &'a ArmModel,
    pub grid: Grid,
    pub weights: ScoreWeights,
    hull: &'a VoxelSet,
    arm_voxels: &'a VoxelSet,
    /// What the scorer keeps of the hull (its own, or one kept with the hull).
    index: Cow<'a, HullIndex>,
    /// The grid's origin and 1 / its voxel size, for [`Self::voxel`].
    origin: DVec3,
    per_voxel: f64,
    arms: [Lattices; 4],
    /// Trunk and shoulder girdle; neck and head (upright, tipped by the placement's head
    /// tilt); the head's shell (tipped with it).
    trunk: Lattices,
    head: Lattices,
    shell: Lattices,
    /// The torso voxels of the last [`TORSO_SETS_KEPT`] placements rasterised
    /// ([`Self::torso_explained`]). Valid for the scorer's life: they depend only on the
    /// placement, the model's body and the hull, none of which a scorer changes.
    explained_cache: Mutex<Vec<(TorsoPlacement, VoxelSet)>>,
    /// The torso's and the head's counts by placement taken so far (the descents come back
    /// to the same placements, and every fit of a frame starts near the others): they depend
    /// only on the placement's position, turn, lean and head tilt, and on the hull.
    torso_memo: Memo<BodyKey, TorsoCounts>,
    /// Each hull voxel's cells in the cameras, for the view coverage (only with a
    /// silhouette weight and cameras, [`Self::with_views`]).
    views: Option<ViewCells>,
    /// [`ScoreWeights::visible`] resolved ([`Self::with_views`]).
    visible: f64,
    /// The cells of the last explained sets asked for ([`Self::cover_base`]), by value.
    cover_cache: Mutex<Vec<(VoxelSet, Arc<Vec<u64>>)>>,
}

/// The torso's coarse lattice spacing at a voxel size: never under a voxel or over 2 cm.
fn body_spacing_cm(voxel_cm: f64) -> f64 {
    (2.0 * voxel_cm).min(2.0).max(voxel_cm)
}

/// [`FrameScorer::torso_memo`]'s key: the head alone or the whole torso, the lattice, and
/// the bits of the placement's position, yaw, leans and head tilt.
type BodyKey = (bool, bool, [u64; 8]);

fn body_key(head_only: bool, coarse: bool, p: &TorsoPlacement) -> BodyKey {
    let [x, y, z] = p.position_cm;
    let [f, s] = p.head_tilt_deg;
    (
        head_only,
        coarse,
        [
            x,
            y,
            z,
            p.yaw_deg,
            p.lean_forward_deg,
            p.lean_side_deg,
            f,
            s,
        ]
        .map(f64::to_bits),
    )
}

/// Placements whose torso voxels a scorer keeps: a tracked frame asks for its start's, its
/// fit's (again for the confidence and the re-acquisition check) and its output's, which the
/// filter moves; a fourth would only lengthen the scan of a list compared by value.
const TORSO_SETS_KEPT: usize = 3;

impl<'a> FrameScorer<'a> {
    /// `hull`: every carved voxel; `arm_voxels`: the voxels an arm must explain (the skin voxels
    /// of an occlusion-aware carve, else the hull again).
    pub fn new(
        model: &'a ArmModel,
        grid: Grid,
        hull: &'a VoxelSet,
        arm_voxels: &'a VoxelSet,
    ) -> Self {
        let index = Cow::Owned(HullIndex::new(&grid, hull));
        Self::with_index_cow(model, grid, hull, arm_voxels, index)
    }

    /// [`Self::new`] with the hull's [`HullIndex`] computed beforehand (it must be `hull`'s).
    pub fn with_index(
        model: &'a ArmModel,
        grid: Grid,
        hull: &'a VoxelSet,
        arm_voxels: &'a VoxelSet,
        index: &'a HullIndex,
    ) -> Self {
        Self::with_index_cow(model, grid, hull, arm_voxels, Cow::Borrowed(index))
    }

    fn with_index_cow(
        model: &'a ArmModel,
        grid: Grid,
        hull: &'a VoxelSet,
        arm_voxels: &'a VoxelSet,
        index: Cow<'a, HullIndex>,
    ) -> Self {
        let s = grid.voxel_cm;
        let arms = Part::ALL.map(|p| Lattices {
            fine: model.part_samples(p, s),
            coarse: model.part_samples(p, 2.0 * s),
        });
        // The torso is large and smooth: its coarse lattice is also its fine one beyond
        // 1 cm voxels (the body's spacing never goes under a voxel or over 2 cm).
        let body_spacing = body_spacing_cm(s);
        let trunk = Lattices {
            fine: model.body.trunk_samples(s.max(1.0)),
            coarse: model.body.trunk_samples(body_spacing),
        };
        let head = Lattices {
            fine: model.body.head_samples(s.max(1.0)),
            coarse: model.body.head_samples(body_spacing),
        };
        let shell = Lattices {
            fine: model.body.shell_samples(s.max(1.0)),
            coarse: model.body.shell_samples(body_spacing),
        };
        Self {
            model,
            grid,
            weights: ScoreWeights::default(),
            hull,
            arm_voxels,
            index,
            origin: DVec3::from(grid.origin_cm),
            per_voxel: 1.0 / grid.voxel_cm,
            arms,
            trunk,
            head,
            shell,
            explained_cache: Mutex::new(Vec::new()),
            torso_memo: Memo::default(),
            views: None,
            visible: 0.0,
            cover_cache: Mutex::new(Vec::new()),
        }
    }

    /// This scorer with the torso's view coverage taken from `cameras` (those the hull was
    /// carved from), when the weights give it a say.
    #[must_use]
    pub fn with_views(mut self, cameras: &[Camera]) -> Self {
        if cameras.is_empty() || self.index.occupied.is_empty() {
            return self;
        }
        self.visible = match self.weights.visible {
            ViewWeight::Fixed(w) => w,
            ViewWeight::Auto => {
                let middle = self
                    .index
                    .occupied
                    .iter()
                    .map(|&v| self.grid.center_of_index(v as usize))
                    .sum::<DVec3>()
                    / self.index.occupied.len() as f64;
                let width = 2.0 * self.model.body.trunk.radii_cm[1];
                views::auto_visible_weight(
                    views::rig_observability(cameras, middle),
                    self.grid.voxel_cm,
                    width,
                )
            }
        };
        if self.weights.silhouette > 0.0 || self.visible > 0.0 {
            let spacing = self.cover_spacing_cm();
            self.views = Some(ViewCells::new(&self.grid, self.hull, cameras, spacing));
        }
        self
    }

    /// The arms' visibility weight in use ([`ScoreWeights::visible`] resolved against the
    /// cameras; 0 without them).
    pub fn visible_weight(&self) -> f64 {
        self.visible
    }

    /// The spacing the view cells are sized for: the torso's coarse lattice's.
    fn cover_spacing_cm(&self) -> f64 {
        body_spacing_cm(self.grid.voxel_cm)
    }

    /// This scorer with the criterion's weights (the project's `fit.weights`).
    #[must_use]
    pub fn with_weights(mut self, weights: ScoreWeights) -> Self {
        self.weights = weights;
        self
    }

    /// The voxel a world point falls in.
    #[inline]
    fn voxel(&self, p: DVec3) -> Option<usize> {
        // A multiplication, not a division, per sample (exact for the usual power-of-two
        // voxel sizes; elsewhere an ulp, far under a voxel).
        let rel = (p - self.origin) * self.per_voxel;
        if rel.x < 0.0 || rel.y < 0.0 || rel.z < 0.0 {
            return None;
        }
        let [nx, ny, nz] = self.grid.dims;
        let (i, j, k) = (rel.x as usize, rel.y as usize, rel.z as usize);
        (i < nx && j < ny && k < nz).then(|| i + nx * (j + ny * k))
    }

    /// Counts of one arm part at a pose; `explained`: arm voxels already accounted for.
    pub fn part_counts(
        &self,
        part: Part,
        pose: &PartPose,
        explained: Option<&VoxelSet>,
        coarse: bool,
    ) -> Counts {
        self.part_counts_beside(part, pose, None, explained, coarse)
    }

    /// [`Self::part_counts`] where samples inside `beside` (the other part of the same arm,
    /// at its pose) earn nothing: a forearm folded back onto its upper arm must not claim the
    /// upper arm's voxels a second time (arms do not interpenetrate).
    pub fn part_counts_beside(
        &self,
        part: Part,
        pose: &PartPose,
        beside: Option<(Part, &PartPose)>,
        explained: Option<&VoxelSet>,
        coarse: bool,
    ) -> Counts {
        let samples = self.arms[part as usize].get(coarse);
        let mut c = Counts {
            total: samples.len(),
            ..Counts::default()
        };
        for &local in samples {
            let p = pose.origin_cm + pose.rotation * local;
            let Some(v) = self.voxel(p) else {
                continue;
            };
            c.inside += 1;
            if !self.hull.contains(v) {
                c.missed += 1;
            } else {
                // Carved: eq. 6 counts it (a sleeve is carved, not skin), the two-sided
                // reward only when it is an arm voxel nothing else explains.
                c.matched += 1;
                if self.arm_voxels.contains(v)
                    && !explained.is_some_and(|e| e.contains(v))
                    && !beside.is_some_and(|(b, bp)| self.model.part_contains(b, bp, p))
                {
                    c.explained_new += 1;
                }
            }
        }
        if (c.inside as f64) < MIN_INSIDE_SHARE * c.total as f64 {
            // Cannot be judged: unmatched, and every sample a miss.
            return Counts {
                inside: c.total,
                matched: 0,
                explained_new: 0,
                missed: c.total,
                total: c.total,
            };
        }
        c
    }

    /// The cells of `explained`'s hull voxels in every camera: what an arm's view coverage
    /// is counted beyond ([`Self::part_cover_reward`]); `None` without views.
    pub fn cover_base(&self, explained: &VoxelSet) -> Option<Arc<Vec<u64>>> {
        let views = self.views.as_ref()?;
        if let Ok(cache) = self.cover_cache.lock()
            && let Some((_, set)) = cache.iter().find(|(e, _)| e == explained)
        {
            return Some(Arc::clone(set));
        }
        let mut set = views.empty();
        for v in explained.indices().filter(|&v| self.hull.contains(v)) {
            views.mark(&mut set, v);
        }
        let set = Arc::new(set);
        if let Ok(mut cache) = self.cover_cache.lock() {
            if cache.len() >= TORSO_SETS_KEPT {
                cache.remove(0);
            }
            cache.push((explained.clone(), Arc::clone(&set)));
        }
        Some(set)
    }

    /// How visible a part at a pose is beyond `base` ([`Self::cover_base`]), in sample units:
    /// the [`ScoreWeights::visible`] weight times the part's samples on that lattice times
    /// the share of the part's cells (those of its samples' arm voxels) that `base` does not
    /// hold, averaged over the cameras. An arm lying in ghost volume in front of or behind
    /// the trunk is hidden by the trunk in every view; a real arm shows beside it in most. A
    /// share, not the cells gained, so that a forearm is not drawn into the unmodelled hand
    /// or the legs to cover more of their silhouette (the cells gained, weighted as the
    /// torso's coverage, lost 207 to 226 BAR frames over three renders against 86).
    /// 0 without views.
    pub fn part_cover_reward(
        &self,
        part: Part,
        pose: &PartPose,
        base: &[u64],
        coarse: bool,
    ) -> f64 {
        let Some(views) = &self.views else {
            return 0.0;
        };
        let (mut own, mut new) = (views.empty(), views.empty());
        // The coarse lattice where its spacing is the cells' ([`Self::with_views`]).
        let lattice = &self.arms[part as usize];
        let samples = if 2.0 * self.grid.voxel_cm <= self.cover_spacing_cm() {
            &lattice.coarse
        } else {
            &lattice.fine
        };
        for &local in samples {
            if let Some(v) = self.voxel(pose.origin_cm + pose.rotation * local)
                && self.arm_voxels.contains(v)
            {
                views.mark(&mut own, v);
                views.mark_new(&mut new, base, v);
            }
        }
        self.visible * views.mean_share(&own, &new) * lattice.get(coarse).len() as f64
    }

    /// The two-sided score of the torso (trunk, neck, head and the head's shell) per body
    /// sample.
    pub fn torso_score(&self, placement: &TorsoPlacement, coarse: bool) -> f64 {
        self.body_score(&self.torso_counts(placement, coarse))
    }

    /// The two-sided score of the neck and head (and the head's shell) alone, per sample:
    /// what the head's tilt changes.
    pub fn head_score(&self, placement: &TorsoPlacement, coarse: bool) -> f64 {
        let c = self
            .torso_memo
            .get_or_compute(body_key(true, coarse, placement), || {
                let (o, r) = self.head_frame(placement);
                let mut c = self.lattice_counts(self.head.get(coarse), o, r);
                c.shell = self.shell_hits(o, r, coarse);
                c
            });
        self.body_score(&c)
    }

    fn body_score(&self, c: &TorsoCounts) -> f64 {
        if c.body == 0 {
            return 0.0;
        }
        let w = self.weights.depth;
        let reward = (1.0 - w) * c.hit as f64 + w * c.depth as f64 / DEPTH_LEVELS as f64;
        (reward - self.weights.miss * c.miss as f64 - self.weights.shell * c.shell as f64)
            / c.body as f64
            + self.weights.silhouette * c.cover
    }

    /// The torso's sample counts at a placement.
    pub fn torso_counts(&self, placement: &TorsoPlacement, coarse: bool) -> TorsoCounts {
        self.torso_memo
            .get_or_compute(body_key(false, coarse, placement), || {
                self.count_torso(placement, coarse)
            })
    }

    fn count_torso(&self, placement: &TorsoPlacement, coarse: bool) -> TorsoCounts {
        let r = placement.world_from_torso_rotation();
        let o = DVec3::from(placement.position_cm);
        let mut c = self.lattice_counts(self.trunk.get(coarse), o, r);
        let (oh, rh) = self.head_frame(placement);
        let h = self.lattice_counts(self.head.get(coarse), oh, rh);
        c.body += h.body;
        c.hit += h.hit;
        c.miss += h.miss;
        c.depth += h.depth;
        c.shell = self.shell_hits(oh, rh, coarse);
        if let Some(views) = &self.views {
            // On the coarse lattices, whose spacing the cells are sized for.
            let mut covered = views.empty();
            for (samples, o, r) in [(&self.trunk.coarse, o, r), (&self.head.coarse, oh, rh)] {
                for &local in samples {
                    if let Some(v) = self.voxel(o + r * local)
                        && self.hull.contains(v)
                    {
                        views.mark(&mut covered, v);
                    }
                }
            }
            c.cover = views.coverage(&covered);
        }
        c
    }

    /// Where the upright head's samples go: `world = o + r * sample`.
    fn head_frame(&self, placement: &TorsoPlacement) -> (DVec3, DMat3) {
        let r = placement.world_from_torso_rotation();
        let rh = r * placement.head_rotation();
        let pivot = self.model.body.head_pivot();
        (
            DVec3::from(placement.position_cm) + r * pivot - rh * pivot,
            rh,
        )
    }

    fn lattice_counts(&self, samples: &[DVec3], o: DVec3, r: DMat3) -> TorsoCounts {
        let mut c = TorsoCounts {
            body: samples.len(),
            ..TorsoCounts::default()
        };
        for &local in samples {
            if let Some(v) = self.voxel(o + r * local) {
                if self.hull.contains(v) {
                    c.hit += 1;
                    c.depth += 1
                        + usize::from(self.index.eroded[0].contains(v))
                        + usize::from(self.index.eroded[1].contains(v));
                } else {
                    c.miss += 1;
                }
            }
        }
        c
    }

    /// Shell samples in the hull, the shell placed with the head (`world = o + r * sample`,
    /// [`Self::head_frame`]).
    fn shell_hits(&self, o: DVec3, r: DMat3, coarse: bool) -> usize {
        self.shell
            .get(coarse)
            .iter()
            .filter(|&&local| {
                self.voxel(o + r * local)
                    .is_some_and(|v| self.hull.contains(v))
            })
            .count()
    }

    /// Eq. 6 per part, in [`Part::ALL`] order: the share of its samples (inside the grid)
    /// that lie in a carved voxel.
    pub fn ratios(&self, placement: &TorsoPlacement, params_deg: &[f64; PARAM_COUNT]) -> [f64; 4] {
        let poses = self.model.part_poses(placement, params_deg);
        Part::ALL.map(|p| self.part_counts(p, &poses[p as usize], None, false).ratio())
    }

    /// The whole pose's two-sided score per sample (torso and both arms, each arm's reward
    /// counting only voxels that the torso and the other arm leave unexplained: the left arm
    /// is placed first). Used to compare whole poses; the search scores part by part.
    pub fn pose_score(&self, placement: &TorsoPlacement, params_deg: &[f64; PARAM_COUNT]) -> f64 {
        self.pose_score_with(placement, params_deg, self.torso_explained(placement))
    }

    /// [`Self::pose_score`] with the torso's voxels at `placement` already rasterised
    /// ([`Self::torso_explained`]).
    pub fn pose_score_with(
        &self,
        placement: &TorsoPlacement,
        params_deg: &[f64; PARAM_COUNT],
        torso_explained: VoxelSet,
    ) -> f64 {
        let w = &self.weights;
        let n_body = self.body_sample_count(false) as f64;
        let torso = self.torso_score(placement, false) * n_body;
        let poses = self.model.part_poses(placement, params_deg);
        let mut explained = torso_explained;
        let mut total = torso;
        let mut samples = n_body;
        for side in Side::BOTH {
            let mut c = Counts::default();
            let [upper, fore] = arm_parts(side);
            c.add(self.part_counts(upper, &poses[upper as usize], Some(&explained), false));
            c.add(self.part_counts_beside(
                fore,
                &poses[fore as usize],
                Some((upper, &poses[upper as usize])),
                Some(&explained),
                false,
            ));
            total += c.explained_new as f64 - w.miss * c.missed as f64;
            if let Some(base) = self.cover_base(&explained) {
                for p in [upper, fore] {
                    total += self.part_cover_reward(p, &poses[p as usize], &base, false);
                }
            }
            samples += c.total as f64;
            if side == Side::Left {
                self.add_arm_explained(&mut explained, side, &poses);
            }
        }
        total / samples.max(1.0)
    }

    /// Samples of the trunk, neck and head on the fine or coarse lattice.
    pub fn body_sample_count(&self, coarse: bool) -> usize {
        self.trunk.get(coarse).len() + self.head.get(coarse).len()
    }

    pub fn sample_count(&self, part: Part) -> usize {
        self.arms[part as usize].fine.len()
    }

    /// Every carved voxel.
    pub fn hull(&self) -> &VoxelSet {
        self.hull
    }

    /// Linear indices of the carved voxels.
    pub fn occupied(&self) -> &[u32] {
        &self.index.occupied
    }

    /// Per carved voxel (in [`Self::occupied`] order), how many 6-neighbourhood erosions it
    /// survives: 0 on the hull's surface, about its distance from the surface in voxels
    /// (in the L1 metric) inside.
    pub fn depths(&self) -> Vec<u16> {
        self.depths_up_to(u16::MAX)
    }

    /// [`Self::depths`], counted up to `max` erosions (deeper voxels get `max`).
    pub fn depths_up_to(&self, max: u16) -> Vec<u16> {
        let mut depth = vec![0u16; self.index.occupied.len()];
        if max == 0 {
            return depth;
        }
        // The first two erosions are the scorer's own.
        let mut level: Vec<usize> = (0..self.index.occupied.len())
            .filter(|&i| self.index.eroded[0].contains(self.index.occupied[i] as usize))
            .collect();
        let mut set = self.index.eroded[0].clone();
        let mut d = 1u16;
        for &i in &level {
            depth[i] = 1;
        }
        while !level.is_empty() && d < max {
            let next_set = if d == 1 {
                self.index.eroded[1].clone()
            } else {
                set.eroded(self.grid.dims)
            };
            level.retain(|&i| next_set.contains(self.index.occupied[i] as usize));
            d += 1;
            for &i in &level {
                depth[i] = d;
            }
            set = next_set;
        }
        depth
    }
}

/// The upper arm and forearm of one side.
pub fn arm_parts(side: Side) -> [Part; 2] {
    match side {
        Side::Left => [Part::LeftUpperArm, Part::LeftForearm],
        Side::Right => [Part::RightUpperArm, Part::RightForearm],
    }
}

#[cfg(test)]
mod view_weight_tests {
    use super::ViewWeight;

    #[test]
    fn a_view_weight_is_auto_or_a_number_and_says_so_otherwise() {
        let parse = |t: &str| serde_json::from_str::<ViewWeight>(t);
        assert_eq!(parse("\"auto\"").unwrap(), ViewWeight::Auto);
        assert_eq!(parse("0.5").unwrap(), ViewWeight::Fixed(0.5));
        assert_eq!(
            serde_json::to_string(&ViewWeight::Auto).unwrap(),
            "\"auto\""
        );
        assert_eq!(
            serde_json::to_string(&ViewWeight::Fixed(1.0)).unwrap(),
            "1.0"
        );
        for bad in ["\"bogus\"", "-1", "[1]"] {
            let e = parse(bad).unwrap_err().to_string();
            assert!(
                e.contains("\"auto\" (from the cameras) or a weight >= 0"),
                "{bad}: {e}"
            );
        }
    }
}
