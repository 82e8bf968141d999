//! The engine: every step of the method, with no GUI dependency.
//!
//! Conventions used everywhere in voxarm:
//! - World frame, right-handed, centimetres: origin near the person's waist, X the person's
//!   front, Y the person's left (the paper's "right-hand direction", read as seen from the
//!   front camera), Z up. The paper's axes read as the person's own right would be
//!   left-handed and break every rotation, so voxarm never uses that reading.
//! - Image: pixels, origin at the top-left corner of the top-left pixel, x right, y down; the
//!   centre of pixel (i, j) is at (i + 0.5, j + 0.5).
//! - Camera frame: x right, y down, z forward (depth), so points in front have positive depth.
//! - Names carry their space and unit: `center_in_world`, `pixel_px`, `length_cm`, `angle_deg`.

pub mod body;
pub mod bvh;
pub mod calib;
pub mod camera;
pub mod carve;
pub mod change;
pub mod fault;
pub mod filter;
pub mod fit;
pub mod footage;
pub mod frame_cache;
pub mod fsutil;
pub mod hull_export;
pub mod io;
pub mod lens;
pub mod marks;
pub mod mask;
pub mod memo;
pub mod model;
pub mod motion;
pub mod pipeline;
pub mod pose;
pub mod project;
pub mod score;
pub mod silhouette;
pub mod snap;
pub mod studio;
pub mod target;
pub mod track;
pub mod union_find;
pub mod voxel;
