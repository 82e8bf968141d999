//! The Calibrate panel's edits of the project: each is one undoable step; the document
//! re-solves the cameras it touches.

use super::LoadedProject;
use crate::engine::calib::intrinsics::Intrinsics;
use crate::engine::calib::{CalibConfig, Correspondence};
use crate::engine::change::Change;
use crate::engine::snap;

/// What the panel asks the App to change in the project.
#[must_use]
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    None,
    /// Place (or move) the click of `point` in camera `camera` (index into the cameras).
    SetClick {
        camera: usize,
        point: String,
        pixel_px: [f64; 2],
        /// The click as made, when `pixel_px` is where it was snapped to.
        clicked_px: Option<[f64; 2]>,
    },
    /// Put the snapped click of `point` back where it was clicked.
    Unsnap {
        camera: usize,
        point: String,
    },
    /// Remove the click of `point` in camera `camera`.
    DeleteClick {
        camera: usize,
        point: String,
    },
    /// The solver and its options (all cameras).
    SetSolver(CalibConfig),
    /// Lenses solved from board pictures, by camera index.
    SetLenses(Vec<(usize, Intrinsics)>),
}

impl Command {
    /// Applies the command to the project as one undoable edit (the document re-solves
    /// the camera). Moving the same point again within a drag merges into one undo step.
    pub fn apply(self, doc: &mut LoadedProject) {
        match self {
            Command::None => {}
            Command::SetClick {
                camera,
                point,
                pixel_px,
                clicked_px,
            } => doc.edit_as(
                &format!("click {camera} {point}"),
                Change::clicks(camera),
                |p| {
                    let Some(cam) = p.cameras.get_mut(camera) else {
                        return;
                    };
                    match cam.correspondences.iter_mut().find(|c| c.point == point) {
                        Some(c) => {
                            c.pixel_px = pixel_px;
                            c.clicked_px = clicked_px;
                        }
                        None => cam.correspondences.push(Correspondence {
                            point,
                            pixel_px,
                            clicked_px,
                        }),
                    }
                },
            ),
            Command::Unsnap { camera, point } => {
                doc.edit_as("unsnap click", Change::clicks(camera), |p| {
                    if let Some(c) = p
                        .cameras
                        .get_mut(camera)
                        .and_then(|cam| cam.correspondences.iter_mut().find(|c| c.point == point))
                    {
                        snap::unsnap(c);
                    }
                });
            }
            Command::DeleteClick { camera, point } => {
                doc.edit_as("delete click", Change::clicks(camera), |p| {
                    if let Some(cam) = p.cameras.get_mut(camera) {
                        cam.correspondences.retain(|c| c.point != point);
                    }
                });
            }
            Command::SetSolver(config) => {
                let all = Change::solver(doc.project.cameras.len());
                doc.edit_as("solver", all, |p| p.calibration = config);
            }
            Command::SetLenses(lenses) => {
                let all = Change::solver(doc.project.cameras.len());
                doc.edit_as("lenses", all, |p| {
                    for (i, lens) in lenses {
                        if let Some(cam) = p.cameras.get_mut(i) {
                            cam.intrinsics = Some(lens);
                        }
                    }
                });
            }
        }
    }
}
