//! Which skin test the cutter runs: the fixed YCbCr box of [`SkinKey`], or a statistical
//! chroma model learned from the recording ([`GaussianSkin`], learned by
//! [`super::learn_skin_model`]).
//!
//! Colours are BT.601 full-range YCbCr in 8-bit levels, computed from RGB exactly as the
//! per-pixel pass does (8-bit fixed-point coefficients), so a model learned from pixels
//! accepts exactly the pixels it was measured on.
//!
//! [`SkinKey`]: super::SkinKey

use serde::{Deserialize, Serialize};

use super::SilhouetteError;
use super::config::invalid;

/// The skin test of a [`super::SilhouetteConfig`]; in the project file
/// `{"kind": "box"}` or `{"kind": "gaussian", "mean": [cb, cr], "cov": [[..], [..]],
/// "max_mahalanobis": d, "y_min": y}`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SkinModel {
    /// The box of the config's `skin` settings ([`super::SkinKey`]): the starting default,
    /// needs nothing from the recording.
    /// (A struct variant with no fields, so that a field given with it is refused.)
    Box {},
    /// A Gaussian in (Cb, Cr) learned from marked pixels.
    Gaussian(GaussianSkin),
}

/// Skin as a Gaussian in the (Cb, Cr) plane: a pixel is skin when its luma is at least
/// `y_min` and its chroma lies within `max_mahalanobis` of `mean` in the metric of `cov`
/// (`d^2 = (c - mean)^T cov^-1 (c - mean)`, bounds inclusive). Unlike the box, the ellipse
/// follows the recording's skin and light: it is tilted and as narrow as the skin's own
/// spread, so a beige wall just beside skin in chroma can fall outside it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussianSkin {
    /// Mean `[Cb, Cr]` of the skin, 8-bit levels.
    pub mean: [f64; 2],
    /// Covariance of `[Cb, Cr]`, levels^2: symmetric, positive definite.
    pub cov: [[f64; 2]; 2],
    /// Largest Mahalanobis distance that is still skin (dimensionless; for a Gaussian, 3
    /// keeps `1 - exp(-3^2 / 2)` = 98.9 % of it).
    pub max_mahalanobis: f64,
    /// Luma floor, 8-bit levels: darker pixels are never skin (their chroma is mostly
    /// noise). Default the box's 48 (see [`super::SkinKey::default`]).
    #[serde(default = "default_y_min")]
    pub y_min: f64,
}

impl Default for SkinModel {
    /// The box: it needs nothing from the recording.
    fn default() -> Self {
        SkinModel::Box {}
    }
}

fn default_y_min() -> f64 {
    super::SkinKey::default().y_min
}

impl GaussianSkin {
    /// The inverse covariance as `[a, b, c]` with `d^2 = a x^2 + 2 b x y + c y^2`, or `None`
    /// when the covariance is not positive definite.
    pub fn precision(&self) -> Option<[f64; 3]> {
        let [[a, b], [_, c]] = self.cov;
        let det = a * c - b * b;
        (a > 0.0 && c > 0.0 && det > 0.0 && det.is_finite()).then(|| [c / det, -b / det, a / det])
    }

    /// Mahalanobis distance of a chroma `[Cb, Cr]` (levels) from the mean; infinite when the
    /// covariance is unusable.
    pub fn mahalanobis(&self, chroma: [f64; 2]) -> f64 {
        let Some([a, b, c]) = self.precision() else {
            return f64::INFINITY;
        };
        let (x, y) = (chroma[0] - self.mean[0], chroma[1] - self.mean[1]);
        (a * x * x + 2.0 * b * x * y + c * y * y).max(0.0).sqrt()
    }

    fn validate(&self) -> Result<(), SilhouetteError> {
        for (name, v) in [
            ("skin_model.mean", self.mean[0]),
            ("skin_model.mean", self.mean[1]),
            ("skin_model.y_min", self.y_min),
        ] {
            if !(0.0..=255.0).contains(&v) {
                return Err(invalid(name, format!("{v}; give a level in 0..=255")));
            }
        }
        let [[a, b], [b2, c]] = self.cov;
        if ![a, b, b2, c].iter().all(|v| v.is_finite()) {
            return Err(invalid(
                "skin_model.cov",
                format!("{:?}; give finite numbers (levels^2)", self.cov),
            ));
        }
        // The file holds decimal text: allow the last digits of a round trip to differ.
        if (b - b2).abs() > 1e-9 * (a.abs() + c.abs()) {
            return Err(invalid(
                "skin_model.cov",
                format!(
                    "{:?}, not symmetric; make cov[0][1] equal cov[1][0]",
                    self.cov
                ),
            ));
        }
        if self.precision().is_none() {
            return Err(invalid(
                "skin_model.cov",
                format!(
                    "{:?}, not positive definite (needs cov[0][0] > 0, cov[1][1] > 0 and a positive determinant); learn the model again from more, varied skin pixels",
                    self.cov
                ),
            ));
        }
        if !(self.max_mahalanobis > 0.0 && self.max_mahalanobis.is_finite()) {
            return Err(invalid(
                "skin_model.max_mahalanobis",
                format!(
                    "{}; give a finite distance > 0 (3 is typical)",
                    self.max_mahalanobis
                ),
            ));
        }
        Ok(())
    }
}

