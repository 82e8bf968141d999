//! voxarm's integration tests, one binary with a module per topic (keeps link time down).

mod auto_pose;
mod bad_inputs;
mod bend;
mod calib;
mod calib_formats;
mod carve;
mod cli;
mod edits;
mod faults;
mod fit;
mod footage;
mod identifiability;
mod intrinsics;
mod middlebury;
mod real_footage;
mod save;
mod skin;
mod studio;
mod track;
