//! Settings of the silhouette cutter, as stored in the project file.
//!
//! A project keeps one shared [`SilhouetteConfig`] and, per camera, a [`SilhouetteOverrides`]
//! whose `Some` fields replace the shared values ([`SilhouetteConfig::with_overrides`]).

use serde::{Deserialize, Serialize};

use super::SilhouetteError;
use super::skin_model::SkinModel;

/// Which pixels a silhouette holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SilhouetteMode {
    /// Pixels that differ from the background image by more than the threshold (paper 2.2):
    /// the whole person, plus anything else that is not in the background.
    Difference,
    /// Pixels of skin colour ([`SkinKey`]); needs no background.
    Skin,
    /// Skin colour AND different from the background: the bare arms, hands and face, as the
    /// paper's experiment cuts them (5.2). A skin-coloured patch of the room stays out.
    #[default]
    SkinAndForeground,
    /// Pixels far from the colour of a plain black, blue or green backdrop, measured on the
    /// image's border (`super::backdrop`); the difference settings' metric and threshold
    /// apply, an automatic threshold coming from the border's spread. Needs no background.
    Backdrop,
}

impl SilhouetteMode {
    pub fn needs_background(self) -> bool {
        matches!(self, Self::Difference | Self::SkinAndForeground)
    }
}

/// Distance between a pixel and its background pixel, in 8-bit levels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistanceMetric {
    /// `sqrt(dr^2 + dg^2 + db^2)`: uses all three channels, so it sees a small change of
    /// every channel (a dark object against a dark floor) best.
    #[default]
    Euclidean,
    /// `max(|dr|, |dg|, |db|)`: a change of one channel counts fully.
    MaxChannel,
    /// The Euclidean distance, minus what a change of light explains (Horprasert, Harwood &
    /// Davis 1999): a pixel `I` that the Euclidean test calls foreground stays background
    /// when it is its background colour `B` scaled, `I ~ alpha B`, with the brightness
    /// distortion `alpha = (I . B) / (B . B)` in `[alpha_low, alpha_high]` ([`ShadowConfig`]:
    /// darker is a shadow, slightly brighter a highlight) and the chromaticity distortion
    /// `CD = |I - alpha B|` within the same threshold. A differently coloured object, or one
    /// much darker or brighter than the background, is still foreground.
    ShadowAware,
}

/// The brightness range of [`DistanceMetric::ShadowAware`] that counts as a change of light.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShadowConfig {
    /// Darkest shadow, as a fraction of the background's brightness (`alpha >= alpha_low`).
    pub alpha_low: f64,
    /// Brightest highlight (`alpha <= alpha_high`).
    pub alpha_high: f64,
}

impl Default for ShadowConfig {
    /// `alpha_low = 0.4`: a cast shadow takes away the direct light and leaves the ambient
    /// (light scattered by the walls, ceiling and floor), which in a lit room is 30 to 50 %
    /// of the total (the studio renders 0.38 ambient under its key and fill), so a shadow
    /// keeps about 0.4 of the surface's brightness or more (softer shadows, several lamps:
    /// 0.5-0.8). Lower would take a dark grey object in front of a light grey wall for a
    /// shadow (the method's blind spot: an achromatic object darker than the background by
    /// a factor above `alpha_low` is lost). `alpha_high = 1.25`: highlights are exposure or
    /// gain drift and a lamp turned up, a few tens of percent; far brighter, same-chroma
    /// pixels are mostly a white garment over a grey background, which must stay foreground.
    /// The chromaticity distortion needs no setting of its own: it is compared with the
    /// difference threshold ([`Threshold::Auto`] from the measured noise). `CD` is in levels
    /// and its noise is the part of the sensor noise perpendicular to `B` (2 of the 3
    /// channels' degrees of freedom, `P(CD > 5.5 s) = exp(-5.5^2 / 2) ~ 3e-7`), the same at
    /// every brightness; as a chroma angle, the tolerance `t / |I|` widens as the pixel
    /// darkens, which is the normalisation by brightness the noise asks for.
    fn default() -> Self {
        Self {
            alpha_low: 0.4,
            alpha_high: 1.25,
        }
    }
}

