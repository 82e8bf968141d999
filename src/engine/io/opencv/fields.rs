//! Reading cameras out of a parsed OpenCV file (a [`Node`] tree of either syntax): the two
//! layouts, the field names and the checks of [`crate::engine::io::foreign`].

use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use super::{DIST_KEYS, K_KEYS, Node, R_KEYS, RVEC_KEYS, T_KEYS, Value, single_camera_name};
use crate::engine::io::foreign::{self, ForeignCamera, OpenCvDistortion, ROTATION_TOLERANCE};
use crate::engine::io::{At, ImportError};

/// Element types an opencv-matrix's `dt` may name (u8, s8, u16, s16, s32, f32, f64, f16).
const DT_TYPES: &[&str] = &["u", "c", "w", "s", "i", "f", "d", "h"];
/// Every field name that marks a mapping as a camera.
const CAMERA_KEYS: [&[&str]; 5] = [K_KEYS, DIST_KEYS, R_KEYS, RVEC_KEYS, T_KEYS];

/// The cameras of a file: its top level is one camera's fields, or one mapping per camera.
pub(super) fn cameras(root: &Node, path: &Path) -> Result<Vec<ForeignCamera>, ImportError> {
    let Value::Map(entries) = &root.value else {
        return Err(ImportError::Syntax {
            path: path.to_path_buf(),
            at: At(root.line),
            message: "the top level must be a mapping: one mapping per camera, keyed by its name (or one camera's fields)".into(),
        });
    };
    if K_KEYS.iter().any(|k| get(entries, k).is_some()) {
        return Ok(vec![camera(
            &single_camera_name(path),
            entries,
            root.line,
            path,
        )?]);
    }
    let mut out = Vec::new();
    for (name, node) in entries {
        if let Value::Map(fields) = &node.value
            && node.tag.is_none()
            && CAMERA_KEYS
                .iter()
                .flat_map(|keys| keys.iter())
                .any(|k| get(fields, k).is_some())
        {
            out.push(camera(name, fields, node.line, path)?);
        }
    }
    if out.is_empty() {
        return Err(ImportError::NoCamerasIn {
            path: path.to_path_buf(),
            hint: "expected one mapping per camera holding camera_matrix, dist_coeffs, R (or rvec) and t",
        });
    }
    Ok(out)
}

fn get<'a>(entries: &'a [(String, Node)], key: &str) -> Option<&'a Node> {
    entries.iter().find(|(k, _)| k == key).map(|(_, n)| n)
}

/// `camera_matrix (or cameraMatrix, K)`.
fn describe(keys: &[&str]) -> String {
    match keys {
        [] => String::new(),
        [one] => (*one).to_string(),
        [first, rest @ ..] => format!("{first} (or {})", rest.join(", ")),
    }
}

/// Numbers of a matrix field: rows x cols, row-major (a flat list is one row).
struct Numbers {
    rows: usize,
    cols: usize,
    values: Vec<f64>,
}

impl Numbers {
    fn matrix3(&self) -> Result<[f64; 9], String> {
        let Ok(values) = <[f64; 9]>::try_from(self.values.as_slice()) else {
            return Err(format!(
                "needs 9 numbers (3x3), found {}; write the whole matrix",
                self.values.len()
            ));
        };
        if self.rows != 1 && (self.rows, self.cols) != (3, 3) {
            return Err(format!(
                "is {}x{}, not 3x3; write it as 3 rows of 3",
                self.rows, self.cols
            ));
        }
        Ok(values)
    }

    fn vector(&self, len: Option<usize>) -> Result<&[f64], String> {
        if self.rows != 1 && self.cols != 1 {
            return Err(format!(
                "is {}x{}, not a vector; write one row or one column",
                self.rows, self.cols
            ));
        }
        match len {
            Some(n) if self.values.len() != n => Err(format!(
                "needs {n} numbers, found {}; write all of them",
                self.values.len()
            )),
            _ => Ok(&self.values),
        }
    }
}

struct Fields<'a> {
    camera: &'a str,
    entries: &'a [(String, Node)],
    path: &'a Path,
}

impl<'a> Fields<'a> {
    fn bad(&self, field: &str, node: &Node, problem: impl Into<String>) -> ImportError {
        ImportError::BadField {
            path: self.path.to_path_buf(),
            at: At(node.line),
            camera: self.camera.to_string(),
            field: field.to_string(),
            problem: problem.into(),
        }
    }

