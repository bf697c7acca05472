//! Point budgets: fewer points per strand for the files people open.
//!
//! A traced strand carries a point every tracing step (about 1.4 mm, 200–540 points on a long
//! style); a DCC tool, a game engine or a simulator wants the fewest points that keep the shape.
//! [`apply_budget`] gives every strand either
//!
//! - [`PointBudget::Tolerance`]: the fewest of its own points (root and tip always) such that the
//!   simplified polyline stays within `tolerance_m` of the original, at least `min_points` and at
//!   most `max_points` of them; or
//! - [`PointBudget::Count`]: exactly `points` points, uniform in arc length (engines' guide
//!   counts: 4/8/16/32/64), per-point attributes interpolated ([`Groom::resampled_to_count`]).
//!
//! # The tolerance mode
//! Ramer–Douglas–Peucker refined greedily from one heap: start from the chord root → tip; while a
//! segment's farthest original point lies more than `tolerance_m` from it (the **point-to-segment**
//! distance, not the distance to the infinite line), split the segment with the largest such
//! distance at that point. Without the cap this keeps exactly the points recursive RDP keeps; with
//! it, the `max_points` most important ones. Below the floor the same rule goes on past the
//! tolerance (the worst remaining point first). Ties go to the earlier segment, so the result is
//! deterministic and independent of the thread count (strands run in parallel, each alone).
//!
//! Why this bounds the Hausdorff distance: every original point of a kept segment `[a, b]` lies
//! within `t` of the chord `ab` (a convex set), so every original segment does too (the distance
//! to a convex set is convex along a segment): original → simplified ≤ `t`. The original path
//! runs continuously from `a` to `b` inside the capsule of radius `t` around `ab`, so its
//! projection onto the chord covers it and every chord point has an original point within `t`:
//! simplified → original ≤ `t`. Hence the symmetric Hausdorff distance is ≤ `t` unless the cap
//! stopped a strand (counted in [`BudgetReport::strands_at_cap`]).
//!
//! Simplifying a simplified groom again changes nothing: the points kept are original points and
//! the farthest point of a segment among a subset containing it is the same point.
//!
//! Kept points keep their per-point widths and colours; strand attributes are unchanged.
//!
//! # Units
//! Metres.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::{DVec3, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::groom::{Groom, GroomBuilder, GroomError};

/// Default tolerance of [`PointBudget::Tolerance`]: 0.15 mm, a tenth of the tracing step and
/// about two hair widths; well under the 2 mm of the finest F1 radius used to score grooms.
///
/// # Units
/// Metres.
pub const DEFAULT_TOLERANCE: f32 = 1.5e-4;
/// Default floor of points per strand (root, tip and two more, so a strand can bend; the
/// smallest guide count engines use).
pub const DEFAULT_MIN_POINTS: usize = 4;
/// Default cap of points per strand in the tolerance mode: room for curled strands at the
/// default tolerance (30 cm of 18 mm / 6 mm curls take 273 points, 20 cm of 8 mm / 4 mm coils
/// 399), far above what straight hair needs (about 13–50).
pub const DEFAULT_MAX_POINTS: usize = 512;
/// Most points a strand may have in either mode (the `.hair` format counts segments in `u16`).
pub const MAX_POINTS_PER_STRAND: usize = u16::MAX as usize + 1;

/// How many points each strand keeps (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum PointBudget {
    /// The fewest original points within a tolerance of the original polyline.
    Tolerance {
        /// Largest allowed Hausdorff distance between the simplified and the original strand
        /// (≥ 0, finite).
        ///
        /// # Units
        /// Metres.
        tolerance_m: f32,
        /// Floor (≥ 2; a strand with fewer points keeps them all).
        min_points: usize,
        /// Cap (≥ `min_points`, ≤ [`MAX_POINTS_PER_STRAND`]).
        max_points: usize,
    },
    /// Exactly this many points per strand, uniform in arc length (2..=[`MAX_POINTS_PER_STRAND`]).
    Count {
        /// Points per strand.
        points: usize,
    },
}

