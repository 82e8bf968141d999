//! A clean plate (the empty scene) estimated from the sequence itself, for footage without a
//! shot of the empty room.
//!
//! The per-pixel median of frames ([`crate::engine::silhouette::median_background`]) is the
//! room wherever the room shows in more than half of them; where the person stays (a torso
//! that barely moves during a take of arm motions), the median keeps a ghost of the person,
//! the background difference then misses the person there and the hull gets holes.
//!
//! [`FramePipeline::clean_plate`] repeats: cut the sampled frames against the current
//! backgrounds, and for each camera `c` carve the hull from *the other cameras only* (a
//! ghost in `c` cannot hide the person from it) and project it into `c`, grown by a margin:
//! that is where the person may be in `c`'s image of that frame. The new background of `c` is,
//! per pixel, the median over the frames where the pixel is outside that region. A pixel
//! inside it in every sampled frame is never seen free: it keeps the previous estimate and is
//! counted ([`CameraPlate::never_free_px`]), so the user knows where the plate is a guess.

use image::RgbImage;
use rayon::prelude::*;

use super::{FramePipeline, PipelineError};
use crate::engine::carve::CameraMasks;
use crate::engine::mask::Mask;
use crate::engine::silhouette::{
    SilhouetteConfig, SilhouetteCutter, SilhouetteError, SilhouetteMode,
};

/// Frames sampled over the sequence. The median's noise falls as 1/sqrt(n) and each
/// pixel needs free frames after the person's region is taken out; 30 frames of 4 cameras at
/// 1088 x 1920 px hold ~750 MB, which bounds it from above.
pub const CLEAN_PLATE_FRAMES: usize = 30;
/// Rounds of carve, exclude, re-estimate. The first round removes most of the ghost; a
/// second one catches what the ghost hid in the first; more rounds change little.
pub const CLEAN_PLATE_ITERATIONS: usize = 2;
/// Pixels added around the projected hull: the person's edge blurs over a few pixels (motion,
/// compression), and a voxel-sized error of the hull is a few pixels in the image.
pub const CLEAN_PLATE_MARGIN_PX: usize = 6;

/// How to estimate the plates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CleanPlateOptions {
    pub frames: usize,
    pub iterations: usize,
    pub margin_px: usize,
}

impl Default for CleanPlateOptions {
    fn default() -> Self {
        Self {
            frames: CLEAN_PLATE_FRAMES,
            iterations: CLEAN_PLATE_ITERATIONS,
            margin_px: CLEAN_PLATE_MARGIN_PX,
        }
    }
}

/// One camera's estimated background.
#[derive(Clone, Debug)]
pub struct CameraPlate {
    pub camera: String,
    pub image: RgbImage,
    /// The pixels never seen free (1), row-major, one byte per pixel.
    pub never_free: Mask,
    /// Pixels covered by the person's possible region in every sampled frame: their colour is
    /// the plain median, which may hold the person.
    pub never_free_px: usize,
    /// Share of the image's pixels that are never free.
    pub never_free_share: f64,
    /// The fewest free frames any other pixel had.
    pub min_free_frames: usize,
}

/// The estimate of every camera.
#[derive(Clone, Debug)]
pub struct CleanPlates {
    pub cameras: Vec<CameraPlate>,
    /// Frame indices sampled.
    pub frames: Vec<usize>,
    /// Frames whose carve failed in a round (an empty silhouette, ...): left out of that
    /// round's exclusion for every camera.
    pub skipped_frames: Vec<usize>,
}

