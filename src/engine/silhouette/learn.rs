//! Learning a skin model from pixels the user marks: boxes on skin and, optionally, boxes
//! on background, on one or several images of the recording ([`learn_skin_model`],
//! [`learn_skin_model_from`]).
//!
//! The model is a Gaussian in (Cb, Cr) ([`GaussianSkin`]): the mean and covariance of the
//! marked skin's chroma (after one round that drops outliers: hair, nipples, a shadow's
//! edge inside the box), a luma floor under the marked skin, and a Mahalanobis threshold.
//! Without background marks the threshold is [`DEFAULT_MAX_MAHALANOBIS`]; with them it is
//! pulled in to reject [`BACKGROUND_REJECTED_TARGET`] of the marked background, but never so
//! far that less than [`MIN_SKIN_KEPT`] of the marked skin stays in. The rates reported are
//! those of the final test, run exactly as the cutter runs it.
//!
//! Image conventions: pixels, origin top-left, y down; a box is `x, y, w, h` in px.

use std::fmt;
use std::str::FromStr;

use image::RgbImage;

use super::pass::{SkinTest, ycbcr256};
use super::{GaussianSkin, SkinKey, SkinModel};

/// Threshold without background marks: a 2-D Gaussian keeps `1 - exp(-3^2 / 2)` = 98.9 %
/// of its samples within 3 (its squared distance is chi-square with 2 degrees of freedom).
pub const DEFAULT_MAX_MAHALANOBIS: f64 = 3.0;
/// Share of the marked background the threshold aims to reject: a wall in skin-like chroma
/// covers far more pixels than the arms, so 1 % of it accepted is already comparable to a
/// forearm in the skin mask before the clean-up.
pub const BACKGROUND_REJECTED_TARGET: f64 = 0.99;
/// Share of the marked skin the threshold keeps at least, even when that accepts background:
/// below it the arms fall apart into specks that the clean-up removes.
pub const MIN_SKIN_KEPT: f64 = 0.9;
/// Outliers of the first fit (beyond this distance) are dropped before the second: 3 keeps
/// 98.9 % of a Gaussian while a dark nipple or hair in the box is far outside.
const TRIM_MAHALANOBIS: f64 = 3.0;
/// Added to each chroma variance, levels^2: the 8-bit rounding of R, G and B moves Cb and Cr
/// by up to ~0.6 level, and a colour is never known better than about one level (a uniform
/// synthetic patch would otherwise give a singular covariance).
const MIN_VARIANCE_LEVELS2: f64 = 1.0;
/// A covariance (3 numbers) from fewer pixels than this is mostly noise; a hand at arm's
/// length is hundreds.
pub const MIN_SKIN_PIXELS: usize = 30;
/// Luma floor range, levels: the learned floor sits under the darkest 1 % of the marked
/// skin, but not above the box's 48 (which holds for skin of every complexion under the
/// box's reasoning, [`SkinKey::default`]) nor below 16, where 8-bit chroma is mostly noise.
const LEARNED_Y_MIN_RANGE: (f64, f64) = (16.0, 48.0);
/// The learned luma floor is this quantile of the marked skin's luma.
const Y_MIN_QUANTILE: f64 = 0.01;

/// A box of pixels, `x, y` its top-left corner, `w, h` its size (px).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

impl PixelRect {
    /// The box spanned by two corners (in either order), px; empty when they coincide.
    pub fn from_corners(a: [u32; 2], b: [u32; 2]) -> Self {
        Self {
            x: a[0].min(b[0]),
            y: a[1].min(b[1]),
            w: a[0].abs_diff(b[0]),
            h: a[1].abs_diff(b[1]),
        }
    }

    fn fits(&self, image: &RgbImage) -> bool {
        u64::from(self.x) + u64::from(self.w) <= u64::from(image.width())
            && u64::from(self.y) + u64::from(self.h) <= u64::from(image.height())
    }

    fn pixels<'a>(&self, image: &'a RgbImage) -> impl Iterator<Item = [u8; 3]> + 'a {
        let r = *self;
        (r.y..r.y + r.h).flat_map(move |y| (r.x..r.x + r.w).map(move |x| image.get_pixel(x, y).0))
    }
}

impl fmt::Display for PixelRect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{},{},{}", self.x, self.y, self.w, self.h)
    }
}

impl FromStr for PixelRect {
    type Err = String;

