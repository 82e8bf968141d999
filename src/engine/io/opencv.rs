//! OpenCV-style calibration files: the YAML that `cv::FileStorage` writes (`%YAML:1.0`,
//! `!!opencv-matrix` with rows, cols, dt, data) and its JSON twin, several cameras per file.
//!
//! Layout (voxarm writes it, and reads it in either syntax):
//! ```yaml
//! %YAML:1.0
//! ---
//! front:                          # one mapping per camera, keyed by its name
//!    image_width: 640
//!    image_height: 480
//!    camera_matrix: !!opencv-matrix
//!       rows: 3
//!       cols: 3
//!       dt: d
//!       data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]
//!    dist_coeffs: !!opencv-matrix  # k1 k2 p1 p2 k3 (4, 5, 8, 12 or 14 values)
//!       rows: 1
//!       cols: 5
//!       dt: d
//!       data: [ -0.1, 0.01, 0., 0., 0. ]
//!    R: !!opencv-matrix            # camera_from_world rotation (or rvec: Rodrigues 3-vector)
//!       ...
//!    t: !!opencv-matrix            # camera_from_world translation, 3x1, in the file's unit
//!       ...
//! ```
//! In JSON a matrix is `{"type_id": "opencv-matrix", "rows": 3, "cols": 3, "dt": "d",
//! "data": [...]}`, as FileStorage writes it. Also read: the single-camera layout of OpenCV's
//! calibration sample (the fields at the top level; the camera is named after the file's
//! stem), matrices as plain lists (flat, or one list per row), the aliases in [`K_KEYS`],
//! [`DIST_KEYS`], [`R_KEYS`], [`RVEC_KEYS`], [`T_KEYS`], and `image_size: [w, h]`. Other keys
//! (calibration_time, avg_reprojection_error, ...) are ignored; a missing distortion means
//! none, a missing image size is taken from the project. Conventions (pixel centre at (0, 0),
//! world unit, distortion model) are in [`super::foreign`].

use std::fmt::Write as _;
use std::path::Path;

use super::foreign::ForeignCamera;
use super::{At, ImportError};

mod fields;
pub mod yaml;

/// Names of the camera matrix (3x3).
pub const K_KEYS: &[&str] = &["camera_matrix", "cameraMatrix", "K"];
/// Names of the distortion coefficients.
pub const DIST_KEYS: &[&str] = &["dist_coeffs", "distortion_coefficients", "distCoeffs", "D"];
/// Names of the rotation matrix (3x3, camera from world).
pub const R_KEYS: &[&str] = &["R", "rotation_matrix"];
/// Names of the Rodrigues rotation vector.
pub const RVEC_KEYS: &[&str] = &["rvec", "rotation_vector"];
/// Names of the translation (camera from world).
pub const T_KEYS: &[&str] = &["t", "tvec", "T", "translation"];

/// A parsed value of either syntax: what the camera reader needs from both.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    pub value: Value,
    /// `opencv-matrix` for `!!opencv-matrix` (YAML) or `"type_id": "opencv-matrix"` (JSON).
    pub tag: Option<String>,
    /// 1-based line (YAML only).
    pub line: Option<usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// Any scalar as its text (numbers are parsed where they are used).
    Scalar(String),
    Seq(Vec<Node>),
    /// Entries in file order.
    Map(Vec<(String, Node)>),
}

/// Parses cv::FileStorage YAML (`path` names the file in messages and, for a single-camera
/// file, the camera).
pub fn parse_yaml(text: &str, path: &Path) -> Result<Vec<ForeignCamera>, ImportError> {
    let root = yaml::parse(text, path)?;
    fields::cameras(&root, path)
}

/// Parses the JSON layout (`path` as for [`parse_yaml`]).
pub fn parse_json(text: &str, path: &Path) -> Result<Vec<ForeignCamera>, ImportError> {
    let root: Node = serde_json::from_str(text).map_err(|e| ImportError::Syntax {
        path: path.to_path_buf(),
        at: At(Some(e.line())),
        message: format!("not valid JSON ({e}); fix the file there"),
    })?;
    fields::cameras(&root, path)
}

/// JSON into a [`Node`] tree, keeping the file's key order and refusing duplicate keys
/// (`serde_json::Value` would sort the keys and keep the last duplicate).
impl<'de> serde::Deserialize<'de> for Node {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(NodeVisitor)
    }
}

struct NodeVisitor;

fn untagged(value: Value) -> Node {
    Node {
        value,
        tag: None,
        line: None,
    }
}

impl<'de> serde::de::Visitor<'de> for NodeVisitor {
    type Value = Node;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E>(self, v: bool) -> Result<Node, E> {
        Ok(untagged(Value::Scalar(v.to_string())))
    }

    fn visit_i64<E>(self, v: i64) -> Result<Node, E> {
        Ok(untagged(Value::Scalar(v.to_string())))
    }

    fn visit_u64<E>(self, v: u64) -> Result<Node, E> {
        Ok(untagged(Value::Scalar(v.to_string())))
    }