impl FramePipeline {
    /// Estimates every camera's background from the sequence (see the module docs).
    /// `progress(round, rounds)` is called before each round.
    pub fn clean_plate(
        &self,
        options: &CleanPlateOptions,
        mut progress: impl FnMut(usize, usize),
    ) -> Result<CleanPlates, PipelineError> {
        let count = self.frame_count();
        let n = count.min(options.frames.max(1));
        let frames: Vec<usize> = (0..n)
            .map(|i| (i as u128 * count as u128 / n as u128) as usize)
            .collect();
        // Every camera's image of every sampled frame (unusable frames left out).
        let cams = self.project.cameras.len();
        let mut images: Vec<Vec<Option<RgbImage>>> = Vec::with_capacity(frames.len());
        for &f in &frames {
            let row: Vec<Option<RgbImage>> = (0..cams)
                .into_par_iter()
                .map(|c| self.load_image_tolerant(c, f).map(Result::ok))
                .collect::<Result<_, _>>()?;
            images.push(row);
        }
        let mut backgrounds: Vec<RgbImage> = (0..cams)
            .map(|c| {
                let usable: Vec<&RgbImage> = images.iter().filter_map(|r| r[c].as_ref()).collect();
                mode_background(&usable).ok_or_else(|| PipelineError::Silhouette {
                    camera: self.project.cameras[c].name.clone(),
                    source: SilhouetteError::NoFrames,
                })
            })
            .collect::<Result<_, _>>()?;
        let mut never_free = vec![0usize; cams];
        let mut never_masks: Vec<Mask> = backgrounds
            .iter()
            .map(|b| Mask::empty(b.width() as usize, b.height() as usize))
            .collect();
        let mut min_free = vec![0usize; cams];
        let mut skipped = Vec::new();
        for round in 0..options.iterations {
            progress(round, options.iterations);
            let cutters: Vec<SilhouetteCutter> = (0..cams)
                .map(|c| self.difference_cutter(c, backgrounds[c].clone()))
                .collect::<Result<_, _>>()?;
            // covered[c][i]: camera c's possible person region in sampled frame i.
            let mut covered: Vec<Vec<Option<Vec<u8>>>> = vec![Vec::new(); cams];
            skipped.clear();
            for (i, row) in images.iter().enumerate() {
                let masks: Vec<Option<Mask>> = row
                    .par_iter()
                    .zip(&cutters)
                    .map(|(img, cutter)| img.as_ref().and_then(|im| cutter.mask(im).ok()))
                    .collect();
                let regions: Vec<Option<Vec<u8>>> = (0..cams)
                    .into_par_iter()
                    .map(|c| self.person_region(&masks, c, round == 0, options.margin_px))
                    .collect();
                if regions.iter().all(Option::is_none) {
                    skipped.push(frames[i]);
                }
                for (c, r) in regions.into_iter().enumerate() {
                    covered[c].push(r);
                }
            }
            let estimates: Vec<(RgbImage, Mask, usize)> = (0..cams)
                .into_par_iter()
                .map(|c| {
                    let column: Vec<Option<&RgbImage>> =
                        images.iter().map(|r| r[c].as_ref()).collect();
                    free_median(&column, &covered[c], &backgrounds[c])
                })
                .collect();
            for (c, (image, nf, mf)) in estimates.into_iter().enumerate() {
                backgrounds[c] = image;
                never_free[c] = nf.count();
                never_masks[c] = nf;
                min_free[c] = mf;
            }
        }
        let cameras = backgrounds
            .into_iter()
            .zip(never_masks)
            .enumerate()
            .map(|(c, (image, never_free_mask))| {
                let total = f64::from(image.width()) * f64::from(image.height());
                CameraPlate {
                    camera: self.project.cameras[c].name.clone(),
                    never_free_px: never_free[c],
                    never_free: never_free_mask,
                    never_free_share: never_free[c] as f64 / total.max(1.0),
                    min_free_frames: min_free[c],
                    image,
                }
            })
            .collect();
        Ok(CleanPlates {
            cameras,
            frames,
            skipped_frames: skipped,
        })
    }

    /// Camera `c`'s background-difference cutter with the project's settings.
    fn difference_cutter(
        &self,
        c: usize,
        background: RgbImage,
    ) -> Result<SilhouetteCutter, PipelineError> {
        let cam = &self.project.cameras[c];
        let config = SilhouetteConfig {
            mode: SilhouetteMode::Difference,
            ..self.project.silhouette.with_overrides(&cam.silhouette)
        };
        SilhouetteCutter::new(config, Some(background)).map_err(|source| {
            PipelineError::Silhouette {
                camera: cam.name.clone(),
                source,
            }
        })
    }

    /// Where the person may be in camera `c`'s image: the hull of the other cameras' masks,
    /// projected into `c` and grown by `margin_px`. `None` when that hull cannot be carved
    /// (too few other views with a mask).
    fn person_region(
        &self,
        masks: &[Option<Mask>],
        c: usize,
        leave_out: bool,
        margin_px: usize,
    ) -> Option<Vec<u8>> {
        let views: Vec<Option<CameraMasks<'_>>> = masks
            .iter()
            .enumerate()
            .map(|(d, m)| {
                m.as_ref()
                    .filter(|_| !leave_out || d != c)
                    .map(|m| CameraMasks {
                        carve: m,
                        skin: None,
                    })
            })
            .collect();
        let present = views.iter().filter(|v| v.is_some()).count();
        if present < self.project.carve.min_views.max(2) {
            return None;
        }
        let hull = self
            .carver
            .carve_partial(&views, &self.project.carve)
            .ok()?;
        let region = self.carver.reproject(&hull, c);
        Some(dilate(
            region.bytes(),
            region.width(),
            region.height(),
            margin_px,
        ))
    }
}

