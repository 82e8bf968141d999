//! Plain projection matrices: one text file per camera holding the 12 numbers of its 3x4
//! `image_from_world`, row by row, separated by whitespace or commas, `#` starting a comment
//! (so `3 lines of 4`, `1 line of 12`, or a CSV export all read the same).
//!
//! A camera's footage, when given, is what `voxarm new` takes (a folder of numbered frames, a
//! video decoded into `cache/NAME/` beside the project, or one image; see
//! [`crate::engine::footage`]): it becomes the camera's frames and gives the image size, else
//! the size is the caller's. Cameras with footage are matched by frame number. The world
//! unit is the caller's ([`WorldUnit`]), rescaled to voxarm's centimetres.
//! [`write_matrix`] writes one back (used by `calib export --format pmatrix`).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use nalgebra::Matrix3x4;

use super::{ImportError, ImportedCamera, WorldUnit, build_project, number, tokens};
use crate::engine::footage::{self, CameraFootage};
use crate::engine::fsutil;
use crate::engine::project::Project;

/// Numbers in a matrix file.
const MATRIX_VALUES: usize = 12;

/// One camera to import.
#[derive(Clone, Debug, PartialEq)]
pub struct PMatrixCamera {
    pub name: String,
    /// The text file with the 12 numbers.
    pub matrix: PathBuf,
    /// The camera's footage, if any (a folder of numbered frames, a video or one image):
    /// gives the image size and becomes its frames.
    pub footage: Option<PathBuf>,
}

/// Parses a matrix file's text (`path` is only used in messages). Returns the matrix and
/// the line of its first value.
pub fn parse_matrix(text: &str, path: &Path) -> Result<(Matrix3x4<f64>, usize), ImportError> {
    let found: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .flat_map(|(i, line)| tokens(line).map(move |t| (i + 1, t)))
        .collect();
    if found.len() != MATRIX_VALUES {
        let (line, what) = match found.get(MATRIX_VALUES) {
            Some(&(line, _)) => (line, "a 3x4 projection matrix (value 13 is on this line)"),
            None => (
                found.last().map_or(1, |&(line, _)| line),
                "a 3x4 projection matrix (the values end on this line)",
            ),
        };
        return Err(ImportError::ValueCount {
            path: path.to_path_buf(),
            line,
            what,
            expected: MATRIX_VALUES,
            found: found.len(),
        });
    }
    let mut values = [0.0; MATRIX_VALUES];
    for (slot, &(line, token)) in values.iter_mut().zip(&found) {
        *slot = number(token, path, line)?;
    }
    Ok((Matrix3x4::from_row_slice(&values), found[0].0))
}

/// Writes a matrix as three rows of four numbers after a `#` comment naming the conventions
/// ([`parse_matrix`] reads it back exactly).
pub fn write_matrix(image_from_world: &Matrix3x4<f64>, unit: WorldUnit) -> String {
    let mut out = format!(
        "# 3x4 projection matrix: pixel ~ P [X Y Z 1], world in {}, pixel origin at the image's top-left corner\n",
        unit.symbol()
    );
    for r in 0..3 {
        let row: Vec<String> = (0..4)
            .map(|c| image_from_world[(r, c)].to_string())
            .collect();
        out.push_str(&row.join(" "));
        out.push('\n');
    }
    out
}

