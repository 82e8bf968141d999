//! Rendered snapshots of each panel (wgpu, software adapter).
