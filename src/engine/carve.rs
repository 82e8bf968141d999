//! Voxel carving: the visual hull of the silhouettes (paper section 2.2).
//!
//! A voxel is kept when its centre projects inside the silhouette of every camera that sees
//! it, or, with `max_rejections = k`, when at most k cameras reject it (tolerates one bad
//! silhouette). Voxels whose centre falls outside a camera's image follow
//! [`OutsidePolicy`]: by default that camera has no say ("every camera that sees it"). A voxel
//! seen by fewer than `min_views` cameras is never kept: one view alone says nothing about
//! depth, so without this rule the part of the grid only one camera sees would hold that
//! camera's whole viewing cone. A camera can be absent from a frame
//! ([`Carver::carve_partial`], its image of the frame is unusable): it is then no view at all,
//! neither rejecting nor counting towards `min_views`, as if the carver had no such camera.
//!
//! Speed: [`Carver::new`] precomputes, per camera, the pixel of every voxel centre (stored
//! block by block, 8x8x8 voxels, so a block's voxels are contiguous) and the exact rectangle
//! a block's pixels span. [`Carver::carve`] asks each camera once per block, from that
//! rectangle and the mask's tile maps (four lookups each), whether it rejects every voxel
//! (no silhouette pixel there), keeps every voxel (all pixels silhouette), or must be asked
//! voxel by voxel. A block with too many whole-block rejections is dropped, one that no
//! camera leaves undecided is kept whole, and only the undecided cameras are asked for the
//! voxels of the rest: the per-voxel work grows with the hull's surface, not its volume.
//! Skin is labelled the same way. Blocks run in parallel.
//!
//! Occlusion-aware arm volume: carve with the whole-person foreground masks and pass the skin
//! masks too; a kept voxel is labelled skin where at least `min_skin_views` cameras see skin at
//! its projection. Torso voxels stay "occupied, not skin", and an arm hidden behind the torso
//! in one view is not carved away as it would be by a skin-only carve.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::camera::Camera;
use super::mask::Mask;
use super::voxel::{Grid, GridError, VoxelSet};

mod blame;
mod person;
mod reproject;
mod tables;
mod votes;

pub use blame::Blame;
pub use person::{PERSON_GAP_CM, PersonPick};

pub use tables::BLOCK;
use tables::Tables;
use votes::{BLOCKS_PER_TASK, Carved, Scratch};

/// Pixel index of a voxel centre that falls outside the image (or behind the camera).
pub const OUTSIDE: u32 = u32::MAX;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutsidePolicy {
    /// A camera that does not see a voxel has no say about it.
    #[default]
    Ignore,
    /// A camera rejects every voxel outside its image (the strict intersection).
    Reject,
}

/// Which volume the arm model is matched against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmVolume {
    /// The paper: carve with the silhouette mode's masks (skin AND foreground by default).
    Silhouette,
    /// Carve the whole person from the foreground masks and label skin voxels (keeps an arm
    /// that the torso hides from one camera).
    #[default]
    OcclusionAware,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CarveConfig {
    pub volume: ArmVolume,
    pub outside: OutsidePolicy,
    /// A voxel survives up to this many rejecting cameras (0 = the paper's intersection).
    pub max_rejections: usize,
    /// Occlusion-aware mode: views that must see skin for a voxel to count as arm.
    pub min_skin_views: usize,
    /// Cameras that must see a voxel (its centre inside their image) for it to be kept.
    pub min_views: usize,
    /// Fit and track only the hull's connected part the tracked body is in ([`Hull::person`]):
    /// another person, shadows and edge phantoms stay out of the fit. Applies when the hull
    /// holds the whole person (a skin-only hull's arms are apart from each other).
    pub person_only: bool,
}

