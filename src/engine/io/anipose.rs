//! The calibration TOML that Anipose (aniposelib `CameraGroup.dump`) and Pose2Sim write:
//!
//! ```toml
//! [cam_0]
//! name = "front"
//! size = [ 1920, 1080 ]                       # width, height in px (floats accepted)
//! matrix = [ [ 1000.0, 0.0, 959.5 ], [ 0.0, 1000.0, 539.5 ], [ 0.0, 0.0, 1.0 ] ]
//! distortions = [ -0.1, 0.01, 0.0, 0.0, 0.0 ] # k1 k2 p1 p2 [k3], OpenCV's order
//! rotation = [ 0.1, -0.2, 0.3 ]               # Rodrigues vector (a 3x3 matrix is read too)
//! translation = [ 100.0, 20.0, 3000.0 ]       # in the unit of the calibration board
//! fisheye = false                             # optional; true is refused
//!
//! [metadata]                                  # optional, ignored
//! adjusted = false
//! error = 0.0
//! ```
//! Every other top-level table is a camera, in file order; its `name` defaults to the table's
//! key. Unknown keys in a camera table are ignored. The translation's unit is whatever the
//! board was measured in: Anipose configurations usually give the square size in mm,
//! Pose2Sim works in metres; the caller names it. Pixels, rotation and distortion follow
//! OpenCV ([`super::foreign`]): first pixel centre at (0, 0), `point_in_camera = R
//! point_in_world + t`.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::foreign::{self, ForeignCamera, OpenCvDistortion};
use super::{At, ImportError, WorldUnit};

/// The one top-level table that is not a camera.
pub const METADATA: &str = "metadata";

/// Parses an Anipose / Pose2Sim calibration (`path` is only used in messages).
pub fn parse(text: &str, path: &Path) -> Result<Vec<ForeignCamera>, ImportError> {
    let line_of = |offset: usize| At(Some(line_at(text, offset)));
    let root = DeTable::parse(text).map_err(|e| ImportError::Syntax {
        path: path.to_path_buf(),
        at: At(e.span().map(|s| line_at(text, s.start))),
        message: format!("not valid TOML: {}; fix the file there", e.message().trim()),
    })?;
    let mut entries: Vec<_> = root.get_ref().iter().collect();
    entries.sort_by_key(|(k, _)| k.span().start);
    let mut cameras = Vec::new();
    for (key, value) in entries {
        let at = line_of(key.span().start);
        let DeValue::Table(table) = value.get_ref() else {
            return Err(ImportError::Syntax {
                path: path.to_path_buf(),
                at,
                message: format!(
                    "top-level key '{}' is not a camera table; put it under [{METADATA}] or remove it",
                    key.get_ref()
                ),
            });
        };
        if key.get_ref() == METADATA {
            continue;
        }
        let c = CameraTable {
            key: key.get_ref(),
            table,
            text,
            path,
            at,
        };
        cameras.push(c.camera()?);
    }
    if cameras.is_empty() {
        return Err(ImportError::NoCamerasIn {
            path: path.to_path_buf(),
            hint: "expected one [cam_N] table per camera with name, size, matrix, distortions, rotation and translation",
        });
    }
    Ok(cameras)
}

/// 1-based line of a byte offset.
fn line_at(text: &str, offset: usize) -> usize {
    let before = text.get(..offset.min(text.len())).unwrap_or(text);
    before.bytes().filter(|b| *b == b'\n').count() + 1
}

struct CameraTable<'a> {
    key: &'a str,
    table: &'a DeTable<'a>,
    text: &'a str,
    path: &'a Path,
    at: At,
}

impl<'a> CameraTable<'a> {
    fn get(&self, field: &str) -> Option<&'a Spanned<DeValue<'a>>> {
        self.table.get(field)
    }

    fn require(&self, field: &str) -> Result<&'a Spanned<DeValue<'a>>, ImportError> {
        self.get(field).ok_or_else(|| ImportError::MissingField {
            path: self.path.to_path_buf(),
            at: self.at,
            camera: self.key.to_string(),
            field: field.to_string(),
        })
    }

    fn bad(
        &self,
        field: &str,
        value: &Spanned<DeValue<'_>>,
        problem: impl Into<String>,
    ) -> ImportError {
        ImportError::BadField {
            path: self.path.to_path_buf(),
            at: At(Some(line_at(self.text, value.span().start))),
            camera: self.key.to_string(),
            field: field.to_string(),
            problem: problem.into(),
        }
    }

    fn number(&self, field: &str, value: &Spanned<DeValue<'_>>) -> Result<f64, ImportError> {
        let v = match value.get_ref() {
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(|v| v as f64),
            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
            other => {
                return Err(self.bad(
                    field,
                    value,
                    format!("expected a number, found a {}", other.type_str()),
                ));
            }
        };
        match v {
            Some(v) if v.is_finite() => Ok(v),
            _ => Err(self.bad(
                field,
                value,
                "is not a finite number; the calibration is broken there",
            )),
        }
    }

    /// A list of numbers of one of the lengths `lens`.
    fn numbers(
        &self,
        field: &str,
        value: &Spanned<DeValue<'_>>,
        lens: &[usize],
    ) -> Result<Vec<f64>, ImportError> {
        let DeValue::Array(items) = value.get_ref() else {
            return Err(self.bad(field, value, "expected a list of numbers [ ... ]"));
        };
        if !lens.contains(&items.len()) {
            let want: Vec<String> = lens.iter().map(ToString::to_string).collect();
            return Err(self.bad(
                field,
                value,
                format!(
                    "needs {} numbers, found {}; write all of them",
                    want.join(" or "),
                    items.len()
                ),
            ));
        }
        items.iter().map(|v| self.number(field, v)).collect()
    }

