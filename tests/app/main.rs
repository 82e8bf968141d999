//! The workbench driven headless with egui_kittest: one test binary, a module per panel.
//! Tests without `.wgpu()` need no GPU; the rendered snapshots (module `snapshots`) are
//! gated on a wgpu adapter (see `../shared/STACK.md`).

mod calibrate;
mod common;
mod new_project;
mod pose;
mod shell;
mod silhouettes;
mod snapshots;
mod track;
mod viewport;
