//! Calibration boards: the printed board's layout, and its corners found in an image.
//!
//! Detection is the `calib-targets` crate's (ChESS corners, a labelled grid, sub-pixel
//! positions; partial boards are fine): its chessboard detector for a plain chessboard, its
//! ChArUco detector (the grid, then the ArUco marker in each white square, then the board's
//! corner ids) when the board carries markers. A chessboard's labels start at the visual
//! top-left corner of what was found, so two images of one board may be labelled from
//! different corners: harmless for a lens solve, where each image has its own board pose. A
//! ChArUco board's labels are the board's own, whatever part of it is seen. The detectors'
//! positions are 0.1 to 0.3 px from the true corners on clean rendered boards, so every
//! corner is refined by [`super::subpix`] (gradients orthogonal to the edges), which brings
//! them to a few hundredths of a pixel.

use calib_targets::aruco::{Dictionary, builtins, resolve_dictionary};
use glam::DVec2;
use image::GrayImage;
use serde::{Deserialize, Serialize};

use super::subpix::{self, Kind, Picture};

/// The printed board. Only `square_cm` enters a solve, and only the board poses: the lens
/// does not depend on the board's scale. `inner_corners` is what the studio prints and what
/// a detection larger than the board is checked against.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoardSpec {
    /// Inner corners across and down the board (squares minus one).
    pub inner_corners: [u32; 2],
    pub square_cm: f64,
    /// The ArUco markers of a ChArUco board; none for a plain chessboard.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub markers: Option<Markers>,
}

impl Default for BoardSpec {
    /// OpenCV's sample board: 9 x 6 inner corners; 3 cm squares (an A3 print).
    fn default() -> Self {
        Self {
            inner_corners: [9, 6],
            square_cm: 3.0,
            markers: None,
        }
    }
}

impl BoardSpec {
    /// The default board with OpenCV's ChArUco markers.
    pub fn charuco() -> Self {
        Self {
            markers: Some(Markers::default()),
            ..Self::default()
        }
    }

    /// Squares across and down.
    pub fn squares(&self) -> [u32; 2] {
        self.inner_corners.map(|n| n + 1)
    }

    /// What the board is, for messages.
    pub fn kind(&self) -> &'static str {
        if self.markers.is_some() {
            "ChArUco board"
        } else {
            "chessboard"
        }
    }
}

/// The markers of a ChArUco board, in OpenCV's layout (its default since 4.6): the top-left
/// square is black, every white square carries a marker, numbered row by row from 0; each
/// marker is its dictionary's bits inside a one-bit black border, centred in its square.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Markers {
    pub dictionary: ArucoDictionary,
    /// The marker's side as a share of the square's.
    pub size: f64,
}

impl Markers {
    /// Bit cells across a marker: its dictionary's bits and a one-bit border on each side
    /// (OpenCV's `borderBits`, 1 on virtually every board).
    pub fn cells(&self) -> usize {
        self.dictionary.0.marker_size() + 2
    }
}

impl BoardSpec {
    /// The detector's description of this board, when it carries markers.
    pub fn charuco_spec(&self) -> Option<calib_targets::charuco::CharucoBoardSpec> {
        let markers = self.markers?;
        let [cols, rows] = self.squares();
        Some(calib_targets::charuco::CharucoBoardSpec::new(
            rows,
            cols,
            self.square_cm as f32,
            markers.size as f32,
            markers.dictionary.0,
        ))
    }
}

impl Default for Markers {
    /// OpenCV's ChArUco sample: 4 x 4 bit markers, 70 % of the square.
    fn default() -> Self {
        Self {
            dictionary: ArucoDictionary(builtins::DICT_4X4_50),
            size: 0.7,
        }
    }
}

/// An ArUco dictionary, stored by its OpenCV name (e.g. `DICT_4X4_50`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct ArucoDictionary(pub Dictionary);

impl PartialEq for ArucoDictionary {
    fn eq(&self, other: &Self) -> bool {
        self.0.name() == other.0.name()
    }
}

impl TryFrom<String> for ArucoDictionary {
    type Error = String;

    fn try_from(name: String) -> Result<Self, Self::Error> {
        resolve_dictionary(&name).map(Self).ok_or_else(|| {
            format!(
                "unknown ArUco dictionary '{name}'; use one of {}",
                builtins::BUILTIN_DICTIONARY_NAMES.join(", ")
            )
        })
    }
}

impl From<ArucoDictionary> for String {
    fn from(d: ArucoDictionary) -> Self {
        d.0.name().to_owned()
    }
}

/// One board corner: its grid label (column, row) and where it is in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardCorner {
    pub grid: [i32; 2],
    pub pixel_px: DVec2,
}

/// The detector reports positions with the centre of pixel (i, j) at (i, j); voxarm puts it
/// at (i + 0.5, j + 0.5).
const PIXEL_CENTRE_OFFSET_PX: f64 = 0.5;
/// The refinement window's half side as a share of the board's square in pixels (well
/// inside the square, so no other corner is in it), and its bounds.
const WINDOW_PER_CELL: f64 = 0.35;
const WINDOW_HALF_PX: (u32, u32) = (2, 7);
/// A refinement that moves a detected corner farther than this is not trusted.
const MAX_REFINE_SHIFT_PX: f64 = 1.5;
/// The square's size in pixels assumed when no two neighbouring corners were found.
const DEFAULT_CELL_PX: f64 = 10.0;