impl SkinModel {
    /// Checks a Gaussian's numbers (the box is checked with the `skin` settings).
    pub fn validate(&self) -> Result<(), SilhouetteError> {
        match self {
            SkinModel::Box {} => Ok(()),
            SkinModel::Gaussian(g) => g.validate(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gaussian() -> GaussianSkin {
        GaussianSkin {
            mean: [110.0, 150.0],
            cov: [[9.0, 3.0], [3.0, 16.0]],
            max_mahalanobis: 3.0,
            y_min: 40.0,
        }
    }

    #[test]
    fn models_read_from_the_project_file_with_errors_that_name_the_problem() {
        let parse = |text: &str| serde_json::from_str::<SkinModel>(text);
        assert!(matches!(parse(r#"{"kind": "box"}"#), Ok(SkinModel::Box {})));
        let text = r#"{"kind": "gaussian", "mean": [110, 150], "cov": [[9, 3], [3, 16]],
                      "max_mahalanobis": 3, "y_min": 40}"#;
        assert!(matches!(parse(text), Ok(SkinModel::Gaussian(g)) if g == gaussian()));
        let Ok(json) = serde_json::to_string(&SkinModel::Gaussian(gaussian())) else {
            panic!("serialise")
        };
        assert!(matches!(parse(&json), Ok(SkinModel::Gaussian(g)) if g == gaussian()));
        // The luma floor may be left out.
        let Ok(SkinModel::Gaussian(g)) = parse(
            r#"{"kind": "gaussian", "mean": [110, 150], "cov": [[9, 3], [3, 16]], "max_mahalanobis": 3}"#,
        ) else {
            panic!("y_min defaulted")
        };
        assert_eq!(g.y_min, default_y_min());
        let message = |text: &str| parse(text).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(message(r#"{"kind": "histogram"}"#).contains("unknown variant `histogram`"));
        assert!(
            message(r#"{"kind": "gaussian", "mean": [110, 150], "max_mahalanobis": 3}"#)
                .contains("missing field `cov`")
        );
        assert!(message(r#"{"kind": "box", "cb_min": 3}"#).contains("unknown field `cb_min`"));
        assert!(
            message(
                r#"{"kind": "gaussian", "mean": [110, 150], "cov": [[9, 3], [3, 16]], "max_mahalanobis": 3, "sigma": 2}"#
            )
            .contains("unknown field `sigma`")
        );
    }

    #[test]
    fn validation_refuses_unusable_gaussians() {
        assert!(SkinModel::Gaussian(gaussian()).validate().is_ok());
        let field = |g: GaussianSkin| match SkinModel::Gaussian(g).validate() {
            Err(SilhouetteError::InvalidConfig { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        let mut g = gaussian();
        g.cov = [[9.0, 3.0], [2.0, 16.0]];
        assert_eq!(field(g), "skin_model.cov");
        g.cov = [[9.0, 12.0], [12.0, 16.0]];
        assert_eq!(field(g), "skin_model.cov");
        g = gaussian();
        g.max_mahalanobis = 0.0;
        assert_eq!(field(g), "skin_model.max_mahalanobis");
        g = gaussian();
        g.mean = [300.0, 150.0];
        assert_eq!(field(g), "skin_model.mean");
    }

    #[test]
    fn mahalanobis_follows_the_covariance() {
        let g = GaussianSkin {
            mean: [100.0, 150.0],
            cov: [[4.0, 0.0], [0.0, 25.0]],
            max_mahalanobis: 3.0,
            y_min: 48.0,
        };
        approx::assert_relative_eq!(g.mahalanobis([104.0, 150.0]), 2.0, epsilon = 1e-12);
        approx::assert_relative_eq!(g.mahalanobis([100.0, 140.0]), 2.0, epsilon = 1e-12);
    }
}