/// Binarisation threshold of the background difference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Threshold {
    /// From the image's own noise: the sensor noise sigma is estimated robustly from the
    /// difference image ([`super::estimate_noise`]) and the threshold is put where noise
    /// alone crosses it at about one pixel in a million
    /// ([`super::AUTO_SIGMA_MULTIPLE_EUCLIDEAN`], [`super::AUTO_SIGMA_MULTIPLE_MAX_CHANNEL`]),
    /// but never below [`super::AUTO_FLOOR_LEVELS`].
    #[default]
    Auto,
    /// A fixed threshold in 8-bit levels of the chosen [`DistanceMetric`]; a pixel whose
    /// distance is strictly greater is foreground.
    Levels(f64),
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DifferenceConfig {
    pub metric: DistanceMetric,
    pub threshold: Threshold,
    /// What counts as a shadow or highlight with [`DistanceMetric::ShadowAware`].
    pub shadow: ShadowConfig,
    /// Skin in front of a skin-coloured background is foreground: where the skin key accepts
    /// the background pixel itself, the difference cannot tell bare skin from it, so a pixel
    /// the key also takes for skin counts as foreground whatever the difference says. For
    /// backgrounds estimated from the take (`voxarm background` turns it on), off otherwise
    /// (see [`DifferenceConfig::default`]).
    pub skin_on_skin: bool,
}

impl Default for DifferenceConfig {
    /// Euclidean distance (all three channels add up, so a low-contrast object is seen
    /// sooner than with the max), threshold from the measured noise ([`Threshold::Auto`]):
    /// the noise differs between cameras and sessions, a fixed number would not follow it.
    ///
    /// `skin_on_skin` off: in a shot of the empty scene a skin-coloured pixel is the room's
    /// own surface (beige wall, wood, a lit beige floor whose noise crosses the key's edge),
    /// which would show as foreground wherever it is seen. A background estimated from the
    /// take holds the person's own colour wherever they stood for most of it (the README's
    /// real take: 4-5 % of each plate is skin-coloured, the man's spot), so their bare chest
    /// in front of it differs by nothing and the masks get holes exactly where the body is,
    /// while the key still sees skin there: `voxarm background` turns it on. A backdrop with
    /// no skin-coloured pixel (blue, green, the studio's) is not affected either way.
    fn default() -> Self {
        Self {
            metric: DistanceMetric::Euclidean,
            threshold: Threshold::Auto,
            shadow: ShadowConfig::default(),
            skin_on_skin: false,
        }
    }
}

/// Skin-colour key: a box in the BT.601 full-range YCbCr space (the JPEG one:
/// `Y = 0.299 R + 0.587 G + 0.114 B`, `Cb = 128 + 0.564 (B - Y)`, `Cr = 128 + 0.713 (R - Y)`,
/// all in 8-bit levels), plus a minimum luma. A pixel is skin when
/// `Y >= y_min`, `cb_min <= Cb <= cb_max` and `cr_min <= Cr <= cr_max` (bounds inclusive).
/// The test runs in integers with 8-bit fixed-point coefficients (`77 R + 150 G + 29 B`, ...);
/// the rounding of the coefficients moves a colour by less than one level.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SkinKey {
    pub y_min: f64,
    pub cb_min: f64,
    pub cb_max: f64,
    pub cr_min: f64,
    pub cr_max: f64,
}

impl Default for SkinKey {
    /// Chai & Ngan's skin box (Cb 77..127, Cr 133..173, found to hold skin of every
    /// complexion under white light), with its two edges next to the grey axis (128, 128)
    /// pulled back: Cb <= 122 and Cr >= 137 keep 6 and 9 levels away from neutral, where any
    /// dim, slightly warm object lands (dark hair, brown wood or cardboard, shadows). Chroma
    /// of a diffuse surface shrinks towards neutral in proportion to its brightness, so the
    /// luma floor goes with it: light skin (Cr - 128 ~ 0.19 Y) reaches Cr 137 at Y ~ 47, hence
    /// `y_min = 48`; dark hair (Y below ~30 even in full light) stays out too, and skin lit
    /// by the ambient light alone (Y ~ 60, Cr ~ 140 at the usual 0.4 ambient) stays in. The blue
    /// backdrop (Cb > 150, Cr < 120) and green or grey clothes (Cr < 130) are far outside.
    /// Very dark skin in dim light can fall under the luma floor: lower `y_min` and `cr_min`
    /// for that camera.
    fn default() -> Self {
        Self {
            y_min: 48.0,
            cb_min: 77.0,
            cb_max: 122.0,
            cr_min: 137.0,
            cr_max: 173.0,
        }
    }
}

/// Morphological clean-up of a raw mask: open, then close, then drop small blobs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CleanupConfig {
    /// Radius (px) of the square structuring element, `(2 r + 1)^2` pixels, of the opening
    /// (removes specks and hairline bridges) and the closing (fills pinholes and cracks);
    /// 0 disables both.
    pub radius_px: u8,
    /// Connected blobs (8-connected) with fewer pixels are dropped; 0 disables.
    pub min_area_px: u32,
}