/// Why no board was taken from a picture.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BoardMiss {
    #[error("no {0} found")]
    NotFound(&'static str),
    #[error(
        "a grid of {found:?} inner corners, larger than calibration.board's {expected:?}; set calibration.board.inner_corners to the printed board"
    )]
    Larger { found: [u32; 2], expected: [u32; 2] },
}

/// Finds the board of `spec` in a grey image: its labelled corners, or why not (none found,
/// or a chessboard larger than `spec`: a mislabelled grid or another board).
pub fn find_board(gray: &GrayImage, spec: &BoardSpec) -> Result<Vec<BoardCorner>, BoardMiss> {
    match (spec.markers, spec.charuco_spec()) {
        (Some(markers), Some(board)) => find_charuco(gray, spec, &markers, &board),
        _ => find_chessboard(gray, spec),
    }
}

fn find_chessboard(gray: &GrayImage, spec: &BoardSpec) -> Result<Vec<BoardCorner>, BoardMiss> {
    use calib_targets::{chessboard::ChessboardParams, detect};
    let chess = detect::default_chess_config();
    let detection =
        detect::detect_chessboard_best(gray, &chess, &ChessboardParams::sweep_default())
            .map_err(|_| BoardMiss::NotFound(spec.kind()))?;
    let found: Vec<([i32; 2], DVec2)> = detection
        .corners
        .iter()
        .map(|c| ([c.grid.u, c.grid.v], pixel_of(c.position.x, c.position.y)))
        .collect();
    let cell_px = detection
        .cell_size
        .map_or_else(|| cell_px(&found), f64::from);
    let corners = refine(gray, &found, cell_px, WINDOW_PER_CELL);
    let span = |axis: usize| {
        let (lo, hi) = corners.iter().fold((i32::MAX, i32::MIN), |(lo, hi), c| {
            (lo.min(c.grid[axis]), hi.max(c.grid[axis]))
        });
        (hi - lo + 1).max(0) as u32
    };
    let (a, b) = (span(0), span(1));
    let (big, small) = (
        spec.inner_corners[0].max(spec.inner_corners[1]),
        spec.inner_corners[0].min(spec.inner_corners[1]),
    );
    if corners.is_empty() {
        return Err(BoardMiss::NotFound(spec.kind()));
    }
    if a.max(b) > big || a.min(b) > small {
        return Err(BoardMiss::Larger {
            found: [a, b],
            expected: spec.inner_corners,
        });
    }
    Ok(corners)
}

/// A ChArUco board: the detector labels each corner by the board's own (column, row), from
/// the markers it decoded, so a board partly out of the picture still gives its true labels.
fn find_charuco(
    gray: &GrayImage,
    spec: &BoardSpec,
    markers: &Markers,
    board: &calib_targets::charuco::CharucoBoardSpec,
) -> Result<Vec<BoardCorner>, BoardMiss> {
    use calib_targets::{charuco::CharucoParams, detect};
    let detection = detect::detect_charuco_best(gray, &CharucoParams::sweep_for_board(board))
        .map_err(|_| BoardMiss::NotFound(spec.kind()))?;
    let square = spec.square_cm as f32;
    let found: Vec<([i32; 2], DVec2)> = detection
        .corners
        .iter()
        .map(|c| {
            let label = [
                (c.target_position.x / square).round() as i32 - 1,
                (c.target_position.y / square).round() as i32 - 1,
            ];
            (label, pixel_of(c.position.x, c.position.y))
        })
        .collect();
    if found.is_empty() {
        return Err(BoardMiss::NotFound(spec.kind()));
    }
    // The marker's border starts (1 - size) / 2 of a square from each corner: the window
    // stays inside that white gap, so the marker's edges do not pull the corner.
    let window = (0.5 * (1.0 - markers.size)).clamp(0.08, WINDOW_PER_CELL);
    Ok(refine(gray, &found, cell_px(&found), window))
}

/// A detector position in voxarm's pixel convention.
fn pixel_of(x: f32, y: f32) -> DVec2 {
    DVec2::new(
        f64::from(x) + PIXEL_CENTRE_OFFSET_PX,
        f64::from(y) + PIXEL_CENTRE_OFFSET_PX,
    )
}

/// The median image distance between corners one square apart.
fn cell_px(found: &[([i32; 2], DVec2)]) -> f64 {
    let mut steps: Vec<f64> = found
        .iter()
        .flat_map(|(g, p)| {
            found
                .iter()
                .filter(move |(h, _)| (h[0] - g[0]).abs() + (h[1] - g[1]).abs() == 1)
                .map(move |(_, q)| p.distance(*q))
        })
        .collect();
    if steps.is_empty() {
        return DEFAULT_CELL_PX;
    }
    let mid = steps.len() / 2;
    *steps.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Every detected corner refined by the image gradients in a window `window_per_cell` of a
/// square wide on each side. A corner the gradients do not confirm (no corner in the window,
/// or one farther than the detector could be off) is left out: one wrong corner costs a
/// lens solve more than a missing one.
fn refine(
    gray: &GrayImage,
    found: &[([i32; 2], DVec2)],
    cell_px: f64,
    window_per_cell: f64,
) -> Vec<BoardCorner> {
    let half =
        ((cell_px * window_per_cell).round() as u32).clamp(WINDOW_HALF_PX.0, WINDOW_HALF_PX.1);
    found
        .iter()
        .filter_map(|&(grid, at)| {
            subpix::refine(
                Picture::Gray(gray),
                at,
                half,
                Kind::Corner,
                MAX_REFINE_SHIFT_PX,
            )
            .map(|f| BoardCorner {
                grid,
                pixel_px: f.position_px,
            })
        })
        .collect()
}
