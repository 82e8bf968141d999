//! Silhouettes: cut the person, or its bare skin, out of each camera image (paper 2.2, 5.2).
//!
//! Four modes ([`SilhouetteMode`]): the background difference (per-pixel RGB distance to a
//! background image above a threshold), a skin-colour key (a YCbCr box), both combined
//! (skin AND foreground), which is how the paper's experiment cuts out the arms against its
//! blue studio, and the backdrop key (distance to a plain backdrop's colour, measured on the
//! image border: no background image, [`estimate_backdrop`]). The background is a background image, or the per-pixel median of frames
//! ([`median_background`]). The threshold defaults to a multiple of the noise measured in
//! the image itself ([`Threshold::Auto`], [`estimate_noise`]); the shadow-aware distance
//! ([`DistanceMetric::ShadowAware`]) keeps shadows and highlights out of the foreground.
//! The skin key is the box or a Gaussian learned from marked pixels of the recording
//! ([`SkinModel`], [`learn_skin_model`]). Raw masks are cleaned by an opening, a closing and
//! the removal of small blobs ([`CleanupConfig`], [`clean_up`]).
//!
//! Image conventions: pixels, origin top-left, y down; RGB 8-bit; distances and colour
//! bounds in 8-bit levels. Output [`Mask`]s are one byte per pixel, row-major.
//!
//! Speed: the per-pixel pass is integer code over bands of rows in parallel (squared
//! distances against a squared threshold, fixed-point YCbCr); the default clean-up
//! (radius 1) runs on the mask bytes; the two masks of [`SilhouetteCutter::masks`] are
//! cleaned in parallel.

mod backdrop;
mod cleanup;
mod config;
mod learn;
mod median;
mod noise;
mod pass;
mod skin_model;
#[cfg(test)]
mod tests;

use image::RgbImage;

use crate::engine::mask::Mask;

pub use backdrop::{
    BACKDROP_BORDER_PX, BACKDROP_FLOOR_LEVELS, BACKDROP_SPREAD_MULTIPLE_EUCLIDEAN,
    BACKDROP_SPREAD_MULTIPLE_MAX_CHANNEL, BORDER_STRETCHES, BackdropEstimate, estimate_backdrop,
};
pub use cleanup::clean_up;
pub use config::{
    CleanupConfig, DifferenceConfig, DistanceMetric, ShadowConfig, SilhouetteConfig,
    SilhouetteMode, SilhouetteOverrides, SkinKey, Threshold,
};
pub use learn::{
    BACKGROUND_REJECTED_TARGET, DEFAULT_MAX_MAHALANOBIS, LearnedSkin, MIN_SKIN_KEPT,
    MIN_SKIN_PIXELS, MarkedImage, PixelRect, SkinLearnError, SkinRates, learn_skin_model,
    learn_skin_model_from, skin_rates,
};
pub use median::median_background;
pub use noise::{
    AUTO_FLOOR_LEVELS, AUTO_SIGMA_MULTIPLE_EUCLIDEAN, AUTO_SIGMA_MULTIPLE_MAX_CHANNEL,
    NOISE_ROW_STEP, NoiseEstimate, estimate_noise,
};
pub use skin_model::{GaussianSkin, SkinModel};

use pass::{DiffTest, SkinTest};

#[derive(Debug, thiserror::Error)]
pub enum SilhouetteError {
    #[error(
        "the image is {}x{} px but the background is {}x{} px; use a background taken by the same camera at the same resolution",
        .image_px[0], .image_px[1], .background_px[0], .background_px[1]
    )]
    SizeMismatch {
        /// Width and height of the image.
        image_px: [u32; 2],
        /// Width and height of the background.
        background_px: [u32; 2],
    },
    #[error("the {what} image is empty (0 pixels); check that its file was found and decoded")]
    EmptyImage {
        /// Which image: "frame", "background", ...
        what: &'static str,
    },
    #[error(
        "silhouette mode {mode:?} needs a background image; give the camera's background image, build one from frames with median_background, or use mode \"skin\""
    )]
    BackgroundMissing { mode: SilhouetteMode },
    #[error(
        "a median background needs at least one frame (better 10 or more, with the person moving); pass the camera's frames"
    )]
    NoFrames,
    #[error(
        "frame {index} is {}x{} px but frame 0 is {}x{} px; a median background takes the frames of one camera only",
        .frame_px[0], .frame_px[1], .first_px[0], .first_px[1]
    )]
    FrameSizeMismatch {
        /// Position of the offending frame in the slice.
        index: usize,
        frame_px: [u32; 2],
        first_px: [u32; 2],
    },
    #[error("silhouette setting {field} is {reason}")]
    InvalidConfig {
        /// Path of the setting, e.g. "skin.cb_min".
        field: &'static str,
        reason: String,
    },
    #[error("the image is {width}x{height} px, 2^32 pixels or more; scale it down")]
    ImageTooLarge { width: u32, height: u32 },
}