    fn visit_f64<E>(self, v: f64) -> Result<Node, E> {
        // `{:?}` prints the shortest text that parses back to the same f64.
        Ok(untagged(Value::Scalar(format!("{v:?}"))))
    }

    fn visit_str<E>(self, v: &str) -> Result<Node, E> {
        Ok(untagged(Value::Scalar(v.to_string())))
    }

    fn visit_unit<E>(self) -> Result<Node, E> {
        Ok(untagged(Value::Scalar("null".into())))
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Node, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element::<Node>()? {
            items.push(item);
        }
        Ok(untagged(Value::Seq(items)))
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Node, A::Error> {
        let mut entries: Vec<(String, Node)> = Vec::new();
        let mut tag = None;
        while let Some((key, value)) = map.next_entry::<String, Node>()? {
            if entries.iter().any(|(k, _)| *k == key) {
                return Err(serde::de::Error::custom(format!(
                    "key '{key}' appears twice in one object; keep one"
                )));
            }
            if key == "type_id"
                && let Value::Scalar(t) = &value.value
            {
                tag = Some(t.clone());
                continue;
            }
            entries.push((key, value));
        }
        Ok(Node {
            value: Value::Map(entries),
            tag,
            line: None,
        })
    }
}

/// Can `name` be a cv::FileStorage key (letters, digits, `_`, `-`; a letter or `_` first)?
pub fn is_yaml_key(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// The cameras as cv::FileStorage YAML in the layout above. Every name must pass
/// [`is_yaml_key`] (the caller checks).
pub fn write_yaml(cameras: &[ForeignCamera]) -> String {
    let mut out = String::from("%YAML:1.0\n---\n");
    for cam in cameras {
        let _ = writeln!(out, "{}:", cam.name);
        if let Some([w, h]) = cam.image_size_px {
            let _ = writeln!(out, "   image_width: {w}\n   image_height: {h}");
        }
        for (key, rows, cols, data) in matrices(cam) {
            let data: Vec<String> = data.iter().map(|v| opencv_real(*v)).collect();
            let _ = writeln!(
                out,
                "   {key}: !!opencv-matrix\n      rows: {rows}\n      cols: {cols}\n      dt: d\n      data: [ {} ]",
                data.join(", ")
            );
        }
    }
    out
}

/// The cameras as JSON in the layout above (any camera name).
pub fn write_json(cameras: &[ForeignCamera]) -> String {
    let mut out = String::from("{\n");
    for (i, cam) in cameras.iter().enumerate() {
        let _ = writeln!(out, "  {}: {{", serde_json::Value::from(cam.name.as_str()));
        if let Some([w, h]) = cam.image_size_px {
            let _ = writeln!(out, "    \"image_width\": {w},\n    \"image_height\": {h},");
        }
        let m = matrices(cam);
        for (j, (key, rows, cols, data)) in m.iter().enumerate() {
            let data: Vec<String> = data.iter().map(|v| format!("{v:?}")).collect();
            let _ = writeln!(
                out,
                "    \"{key}\": {{\"type_id\": \"opencv-matrix\", \"rows\": {rows}, \"cols\": {cols}, \"dt\": \"d\", \"data\": [{}]}}{}",
                data.join(", "),
                if j + 1 < m.len() { "," } else { "" }
            );
        }
        let _ = writeln!(out, "  }}{}", if i + 1 < cameras.len() { "," } else { "" });
    }
    out.push_str("}\n");
    out
}

/// A double as cv::FileStorage writes it: `%.16e` (17 significant digits, enough to read back
/// the same f64) with a signed two-digit exponent, and `0.` for zero.
fn opencv_real(v: f64) -> String {
    if v == 0.0 {
        return if v.is_sign_negative() {
            "-0.".into()
        } else {
            "0.".into()
        };
    }
    let text = format!("{v:.16e}");
    match text.split_once('e') {
        Some((mantissa, exp)) => {
            let exp: i32 = exp.parse().unwrap_or(0);
            let sign = if exp < 0 { '-' } else { '+' };
            format!("{mantissa}e{sign}{:02}", exp.abs())
        }
        None => text,
    }
}

/// The matrices written per camera: key, rows, cols, row-major data.
fn matrices(cam: &ForeignCamera) -> [(&'static str, usize, usize, Vec<f64>); 4] {
    let row_major = |m: &nalgebra::Matrix3<f64>| (0..9).map(|i| m[(i / 3, i % 3)]).collect();
    [
        ("camera_matrix", 3, 3, row_major(&cam.k)),
        ("dist_coeffs", 1, 5, cam.distortion.first_five().to_vec()),
        ("R", 3, 3, row_major(&cam.camera_from_world_rotation)),
        (
            "t",
            3,
            1,
            cam.camera_from_world_translation.iter().copied().collect(),
        ),
    ]
}

/// The camera named by the file when a file holds one camera's fields at the top level.
fn single_camera_name(path: &Path) -> String {
    path.file_stem().map_or_else(
        || "camera".to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

#[cfg(test)]
mod tests;
