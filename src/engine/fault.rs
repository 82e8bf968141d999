//! Faults of one frame: a camera whose image or silhouette cannot be used for that frame.
//!
//! A run never stops for one bad frame. A camera with a fault is left out of that frame's
//! carve; the frame is carved from the others while `carve.min_views` remain, else it has no
//! hull and the tracker lets the prediction stand. Every fault is listed per frame in the
//! track exports (`faults: [{"camera", "kind"}]`; in CSV one cell, [`list_cell`]) and counted
//! in `track --json` ([`FaultTally`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// What went wrong with one camera's frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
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
    pub const ALL: [FaultKind; 6] = [
        FaultKind::Missing,
        FaultKind::Unreadable,
        FaultKind::Black,
        FaultKind::EmptySilhouette,
        FaultKind::FullSilhouette,
        FaultKind::TooFewViews,
    ];

    /// The kind of a snake_case name ([`FaultKind::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The snake_case name, as in the exports.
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

impl Fault {
    pub fn new(camera: impl Into<String>, kind: FaultKind) -> Self {
        Self {
            camera: camera.into(),
            kind,
        }
    }

    /// The frame-wide fault: too few cameras left to carve.
    pub fn too_few_views() -> Self {
        Self::new("", FaultKind::TooFewViews)
    }
}

impl std::fmt::Display for Fault {
    /// `camera: kind name`, or the kind name alone for a frame-wide fault.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = self.kind.name().replace('_', " ");
        if self.camera.is_empty() {
            write!(f, "{kind}")
        } else {
            write!(f, "{}: {kind}", self.camera)
        }
    }
}

/// A frame's faults as one CSV cell: `camera:kind` joined by `;` (`front:black;above:
/// empty_silhouette`), a frame-wide fault as its kind alone, empty when clean. Camera names
/// may hold `:` (the kind is after the last one) but not `;` (the JSON export is exact).
pub fn list_cell(faults: &[Fault]) -> String {
    let items: Vec<String> = faults
        .iter()
        .map(|f| {
            if f.camera.is_empty() {
                f.kind.name().to_string()
            } else {
                format!("{}:{}", f.camera, f.kind.name())
            }
        })
        .collect();
    items.join(";")
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error(
    "unknown fault '{item}' in a faults cell; write camera:kind with kind one of missing, unreadable, black, empty_silhouette, full_silhouette, too_few_views"
)]
pub struct ParseFaultError {
    pub item: String,
}

/// Reads a [`list_cell`] back.
pub fn parse_list_cell(cell: &str) -> Result<Vec<Fault>, ParseFaultError> {
    cell.split(';')
        .filter(|item| !item.is_empty())
        .map(|item| {
            let (camera, kind) = item.rsplit_once(':').unwrap_or(("", item));
            FaultKind::from_name(kind)
                .map(|kind| Fault::new(camera, kind))
                .ok_or_else(|| ParseFaultError {
                    item: item.to_string(),
                })
        })
        .collect()
}

/// How many frames had a fault, and how many faults of each kind (a camera-frame each; a
/// frame-wide `too_few_views` once per frame).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct FaultTally {
    /// Frames with at least one fault.
    pub frames: usize,
    /// Faults per kind (only the kinds that occurred).
    pub by_kind: BTreeMap<FaultKind, usize>,
}

impl FaultTally {
    /// Tallies each frame's faults.
    pub fn of<'a>(frames: impl IntoIterator<Item = &'a [Fault]>) -> Self {
        let mut tally = Self::default();
        for faults in frames {
            tally.frames += usize::from(!faults.is_empty());
            for f in faults {
                *tally.by_kind.entry(f.kind).or_default() += 1;
            }
        }
        tally
    }

    pub fn is_empty(&self) -> bool {
        self.frames == 0
    }

    /// `3 frames with faults (2 black, 1 missing)`, or `no faults`.
    pub fn summary(&self) -> String {
        if self.is_empty() {
            return "no faults".into();
        }
        let kinds: Vec<String> = self
            .by_kind
            .iter()
            .map(|(k, n)| format!("{n} {}", k.name().replace('_', " ")))
            .collect();
        let s = if self.frames == 1 { "" } else { "s" };
        format!(
            "{} frame{s} with faults ({})",
            self.frames,
            kinds.join(", ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_faults_cell_reads_back() {
        let faults = vec![
            Fault::new("front", FaultKind::Black),
            Fault::new("cam:2", FaultKind::EmptySilhouette),
            Fault::too_few_views(),
        ];
        let cell = list_cell(&faults);
        assert_eq!(cell, "front:black;cam:2:empty_silhouette;too_few_views");
        assert_eq!(parse_list_cell(&cell), Ok(faults));
        assert_eq!(parse_list_cell(""), Ok(Vec::new()));
        assert!(parse_list_cell("front:purple").is_err());
    }

    #[test]
    fn names_match_the_serde_names() {
        for kind in FaultKind::ALL {
            let json = serde_json::to_string(&kind).unwrap_or_default();
            assert_eq!(json, format!("\"{}\"", kind.name()));
            assert_eq!(FaultKind::from_name(kind.name()), Some(kind));
        }
    }

    #[test]
    fn the_tally_counts_frames_and_kinds() {
        let frames = [
            vec![Fault::new("a", FaultKind::Black)],
            vec![],
            vec![
                Fault::new("a", FaultKind::Missing),
                Fault::new("b", FaultKind::Black),
                Fault::too_few_views(),
            ],
        ];
        let tally = FaultTally::of(frames.iter().map(Vec::as_slice));
        assert_eq!(tally.frames, 2);
        assert_eq!(tally.by_kind[&FaultKind::Black], 2);
        assert_eq!(tally.by_kind.len(), 3);
        let json = serde_json::to_value(&tally).unwrap_or_default();
        assert_eq!(json["by_kind"]["too_few_views"], 1);
        assert_eq!(
            tally.summary(),
            "2 frames with faults (1 missing, 2 black, 1 too few views)"
        );
    }
}
