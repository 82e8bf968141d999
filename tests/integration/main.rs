//! voxarm's integration tests, one binary with a module per topic (keeps link time down).

mod calib;
mod carve;
mod fit;
mod middlebury;
mod studio;
mod track;
