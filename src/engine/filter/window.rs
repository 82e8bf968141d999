//! The last frames of a parameter's track with their lag-product sums kept up to date, so a
//! refit costs O(h^3) instead of a pass over the window.

use std::collections::VecDeque;

use super::ar::LagMoments;

#[derive(Clone, Debug)]
pub(super) struct TrackWindow {
    values: VecDeque<f64>,
    /// Which values are measurements (the others are predictions of skipped frames).
    measured: VecDeque<bool>,
    capacity: usize,
    moments: LagMoments,
    /// Rows removed since the sums were last rebuilt from the values.
    removed_since_rebuild: usize,
    /// Scratch row, oldest sample first.
    row: Vec<f64>,
    row_measured: Vec<bool>,
}

impl TrackWindow {
    /// A window of `capacity` frames (> `max_order`) for fits up to `max_order`.
    pub(super) fn new(capacity: usize, max_order: usize) -> Self {
        Self {
            values: VecDeque::with_capacity(capacity + 1),
            measured: VecDeque::with_capacity(capacity + 1),
            capacity,
            moments: LagMoments::new(max_order),
            removed_since_rebuild: 0,
            row: Vec::with_capacity(max_order + 1),
            row_measured: Vec::with_capacity(max_order + 1),
        }
    }

    pub(super) fn moments(&self) -> &LagMoments {
        &self.moments
    }

    /// Appends a frame's value; `measured` = false for a prediction standing in for a
    /// skipped frame (it carries no measurement noise).
    pub(super) fn push(&mut self, value: f64, measured: bool) {
        let lags = self.moments.max_order();
        self.values.push_back(value);
        self.measured.push_back(measured);
        let n = self.values.len();
        if n > lags {
            self.load_row(n - 1 - lags);
            self.moments.add_row(&self.row, &self.row_measured, 1.0);
        }
        if n > self.capacity {
            self.load_row(0);
            self.moments.add_row(&self.row, &self.row_measured, -1.0);
            self.values.pop_front();
            self.measured.pop_front();
            self.removed_since_rebuild += 1;
            // Adding and removing rows leaves round-off behind; rebuilding once per window
            // length bounds it at the cost of one pass, amortised to O(h^2) per frame.
            if self.removed_since_rebuild >= self.capacity {
                self.rebuild();
            }
        }
    }

    fn load_row(&mut self, start: usize) {
        let lags = self.moments.max_order();
        self.row.clear();
        self.row
            .extend(self.values.range(start..=start + lags).copied());
        self.row_measured.clear();
        self.row_measured
            .extend(self.measured.range(start..=start + lags).copied());
    }

    fn rebuild(&mut self) {
        let lags = self.moments.max_order();
        self.moments = LagMoments::new(lags);
        for start in 0..self.values.len().saturating_sub(lags) {
            self.load_row(start);
            self.moments.add_row(&self.row, &self.row_measured, 1.0);
        }
        self.removed_since_rebuild = 0;
    }
}