/// Imports the cameras as a project to be saved at `project_path`, whose folder must exist
/// when a camera's footage is a video (its frames are decoded into the folder's cache).
/// `size_px` is used for a camera without footage, and must agree with the footage of one
/// that has it.
pub fn import(
    name: &str,
    cameras: &[PMatrixCamera],
    size_px: Option<[u32; 2]>,
    unit: WorldUnit,
    project_path: &Path,
) -> Result<Project, ImportError> {
    let sources: Vec<(String, PathBuf)> = cameras
        .iter()
        .filter_map(|c| Some((c.name.clone(), c.footage.clone()?)))
        .collect();
    let footage = if sources.is_empty() {
        None
    } else {
        let cancel = AtomicBool::new(false);
        Some(footage::read_cameras(
            &sources,
            project_path,
            &|_, _| {},
            &cancel,
        )?)
    };
    let frames_of = |camera: &str| -> Option<&CameraFootage> {
        footage.as_ref()?.cameras.iter().find(|f| f.name == camera)
    };
    let mut imported = Vec::with_capacity(cameras.len());
    for cam in cameras {
        let text = fsutil::read_to_string(&cam.matrix)?;
        let (matrix, line) = parse_matrix(&text, &cam.matrix)?;
        let frames = cam.footage.as_ref().and_then(|_| frames_of(&cam.name));
        let image_size_px = match (frames, size_px) {
            (Some(frames), given) => {
                if let Some(given) = given
                    && given != frames.size_px
                {
                    return Err(ImportError::SizeMismatch {
                        camera: cam.name.clone(),
                        path: cam.footage.clone().unwrap_or_default(),
                        given,
                        actual: frames.size_px,
                    });
                }
                frames.size_px
            }
            (None, Some(given)) => given,
            (None, None) => {
                return Err(ImportError::NoImageSize {
                    camera: cam.name.clone(),
                });
            }
        };
        imported.push(ImportedCamera {
            name: cam.name.clone(),
            source: (cam.matrix.clone(), line),
            image_size_px,
            image_from_world_cm: super::image_from_world_cm(&matrix, unit),
            image: None,
        });
    }
    let mut project = build_project(name, imported, project_path)?;
    if let Some(footage) = &footage {
        for pc in &mut project.cameras {
            if let Some(frames) = frames_of(&pc.name) {
                pc.images.frames = Some(frames.pattern.clone());
                pc.images.first_frame = footage.first;
            }
        }
        project.frame_count = footage.count;
        project.fps = footage.fps;
    }
    Ok(project)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::camera::Camera;
    use approx::assert_relative_eq;
    use glam::DVec3;

    const P: &str = "# front camera, world in mm\n\
                     800, 0, 320, 640000\n\
                     0, 800, 240, 480000\n\
                     0, 0, 1, 2000   # 2 m away\n";

    #[test]
    fn comma_or_space_separated_rows_with_comments_parse() {
        let (m, line) = parse_matrix(P, Path::new("front.txt")).unwrap();
        assert_eq!(line, 2);
        assert_eq!(m[(0, 2)], 320.0);
        assert_eq!(m[(2, 3)], 2000.0);
        let one_line = "800 0 320 640000 0 800 240 480000 0 0 1 2000";
        assert_eq!(parse_matrix(one_line, Path::new("f")).unwrap().0, m);
    }

    #[test]
    fn written_matrices_read_back_exactly() {
        let (m, _) = parse_matrix(P, Path::new("front.txt")).unwrap();
        let m = m * (1.0 / 3.0);
        let (back, line) =
            parse_matrix(&write_matrix(&m, WorldUnit::Millimetre), Path::new("w")).unwrap();
        assert_eq!(back, m);
        assert_eq!(line, 2, "after the comment line");
    }

    #[test]
    fn bad_matrix_files_name_the_line() {
        let p = Path::new("m.txt");
        let err = parse_matrix("1 2 3 4\n5 6 7 8\n9 10 11\n", p).unwrap_err();
        assert!(
            matches!(
                err,
                ImportError::ValueCount {
                    line: 3,
                    found: 11,
                    ..
                }
            ),
            "{err}"
        );
        let err = parse_matrix("1 2 3 4\n5 6 7 8\n9 10 11 12 13 14\n", p).unwrap_err();
        assert!(
            matches!(
                err,
                ImportError::ValueCount {
                    line: 3,
                    found: 14,
                    ..
                }
            ),
            "{err}"
        );
        let err = parse_matrix("1 2 3 4\n5 x 7 8\n9 10 11 12\n", p).unwrap_err();
        assert!(
            matches!(err, ImportError::NotANumber { line: 2, .. }),
            "{err}"
        );
        let err = parse_matrix("1 2 3 4\n5 6 7 8\n9 10 11 inf\n", p).unwrap_err();
        assert!(
            matches!(err, ImportError::NonFinite { line: 3, .. }),
            "{err}"
        );
    }

    #[test]
    fn cameras_import_with_the_unit_and_size_checked() {
        let dir = std::env::temp_dir().join(format!("voxarm-pmatrix-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let matrix = dir.join("front.txt");
        std::fs::write(&matrix, P).unwrap();
        let singular = dir.join("flat.txt");
        std::fs::write(&singular, "1 0 0 0\n0 1 0 0\n0 0 0 1\n").unwrap();
        let image = dir.join("front.png");
        image::RgbImage::new(64, 48).save(&image).unwrap();
        let project_path = dir.join("p.json");
        let cam = |name: &str, m: &Path, footage: Option<&Path>| PMatrixCamera {
            name: name.into(),
            matrix: m.to_path_buf(),
            footage: footage.map(Path::to_path_buf),
        };

        let cams = [cam("front", &matrix, None)];
        let project = import(
            "t",
            &cams,
            Some([640, 480]),
            WorldUnit::Millimetre,
            &project_path,
        )
        .unwrap();
        let c: Camera = project.cameras[0].camera().unwrap();
        assert_relative_eq!(
            c.center_in_world(),
            DVec3::new(0.0, 0.0, -200.0),
            epsilon = 1e-9
        );
        assert_relative_eq!(
            c.project(DVec3::new(10.0, 0.0, 0.0)).unwrap().x,
            320.0 + 800.0 * 100.0 / 2000.0,
            epsilon = 1e-9
        );
        assert!(matches!(
            import("t", &cams, None, WorldUnit::Millimetre, &project_path),
            Err(ImportError::NoImageSize { .. })
        ));
        let with_image = [cam("front", &matrix, Some(&image))];
        let project = import("t", &with_image, None, WorldUnit::Centimetre, &project_path).unwrap();
        assert_eq!(project.cameras[0].image_size_px, [64, 48]);
        assert_eq!(
            project.cameras[0].images.frames.as_deref(),
            Some("front.png")
        );
        assert!(matches!(
            import(
                "t",
                &with_image,
                Some([640, 480]),
                WorldUnit::Centimetre,
                &project_path
            ),
            Err(ImportError::SizeMismatch { .. })
        ));
        // A folder of numbered frames, as `voxarm new` takes it; matched with another camera's
        // folder by number (frame 3 only one camera has is left out).
        for (folder, count) in [("side", 4), ("top", 3)] {
            std::fs::create_dir_all(dir.join(folder)).unwrap();
            for n in 1..=count {
                image::RgbImage::new(32, 24)
                    .save(dir.join(folder).join(format!("f_{n:03}.png")))
                    .unwrap();
            }
        }
        let folders = [
            cam("side", &matrix, Some(&dir.join("side"))),
            cam("top", &matrix, Some(&dir.join("top"))),
            cam("front", &matrix, None),
        ];
        let project = import(
            "t",
            &folders,
            Some([32, 24]),
            WorldUnit::Centimetre,
            &project_path,
        )
        .unwrap();
        assert_eq!(project.frame_count, 3);
        let images = &project.cameras[0].images;
        assert_eq!(images.frames.as_deref(), Some("side/f_%03d.png"));
        assert_eq!(images.first_frame, 1);
        assert_eq!(project.cameras[2].images.frames, None);
        let twice = [cam("a", &matrix, None), cam("a", &matrix, None)];
        assert!(matches!(
            import(
                "t",
                &twice,
                Some([640, 480]),
                WorldUnit::Centimetre,
                &project_path
            ),
            Err(ImportError::DuplicateCamera { .. })
        ));
        let flat = [cam("flat", &singular, None)];
        assert!(matches!(
            import(
                "t",
                &flat,
                Some([640, 480]),
                WorldUnit::Centimetre,
                &project_path
            ),
            Err(ImportError::Singular { line: 1, .. })
        ));
        assert!(matches!(
            import(
                "t",
                &[],
                Some([640, 480]),
                WorldUnit::Centimetre,
                &project_path
            ),
            Err(ImportError::NoCameras)
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