    /// The one field among `keys` that is present, if any (two of them is an error).
    fn find(&self, keys: &[&'a str]) -> Result<Option<(&'a str, &'a Node)>, ImportError> {
        let mut found = keys
            .iter()
            .filter_map(|k| get(self.entries, k).map(|n| (*k, n)));
        let first = found.next();
        if let (Some((a, node)), Some((b, _))) = (first, found.next()) {
            return Err(self.bad(
                &format!("{a} and {b}"),
                node,
                "both name the same thing; keep one",
            ));
        }
        Ok(first)
    }

    fn require(&self, keys: &[&'a str], at: At) -> Result<(&'a str, &'a Node), ImportError> {
        self.find(keys)?.ok_or_else(|| ImportError::MissingField {
            path: self.path.to_path_buf(),
            at,
            camera: self.camera.to_string(),
            field: describe(keys),
        })
    }

    fn number(&self, field: &str, node: &Node) -> Result<f64, ImportError> {
        let Value::Scalar(s) = &node.value else {
            return Err(self.bad(field, node, "expected a number, found a list or mapping"));
        };
        let Ok(v) = s.trim().parse::<f64>() else {
            return Err(self.bad(
                field,
                node,
                format!("'{s}' is not a number; write plain decimal numbers"),
            ));
        };
        if !v.is_finite() {
            return Err(self.bad(
                field,
                node,
                format!("'{s}' is not a finite number; the calibration is broken there"),
            ));
        }
        Ok(v)
    }

    /// A positive whole number (a size or a matrix dimension).
    fn count(&self, field: &str, node: &Node) -> Result<u32, ImportError> {
        let v = self.number(field, node)?;
        if !(v >= 1.0 && v <= f64::from(u32::MAX) && v.fract() == 0.0) {
            return Err(self.bad(field, node, format!("{v} is not a positive whole number")));
        }
        Ok(v as u32)
    }

    fn numbers(&self, field: &str, node: &Node) -> Result<Numbers, ImportError> {
        let scalars = |items: &[Node]| -> Result<Vec<f64>, ImportError> {
            items.iter().map(|n| self.number(field, n)).collect()
        };
        let is_scalar = |n: &Node| matches!(n.value, Value::Scalar(_));
        match (&node.value, node.tag.as_deref()) {
            (Value::Map(m), Some("opencv-matrix")) => {
                let part = |key: &str| {
                    get(m, key).ok_or_else(|| {
                        self.bad(
                            field,
                            node,
                            format!("the opencv-matrix has no '{key}'; add it"),
                        )
                    })
                };
                let rows = self.count(&format!("{field}.rows"), part("rows")?)? as usize;
                let cols = self.count(&format!("{field}.cols"), part("cols")?)? as usize;
                let dt = part("dt")?;
                if !matches!(&dt.value, Value::Scalar(t) if DT_TYPES.contains(&t.as_str())) {
                    return Err(self.bad(
                        field,
                        dt,
                        "dt must be an element type such as d (double)",
                    ));
                }
                let data = part("data")?;
                let Value::Seq(items) = &data.value else {
                    return Err(self.bad(field, data, "data must be a list [ ... ]"));
                };
                if !items.iter().all(is_scalar) {
                    return Err(self.bad(field, data, "data must be a flat list of numbers"));
                }
                let values = scalars(items)?;
                if rows.checked_mul(cols) != Some(values.len()) {
                    return Err(self.bad(
                        field,
                        data,
                        format!(
                            "rows x cols is {rows}x{cols} but data has {} numbers; make them agree",
                            values.len()
                        ),
                    ));
                }
                Ok(Numbers { rows, cols, values })
            }
            (Value::Map(_), tag) => Err(self.bad(
                field,
                node,
                format!(
                    "is a mapping{}; write an !!opencv-matrix or a list of numbers",
                    tag.map(|t| format!(" tagged {t}")).unwrap_or_default()
                ),
            )),
            (Value::Seq(items), _) if items.iter().all(is_scalar) => Ok(Numbers {
                rows: 1,
                cols: items.len(),
                values: scalars(items)?,
            }),
            (Value::Seq(rows), _) => {
                let mut values = Vec::new();
                let mut cols = None;
                for row in rows {
                    let Value::Seq(items) = &row.value else {
                        return Err(self.bad(
                            field,
                            row,
                            "mixes numbers and lists; write one list per row",
                        ));
                    };
                    if !items.iter().all(is_scalar) || cols.is_some_and(|c| c != items.len()) {
                        return Err(self.bad(
                            field,
                            row,
                            "its rows must be lists of numbers of one length",
                        ));
                    }
                    cols = Some(items.len());
                    values.extend(scalars(items)?);
                }
                Ok(Numbers {
                    rows: rows.len(),
                    cols: cols.unwrap_or(0),
                    values,
                })
            }
            (Value::Scalar(_), _) => Err(self.bad(
                field,
                node,
                "is a single value; write a list or an !!opencv-matrix",
            )),
        }
    }

    fn image_size(&self, at: At) -> Result<Option<[u32; 2]>, ImportError> {
        let w = self.find(&["image_width"])?;
        let h = self.find(&["image_height"])?;
        let size = self.find(&["image_size"])?;
        let missing = |field: &str| ImportError::MissingField {
            path: self.path.to_path_buf(),
            at,
            camera: self.camera.to_string(),
            field: field.to_string(),
        };
        match (w, h, size) {
            (None, None, None) => Ok(None),
            (Some((_, w)), Some((_, h)), None) => Ok(Some([
                self.count("image_width", w)?,
                self.count("image_height", h)?,
            ])),
            (None, None, Some((_, node))) => {
                let n = self.numbers("image_size", node)?;
                let v = n
                    .vector(Some(2))
                    .map_err(|p| self.bad("image_size", node, p))?;
                let mut px = [0; 2];
                for (slot, v) in px.iter_mut().zip(v) {
                    let scalar = Node {
                        value: Value::Scalar(v.to_string()),
                        tag: None,
                        line: node.line,
                    };
                    *slot = self.count("image_size", &scalar)?;
                }
                Ok(Some(px))
            }
            (Some(_), None, None) => Err(missing("image_height")),
            (None, Some(_), None) => Err(missing("image_width")),
            (_, _, Some((_, node))) => Err(self.bad(
                "image_size",
                node,
                "given with image_width / image_height; keep one of the two",
            )),
        }
    }

    fn rotation(&self, at: At) -> Result<Matrix3<f64>, ImportError> {
        let matrix = match self.find(R_KEYS)? {
            Some((key, node)) => {
                let values = self.numbers(key, node)?.matrix3();
                let r = Matrix3::from_row_slice(&values.map_err(|p| self.bad(key, node, p))?);
                foreign::check_rotation(&r).map_err(|p| self.bad(key, node, p))?;
                Some((key, node, r))
            }
            None => None,
        };
        let vector = match self.find(RVEC_KEYS)? {
            Some((key, node)) => {
                let n = self.numbers(key, node)?;
                let v = n.vector(Some(3)).map_err(|p| self.bad(key, node, p))?;
                let r = foreign::rotation_from_rodrigues(&Vector3::from_column_slice(v));
                // A huge vector overflows to NaN.
                foreign::check_rotation(&r).map_err(|p| self.bad(key, node, p))?;
                Some(r)
            }
            None => None,
        };
        match (matrix, vector) {
            (Some((key, node, r)), Some(from_vector)) => {
                let off = (r - from_vector).abs().max();
                if !(off <= ROTATION_TOLERANCE) {
                    return Err(self.bad(
                        &format!("{key} and its Rodrigues vector"),
                        node,
                        format!("they disagree by {off:.1e}; keep one"),
                    ));
                }
                Ok(r)
            }
            (Some((_, _, r)), None) | (None, Some(r)) => Ok(r),
            (None, None) => Err(ImportError::MissingField {
                path: self.path.to_path_buf(),
                at,
                camera: self.camera.to_string(),
                field: format!("rotation {} or {}", describe(R_KEYS), describe(RVEC_KEYS)),
            }),
        }
    }
}

/// One camera from its mapping's entries (`line`: where the mapping starts).
fn camera(
    name: &str,
    entries: &[(String, Node)],
    line: Option<usize>,
    path: &Path,
) -> Result<ForeignCamera, ImportError> {
    let f = Fields {
        camera: name,
        entries,
        path,
    };
    let at = At(line);
    let (k_key, k_node) = f.require(K_KEYS, at)?;
    let k_values = f.numbers(k_key, k_node)?.matrix3();
    let k = k_values
        .and_then(|v| foreign::check_k(&v))
        .map_err(|p| f.bad(k_key, k_node, p))?;
    let distortion = match f.find(DIST_KEYS)? {
        Some((key, node)) => {
            let n = f.numbers(key, node)?;
            n.vector(None)
                .and_then(OpenCvDistortion::from_coefficients)
                .map_err(|p| f.bad(key, node, p))?
        }
        None => OpenCvDistortion::default(),
    };
    let rotation = f.rotation(at)?;
    let (t_key, t_node) = f.require(T_KEYS, at)?;
    let t_numbers = f.numbers(t_key, t_node)?;
    let t = t_numbers
        .vector(Some(3))
        .map_err(|p| f.bad(t_key, t_node, p))?;
    Ok(ForeignCamera {
        name: name.to_string(),
        line,
        image_size_px: f.image_size(at)?,
        k,
        distortion,
        camera_from_world_rotation: rotation,
        camera_from_world_translation: Vector3::from_column_slice(t),
    })
}