/// Both masks of one image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SilhouetteMasks {
    /// Background difference: the whole person (and anything else new in the scene).
    pub foreground: Mask,
    /// Skin colour AND foreground, cleaned, then cut to the cleaned foreground, so
    /// `skin` is always inside `foreground`: foreground-but-not-skin is what may hide skin
    /// (torso, clothes, an occluder).
    pub skin: Mask,
}

/// The silhouette cutter of one camera: a config and, for the modes that need it, the
/// background image. `Sync`: cut the cameras of a frame in parallel (`par_iter`), each call
/// also runs its per-pixel pass over bands of rows in parallel.
#[derive(Clone, Debug)]
pub struct SilhouetteCutter {
    config: SilhouetteConfig,
    background: Option<RgbImage>,
    skin: SkinTest,
    /// Pixels whose background is unknown (1): never seen free of the person while the
    /// background was estimated from the sequence (`voxarm background`). The person covered
    /// them in every frame sampled, so they count as foreground whatever the difference says;
    /// their skin label comes from the skin key alone. Stored as their indices: a few
    /// percent of the image, visited alone.
    unknown: Option<Vec<u32>>,
    /// Pixels whose background the skin key accepts, with `difference.skin_on_skin` on
    /// ([`DifferenceConfig::skin_on_skin`]): a skin pixel there is foreground. Their indices,
    /// like `unknown`; none without a background.
    skin_plate: Vec<u32>,
}

impl SilhouetteCutter {
    /// Checks the config and that the mode has the background it needs.
    pub fn new(
        config: SilhouetteConfig,
        background: Option<RgbImage>,
    ) -> Result<Self, SilhouetteError> {
        config.validate()?;
        match &background {
            Some(bg) => check_image(bg, "background")?,
            None if config.mode.needs_background() => {
                return Err(SilhouetteError::BackgroundMissing { mode: config.mode });
            }
            None => {}
        }
        let skin = SkinTest::with_model(&config.skin, &config.skin_model);
        let skin_plate = skin_plate(&config, skin, background.as_ref());
        Ok(Self {
            skin,
            config,
            background,
            unknown: None,
            skin_plate,
        })
    }

    /// This cutter with the background's unknown pixels (see the field); a mask of another
    /// size than the background is an error.
    pub fn with_unknown(mut self, unknown: Option<&Mask>) -> Result<Self, SilhouetteError> {
        if let (Some(u), Some(bg)) = (unknown, &self.background)
            && (u.width() != bg.width() as usize || u.height() != bg.height() as usize)
        {
            return Err(SilhouetteError::SizeMismatch {
                image_px: [u.width() as u32, u.height() as u32],
                background_px: [bg.width(), bg.height()],
            });
        }
        // Masks are under 2^32 px (checked where they are made): the indices fit u32.
        self.unknown = unknown.filter(|u| !u.is_empty()).map(|u| {
            u.bytes()
                .iter()
                .enumerate()
                .filter(|&(_, &b)| b != 0)
                .map(|(i, _)| i as u32)
                .collect()
        });
        Ok(self)
    }

    /// What the difference cannot see, filled in after it: skin in front of a skin-coloured
    /// background, then the background's unknown pixels.
    fn fill_plate_gaps(&self, image: &RgbImage, fg: &mut [u8], mut skin: Option<&mut [u8]>) {
        self.fill_skin_on_skin(image, fg, skin.as_deref_mut());
        self.fill_unknown(image, fg, skin);
    }

    /// Sets the pixels of skin in front of a skin-coloured background to foreground and skin.
    fn fill_skin_on_skin(&self, image: &RgbImage, fg: &mut [u8], mut skin: Option<&mut [u8]>) {
        let rgb = image.as_raw();
        for &i in &self.skin_plate {
            let i = i as usize;
            let Some(p) = rgb.get(3 * i..3 * i + 3) else {
                continue;
            };
            if self.skin.is_skin(p[0], p[1], p[2]) {
                if let Some(f) = fg.get_mut(i) {
                    *f = 1;
                }
                if let Some(s) = skin.as_deref_mut().and_then(|s| s.get_mut(i)) {
                    *s = 1;
                }
            }
        }
    }