/// Per pixel and channel, the median over the frames where `covered` leaves the pixel free
/// (a frame without a region, or without an image, is left out); pixels never free keep
/// `previous`. Returns the image, the never-free pixels and the fewest free frames of the rest.
fn free_median(
    frames: &[Option<&RgbImage>],
    covered: &[Option<Vec<u8>>],
    previous: &RgbImage,
) -> (RgbImage, Mask, usize) {
    let (w, h) = previous.dimensions();
    let (w, h) = (w as usize, h as usize);
    let usable: Vec<(&[u8], &[u8])> = frames
        .iter()
        .zip(covered)
        .filter_map(|(f, c)| Some((f.as_ref()?.as_raw().as_slice(), c.as_deref()?)))
        .collect();
    let mut out = previous.as_raw().clone();
    let mut never_bytes = vec![0u8; w * h];
    let stats: Vec<usize> = out
        .par_chunks_mut(w * 3)
        .zip(never_bytes.par_chunks_mut(w))
        .enumerate()
        .map_init(
            || std::array::from_fn::<Vec<u8>, 3, _>(|_| Vec::with_capacity(usable.len())),
            |values, (y, (row, never))| {
                let mut fewest = usize::MAX;
                for x in 0..w {
                    let p = y * w + x;
                    for v in values.iter_mut() {
                        v.clear();
                    }
                    for (frame, region) in &usable {
                        if region[p] == 0 {
                            for (ch, v) in values.iter_mut().enumerate() {
                                v.push(frame[p * 3 + ch]);
                            }
                        }
                    }
                    let free = values[0].len();
                    if free == 0 {
                        never[x] = 1;
                        continue;
                    }
                    fewest = fewest.min(free);
                    for (ch, v) in values.iter_mut().enumerate() {
                        row[x * 3 + ch] = median_of(v);
                    }
                }
                fewest
            },
        )
        .collect();
    let fewest = stats.into_iter().min().unwrap_or(0);
    let fewest = if fewest == usize::MAX { 0 } else { fewest };
    let image = RgbImage::from_raw(w as u32, h as u32, out).unwrap_or_else(|| previous.clone());
    let never = Mask::from_bytes(w, h, never_bytes).unwrap_or_else(|| Mask::empty(w, h));
    (image, never, fewest)
}

/// Two colours closer than this in every channel (8-bit levels) agree: about 3 sigma of a
/// compressed video's noise on a still background (sigma 2-4 levels).
const AGREE_LEVELS: i16 = 12;

/// Per pixel, the colour most frames agree on (within [`AGREE_LEVELS`]), averaged over those
/// frames: the room where it shows in more frames than any one colour of the person does.
/// Unlike the median it needs no majority: a pixel the person covers in 70 % of the frames
/// with a moving, changing body still gets the room's colour from the other 30 %, as long as
/// no single colour of the person holds there longer. `None` without frames or sizes that
/// differ.
fn mode_background(frames: &[&RgbImage]) -> Option<RgbImage> {
    let first = frames.first()?;
    let (w, h) = first.dimensions();
    if frames.iter().any(|f| f.dimensions() != (w, h)) {
        return None;
    }
    let (w, h) = (w as usize, h as usize);
    let raws: Vec<&[u8]> = frames.iter().map(|f| f.as_raw().as_slice()).collect();
    let mut out = vec![0u8; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each_init(
        || vec![[0i16; 3]; raws.len()],
        |values, (y, row)| {
            for x in 0..w {
                let p = (y * w + x) * 3;
                for (v, raw) in values.iter_mut().zip(&raws) {
                    *v = [
                        i16::from(raw[p]),
                        i16::from(raw[p + 1]),
                        i16::from(raw[p + 2]),
                    ];
                }
                let agree = |a: &[i16; 3], b: &[i16; 3]| {
                    (a[0] - b[0]).abs() <= AGREE_LEVELS
                        && (a[1] - b[1]).abs() <= AGREE_LEVELS
                        && (a[2] - b[2]).abs() <= AGREE_LEVELS
                };
                let best = values
                    .iter()
                    .max_by_key(|a| values.iter().filter(|b| agree(a, b)).count())
                    .copied()
                    .unwrap_or_default();
                let (mut sum, mut n) = ([0i32; 3], 0i32);
                for v in values.iter().filter(|v| agree(&best, v)) {
                    for ch in 0..3 {
                        sum[ch] += i32::from(v[ch]);
                    }
                    n += 1;
                }
                for ch in 0..3 {
                    row[x * 3 + ch] = ((sum[ch] + n / 2) / n.max(1)) as u8;
                }
            }
        },
    );
    RgbImage::from_raw(w as u32, h as u32, out)
}

/// The median of a non-empty list (the two middle values averaged, half up).
fn median_of(v: &mut [u8]) -> u8 {
    v.sort_unstable();
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (u16::from(v[n / 2 - 1]) + u16::from(v[n / 2])).div_ceil(2) as u8
    }
}

