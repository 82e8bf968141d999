//! voxarm: markerless arm motion capture from several calibrated cameras.
//!
//! The method is Soma & Nagahashi's: calibrate each camera by DLT from clicked points of a
//! reference cube, cut silhouettes, carve the visual hull into a voxel grid, fit an
//! articulated arm model by the share of each part's volume that is carved, and track the
//! motion parameters with a per-parameter AR(h) Kalman filter.
//!
//! - [`engine`] holds every step with no GUI dependency (builds with `--no-default-features`).
//! - `app` (feature `app`, on by default) is the egui/eframe/wgpu workbench over the engine.
//! - `cli` (feature `cli`, part of `app`) holds one file per subcommand of the `voxarm`
//!   binary.

#[cfg(feature = "cli")]
pub mod cli;
pub mod engine;

#[cfg(feature = "app")]
pub mod app;
