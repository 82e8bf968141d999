//! Calibration targets: named reference points with known world coordinates.
//!
//! A target is data (`assets/targets/cube50.json` is the paper's 50 cm reference cube): its
//! points are given in the target's own frame (`local_cm`) and the target's placement in the
//! world (origin and yaw about Z), so moving the cube means editing two numbers. `edges`
//! (pairs of point names) are drawn as the overlay that checks a calibration (paper Fig. 1b).
//! World frame: right-handed, cm, X the person's front, Y the person's left, Z up.

use std::collections::HashSet;
use std::path::Path;

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::fsutil;

/// The default target, built in so a project always has one.
pub const CUBE50_JSON: &str = include_str!("../../assets/targets/cube50.json");

#[derive(Debug, thiserror::Error)]
pub enum TargetError {
    #[error(transparent)]
    Io(#[from] fsutil::FsError),
    #[error("target file {path}: {message}; fix the JSON (see assets/targets/cube50.json)")]
    Parse { path: String, message: String },
    #[error("target '{target}': point name '{point}' appears twice; give every point its own name")]
    DuplicatePoint { target: String, point: String },
    #[error(
        "target '{target}': point '{point}' has a NaN or infinite coordinate; give finite centimetres"
    )]
    NonFinite { target: String, point: String },
    #[error("target '{target}': edge names unknown point '{point}'")]
    UnknownEdgePoint { target: String, point: String },
    #[error("target '{target}' has {got} points; a DLT calibration needs at least 6")]
    TooFewPoints { target: String, got: usize },
    /// A target file that parses but does not hold a usable target.
    #[error("target file {path}: {source}")]
    InFile {
        path: String,
        #[source]
        source: Box<TargetError>,
    },
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetPlacement {
    pub origin_in_world_cm: [f64; 3],
    #[serde(default)]
    pub yaw_deg: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetPointFile {
    pub name: String,
    pub local_cm: [f64; 3],
}

/// The on-disk layout of a target file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub placement: TargetPlacement,
    pub points: Vec<TargetPointFile>,
    #[serde(default)]
    pub edges: Vec<[String; 2]>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TargetPoint {
    pub name: String,
    pub in_world_cm: DVec3,
}

/// A validated target with world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    pub name: String,
    pub points: Vec<TargetPoint>,
    /// Indices into `points`.
    pub edges: Vec<(usize, usize)>,
}

impl Target {
    pub fn load(path: &Path) -> Result<Self, TargetError> {
        let text = fsutil::read_to_string(path)?;
        let name = path.display().to_string();
        Self::from_json(&text, &name).map_err(|e| match e {
            TargetError::Io(_) | TargetError::Parse { .. } | TargetError::InFile { .. } => e,
            other => TargetError::InFile {
                path: name,
                source: Box::new(other),
            },
        })
    }

    /// The built-in 50 cm cube.
    pub fn cube50() -> Self {
        // The asset is compiled in and covered by a test, so this cannot fail at run time.
        Self::from_json(CUBE50_JSON, "built-in cube50").unwrap_or_else(|e| panic!("{e}"))
    }

    pub fn from_json(text: &str, source: &str) -> Result<Self, TargetError> {
        let file: TargetFile = serde_json::from_str(text).map_err(|e| TargetError::Parse {
            path: source.to_string(),
            message: e.to_string(),
        })?;
        Self::from_file(&file)
    }

    pub fn from_file(file: &TargetFile) -> Result<Self, TargetError> {
        let target = file.name.clone();
        let mut seen = HashSet::new();
        let rotation = DMat3::from_rotation_z(file.placement.yaw_deg.to_radians());
        let origin = DVec3::from(file.placement.origin_in_world_cm);
        let mut points = Vec::with_capacity(file.points.len());
        for p in &file.points {
            if !seen.insert(p.name.as_str()) {
                return Err(TargetError::DuplicatePoint {
                    target,
                    point: p.name.clone(),
                });
            }
            let in_world_cm = origin + rotation * DVec3::from(p.local_cm);
            if !in_world_cm.is_finite() {
                return Err(TargetError::NonFinite {
                    target,
                    point: p.name.clone(),
                });
            }
            points.push(TargetPoint {
                name: p.name.clone(),
                in_world_cm,
            });
        }
        if points.len() < 6 {
            return Err(TargetError::TooFewPoints {
                target,
                got: points.len(),
            });
        }
        let index = |name: &str| points.iter().position(|p| p.name == name);
        let mut edges = Vec::with_capacity(file.edges.len());
        for [a, b] in &file.edges {
            let (Some(i), Some(j)) = (index(a), index(b)) else {
                let point = if index(a).is_none() { a } else { b };
                return Err(TargetError::UnknownEdgePoint {
                    target,
                    point: point.clone(),
                });
            };
            edges.push((i, j));
        }
        Ok(Self {
            name: file.name.clone(),
            points,
            edges,
        })
    }

    pub fn point(&self, name: &str) -> Option<&TargetPoint> {
        self.points.iter().find(|p| p.name == name)
    }

    /// Centre of the target's points (the cube's centre for the cube).
    pub fn centroid_cm(&self) -> DVec3 {
        let sum: DVec3 = self.points.iter().map(|p| p.in_world_cm).sum();
        sum / self.points.len().max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_cube_has_corners_midpoints_and_edges() {
        let cube = Target::cube50();
        assert_eq!(cube.points.len(), 20);
        assert_eq!(cube.edges.len(), 12);
        for &(i, j) in &cube.edges {
            let len = (cube.points[i].in_world_cm - cube.points[j].in_world_cm).length();
            assert!((len - 50.0).abs() < 1e-12);
        }
        let mid = cube.point("edge_h00").unwrap().in_world_cm;
        let a = cube.point("corner_000").unwrap().in_world_cm;
        let b = cube.point("corner_100").unwrap().in_world_cm;
        assert!((mid - (a + b) / 2.0).length() < 1e-12);
    }

    #[test]
    fn bad_targets_are_typed_errors() {
        let dup = r#"{"name":"t","placement":{"origin_in_world_cm":[0,0,0]},
            "points":[{"name":"a","local_cm":[0,0,0]},{"name":"a","local_cm":[1,0,0]}]}"#;
        assert!(matches!(
            Target::from_json(dup, "dup"),
            Err(TargetError::DuplicatePoint { .. })
        ));
        let few = r#"{"name":"t","placement":{"origin_in_world_cm":[0,0,0]},
            "points":[{"name":"a","local_cm":[0,0,0]}]}"#;
        assert!(matches!(
            Target::from_json(few, "few"),
            Err(TargetError::TooFewPoints { got: 1, .. })
        ));
        assert!(matches!(
            Target::from_json("{", "broken"),
            Err(TargetError::Parse { .. })
        ));
    }
}