impl Default for CarveConfig {
    /// Strict intersection over the cameras that see a voxel; skin needs 2 views, the fewest
    /// that still triangulate (one view alone cannot tell skin in front from skin behind), and
    /// so does any kept voxel (`min_views`), for the same reason.
    fn default() -> Self {
        Self {
            volume: ArmVolume::OcclusionAware,
            outside: OutsidePolicy::Ignore,
            max_rejections: 0,
            min_skin_views: 2,
            min_views: 2,
            person_only: true,
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CarveError {
    #[error(transparent)]
    Grid(#[from] GridError),
    #[error("carving needs at least one camera; calibrate the project's cameras first")]
    NoCameras,
    #[error(
        "{cameras} cameras: the carver counts votes in bytes and takes at most {max}; carve with fewer"
    )]
    TooManyCameras { cameras: usize, max: usize },
    #[error("{got} masks given for {cameras} cameras; give one silhouette per camera")]
    MaskCount { got: usize, cameras: usize },
    #[error(
        "camera '{camera}': the mask is {mask_w}x{mask_h} px but the camera's image is {image_w}x{image_h}; use the camera's own images"
    )]
    MaskSize {
        camera: String,
        mask_w: usize,
        mask_h: usize,
        image_w: u32,
        image_h: u32,
    },
    #[error(
        "camera '{camera}': the silhouette is empty (no foreground pixel); lower the threshold or check the images"
    )]
    EmptySilhouette { camera: String },
    /// Every pixel is foreground: the silhouette says nothing about where the person is
    /// (the background image is of another scene, or the threshold is too low). The carver
    /// itself accepts such a mask (the camera then rejects nothing); the frame pipeline,
    /// whose masks come from images, refuses it ([`check_informative`]).
    #[error(
        "camera '{camera}': every pixel of the silhouette is foreground, so it says nothing about where the person is; check the camera's background image or raise the threshold"
    )]
    FullSilhouette { camera: String },
}

/// Refuses a silhouette cut from an image that covers the whole image: background
/// subtraction failed there, and carving with it would keep the camera's whole view.
pub fn check_informative(camera: &str, mask: &Mask) -> Result<(), CarveError> {
    if mask.is_full() {
        return Err(CarveError::FullSilhouette {
            camera: camera.to_string(),
        });
    }
    Ok(())
}

/// The masks of one camera: what to carve with, and optionally where skin is.
#[derive(Clone, Copy, Debug)]
pub struct CameraMasks<'a> {
    pub carve: &'a Mask,
    pub skin: Option<&'a Mask>,
}

/// A carved volume.
#[derive(Clone, Debug, PartialEq)]
pub struct Hull {
    pub grid: Grid,
    /// Linear indices of the kept voxels (in block order, not sorted).
    pub occupied: Vec<u32>,
    pub set: VoxelSet,
    /// Kept voxels seen as skin by enough views (occlusion-aware mode only).
    pub skin: Option<VoxelSet>,
}

impl Hull {
    pub fn count(&self) -> usize {
        self.occupied.len()
    }

    /// The voxels an arm must explain: the skin voxels of an occlusion-aware carve, else the
    /// whole hull ([`crate::engine::score::FrameScorer::new`]'s target).
    pub fn arm_voxels(&self) -> &VoxelSet {
        self.skin.as_ref().unwrap_or(&self.set)
    }

    /// The kept voxels with an empty 6-neighbour or on the grid's border: all that can be
    /// seen of the hull (the Volume panel draws them), in the order of `occupied`.
    pub fn surface(&self) -> Vec<u32> {
        let inner = self.set.eroded(self.grid.dims);
        self.occupied
            .iter()
            .copied()
            .filter(|&v| !inner.contains(v as usize))
            .collect()
    }

    /// Axis-aligned bounds of the kept voxels (outer faces, world cm), `None` when empty.
    pub fn bbox_cm(&self) -> Option<[[f64; 3]; 2]> {
        let mut lo = [usize::MAX; 3];
        let mut hi = [0usize; 3];
        for &v in &self.occupied {
            let c = self.grid.coords(v as usize);
            for a in 0..3 {
                lo[a] = lo[a].min(c[a]);
                hi[a] = hi[a].max(c[a]);
            }
        }
        if self.occupied.is_empty() {
            return None;
        }
        let o = self.grid.origin_cm;
        let s = self.grid.voxel_cm;
        Some([
            [0, 1, 2].map(|a| o[a] + lo[a] as f64 * s),
            [0, 1, 2].map(|a| o[a] + (hi[a] + 1) as f64 * s),
        ])
    }
}

/// A grid and its cameras with the precomputed voxel-to-pixel tables.
pub struct Carver {
    grid: Grid,
    cameras: Vec<Camera>,
    tables: Tables,
}

