//! Clicked correspondences as CSV, `camera,point,u,v`: pixels of the calibration target's
//! reference points in each camera's calibration image, for clicking in another tool or by
//! script.
//!
//! `u, v` are pixels with the origin at the top-left corner of the top-left pixel (x right,
//! y down), as everywhere in voxarm. A header line `camera,point,u,v` is optional; blank lines
//! and lines starting with `#` are skipped. Every row must name a camera of the project and a
//! point of its target; a camera/point pair given twice is an error (which one would be
//! meant?).

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::super::calib::Correspondence;
use super::super::project::Project;
use super::super::target::Target;

#[derive(Debug, thiserror::Error)]
pub enum PointsError {
    #[error(
        "{path}:{line}: expected 4 comma-separated values camera,point,u,v, found {found}; fix that line"
    )]
    Columns {
        path: PathBuf,
        line: usize,
        found: usize,
    },
    #[error(
        "{path}:{line}: '{token}' is not a finite pixel coordinate; write a plain decimal number"
    )]
    Number {
        path: PathBuf,
        line: usize,
        token: String,
    },
    #[error("{path}:{line}: the project has no camera '{camera}' (it has: {known})")]
    UnknownCamera {
        path: PathBuf,
        line: usize,
        camera: String,
        known: String,
    },
    #[error(
        "{path}:{line}: the target has no point '{point}'; use the names of the target file (e.g. {example})"
    )]
    UnknownPoint {
        path: PathBuf,
        line: usize,
        point: String,
        example: String,
    },
    #[error(
        "{path}:{line}: camera '{camera}' point '{point}' is given twice; keep one of the lines"
    )]
    Duplicate {
        path: PathBuf,
        line: usize,
        camera: String,
        point: String,
    },
}

/// One CSV row.
#[derive(Clone, Debug, PartialEq)]
pub struct PointRow {
    pub camera: String,
    pub correspondence: Correspondence,
}

