//! Voxel carving: the visual hull of the silhouettes (paper section 2.2).
//!
//! A voxel is kept when its centre projects inside the silhouette of every camera that sees
//! it, or, with `max_rejections = k`, when at most k cameras reject it (tolerates one bad
//! silhouette). Voxels whose centre falls outside a camera's image follow
//! [`OutsidePolicy`]: by default that camera has no say ("every camera that sees it"). A voxel
//! seen by fewer than `min_views` cameras is never kept: one view alone says nothing about
//! depth, so without this rule the part of the grid only one camera sees would hold that
//! camera's whole viewing cone.
//!
//! Speed: [`Carver::new`] precomputes, per camera, the pixel of every voxel centre (stored
//! block by block, 8x8x8 voxels, so a block's voxels are contiguous) and each block's
//! projected pixel rectangle. [`Carver::carve`] first drops whole blocks whose rectangle holds
//! no silhouette pixel in more than k cameras (four lookups in the mask's tile map), then tests
//! the voxels of the remaining blocks in parallel, stopping at the (k+1)-th rejection.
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

mod tables;

pub use tables::BLOCK;
use tables::{BlockRect, Tables};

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
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CarveError {
    #[error(transparent)]
    Grid(#[from] GridError),
    #[error("carving needs at least one camera; calibrate the project's cameras first")]
    NoCameras,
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
    if mask.count() == mask.width() * mask.height() && mask.count() > 0 {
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

/// Per camera: how many voxels it removed that the others kept, and which.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Blame {
    pub camera: String,
    pub removed: usize,
    #[serde(skip)]
    pub voxels: Vec<u32>,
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

    fn check_masks(&self, masks: &[CameraMasks<'_>]) -> Result<(), CarveError> {
        if masks.len() != self.cameras.len() {
            return Err(CarveError::MaskCount {
                got: masks.len(),
                cameras: self.cameras.len(),
            });
        }
        for (cam, m) in self.cameras.iter().zip(masks) {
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
            if m.carve.count() == 0 {
                return Err(CarveError::EmptySilhouette {
                    camera: cam.name.clone(),
                });
            }
        }
        Ok(())
    }

    /// Cameras that reject a whole block without looking at its voxels.
    fn block_rejections(
        &self,
        block: usize,
        masks: &[CameraMasks<'_>],
        outside: OutsidePolicy,
    ) -> usize {
        (0..self.cameras.len())
            .filter(|&c| match self.tables.rect(c, block) {
                BlockRect::Inside { x0, y0, x1, y1 } => !masks[c].carve.any_in_rect(x0, y0, x1, y1),
                BlockRect::Partial { x0, y0, x1, y1 } => {
                    outside == OutsidePolicy::Reject && !masks[c].carve.any_in_rect(x0, y0, x1, y1)
                }
                BlockRect::Outside => outside == OutsidePolicy::Reject,
                BlockRect::Unknown => false,
            })
            .count()
    }

    /// Cameras that may see some voxel of a block (its rectangle is not wholly outside).
    fn block_views(&self, block: usize) -> usize {
        (0..self.cameras.len())
            .filter(|&c| !matches!(self.tables.rect(c, block), BlockRect::Outside))
            .count()
    }

    /// Cameras whose image holds the centre of a voxel (by block-major offset).
    fn voxel_views(&self, offset: usize) -> usize {
        (0..self.cameras.len())
            .filter(|&c| self.tables.pixel_of_offset(c, offset) != OUTSIDE)
            .count()
    }

    /// Rejections of one voxel (by block-major offset), stopping once `stop` is reached.
    fn voxel_rejections(
        &self,
        offset: usize,
        masks: &[CameraMasks<'_>],
        outside: OutsidePolicy,
        stop: usize,
    ) -> usize {
        let mut rejections = 0;
        for (c, m) in masks.iter().enumerate() {
            let px = self.tables.pixel_of_offset(c, offset);
            let rejected = if px == OUTSIDE {
                outside == OutsidePolicy::Reject
            } else {
                m.carve.bytes()[px as usize] == 0
            };
            if rejected {
                rejections += 1;
                if rejections >= stop {
                    break;
                }
            }
        }
        rejections
    }

    fn skin_views(&self, offset: usize, masks: &[CameraMasks<'_>]) -> usize {
        masks
            .iter()
            .enumerate()
            .filter(|(c, m)| {
                let px = self.tables.pixel_of_offset(*c, offset);
                px != OUTSIDE && m.skin.is_some_and(|s| s.bytes()[px as usize] != 0)
            })
            .count()
    }

    /// Carves the hull of `masks` (one per camera, in the carver's camera order).
    pub fn carve(
        &self,
        masks: &[CameraMasks<'_>],
        config: &CarveConfig,
    ) -> Result<Hull, CarveError> {
        self.check_masks(masks)?;
        let k = config.max_rejections;
        let with_skin = masks.iter().any(|m| m.skin.is_some());
        let kept: Vec<(u32, bool)> = (0..self.tables.block_count())
            .into_par_iter()
            .filter(|&b| {
                self.block_views(b) >= config.min_views
                    && self.block_rejections(b, masks, config.outside) <= k
            })
            .flat_map_iter(|b| {
                let range = self.tables.block_range(b);
                let mut out = Vec::new();
                for offset in range {
                    if self.voxel_rejections(offset, masks, config.outside, k + 1) <= k
                        && self.voxel_views(offset) >= config.min_views
                    {
                        let skin =
                            with_skin && self.skin_views(offset, masks) >= config.min_skin_views;
                        out.push((self.tables.linear(offset), skin));
                    }
                }
                out
            })
            .collect();
        let len = self.grid.len();
        let occupied: Vec<u32> = kept.iter().map(|&(v, _)| v).collect();
        let set = VoxelSet::from_indices(len, &occupied);
        let skin = with_skin.then(|| {
            let mut s = VoxelSet::new(len);
            for &(v, is_skin) in &kept {
                if is_skin {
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

    /// For each camera, the voxels it removed that would be kept without its vote.
    pub fn blame(
        &self,
        masks: &[CameraMasks<'_>],
        config: &CarveConfig,
    ) -> Result<Vec<Blame>, CarveError> {
        self.check_masks(masks)?;
        let k = config.max_rejections;
        let n = self.cameras.len();
        let per_block: Vec<Vec<(usize, u32)>> = (0..self.tables.block_count())
            .into_par_iter()
            .filter(|&b| {
                self.block_views(b) >= config.min_views
                    && self.block_rejections(b, masks, config.outside) <= k + 1
            })
            .map(|b| {
                let mut out = Vec::new();
                for offset in self.tables.block_range(b) {
                    if self.voxel_rejections(offset, masks, config.outside, k + 2) != k + 1
                        || self.voxel_views(offset) < config.min_views
                    {
                        continue;
                    }
                    for (c, m) in masks.iter().enumerate() {
                        let px = self.tables.pixel_of_offset(c, offset);
                        let rejected = if px == OUTSIDE {
                            config.outside == OutsidePolicy::Reject
                        } else {
                            m.carve.bytes()[px as usize] == 0
                        };
                        if rejected {
                            out.push((c, self.tables.linear(offset)));
                        }
                    }
                }
                out
            })
            .collect();
        let mut blame: Vec<Blame> = self
            .cameras
            .iter()
            .map(|c| Blame {
                camera: c.name.clone(),
                removed: 0,
                voxels: Vec::new(),
            })
            .collect();
        for (c, v) in per_block.into_iter().flatten() {
            if c < n {
                blame[c].voxels.push(v);
            }
        }
        for b in &mut blame {
            b.removed = b.voxels.len();
        }
        Ok(blame)
    }

    /// The hull re-projected into camera `c`: every pixel covered by a kept voxel's footprint
    /// (the bounding box of its 8 projected corners).
    pub fn reproject(&self, hull: &Hull, c: usize) -> Mask {
        let cam = &self.cameras[c];
        let [w, h] = cam.image_size_px;
        let (w, h) = (w as usize, h as usize);
        let mut bytes = vec![0u8; w * h];
        let half = self.grid.voxel_cm / 2.0;
        for &v in &hull.occupied {
            let centre = self.grid.center_of_index(v as usize);
            let mut lo = glam::DVec2::splat(f64::INFINITY);
            let mut hi = glam::DVec2::splat(f64::NEG_INFINITY);
            let mut in_front = true;
            for corner in 0..8 {
                let d = glam::DVec3::new(
                    if corner & 1 == 0 { -half } else { half },
                    if corner & 2 == 0 { -half } else { half },
                    if corner & 4 == 0 { -half } else { half },
                );
                let (px, depth) = cam.project_with_depth(centre + d);
                in_front &= depth > 0.0;
                lo = lo.min(px);
                hi = hi.max(px);
            }
            if !in_front {
                continue;
            }
            let x0 = lo.x.floor().max(0.0) as usize;
            let y0 = lo.y.floor().max(0.0) as usize;
            let x1 = (hi.x.floor().min(w as f64 - 1.0)) as isize;
            let y1 = (hi.y.floor().min(h as f64 - 1.0)) as isize;
            for y in y0 as isize..=y1 {
                for x in x0 as isize..=x1 {
                    bytes[y as usize * w + x as usize] = 1;
                }
            }
        }
        Mask::from_bytes(w, h, bytes).unwrap_or_else(|| Mask::empty(w, h))
    }

    /// Share of camera `c`'s silhouette covered by the re-projected hull.
    pub fn coverage(&self, hull: &Hull, c: usize, silhouette: &Mask) -> f64 {
        let re = self.reproject(hull, c);
        let (mut inside, mut total) = (0usize, 0usize);
        for (s, r) in silhouette.bytes().iter().zip(re.bytes()) {
            if *s != 0 {
                total += 1;
                inside += usize::from(*r != 0);
            }
        }
        if total == 0 {
            0.0
        } else {
            inside as f64 / total as f64
        }
    }
}
