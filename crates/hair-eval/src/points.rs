//! Strand points with tangents: the common input of the point-based metrics.

use std::num::NonZeroUsize;

use glam::Vec3;
use hair_groom::Groom;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use crate::EvalError;

/// Points with oriented unit tangents, shape `[P]` each, plus a k-d tree over the points.
///
/// Built from a groom ([`OrientedPoints::from_groom`]: tangents point root → tip) or from any
/// field samples ([`OrientedPoints::new`]). A zero tangent (degenerate strand) never matches an
/// angle threshold.
///
/// # Units
/// Positions in metres.
pub struct OrientedPoints {
    positions: Vec<Vec3>,
    tangents: Vec<Vec3>,
    tree: ImmutableKdTree<f32, 3>,
}

impl std::fmt::Debug for OrientedPoints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OrientedPoints")
            .field("len", &self.positions.len())
            .finish_non_exhaustive()
    }
}

impl OrientedPoints {
    /// Samples of a field: `positions[i]` with orientation `orientations[i]` (normalised here).
    ///
    /// # Errors
    /// [`EvalError::LengthMismatch`], [`EvalError::Empty`], [`EvalError::BadValue`] for a
    /// non-finite position or a zero / non-finite orientation.
    pub fn new(positions: Vec<Vec3>, orientations: Vec<Vec3>) -> Result<Self, EvalError> {
        if positions.len() != orientations.len() {
            return Err(EvalError::LengthMismatch {
                what: "positions vs orientations",
                left: positions.len(),
                right: orientations.len(),
            });
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(EvalError::BadValue {
                what: "position",
                index: i,
            });
        }
        let mut tangents = orientations;
        for (i, t) in tangents.iter_mut().enumerate() {
            match t.try_normalize() {
                Some(u) => *t = u,
                None => {
                    return Err(EvalError::BadValue {
                        what: "orientation",
                        index: i,
                    });
                }
            }
        }
        Self::build(positions, tangents, "point set")
    }

    /// The points of `groom` resampled every `spacing` (see `Groom::resampled`), with the
    /// oriented (root → tip) tangent of each: central differences inside a strand, one-sided
    /// at its ends.
    ///
    /// # Units
    /// `spacing` in metres (> 0); [`crate::DEFAULT_RESAMPLE_SPACING`] is 1 mm.
    ///
    /// # Errors
    /// [`EvalError::Empty`] for a groom without strands, [`EvalError::Groom`] for a bad spacing.
    pub fn from_groom(groom: &Groom, spacing: f32) -> Result<Self, EvalError> {
        let g = groom.resampled(spacing)?;
        let (positions, tangents) = groom_tangents(&g);
        Self::build(positions, tangents, "groom")
    }

    /// Like [`OrientedPoints::from_groom`] without resampling (the groom's own points).
    ///
    /// # Errors
    /// [`EvalError::Empty`] for a groom without strands.
    pub fn from_groom_points(groom: &Groom) -> Result<Self, EvalError> {
        let (positions, tangents) = groom_tangents(groom);
        Self::build(positions, tangents, "groom")
    }

    fn build(
        positions: Vec<Vec3>,
        tangents: Vec<Vec3>,
        which: &'static str,
    ) -> Result<Self, EvalError> {
        if positions.is_empty() {
            return Err(EvalError::Empty { which });
        }
        let arr: Vec<[f32; 3]> = positions.iter().map(|p| p.to_array()).collect();
        let tree = ImmutableKdTree::new_from_slice(&arr)
            .expect("a non-empty set of finite points builds a k-d tree");
        Ok(OrientedPoints {
            positions,
            tangents,
            tree,
        })
    }

    /// The points, shape `[P]`.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
    /// The unit tangents (zero where undefined), shape `[P]`.
    pub fn tangents(&self) -> &[Vec3] {
        &self.tangents
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    /// Always false (an empty set cannot be built).
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Index and squared distance of the nearest point to `q`.
    ///
    /// # Units
    /// Squared metres.
    pub fn nearest(&self, q: Vec3) -> (usize, f32) {
        let n = self
            .tree
            .query(&q.to_array())
            .nearest_one::<SquaredEuclidean<f32>>()
            .execute();
        (n.item as usize, n.distance)
    }

    /// Indices and squared distances of the `k` points nearest to `q`, nearest first (fewer
    /// when the set is smaller).
    ///
    /// # Units
    /// Squared metres.
    pub fn nearest_k(&self, q: Vec3, k: NonZeroUsize) -> impl Iterator<Item = (usize, f32)> {
        self.tree
            .query(&q.to_array())
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute()
            .into_iter()
            .map(|n| (n.item as usize, n.distance))
    }

    /// Whether some point lies within `radius` of `q` (inclusive) with unit tangent `t`
    /// satisfying `|t · tangent| ≥ min_abs_cos` (an unoriented angle ≤ θ for
    /// `min_abs_cos = cos θ`).
    ///
    /// # Units
    /// `radius` in metres.
    pub fn has_match(&self, q: Vec3, t: Vec3, radius: f32, min_abs_cos: f32) -> bool {
        // Most matched queries match their nearest point: answer those without visiting the
        // whole ball (same result: the nearest point is one of the ball's points).
        let (nearest, d2) = self.nearest(q);
        if d2 > radius * radius {
            return false;
        }
        if self.tangents[nearest].dot(t).abs() >= min_abs_cos {
            return true;
        }
        let mut found = false;
        self.tree
            .query(&q.to_array())
            .within::<SquaredEuclidean<f32>>(radius * radius)
            .unsorted()
            .visit(|n| {
                if !found && self.tangents[n.item as usize].dot(t).abs() >= min_abs_cos {
                    found = true;
                }
            });
        found
    }

    /// Whether any point lies within `radius` of `q` (inclusive).
    ///
    /// # Units
    /// `radius` in metres.
    pub fn any_within(&self, q: Vec3, radius: f32) -> bool {
        self.nearest(q).1 <= radius * radius
    }
}

/// Points and oriented tangents of every strand of `g`, in order.
fn groom_tangents(g: &Groom) -> (Vec<Vec3>, Vec<Vec3>) {
    let offsets = g.offsets();
    let pts = g.points();
    let tangents: Vec<Vec3> = (0..g.strand_count())
        .into_par_iter()
        .flat_map_iter(|s| {
            let p = &pts[offsets[s]..offsets[s + 1]];
            let n = p.len();
            (0..n).map(move |k| {
                let a = p[k.saturating_sub(1)];
                let b = p[(k + 1).min(n - 1)];
                (b - a).normalize_or_zero()
            })
        })
        .collect();
    (pts.to_vec(), tangents)
}