impl Carver {
    /// Builds the tables (the slow part: rebuild only when the grid or a camera changes).
    pub fn new(grid: Grid, cameras: Vec<Camera>) -> Result<Self, CarveError> {
        grid.validate()?;
        if cameras.is_empty() {
            return Err(CarveError::NoCameras);
        }
        if cameras.len() > MAX_CAMERAS {
            return Err(CarveError::TooManyCameras {
                cameras: cameras.len(),
                max: MAX_CAMERAS,
            });
        }
        let tables = Tables::build(&grid, &cameras);
        Ok(Self {
            grid,
            cameras,
            tables,
        })
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }

    /// Pixel index (`y * width + x`) of voxel `linear`'s centre in camera `c`, or [`OUTSIDE`].
    pub fn pixel_of(&self, c: usize, linear: usize) -> u32 {
        self.tables.pixel_of_linear(c, linear)
    }

    fn check_masks(&self, masks: &[Option<CameraMasks<'_>>]) -> Result<(), CarveError> {
        if masks.len() != self.cameras.len() {
            return Err(CarveError::MaskCount {
                got: masks.len(),
                cameras: self.cameras.len(),
            });
        }
        for (cam, m) in self.cameras.iter().zip(masks) {
            let Some(m) = m else { continue };
            for mask in std::iter::once(m.carve).chain(m.skin) {
                let [w, h] = cam.image_size_px;
                if mask.width() != w as usize || mask.height() != h as usize {
                    return Err(CarveError::MaskSize {
                        camera: cam.name.clone(),
                        mask_w: mask.width(),
                        mask_h: mask.height(),
                        image_w: w,
                        image_h: h,
                    });
                }
            }
            if m.carve.is_empty() {
                return Err(CarveError::EmptySilhouette {
                    camera: cam.name.clone(),
                });
            }
        }
        Ok(())
    }

    /// Carves the hull of `masks` (one per camera, in the carver's camera order).
    pub fn carve(
        &self,
        masks: &[CameraMasks<'_>],
        config: &CarveConfig,
    ) -> Result<Hull, CarveError> {
        self.carve_partial(&all_present(masks), config)
    }

    /// Carves the hull from the cameras present (`Some`, in the carver's camera order). An
    /// absent camera (`None`: its image of this frame is unusable) is no view at all: it
    /// rejects nothing and does not count towards `min_views`, so the hull is the one a
    /// carver built without that camera would carve.
    pub fn carve_partial(
        &self,
        masks: &[Option<CameraMasks<'_>>],
        config: &CarveConfig,
    ) -> Result<Hull, CarveError> {
        self.check_masks(masks)?;
        let with_skin = present(masks).any(|(_, m)| m.skin.is_some());
        let blocks = self.tables.block_count();
        let pieces: Vec<Carved> = (0..blocks.div_ceil(BLOCKS_PER_TASK))
            .into_par_iter()
            .map(|task| {
                let (mut scratch, mut out) = (Scratch::default(), Carved::default());
                let first = task * BLOCKS_PER_TASK;
                for b in first..(first + BLOCKS_PER_TASK).min(blocks) {
                    self.carve_block(b, masks, config, &mut scratch, &mut out);
                }
                out
            })
            .collect();
        let len = self.grid.len();
        let occupied: Vec<u32> = pieces
            .iter()
            .flat_map(|p| p.occupied.iter().copied())
            .collect();
        let set = VoxelSet::from_indices(len, &occupied);
        let skin = with_skin.then(|| {
            let mut s = VoxelSet::new(len);
            for p in &pieces {
                for &v in &p.skin {
                    s.insert(v as usize);
                }
            }
            s
        });
        Ok(Hull {
            grid: self.grid,
            occupied,
            set,
            skin,
        })
    }
}

/// Cameras a carver takes: a voxel's votes are counted in a byte.
pub const MAX_CAMERAS: usize = u8::MAX as usize;

/// Every camera present.
fn all_present<'a>(masks: &[CameraMasks<'a>]) -> Vec<Option<CameraMasks<'a>>> {
    masks.iter().copied().map(Some).collect()
}

/// The present cameras with their index.
fn present<'m, 'a>(
    masks: &'m [Option<CameraMasks<'a>>],
) -> impl Iterator<Item = (usize, &'m CameraMasks<'a>)> {
    masks
        .iter()
        .enumerate()
        .filter_map(|(c, m)| m.as_ref().map(|m| (c, m)))
}