impl Default for PointBudget {
    fn default() -> Self {
        PointBudget::Tolerance {
            tolerance_m: DEFAULT_TOLERANCE,
            min_points: DEFAULT_MIN_POINTS,
            max_points: DEFAULT_MAX_POINTS,
        }
    }
}

impl PointBudget {
    /// The tolerance mode with the default floor and cap.
    pub fn tolerance(tolerance_m: f32) -> Self {
        PointBudget::Tolerance {
            tolerance_m,
            min_points: DEFAULT_MIN_POINTS,
            max_points: DEFAULT_MAX_POINTS,
        }
    }

    /// Checks the parameters; the error names the parameter and the allowed range.
    pub fn validate(&self) -> Result<(), GroomError> {
        match *self {
            PointBudget::Tolerance {
                tolerance_m,
                min_points,
                max_points,
            } => {
                if !(tolerance_m.is_finite() && tolerance_m >= 0.0) {
                    return Err(GroomError::BadParameter {
                        name: "tolerance_m",
                        value: f64::from(tolerance_m),
                        expected: "a finite tolerance >= 0 (metres)",
                    });
                }
                if min_points < 2 {
                    return Err(GroomError::BadParameter {
                        name: "min_points",
                        value: min_points as f64,
                        expected: "at least 2 points per strand (root and tip)",
                    });
                }
                if max_points < min_points || max_points > MAX_POINTS_PER_STRAND {
                    return Err(GroomError::BadParameter {
                        name: "max_points",
                        value: max_points as f64,
                        expected: "min_points <= max_points <= 65536",
                    });
                }
                Ok(())
            }
            PointBudget::Count { points } => {
                if !(2..=MAX_POINTS_PER_STRAND).contains(&points) {
                    return Err(GroomError::BadParameter {
                        name: "points_per_strand",
                        value: points as f64,
                        expected: "2..=65536 points per strand (engines use 4, 8, 16, 32, 64)",
                    });
                }
                Ok(())
            }
        }
    }
}

/// What [`apply_budget`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct BudgetReport {
    /// Points before.
    pub points_before: usize,
    /// Points after.
    pub points_after: usize,
    /// Strands the cap stopped while a point was still farther than the tolerance (their
    /// deviation can exceed it; 0 in the count mode).
    pub strands_at_cap: usize,
    /// Largest distance of a dropped original point from its simplified segment, over all
    /// strands (the Hausdorff distance of the worst strand; 0 in the count mode, which does not
    /// measure it).
    ///
    /// # Units
    /// Metres.
    pub max_deviation_m: f32,
}

/// Applies a point budget to every strand (see the module docs). Strand attributes are kept;
/// per-point widths and colours are kept with their points (tolerance) or interpolated (count).
pub fn apply_budget(
    groom: &Groom,
    budget: &PointBudget,
) -> Result<(Groom, BudgetReport), GroomError> {
    budget.validate()?;
    match *budget {
        PointBudget::Count { points } => {
            let out = groom.resampled_to_count(points)?;
            let report = BudgetReport {
                points_before: groom.point_count(),
                points_after: out.point_count(),
                strands_at_cap: 0,
                max_deviation_m: 0.0,
            };
            Ok((out, report))
        }
        PointBudget::Tolerance {
            tolerance_m,
            min_points,
            max_points,
        } => {
            let kept: Vec<Simplified> = (0..groom.strand_count())
                .into_par_iter()
                .map(|i| {
                    let s = groom.strand(i).expect("i < strand_count");
                    simplify_polyline(s.points, tolerance_m, min_points, max_points)
                })
                .collect();
            let total: usize = kept.iter().map(|k| k.indices.len()).sum();
            let mut b = GroomBuilder::with_capacity(groom.strand_count(), total);
            let (mut pts, mut pw, mut pc) = (Vec::new(), Vec::new(), Vec::new());
            let mut report = BudgetReport {
                points_before: groom.point_count(),
                points_after: total,
                ..BudgetReport::default()
            };
            for (s, k) in groom.strands().zip(&kept) {
                pts.clear();
                pw.clear();
                pc.clear();
                pts.extend(k.indices.iter().map(|&j| s.points[j]));
                if let Some(w) = s.point_width {
                    pw.extend(k.indices.iter().map(|&j| w[j]));
                }
                if let Some(c) = s.point_color {
                    pc.extend(k.indices.iter().map(|&j| c[j]));
                }
                b.push_strand_full(
                    &pts,
                    s.attributes,
                    s.point_width.map(|_| &pw[..]),
                    s.point_color.map(|_| &pc[..]),
                );
                report.strands_at_cap += usize::from(k.deviation_m > f64::from(tolerance_m));
                report.max_deviation_m = report.max_deviation_m.max(k.deviation_m as f32);
            }
            Ok((b.build()?, report))
        }
    }
}