    /// Sets the unknown pixels to foreground, and their skin label to the skin key's.
    fn fill_unknown(&self, image: &RgbImage, fg: &mut [u8], mut skin: Option<&mut [u8]>) {
        let Some(unknown) = &self.unknown else {
            return;
        };
        let rgb = image.as_raw();
        for &i in unknown {
            let i = i as usize;
            if let Some(f) = fg.get_mut(i) {
                *f = 1;
            }
            if let (Some(skin), Some(p)) = (skin.as_deref_mut(), rgb.get(3 * i..3 * i + 3))
                && let Some(s) = skin.get_mut(i)
            {
                *s = u8::from(self.skin.is_skin(p[0], p[1], p[2]));
            }
        }
    }

    pub fn config(&self) -> &SilhouetteConfig {
        &self.config
    }

    /// Takes new settings, keeping the background (and its unknown pixels): a threshold or
    /// skin edit costs no image load. Fails like [`Self::new`] when the settings are invalid
    /// or the new mode needs a background this cutter does not have (then build a new one).
    pub fn reconfigure(&mut self, config: SilhouetteConfig) -> Result<(), SilhouetteError> {
        config.validate()?;
        if self.background.is_none() && config.mode.needs_background() {
            return Err(SilhouetteError::BackgroundMissing { mode: config.mode });
        }
        self.skin = SkinTest::with_model(&config.skin, &config.skin_model);
        // A threshold or clean-up edit leaves the plate's skin pixels as they were.
        let old = &self.config;
        if config.skin != old.skin
            || config.skin_model != old.skin_model
            || config.difference.skin_on_skin != old.difference.skin_on_skin
        {
            self.skin_plate = skin_plate(&config, self.skin, self.background.as_ref());
        }
        self.config = config;
        Ok(())
    }

    pub fn background(&self) -> Option<&RgbImage> {
        self.background.as_ref()
    }

    /// The difference threshold (levels) used for this image: the configured one, or for
    /// [`Threshold::Auto`] the one from this image's noise (backdrop mode: from its border's
    /// spread).
    pub fn threshold_levels(&self, image: &RgbImage) -> Result<f64, SilhouetteError> {
        if self.config.mode == SilhouetteMode::Backdrop {
            check_image(image, "frame")?;
            let d = &self.config.difference;
            let backdrop = backdrop::backdrop_of(image, d.metric);
            return Ok(backdrop.threshold_levels(d.threshold, d.metric));
        }
        let background = self.background_for(image)?;
        Ok(self.threshold_with(image, background))
    }

    /// Foreground and skin masks of an image (needs a background, whatever the mode but the
    /// backdrop key, whose foreground is its key).
    pub fn masks(&self, image: &RgbImage) -> Result<SilhouetteMasks, SilhouetteError> {
        if self.config.mode == SilhouetteMode::Backdrop {
            return self.backdrop_masks(image);
        }
        let background = self.background_for(image)?;
        let diff = self.diff_test(image, background);
        let (w, h) = (image.width() as usize, image.height() as usize);
        let (mut fg, mut skin) =
            pass::both(image.as_raw(), background.as_raw(), w, h, diff, self.skin);
        self.fill_plate_gaps(image, &mut fg, Some(&mut skin));
        let (fg, mut skin) = rayon::join(|| self.clean(fg, image), || self.clean(skin, image));
        // Both are 0/1 bytes.
        for (s, &f) in skin.iter_mut().zip(&fg) {
            *s &= f;
        }
        Ok(SilhouetteMasks {
            foreground: to_mask(image, fg)?,
            skin: to_mask(image, skin)?,
        })
    }

    /// The cleaned mask of the configured mode: the foreground, the raw skin key, skin AND
    /// foreground, or the backdrop key.
    pub fn mask(&self, image: &RgbImage) -> Result<Mask, SilhouetteError> {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let bytes = match self.config.mode {
            SilhouetteMode::Skin => {
                check_image(image, "frame")?;
                pass::skin(image.as_raw(), w, h, self.skin)
            }
            SilhouetteMode::Difference => {
                let background = self.background_for(image)?;
                let test = self.diff_test(image, background);
                let mut fg = pass::difference(image.as_raw(), background.as_raw(), w, h, test);
                self.fill_plate_gaps(image, &mut fg, None);
                fg
            }
            SilhouetteMode::SkinAndForeground => {
                let background = self.background_for(image)?;
                let test = self.diff_test(image, background);
                let (mut fg, mut skin) =
                    pass::both(image.as_raw(), background.as_raw(), w, h, test, self.skin);
                self.fill_plate_gaps(image, &mut fg, Some(&mut skin));
                skin
            }
            SilhouetteMode::Backdrop => {
                check_image(image, "frame")?;
                self.backdrop_key(image)
            }
        };
        to_mask(image, self.clean(bytes, image))
    }

