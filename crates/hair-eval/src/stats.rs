//! Small statistics helpers: mean and nearest-rank percentiles.

use serde::{Deserialize, Serialize};

/// Mean and 90th percentile of a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanP90 {
    /// Arithmetic mean (summed in f64).
    pub mean: f64,
    /// 90th percentile (nearest rank).
    pub p90: f64,
}

/// Nearest-rank percentile of an ascending-sorted, non-empty slice: the value at rank
/// `⌈q·n⌉` (1-based), `q ∈ [0, 1]`.
pub fn percentile_sorted(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    let rank = (q * n as f64).ceil().clamp(1.0, n as f64) as usize;
    sorted[rank - 1]
}

/// Mean of a slice (0 when empty).
pub fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        0.0
    } else {
        values.iter().sum::<f64>() / values.len() as f64
    }
}

/// [`MeanP90`] of `values` (sorted in place); zeros when empty.
pub fn mean_p90(values: &mut [f64]) -> MeanP90 {
    if values.is_empty() {
        return MeanP90 {
            mean: 0.0,
            p90: 0.0,
        };
    }
    values.sort_by(f64::total_cmp);
    MeanP90 {
        mean: mean(values),
        p90: percentile_sorted(values, 0.9),
    }
}