    /// `X,Y,W,H` in px.
    fn from_str(s: &str) -> Result<Self, String> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let numbers: Result<Vec<u32>, _> = parts.iter().map(|p| p.parse::<u32>()).collect();
        match numbers.as_deref() {
            Ok(&[x, y, w, h]) if w > 0 && h > 0 => Ok(Self { x, y, w, h }),
            Ok(&[_, _, _, _]) => Err(format!("'{s}' has a zero width or height")),
            _ => Err(format!(
                "'{s}' is not a box X,Y,W,H (four whole numbers of pixels, e.g. 560,330,60,90)"
            )),
        }
    }
}

/// One image and the boxes marked on it.
#[derive(Clone, Copy, Debug)]
pub struct MarkedImage<'a> {
    pub image: &'a RgbImage,
    pub skin: &'a [PixelRect],
    pub background: &'a [PixelRect],
}

/// How a skin test does on the marked pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkinRates {
    /// Share of the marked skin pixels the test accepts.
    pub skin_kept: f64,
    /// Share of the marked background pixels it rejects; `None` without background marks.
    pub background_rejected: Option<f64>,
}

/// A learned model and how it does on the pixels it was learned from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LearnedSkin {
    pub model: GaussianSkin,
    pub rates: SkinRates,
    /// Marked pixels: skin, background.
    pub pixels: [usize; 2],
}

#[derive(Debug, thiserror::Error)]
pub enum SkinLearnError {
    #[error("no box on skin was given; mark at least one box that holds only skin")]
    NoSkinBox,
    #[error(
        "the box {rect} (x,y,w,h) is not inside the {}x{} px image; give a box within it",
        .image_px[0], .image_px[1]
    )]
    BoxOutside {
        rect: PixelRect,
        /// Width and height of the image.
        image_px: [u32; 2],
    },
    #[error(
        "only {got} of the marked skin pixels are bright enough to have a colour (need {need}); mark a larger box on lit skin"
    )]
    TooFewSkinPixels { got: usize, need: usize },
}

/// Learns a Gaussian skin model from boxes on one image (see the module doc).
pub fn learn_skin_model(
    image: &RgbImage,
    skin_rects: &[PixelRect],
    background_rects: &[PixelRect],
) -> Result<LearnedSkin, SkinLearnError> {
    learn_skin_model_from(&[MarkedImage {
        image,
        skin: skin_rects,
        background: background_rects,
    }])
}

/// Learns a Gaussian skin model from boxes on several images (several cameras or frames of
/// one recording): their pixels are pooled.
pub fn learn_skin_model_from(marked: &[MarkedImage]) -> Result<LearnedSkin, SkinLearnError> {
    let (skin, background) = samples(marked)?;
    if skin.is_empty() {
        return Err(SkinLearnError::NoSkinBox);
    }
    let mut luma: Vec<f64> = skin.iter().map(|&[r, g, b]| ycbcr(r, g, b)[0]).collect();
    let (lo, hi) = LEARNED_Y_MIN_RANGE;
    let y_min = quantile(&mut luma, Y_MIN_QUANTILE).clamp(lo, hi);
    let lit: Vec<[f64; 2]> = skin
        .iter()
        .map(|&[r, g, b]| ycbcr(r, g, b))
        .filter(|c| c[0] >= y_min)
        .map(|c| [c[1], c[2]])
        .collect();
    if lit.len() < MIN_SKIN_PIXELS {
        return Err(SkinLearnError::TooFewSkinPixels {
            got: lit.len(),
            need: MIN_SKIN_PIXELS,
        });
    }
    let first = fit(&lit, y_min);
    let kept: Vec<[f64; 2]> = lit
        .iter()
        .copied()
        .filter(|&c| first.mahalanobis(c) <= TRIM_MAHALANOBIS)
        .collect();
    let mut model = if kept.len() >= MIN_SKIN_PIXELS {
        fit(&kept, y_min)
    } else {
        first
    };
    model.max_mahalanobis = threshold(&model, &skin, &background);
    let rates = skin_rates(&SkinKey::default(), &SkinModel::Gaussian(model), marked)?;
    Ok(LearnedSkin {
        model,
        rates,
        pixels: [skin.len(), background.len()],
    })
}

