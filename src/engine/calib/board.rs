//! Calibration boards: the printed chessboard's layout, and its corners found in an image.
//!
//! Detection is the `calib-targets` crate's chessboard detector (ChESS corners, a labelled
//! grid, sub-pixel positions; partial boards are fine). Its labels start at the visual
//! top-left corner of what it found, so two images of one board may be labelled from
//! different corners: harmless for a lens solve, where each image has its own board pose.
//! Its ChESS positions are 0.1 to 0.3 px from the true corners on clean rendered boards, so
//! every corner is refined by [`super::subpix`] (gradients orthogonal to the edges), which
//! brings them to a few hundredths of a pixel.

use glam::DVec2;
use image::GrayImage;
use serde::{Deserialize, Serialize};

use super::subpix::{self, Kind, Picture};

/// The printed chessboard. Only `square_cm` enters a solve, and only the board poses: the
/// lens does not depend on the board's scale. `inner_corners` is what the studio prints and
/// what a detection larger than the board is checked against.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoardSpec {
    /// Inner corners across and down the board (squares minus one).
    pub inner_corners: [u32; 2],
    pub square_cm: f64,
}

impl Default for BoardSpec {
    /// OpenCV's sample board: 9 x 6 inner corners; 3 cm squares (an A3 print).
    fn default() -> Self {
        Self {
            inner_corners: [9, 6],
            square_cm: 3.0,
        }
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

/// Why no board was taken from a picture.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BoardMiss {
    #[error("no chessboard found")]
    NotFound,
    #[error(
        "a grid of {found:?} inner corners, larger than calibration.board's {expected:?}; set calibration.board.inner_corners to the printed board"
    )]
    Larger { found: [u32; 2], expected: [u32; 2] },
}

/// Finds a chessboard in a grey image: its labelled corners, or why not (none found, or one
/// larger than `spec`: a mislabelled grid or another board).
pub fn find_chessboard(gray: &GrayImage, spec: &BoardSpec) -> Result<Vec<BoardCorner>, BoardMiss> {
    use calib_targets::{chessboard::ChessboardParams, detect};
    let chess = detect::default_chess_config();
    let detection =
        detect::detect_chessboard_best(gray, &chess, &ChessboardParams::sweep_default())
            .map_err(|_| BoardMiss::NotFound)?;
    let cell_px = f64::from(detection.cell_size.unwrap_or(10.0));
    let half =
        ((cell_px * WINDOW_PER_CELL).round() as u32).clamp(WINDOW_HALF_PX.0, WINDOW_HALF_PX.1);
    let corners: Vec<BoardCorner> = detection
        .corners
        .iter()
        .map(|c| {
            let found = DVec2::new(
                f64::from(c.position.x) + PIXEL_CENTRE_OFFSET_PX,
                f64::from(c.position.y) + PIXEL_CENTRE_OFFSET_PX,
            );
            let refined = subpix::refine(
                Picture::Gray(gray),
                found,
                half,
                Kind::Corner,
                MAX_REFINE_SHIFT_PX,
            )
            .map_or(found, |f| f.position_px);
            BoardCorner {
                grid: [c.grid.u, c.grid.v],
                pixel_px: refined,
            }
        })
        .collect();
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
        return Err(BoardMiss::NotFound);
    }
    if a.max(b) > big || a.min(b) > small {
        return Err(BoardMiss::Larger {
            found: [a, b],
            expected: spec.inner_corners,
        });
    }
    Ok(corners)
}
