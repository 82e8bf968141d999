//! Faults of one frame: a camera whose image or silhouette cannot be used for that frame.
//!
//! A run never stops for one bad frame. A camera with a fault is left out of that frame's
//! carve; the frame is carved from the others while `carve.min_views` remain, else it has no
//! hull and the tracker lets the prediction stand. Every fault is listed per frame in the
//! track exports (`faults: [{"camera", "kind"}]`) and counted in `track --json`.

use serde::{Deserialize, Serialize};

/// What went wrong with one camera's frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// The frame's file does not exist.
    Missing,
    /// The file exists but cannot be decoded (or has the wrong size).
    Unreadable,
    /// The image is (nearly) black: a dropped frame.
    Black,
    /// The silhouette has no foreground pixel.
    EmptySilhouette,
    /// The silhouette is (nearly) all foreground: a light change or a moved camera.
    FullSilhouette,
    /// Too few cameras were left to carve the frame (`camera` is empty).
    TooFewViews,
}

impl FaultKind {
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Missing => "missing",
            FaultKind::Unreadable => "unreadable",
            FaultKind::Black => "black",
            FaultKind::EmptySilhouette => "empty_silhouette",
            FaultKind::FullSilhouette => "full_silhouette",
            FaultKind::TooFewViews => "too_few_views",
        }
    }
}

/// One camera's fault in one frame.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Fault {
    pub camera: String,
    pub kind: FaultKind,
}