/// How the skin test of `key` and `model` (as in a [`super::SilhouetteConfig`]) does on the
/// marked pixels.
pub fn skin_rates(
    key: &SkinKey,
    model: &SkinModel,
    marked: &[MarkedImage],
) -> Result<SkinRates, SkinLearnError> {
    let (skin, background) = samples(marked)?;
    let test = SkinTest::with_model(key, model);
    let accepted = |px: &[[u8; 3]]| {
        px.iter()
            .filter(|&&[r, g, b]| test.is_skin(r, g, b))
            .count()
    };
    let share = |n: usize, of: usize| if of == 0 { 0.0 } else { n as f64 / of as f64 };
    Ok(SkinRates {
        skin_kept: share(accepted(&skin), skin.len()),
        background_rejected: (!background.is_empty())
            .then(|| 1.0 - share(accepted(&background), background.len())),
    })
}

/// The marked skin and background pixels, every box checked to lie inside its image.
type Samples = (Vec<[u8; 3]>, Vec<[u8; 3]>);

fn samples(marked: &[MarkedImage]) -> Result<Samples, SkinLearnError> {
    let (mut skin, mut background) = (Vec::new(), Vec::new());
    for m in marked {
        for (rects, out) in [(m.skin, &mut skin), (m.background, &mut background)] {
            for rect in rects {
                if !rect.fits(m.image) {
                    return Err(SkinLearnError::BoxOutside {
                        rect: *rect,
                        image_px: [m.image.width(), m.image.height()],
                    });
                }
                out.extend(rect.pixels(m.image));
            }
        }
    }
    Ok((skin, background))
}

/// `[Y, Cb, Cr]` in levels, as the pass computes them.
fn ycbcr(r: u8, g: u8, b: u8) -> [f64; 3] {
    let (y, cb, cr) = ycbcr256(r, g, b);
    [
        f64::from(y) / 256.0,
        f64::from(cb) / 256.0 + 128.0,
        f64::from(cr) / 256.0 + 128.0,
    ]
}

/// Mean and covariance (plus the rounding floor) of chroma samples.
fn fit(chroma: &[[f64; 2]], y_min: f64) -> GaussianSkin {
    let n = chroma.len().max(1) as f64;
    let mean = [0, 1].map(|k| chroma.iter().map(|c| c[k]).sum::<f64>() / n);
    let mut cov = [[0.0; 2]; 2];
    for c in chroma {
        let d = [c[0] - mean[0], c[1] - mean[1]];
        for (i, row) in cov.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += d[i] * d[j] / n;
            }
        }
    }
    cov[0][0] += MIN_VARIANCE_LEVELS2;
    cov[1][1] += MIN_VARIANCE_LEVELS2;
    GaussianSkin {
        mean,
        cov,
        max_mahalanobis: DEFAULT_MAX_MAHALANOBIS,
        y_min,
    }
}

/// The Mahalanobis threshold (see the module doc). Pixels under the luma floor count as
/// infinitely far: no threshold accepts them.
fn threshold(model: &GaussianSkin, skin: &[[u8; 3]], background: &[[u8; 3]]) -> f64 {
    if background.is_empty() {
        return DEFAULT_MAX_MAHALANOBIS;
    }
    let distances = |px: &[[u8; 3]]| -> Vec<f64> {
        px.iter()
            .map(|&[r, g, b]| {
                let [y, cb, cr] = ycbcr(r, g, b);
                if y < model.y_min {
                    f64::INFINITY
                } else {
                    model.mahalanobis([cb, cr])
                }
            })
            .collect()
    };
    let mut bg = distances(background);
    let mut sk = distances(skin);
    // The nearest background pixels beyond the target share: a threshold just under the
    // (1 - target) quantile accepts at most that share.
    let reject_at = quantile(&mut bg, 1.0 - BACKGROUND_REJECTED_TARGET);
    let keep_at = quantile(&mut sk, MIN_SKIN_KEPT);
    let t = (reject_at * (1.0 - 1e-9)).min(DEFAULT_MAX_MAHALANOBIS);
    // Inclusive, and past the f32 rounding of the pass, so the quantile's pixel stays in.
    if keep_at.is_finite() {
        t.max(keep_at * (1.0 + 1e-6))
    } else {
        t
    }
}

/// The `p`-quantile (lower, by sorting) of `values`; `0` for none.
fn quantile(values: &mut [f64], p: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let k = ((p * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1;
    values[k]
}

#[cfg(test)]
mod tests;
