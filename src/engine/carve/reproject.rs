//! The hull seen from a camera again: its re-projection and how much of a silhouette it covers
//! (the per-camera check that the carve kept what the camera saw).

use super::{Carver, Hull};
use crate::engine::mask::Mask;

impl Carver {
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