    /// Three rows of three numbers.
    fn matrix3(&self, field: &str, value: &Spanned<DeValue<'_>>) -> Result<[f64; 9], ImportError> {
        let shape = "must be 3 rows of 3 numbers, [ [ a, b, c ], [ d, e, f ], [ g, h, i ] ]";
        let DeValue::Array(rows) = value.get_ref() else {
            return Err(self.bad(field, value, shape));
        };
        if rows.len() != 3 {
            return Err(self.bad(field, value, shape));
        }
        let mut out = [0.0; 9];
        for (r, row) in rows.iter().enumerate() {
            if !matches!(row.get_ref(), DeValue::Array(_)) {
                return Err(self.bad(field, row, shape));
            }
            let values = self.numbers(field, row, &[3])?;
            out[3 * r..3 * r + 3].copy_from_slice(&values);
        }
        Ok(out)
    }

    fn size(&self) -> Result<[u32; 2], ImportError> {
        let value = self.require("size")?;
        let v = self.numbers("size", value, &[2])?;
        let mut px = [0; 2];
        for (slot, v) in px.iter_mut().zip(v) {
            if !(v >= 1.0 && v <= f64::from(u32::MAX) && v.fract() == 0.0) {
                return Err(self.bad(
                    "size",
                    value,
                    format!("{v} is not a positive whole number of pixels"),
                ));
            }
            *slot = v as u32;
        }
        Ok(px)
    }

    fn rotation(&self) -> Result<Matrix3<f64>, ImportError> {
        let value = self.require("rotation")?;
        let is_matrix = matches!(value.get_ref(), DeValue::Array(rows)
            if rows.iter().all(|r| matches!(r.get_ref(), DeValue::Array(_))) && !rows.is_empty());
        if is_matrix {
            let r = Matrix3::from_row_slice(&self.matrix3("rotation", value)?);
            foreign::check_rotation(&r).map_err(|p| self.bad("rotation", value, p))?;
            return Ok(r);
        }
        let v = self.numbers("rotation", value, &[3])?;
        let r = foreign::rotation_from_rodrigues(&Vector3::from_column_slice(&v));
        // A huge vector overflows to NaN.
        foreign::check_rotation(&r).map_err(|p| self.bad("rotation", value, p))?;
        Ok(r)
    }

    fn camera(&self) -> Result<ForeignCamera, ImportError> {
        let name = match self.get("name") {
            Some(v) => match v.get_ref() {
                DeValue::String(s) if !s.is_empty() => s.to_string(),
                _ => return Err(self.bad("name", v, "must be a non-empty text in quotes")),
            },
            None => self.key.to_string(),
        };
        if let Some(v) = self.get("fisheye") {
            match v.get_ref() {
                DeValue::Boolean(false) => {}
                DeValue::Boolean(true) => {
                    return Err(self.bad(
                        "fisheye",
                        v,
                        "the fisheye model is not voxarm's radial k1, k2 model; calibrate this camera with the pinhole model",
                    ));
                }
                _ => return Err(self.bad("fisheye", v, "must be true or false")),
            }
        }
        let image_size_px = self.size()?;
        let matrix = self.require("matrix")?;
        let k = foreign::check_k(&self.matrix3("matrix", matrix)?)
            .map_err(|p| self.bad("matrix", matrix, p))?;
        let distortions = self.require("distortions")?;
        let coeffs = self.numbers("distortions", distortions, &[4, 5, 8, 12, 14])?;
        let distortion = OpenCvDistortion::from_coefficients(&coeffs)
            .map_err(|p| self.bad("distortions", distortions, p))?;
        let rotation = self.rotation()?;
        let t = self.numbers("translation", self.require("translation")?, &[3])?;
        Ok(ForeignCamera {
            name,
            line: self.at.0,
            image_size_px: Some(image_size_px),
            k,
            distortion,
            camera_from_world_rotation: rotation,
            camera_from_world_translation: Vector3::from_column_slice(&t),
        })
    }
}

/// The cameras as Anipose / Pose2Sim TOML (tables `cam_0`, `cam_1`, ...; the unit is named
/// in a comment). Every camera must have an image size.
pub fn write(cameras: &[ForeignCamera], unit: WorldUnit) -> String {
    let list = |v: &[f64]| {
        let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        format!("[ {} ]", items.join(", "))
    };
    let mut out = format!(
        "# Camera calibration (Anipose / Pose2Sim layout) written by voxarm; translation in {}.\n",
        unit.symbol()
    );
    for (i, cam) in cameras.iter().enumerate() {
        let [w, h] = cam.image_size_px.unwrap_or([0, 0]);
        let rows: Vec<String> = (0..3)
            .map(|r| list(&[cam.k[(r, 0)], cam.k[(r, 1)], cam.k[(r, 2)]]))
            .collect();
        let rvec = foreign::rodrigues_from_rotation(&cam.camera_from_world_rotation);
        let t = &cam.camera_from_world_translation;
        let _ = write!(
            out,
            "\n[cam_{i}]\nname = {}\nsize = [ {w}, {h} ]\nmatrix = [ {} ]\ndistortions = {}\nrotation = {}\ntranslation = {}\n",
            toml_string(&cam.name),
            rows.join(", "),
            list(&cam.distortion.first_five()),
            list(&[rvec.x, rvec.y, rvec.z]),
            list(&[t.x, t.y, t.z]),
        );
    }
    out.push_str("\n[metadata]\nadjusted = false\nerror = 0.0\n");
    out
}

/// A TOML basic string: quotes and backslashes escaped, control characters as `\uXXXX`.
fn toml_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests;