impl Default for CleanupConfig {
    /// Radius 1: a 3 x 3 opening removes every isolated noise pixel and pair, while a
    /// forearm (~8 cm: ~18 px wide at 3.5 m with an 800 px focal length) loses nothing but its corner
    /// pixels; larger radii start to eat fingers and wrists. Min area 50 px: about a 7 x 7
    /// patch, far below a hand (~10 x 10 cm, ~500 px at that scale), far above clusters of
    /// noise pixels that survived the opening.
    fn default() -> Self {
        Self {
            radius_px: 1,
            min_area_px: 50,
        }
    }
}

/// Everything the silhouette cutter of one camera needs to know.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SilhouetteConfig {
    /// Default [`SilhouetteMode::SkinAndForeground`]: the paper's arm experiment.
    pub mode: SilhouetteMode,
    /// Background difference: Euclidean distance, automatic threshold.
    pub difference: DifferenceConfig,
    /// Skin key: the narrowed Chai & Ngan YCbCr box (see [`SkinKey::default`]).
    pub skin: SkinKey,
    /// Which skin test runs: the box of `skin` (the default), or a chroma model learned from
    /// the recording ([`SkinModel::Gaussian`], [`super::learn_skin_model`]).
    pub skin_model: SkinModel,
    /// Open + close with radius 1, drop blobs under 50 px (see [`CleanupConfig::default`]).
    pub cleanup: CleanupConfig,
}

/// Per-camera replacements for fields of the shared [`SilhouetteConfig`]; `None` keeps the
/// shared value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SilhouetteOverrides {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<SilhouetteMode>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub metric: Option<DistanceMetric>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threshold: Option<Threshold>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shadow: Option<ShadowConfig>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skin: Option<SkinKey>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skin_model: Option<SkinModel>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cleanup: Option<CleanupConfig>,
}

impl SilhouetteConfig {
    /// This config with a camera's overrides applied.
    #[must_use]
    pub fn with_overrides(&self, overrides: &SilhouetteOverrides) -> Self {
        Self {
            mode: overrides.mode.unwrap_or(self.mode),
            difference: DifferenceConfig {
                metric: overrides.metric.unwrap_or(self.difference.metric),
                threshold: overrides.threshold.unwrap_or(self.difference.threshold),
                shadow: overrides.shadow.unwrap_or(self.difference.shadow),
                skin_on_skin: self.difference.skin_on_skin,
            },
            skin: overrides.skin.unwrap_or(self.skin),
            skin_model: overrides.skin_model.unwrap_or(self.skin_model),
            cleanup: overrides.cleanup.unwrap_or(self.cleanup),
        }
    }

    /// Checks every number (finite, in range, min <= max).
    pub fn validate(&self) -> Result<(), SilhouetteError> {
        if let Threshold::Levels(t) = self.difference.threshold
            && !(t.is_finite() && t >= 0.0)
        {
            return Err(invalid(
                "difference.threshold",
                format!("{t} levels; give a finite number >= 0, or \"auto\""),
            ));
        }
        let shadow = &self.difference.shadow;
        if !(shadow.alpha_low > 0.0 && shadow.alpha_low <= 1.0) {
            return Err(invalid(
                "difference.shadow.alpha_low",
                format!(
                    "{}; give the darkest shadow as a fraction of the background's brightness, in (0, 1]",
                    shadow.alpha_low
                ),
            ));
        }
        if !(shadow.alpha_high >= 1.0 && shadow.alpha_high.is_finite()) {
            return Err(invalid(
                "difference.shadow.alpha_high",
                format!(
                    "{}; give the brightest highlight as a multiple of the background's brightness, finite and >= 1",
                    shadow.alpha_high
                ),
            ));
        }
        self.skin_model.validate()?;
        let k = &self.skin;
        let in_range = |name: &'static str, v: f64| {
            if (0.0..=255.0).contains(&v) {
                Ok(())
            } else {
                Err(invalid(name, format!("{v}; give a level in 0..=255")))
            }
        };
        in_range("skin.y_min", k.y_min)?;
        for (lo_name, lo, hi_name, hi) in [
            ("skin.cb_min", k.cb_min, "skin.cb_max", k.cb_max),
            ("skin.cr_min", k.cr_min, "skin.cr_max", k.cr_max),
        ] {
            in_range(lo_name, lo)?;
            in_range(hi_name, hi)?;
            if lo > hi {
                return Err(invalid(
                    lo_name,
                    format!("{lo} is above {hi_name} = {hi}; swap them"),
                ));
            }
        }
        Ok(())
    }
}

pub(super) fn invalid(field: &'static str, reason: String) -> SilhouetteError {
    SilhouetteError::InvalidConfig { field, reason }
}