    /// The backdrop key of a checked image, raw: foreground where the pixel is far from the
    /// colour of the image's border.
    fn backdrop_key(&self, image: &RgbImage) -> Vec<u8> {
        let d = &self.config.difference;
        let backdrop = backdrop::backdrop_of(image, d.metric);
        let levels = backdrop.threshold_levels(d.threshold, d.metric);
        let test = backdrop::KeyTest::new(backdrop.colour, d.metric, levels);
        let (w, h) = (image.width() as usize, image.height() as usize);
        backdrop::key(image.as_raw(), w, h, &test)
    }

    /// [`Self::masks`] in backdrop mode: the key is the foreground, skin is cut to it.
    fn backdrop_masks(&self, image: &RgbImage) -> Result<SilhouetteMasks, SilhouetteError> {
        check_image(image, "frame")?;
        let (w, h) = (image.width() as usize, image.height() as usize);
        let (fg, skin) = rayon::join(
            || self.clean(self.backdrop_key(image), image),
            || self.clean(pass::skin(image.as_raw(), w, h, self.skin), image),
        );
        let skin = skin.iter().zip(&fg).map(|(&s, &f)| s & f).collect();
        Ok(SilhouetteMasks {
            foreground: to_mask(image, fg)?,
            skin: to_mask(image, skin)?,
        })
    }

    fn background_for(&self, image: &RgbImage) -> Result<&RgbImage, SilhouetteError> {
        let Some(background) = &self.background else {
            return Err(SilhouetteError::BackgroundMissing {
                mode: self.config.mode,
            });
        };
        check_pair(image, background)?;
        Ok(background)
    }

    fn threshold_with(&self, image: &RgbImage, background: &RgbImage) -> f64 {
        match self.config.difference.threshold {
            Threshold::Levels(t) => t,
            Threshold::Auto => noise::noise_of(image, background)
                .auto_threshold_levels(self.config.difference.metric),
        }
    }

    fn diff_test(&self, image: &RgbImage, background: &RgbImage) -> DiffTest {
        DiffTest::new(
            self.config.difference.metric,
            self.threshold_with(image, background),
        )
        .with_shadow(&self.config.difference.shadow)
    }

    fn clean(&self, bytes: Vec<u8>, image: &RgbImage) -> Vec<u8> {
        let (w, h) = (image.width() as usize, image.height() as usize);
        cleanup::clean_bytes(bytes, w, h, &self.config.cleanup)
    }
}

/// The background pixels the key takes for skin, when the config asks for skin on skin.
fn skin_plate(config: &SilhouetteConfig, key: SkinTest, background: Option<&RgbImage>) -> Vec<u32> {
    let Some(bg) = background.filter(|_| config.difference.skin_on_skin) else {
        return Vec::new();
    };
    let (w, h) = (bg.width() as usize, bg.height() as usize);
    // Checked images are under 2^32 px (check_image): the indices fit u32.
    pass::skin(bg.as_raw(), w, h, key)
        .iter()
        .enumerate()
        .filter(|&(_, &b)| b != 0)
        .map(|(i, _)| i as u32)
        .collect()
}

/// Non-empty, and under 2^32 px (the blob labelling keeps run coordinates in u32).
fn check_image(image: &RgbImage, what: &'static str) -> Result<(), SilhouetteError> {
    let (width, height) = image.dimensions();
    if width == 0 || height == 0 {
        return Err(SilhouetteError::EmptyImage { what });
    }
    if u64::from(width) * u64::from(height) >= 1 << 32 {
        return Err(SilhouetteError::ImageTooLarge { width, height });
    }
    Ok(())
}

/// Both images usable and of one size.
fn check_pair(image: &RgbImage, background: &RgbImage) -> Result<(), SilhouetteError> {
    check_image(image, "frame")?;
    check_image(background, "background")?;
    if image.dimensions() != background.dimensions() {
        return Err(SilhouetteError::SizeMismatch {
            image_px: [image.width(), image.height()],
            background_px: [background.width(), background.height()],
        });
    }
    Ok(())
}

fn to_mask(image: &RgbImage, bytes: Vec<u8>) -> Result<Mask, SilhouetteError> {
    let (width, height) = image.dimensions();
    Mask::from_bytes(width as usize, height as usize, bytes)
        .ok_or(SilhouetteError::ImageTooLarge { width, height })
}