/// Grows a 0/1 mask by `r` pixels (a square, separable max filter).
fn dilate(bytes: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    if r == 0 || w == 0 || h == 0 {
        return bytes.to_vec();
    }
    let mut rows = vec![0u8; w * h];
    rows.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let line = &bytes[y * w..(y + 1) * w];
        // Running count of set pixels in the window [x - r, x + r].
        let mut count = line[..r.min(w)].iter().filter(|&&b| b != 0).count();
        for x in 0..w {
            if x + r < w && line[x + r] != 0 {
                count += 1;
            }
            if x > r && line[x - r - 1] != 0 {
                count -= 1;
            }
            out[x] = u8::from(count > 0);
        }
    });
    let mut out = vec![0u8; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, line)| {
        let y0 = y.saturating_sub(r);
        let y1 = (y + r).min(h - 1);
        for yy in y0..=y1 {
            let src = &rows[yy * w..(yy + 1) * w];
            for (o, &s) in line.iter_mut().zip(src) {
                *o |= s;
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilate_grows_a_pixel_into_a_square() {
        let (w, h) = (7, 5);
        let mut bytes = vec![0u8; w * h];
        bytes[2 * w + 3] = 1;
        let out = dilate(&bytes, w, h, 1);
        let set: Vec<(usize, usize)> = (0..w * h)
            .filter(|&p| out[p] != 0)
            .map(|p| (p % w, p / w))
            .collect();
        assert_eq!(set.len(), 9);
        assert!(
            set.iter()
                .all(|&(x, y)| (2..=4).contains(&x) && (1..=3).contains(&y))
        );
        // At the border the square is cut, not wrapped.
        let mut corner = vec![0u8; w * h];
        corner[0] = 1;
        assert_eq!(
            dilate(&corner, w, h, 2).iter().filter(|&&b| b != 0).count(),
            9
        );
    }

    #[test]
    fn the_mode_finds_the_room_where_the_person_covers_most_frames() {
        // One pixel over 5 frames: the room (100) shows twice, the person three times in
        // three different colours: the median (150) would be the person, the mode is the room.
        let frames: Vec<RgbImage> = [100u8, 150, 102, 200, 250]
            .iter()
            .map(|&v| RgbImage::from_raw(1, 1, vec![v, v, v]).unwrap())
            .collect();
        let refs: Vec<&RgbImage> = frames.iter().collect();
        let plate = mode_background(&refs).unwrap();
        assert_eq!(plate.as_raw(), &vec![101, 101, 101]);
    }

    #[test]
    fn the_free_median_ignores_covered_frames_and_counts_never_free_pixels() {
        // 3 frames of a 2 x 1 image: pixel 0 shows the room (10) twice and the person (200)
        // once, but the person's frame covers it; pixel 1 is covered in every frame.
        let frame = |a: u8, b: u8| RgbImage::from_raw(2, 1, vec![a, a, a, b, b, b]).unwrap();
        let frames = [frame(10, 50), frame(200, 60), frame(12, 70)];
        let refs: Vec<Option<&RgbImage>> = frames.iter().map(Some).collect();
        let covered = vec![Some(vec![0, 1]), Some(vec![1, 1]), Some(vec![0, 1])];
        let previous = frame(99, 99);
        let (image, never, fewest) = free_median(&refs, &covered, &previous);
        assert_eq!(image.as_raw()[..3], [11, 11, 11], "median of 10 and 12");
        assert_eq!(
            image.as_raw()[3..],
            [99, 99, 99],
            "never free: previous kept"
        );
        assert_eq!((never.bytes(), fewest), (&[0u8, 1][..], 2));
    }
}