/// One strand simplified by [`simplify_polyline`].
#[derive(Clone, Debug, PartialEq)]
pub struct Simplified {
    /// Indices of the kept points, increasing, first `0` and last `len − 1`.
    pub indices: Vec<usize>,
    /// Largest point-to-segment distance of a dropped point (0 when every point is kept).
    ///
    /// # Units
    /// Metres.
    pub deviation_m: f64,
}

/// A segment `[a, b]` of kept points and its farthest interior original point.
#[derive(Clone, Copy, Debug)]
struct Segment {
    a: usize,
    b: usize,
    far: usize,
    distance: f64,
}

impl PartialEq for Segment {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Segment {}
impl PartialOrd for Segment {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Segment {
    /// Larger distance first; on a tie, the earlier segment first.
    fn cmp(&self, other: &Self) -> Ordering {
        self.distance
            .total_cmp(&other.distance)
            .then_with(|| other.a.cmp(&self.a))
    }
}

/// Distance from `p` to the segment `[a, b]` (to `a` when the segment is degenerate).
fn point_segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

fn farthest(points: &[Vec3], a: usize, b: usize) -> Option<Segment> {
    if b <= a + 1 {
        return None;
    }
    let (pa, pb) = (points[a].as_dvec3(), points[b].as_dvec3());
    let mut best = Segment {
        a,
        b,
        far: a + 1,
        distance: -1.0,
    };
    for (k, p) in points.iter().enumerate().take(b).skip(a + 1) {
        let d = point_segment_distance(p.as_dvec3(), pa, pb);
        if d > best.distance {
            best.far = k;
            best.distance = d;
        }
    }
    Some(best)
}

/// Simplifies one polyline (see the module docs): the indices of the points kept.
///
/// `min_points` is clamped to the point count; a polyline of ≤ 2 points is kept as it is.
///
/// # Units
/// `tolerance_m` in metres.
pub fn simplify_polyline(
    points: &[Vec3],
    tolerance_m: f32,
    min_points: usize,
    max_points: usize,
) -> Simplified {
    let n = points.len();
    if n <= 2 {
        return Simplified {
            indices: (0..n).collect(),
            deviation_m: 0.0,
        };
    }
    let tolerance = f64::from(tolerance_m);
    let min_points = min_points.min(n);
    let max_points = max_points.max(min_points).max(2);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut count = 2;
    let mut heap = BinaryHeap::new();
    heap.extend(farthest(points, 0, n - 1));
    while let Some(&top) = heap.peek() {
        let needed = count < min_points || top.distance > tolerance;
        if !needed || count >= max_points {
            break;
        }
        heap.pop();
        keep[top.far] = true;
        count += 1;
        heap.extend(farthest(points, top.a, top.far));
        heap.extend(farthest(points, top.far, top.b));
    }
    Simplified {
        indices: (0..n).filter(|&k| keep[k]).collect(),
        deviation_m: heap.peek().map_or(0.0, |s| s.distance.max(0.0)),
    }
}
