//! What an edit of a project touched, so that each consumer redoes only its share: a camera's
//! calibration is solved again only when its clicks (or the solver) changed, the current
//! frame is cut and carved again only when something the volume depends on changed, and a
//! pose, model, fit or filter edit only re-scores the pose against the volume already carved.
//!
//! A panel's edit declares its change ([`Change::clicks`], [`Change::cut`], ...: the section
//! and the camera it touched). Undo, redo and a restored autosave, which can touch anything,
//! get theirs from [`Change::between`], which compares the two projects section by section (a
//! few kilobytes; far under a millisecond); debug builds check every declared change against
//! it.

use super::project::{Project, ProjectCamera};

/// What changed between two versions of a project.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Change {
    /// Cameras (indices into the new project) whose calibration must be solved again: their
    /// clicks or image size changed, or every camera when the solver, the target or the
    /// camera list did.
    pub solve: Vec<usize>,
    /// Cameras whose silhouette cut changed (their images or their effective settings).
    pub silhouettes: Vec<usize>,
    /// The current frame's volume depends on what changed (grid, frames, silhouettes,
    /// carve settings, a camera's matrix, lens or images): cut and carve it again.
    pub volume: bool,
    /// The pose, the model, the fit or the filter changed: score the pose again (against the
    /// same volume unless `volume`).
    pub pose: bool,
}

impl Change {
    /// The change from `old` to `new`.
    pub fn between(old: &Project, new: &Project) -> Self {
        let same_cameras = old.cameras.len() == new.cameras.len()
            && old
                .cameras
                .iter()
                .zip(&new.cameras)
                .all(|(a, b)| a.name == b.name);
        let resolve_all =
            !same_cameras || old.calibration != new.calibration || old.target != new.target;
        let solve = new
            .cameras
            .iter()
            .enumerate()
            .filter(|&(i, b)| {
                resolve_all || {
                    let a = &old.cameras[i];
                    a.correspondences != b.correspondences
                        || a.image_size_px != b.image_size_px
                        || a.intrinsics != b.intrinsics
                }
            })
            .map(|(i, _)| i)
            .collect();
        let shared_cut = old.silhouette != new.silhouette
            || old.carve.volume != new.carve.volume
            || old.frame_count != new.frame_count;
        let silhouettes: Vec<usize> = new
            .cameras
            .iter()
            .enumerate()
            .filter(|&(i, b)| !same_cameras || shared_cut || cut_changed(&old.cameras[i], b))
            .map(|(i, _)| i)
            .collect();
        let volume = !silhouettes.is_empty()
            || old.grid != new.grid
            || old.carve != new.carve
            || old.cameras.iter().zip(&new.cameras).any(|(a, b)| {
                a.image_from_world != b.image_from_world || a.distortion != b.distortion
            });
        let pose = old.initial_pose != new.initial_pose
            || old.model != new.model
            || old.fit != new.fit
            || old.filter != new.filter
            || old.fps != new.fps;
        Self {
            solve,
            silhouettes,
            volume,
            pose,
        }
    }

    /// The clicks of camera `camera` changed: solve it again (a moved matrix then moves the
    /// volume, which the consumer sees from the matrices).
    pub fn clicks(camera: usize) -> Self {
        Self {
            solve: vec![camera],
            ..Self::default()
        }
    }

    /// The solver changed: every one of `cameras` is solved again.
    pub fn solver(cameras: usize) -> Self {
        Self {
            solve: (0..cameras).collect(),
            ..Self::default()
        }
    }

    /// The silhouette cut of `cameras` changed (and with it the volume).
    pub fn cut(cameras: impl IntoIterator<Item = usize>) -> Self {
        Self {
            silhouettes: cameras.into_iter().collect(),
            volume: true,
            ..Self::default()
        }
    }

    /// The grid or the carve settings changed: carve again with the same silhouettes.
    pub fn volume() -> Self {
        Self {
            volume: true,
            ..Self::default()
        }
    }