/// Parses the CSV, checking names against the project's cameras and the target's points.
pub fn parse_csv(
    text: &str,
    path: &Path,
    project: &Project,
    target: &Target,
) -> Result<Vec<PointRow>, PointsError> {
    let point_names: HashSet<&str> = target.points.iter().map(|p| p.name.as_str()).collect();
    let mut seen = HashSet::new();
    let mut rows = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let raw = raw.trim();
        if raw.is_empty() || raw.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = raw.split(',').map(str::trim).collect();
        if cols.len() != 4 {
            return Err(PointsError::Columns {
                path: path.to_path_buf(),
                line,
                found: cols.len(),
            });
        }
        if rows.is_empty() && cols[0].eq_ignore_ascii_case("camera") {
            continue;
        }
        let number = |token: &str| match token.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(PointsError::Number {
                path: path.to_path_buf(),
                line,
                token: token.to_string(),
            }),
        };
        let (u, v) = (number(cols[2])?, number(cols[3])?);
        let (camera, point) = (cols[0], cols[1]);
        if project.camera(camera).is_none() {
            return Err(PointsError::UnknownCamera {
                path: path.to_path_buf(),
                line,
                camera: camera.to_string(),
                known: project
                    .cameras
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        if !point_names.contains(point) {
            return Err(PointsError::UnknownPoint {
                path: path.to_path_buf(),
                line,
                point: point.to_string(),
                example: target
                    .points
                    .first()
                    .map_or_else(String::new, |p| p.name.clone()),
            });
        }
        if !seen.insert((camera.to_string(), point.to_string())) {
            return Err(PointsError::Duplicate {
                path: path.to_path_buf(),
                line,
                camera: camera.to_string(),
                point: point.to_string(),
            });
        }
        rows.push(PointRow {
            camera: camera.to_string(),
            correspondence: Correspondence {
                point: point.to_string(),
                pixel_px: [u, v],
                clicked_px: None,
            },
        });
    }
    Ok(rows)
}

/// Puts the rows into the project: a row replaces that camera's click of the same point;
/// with `replace`, each camera named in the rows loses its other clicks too. Returns how many
/// clicks were set.
pub fn apply(project: &mut Project, rows: &[PointRow], replace: bool) -> usize {
    if replace {
        for cam in &mut project.cameras {
            if rows.iter().any(|r| r.camera == cam.name) {
                cam.correspondences.clear();
            }
        }
    }
    for row in rows {
        let Some(cam) = project.cameras.iter_mut().find(|c| c.name == row.camera) else {
            continue;
        };
        match cam
            .correspondences
            .iter_mut()
            .find(|c| c.point == row.correspondence.point)
        {
            Some(existing) => *existing = row.correspondence.clone(),
            None => cam.correspondences.push(row.correspondence.clone()),
        }
    }
    rows.len()
}

/// Every camera's clicks as CSV (with the header), in the project's order.
pub fn to_csv(project: &Project) -> String {
    let mut out = String::from("camera,point,u,v\n");
    for cam in &project.cameras {
        for c in &cam.correspondences {
            // `{}` prints the shortest text that parses back to the same f64.
            let _ = writeln!(
                out,
                "{},{},{},{}",
                cam.name, c.point, c.pixel_px[0], c.pixel_px[1]
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::project::ProjectCamera;

    fn project() -> Project {
        let cam = |name: &str| ProjectCamera {
            name: name.into(),
            image_size_px: [640, 480],
            image_from_world: None,
            distortion: Default::default(),
            correspondences: vec![Correspondence {
                point: "corner_000".into(),
                pixel_px: [1.0, 2.0],
                clicked_px: None,
            }],
            images: Default::default(),
            intrinsics: None,
            silhouette: Default::default(),
        };
        Project::new("t", vec![cam("front"), cam("left")])
    }

    #[test]
    fn clicks_round_trip_through_csv_exactly() {
        let target = Target::cube50();
        let mut p = project();
        p.cameras[1].correspondences.push(Correspondence {
            point: target.points[3].name.clone(),
            pixel_px: [123.456_789_012_345, 0.1 + 0.2],
            clicked_px: None,
        });
        let csv = to_csv(&p);
        let rows = parse_csv(&csv, Path::new("c.csv"), &p, &target).unwrap();
        let mut q = p.clone();
        for cam in &mut q.cameras {
            cam.correspondences.clear();
        }
        assert_eq!(apply(&mut q, &rows, false), 3);
        assert_eq!(q, p);
    }

    #[test]
    fn rows_replace_the_same_point_and_replace_clears_the_rest() {
        let target = Target::cube50();
        let mut p = project();
        let other = &target.points[1].name;
        let text = format!("# mine\ncamera,point,u,v\nfront,corner_000,5,6\n\nfront,{other},7,8\n");
        let rows = parse_csv(&text, Path::new("c.csv"), &p, &target).unwrap();
        apply(&mut p, &rows, false);
        assert_eq!(p.cameras[0].correspondences.len(), 2);
        assert_eq!(p.cameras[0].correspondences[0].pixel_px, [5.0, 6.0]);
        let only = parse_csv(
            &format!("front,{other},1,1"),
            Path::new("c.csv"),
            &p,
            &target,
        )
        .unwrap();
        apply(&mut p, &only, true);
        assert_eq!(p.cameras[0].correspondences.len(), 1);
        assert_eq!(p.cameras[1].correspondences.len(), 1, "left untouched");
    }

    #[test]
    fn bad_rows_name_the_line_and_the_fix() {
        let target = Target::cube50();
        let p = project();
        let err = |text: &str| {
            parse_csv(text, Path::new("clicks.csv"), &p, &target)
                .unwrap_err()
                .to_string()
        };
        assert!(err("front,corner_000,1").contains("clicks.csv:1: expected 4"));
        assert!(err("front,corner_000,1,NaN").contains("'NaN' is not a finite"));
        assert!(err("a,b\nback,corner_000,1,2").contains("clicks.csv:1"));
        assert!(err("back,corner_000,1,2").contains("no camera 'back' (it has: front, left)"));
        assert!(err("front,corner_999,1,2").contains("no point 'corner_999'"));
        assert!(err("front,corner_000,1,2\nfront,corner_000,3,4").contains("clicks.csv:2"));
    }
}