    /// Only the pose, model, fit or filter changed: score again against the same volume.
    pub fn pose() -> Self {
        Self {
            pose: true,
            ..Self::default()
        }
    }

    /// Everything `other` asks redone is also asked by `self` (a panel's declared change
    /// against the one the two projects show).
    pub fn covers(&self, other: &Change) -> bool {
        other.solve.iter().all(|i| self.solve.contains(i))
            && other
                .silhouettes
                .iter()
                .all(|i| self.silhouettes.contains(i))
            && (self.volume || !other.volume)
            && (self.pose || !other.pose)
    }

    /// Nothing any consumer depends on changed (e.g. only the project's name).
    pub fn is_empty(&self) -> bool {
        self.solve.is_empty() && !self.volume && !self.pose
    }
}

/// Whether a camera's own share of the cut changed: its images or its setting overrides.
fn cut_changed(a: &ProjectCamera, b: &ProjectCamera) -> bool {
    a.images != b.images || a.silhouette != b.silhouette || a.image_size_px != b.image_size_px
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::calib::Correspondence;
    use crate::engine::camera::RadialDistortion;
    use crate::engine::project::CameraImages;
    use crate::engine::silhouette::{SilhouetteOverrides, Threshold};

    fn project() -> Project {
        let camera = |name: &str| ProjectCamera {
            name: name.into(),
            image_size_px: [640, 480],
            image_from_world: None,
            distortion: RadialDistortion::default(),
            correspondences: Vec::new(),
            images: CameraImages::default(),
            intrinsics: None,
            silhouette: SilhouetteOverrides::default(),
        };
        Project::new("t", vec![camera("front"), camera("side")])
    }

    #[test]
    fn a_click_resolves_only_its_camera_and_keeps_the_volume() {
        let old = project();
        let mut new = old.clone();
        new.cameras[1].correspondences.push(Correspondence {
            point: "corner_000".into(),
            pixel_px: [10.0, 20.0],
            clicked_px: None,
        });
        let c = Change::between(&old, &new);
        assert_eq!(c.solve, [1]);
        assert!(
            !c.volume,
            "the volume follows the solved matrix, not the click"
        );
        assert!(!c.pose);
    }

    #[test]
    fn a_threshold_recuts_every_camera_and_a_pose_edit_only_rescores() {
        let old = project();
        let mut new = old.clone();
        new.silhouette.difference.threshold = Threshold::Levels(41.0);
        let c = Change::between(&old, &new);
        assert!(c.volume && c.solve.is_empty() && !c.pose);
        assert_eq!(c.silhouettes.len(), old.cameras.len());

        let mut posed = old.clone();
        posed.initial_pose = Some(old.rest_pose(0));
        let c = Change::between(&old, &posed);
        assert!(c.pose && !c.volume && c.solve.is_empty());

        let mut solver = old.clone();
        solver.calibration.leave_one_out = !solver.calibration.leave_one_out;
        assert_eq!(
            Change::between(&old, &solver).solve.len(),
            old.cameras.len()
        );
        let mut renamed = old.clone();
        renamed.name = "other".into();
        assert!(Change::between(&old, &renamed).is_empty());
    }

    #[test]
    fn a_declared_change_covers_what_the_projects_show_and_a_narrower_one_does_not() {
        let old = project();
        let mut clicked = old.clone();
        clicked.cameras[1].correspondences.push(Correspondence {
            point: "corner_000".into(),
            pixel_px: [1.0, 2.0],
            clicked_px: None,
        });
        let shown = Change::between(&old, &clicked);
        assert!(Change::clicks(1).covers(&shown));
        assert!(!Change::clicks(0).covers(&shown));
        assert!(!Change::pose().covers(&shown));

        let mut cut = old.clone();
        cut.cameras[0].silhouette.threshold = Some(Threshold::Levels(12.0));
        let shown = Change::between(&old, &cut);
        assert!(Change::cut([0]).covers(&shown));
        assert!(!Change::cut([1]).covers(&shown));
        assert!(!Change::volume().covers(&shown));
    }
}
