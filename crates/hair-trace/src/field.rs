//! Orientation samples ([`OrientationField`]) and the interpolated field the tracer follows.
//!
//! The paper (§"Strand Tracing") blends the samples `sᵢ` within a ball of radius `r` around the
//! query point `x`:
//!
//! ```text
//! o(x) = normalize( Σᵢ wᵢ oᵢ / Σᵢ wᵢ ),   wᵢ = 1 / max(‖x − sᵢ‖, ε)
//! ```
//!
//! where `r` is the mean nearest-neighbour distance of the **volume** samples and `ε = 10⁻³ r`
//! keeps the weight of a sample under the query finite. The samples are **oriented** (root →
//! tip: diffusion Stages II and III resolve the signs), each keeps its own sign, and the strand
//! follows `o` as it is. That is [`crate::Blend::Oriented`].
//!
//! [`crate::Blend::Aligned`] (the default) departs from it: each sample is first sign-aligned
//! to the strand's current heading `h`,
//!
//! ```text
//! o(x, h) = normalize( Σᵢ wᵢ σᵢ oᵢ ),   σᵢ = sign(oᵢ · h),
//! ```
//!
//! so the result never points against `h`. Where Stage II's signs are inconsistent (antiparallel
//! samples in one neighbourhood), antiparallel neighbours then reinforce instead of cancelling;
//! the price is that tracing reads the field as unoriented: a strand keeps the sense it started
//! with and can run against the oriented field (the wrong way round a bun's coil, back up a
//! tail).
//!
//! [`crate::Blend::Guided`] keeps the aligned blend but takes the sign reference from the
//! oriented one: the tracer aligns the samples to the heading turned toward the side that the
//! oriented blend leans to (see [`crate::integrate`]), and a baked node is the blend
//! sign-aligned to the oriented blend at the node (not to its nearest sample), so nodes that mix
//! samples along and across a strand keep the oriented field's side.
//!
//! Every sample kind (volume, surface, scalp) takes part in the blend; only the volume samples
//! define `r`. The normalisation by `Σ wᵢ` does not change the direction and is skipped.
//!
//! Two evaluators implement either blend (see [`crate::Interpolation`]):
//! - [`DirectField`]: the exact blend, from a uniform grid of cell size ≥ `r` over the samples
//!   (counting-sorted, so the samples of a row of cells are contiguous; no allocation per query).
//!   Where no sample lies within `r` it falls back to the nearest sample (kiddo; aligned to `h`
//!   under `Aligned`), or reports "no field" ([`crate::Fallback`]).
//! - [`BakedField`]: the blend evaluated once at the nodes of a regular grid of spacing
//!   `h = bake_spacing_factor · r` and a query is the trilinear blend of the 8 surrounding node
//!   vectors, normalised. `Aligned`: each node is the blend sign-aligned to its nearest sample
//!   within `r`, and each node vector is sign-aligned to the heading in the query. `Oriented`:
//!   each node is the plain oriented blend (its nearest sample's orientation where that blend
//!   cancels), and the query blends the node vectors as they are. Only blocks of `8³` nodes that
//!   meet the `r + 2h` neighbourhood of a sample are stored (quantised to `i16`). Stored nodes
//!   with no sample within `r` take the value of the nearest non-empty node (breadth-first over
//!   the stored nodes, a city-block approximation of "nearest sample") under
//!   [`crate::Fallback::Nearest`], and a query whose cell touches an unstored block takes the
//!   nearest sample's orientation; under [`crate::Fallback::Stop`] such nodes stay empty (a
//!   query whose non-empty corners carry less than half the trilinear weight reports "no
//!   field").

use std::collections::VecDeque;
use std::num::NonZero;

use glam::{Vec3, Vec3A};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{Blend, Fallback};

/// What a sample of the orientation field stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SampleKind {
    /// A sample inside the hair volume Ω (`S^Ω` in the paper): defines the blend radius `r` and is
    /// a gap-filling seed.
    Volume,
    /// A sample on the hair surface ∂Ω.
    Surface,
    /// A sample on the scalp.
    Scalp,
}

/// Why an [`OrientationField`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FieldError {
    /// The per-sample arrays differ in length.
    #[error(
        "positions ({positions}), orientations ({orientations}) and kinds ({kinds}) must have one entry per sample"
    )]
    LengthMismatch {
        /// Number of positions.
        positions: usize,
        /// Number of orientations.
        orientations: usize,
        /// Number of kinds.
        kinds: usize,
    },
    /// A position has a NaN or infinite coordinate.
    #[error("sample {index} has a non-finite position {position:?}; remove it")]
    NonFinitePosition {
        /// Sample index.
        index: usize,
        /// The position as given.
        position: [f32; 3],
    },
    /// An orientation is (near) zero or not finite, so it has no direction.
    #[error(
        "sample {index} has orientation {orientation:?}, which cannot be normalised; give a unit vector"
    )]
    BadOrientation {
        /// Sample index.
        index: usize,
        /// The orientation as given.
        orientation: [f32; 3],
    },
    /// Fewer than two volume samples: the blend radius (their mean nearest-neighbour distance) is
    /// undefined.
    #[error(
        "the field has {count} volume sample(s); at least 2 are needed to derive the blend radius r"
    )]
    TooFewVolumeSamples {
        /// Number of volume samples.
        count: usize,
    },
    /// The volume samples' mean nearest-neighbour distance is zero (all coincide).
    #[error(
        "the volume samples' mean nearest-neighbour distance is {distance}; remove duplicate samples"
    )]
    DegenerateSpacing {
        /// The mean nearest-neighbour distance (metres).
        distance: f32,
    },
}

/// A volumetric orientation field given at scattered samples (the output of diffusion Stage III).
///
/// Invariants (checked by [`OrientationField::new`]): one position, one **unit** orientation and
/// one kind per sample; every position finite.
///
/// # Units
/// Positions in metres; orientations are unit vectors (oriented: root → tip).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrientationField {
    positions: Vec<Vec3>,
    orientations: Vec<Vec3>,
    kinds: Vec<SampleKind>,
}

impl OrientationField {
    /// Validates the arrays and builds a field. Orientations are normalised; one shorter than
    /// `1e-6` (or non-finite) is an error.
    pub fn new(
        positions: Vec<Vec3>,
        mut orientations: Vec<Vec3>,
        kinds: Vec<SampleKind>,
    ) -> Result<Self, FieldError> {
        if positions.len() != orientations.len() || positions.len() != kinds.len() {
            return Err(FieldError::LengthMismatch {
                positions: positions.len(),
                orientations: orientations.len(),
                kinds: kinds.len(),
            });
        }
        if let Some(index) = positions.iter().position(|p| !p.is_finite()) {
            return Err(FieldError::NonFinitePosition {
                index,
                position: positions[index].to_array(),
            });
        }
        for (index, o) in orientations.iter_mut().enumerate() {
            let len = o.length();
            if !(len.is_finite() && len > 1e-6) {
                return Err(FieldError::BadOrientation {
                    index,
                    orientation: o.to_array(),
                });
            }
            *o /= len;
        }
        Ok(Self {
            positions,
            orientations,
            kinds,
        })
    }

    /// A field whose samples are all [`SampleKind::Volume`].
    pub fn from_volume(positions: Vec<Vec3>, orientations: Vec<Vec3>) -> Result<Self, FieldError> {
        let kinds = vec![SampleKind::Volume; positions.len()];
        Self::new(positions, orientations, kinds)
    }

    /// Sample positions, shape `[N]` (metres).
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Unit sample orientations, shape `[N]`.
    pub fn orientations(&self) -> &[Vec3] {
        &self.orientations
    }

    /// Sample kinds, shape `[N]`.
    pub fn kinds(&self) -> &[SampleKind] {
        &self.kinds
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when the field has no samples.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Indices of the volume samples, ascending.
    pub fn volume_indices(&self) -> Vec<usize> {
        (0..self.len())
            .filter(|&i| self.kinds[i] == SampleKind::Volume)
            .collect()
    }

    /// Mean distance from each volume sample to its nearest other volume sample (`r` in the
    /// paper), computed with a kiddo k-d tree and summed in `f64`.
    ///
    /// # Units
    /// Metres.
    pub fn mean_nearest_neighbour_distance(&self) -> Result<f32, FieldError> {
        let volume: Vec<[f32; 3]> = self
            .positions
            .iter()
            .zip(&self.kinds)
            .filter(|(_, k)| **k == SampleKind::Volume)
            .map(|(p, _)| p.to_array())
            .collect();
        if volume.len() < 2 {
            return Err(FieldError::TooFewVolumeSamples {
                count: volume.len(),
            });
        }
        let tree: ImmutableKdTree<f32, 3> = ImmutableKdTree::new_from_slice(&volume)
            .expect("a k-d tree over a non-empty set of finite points builds");
        let two = NonZero::new(2usize).expect("2 is non-zero");
        // Distances in parallel, summed in order: the same radius for any thread count.
        let distances: Vec<f64> = volume
            .par_iter()
            .map(|q| {
                let hits = tree
                    .query(q)
                    .nearest_n::<SquaredEuclidean<f32>>(two)
                    .execute();
                // The first hit is the sample itself (or a duplicate at distance 0); the largest
                // of the two squared distances is the nearest *other* sample.
                let d2 = hits.iter().map(|h| h.distance).fold(0.0f32, f32::max);
                f64::from(d2.sqrt())
            })
            .collect();
        let sum: f64 = distances.iter().sum();
        let distance = (sum / volume.len() as f64) as f32;
        if distance.is_finite() && distance > 0.0 {
            Ok(distance)
        } else {
            Err(FieldError::DegenerateSpacing { distance })
        }
    }
}

/// Evaluates the interpolated orientation at a point (see the module docs for the two blends).
pub trait FieldSampler: Sync {
    /// The unit orientation at `x`, or `None` when the field is undefined there (no sample
    /// within `r` under [`Fallback::Stop`], or a blend that cancels exactly). Under
    /// [`Blend::Aligned`] it has a non-negative dot product with `heading`; under
    /// [`Blend::Oriented`] it is the field's own orientation (root → tip) and `heading` is
    /// unused.
    fn orientation(&self, x: Vec3, heading: Vec3) -> Option<Vec3>;

    /// [`FieldSampler::orientation`], allowed to keep data between the calls of one strand in
    /// `cache` (the baked field keeps the last grid cell's corners: consecutive RK2 evaluations
    /// `r/8` apart mostly share a cell). The result is identical to `orientation`'s.
    fn orientation_cached(&self, x: Vec3, heading: Vec3, cache: &mut FieldCache) -> Option<Vec3> {
        let _ = cache;
        self.orientation(x, heading)
    }
}

/// Scratch of [`FieldSampler::orientation_cached`] for one strand (start each strand with
/// [`FieldCache::default`]).
#[derive(Clone, Debug)]
pub struct FieldCache {
    /// Whether the strand is traced root → tip (oriented scalp samples then keep their sign).
    rooted: bool,
    /// Linear index of the cached cell, `usize::MAX` when none.
    cell: usize,
    /// The cell's 8 corner vectors, `dz·4 + dy·2 + dx`.
    corners: [Vec3A; 8],
}

impl Default for FieldCache {
    fn default() -> Self {
        Self {
            rooted: false,
            cell: usize::MAX,
            corners: [Vec3A::ZERO; 8],
        }
    }
}

impl FieldCache {
    /// A cache for a strand traced from its root toward its tip.
    pub fn rooted() -> Self {
        Self {
            rooted: true,
            ..Self::default()
        }
    }
}

/// Largest number of cells of a [`SampleGrid`]; coarser cells are used beyond it.
const MAX_GRID_CELLS: usize = 1 << 24;

/// Samples within `r` of a bake node handled in one pass (more take a second pass).
const BAKE_NEIGHBOURS: usize = 48;

/// Largest number of nodes of a [`BakedField`]; a coarser spacing is used beyond it.
pub(crate) const MAX_BAKE_NODES: usize = 1 << 25;

/// Largest number of blocks (stored or not) of a [`BakedField`]'s block table.
const MAX_BAKE_BLOCKS: usize = 1 << 22;

/// A uniform grid over the samples with cell size ≥ `r`: samples counting-sorted by cell, so the
/// cells `x0..=x1` of one `(y, z)` row are one contiguous range.
pub(crate) struct SampleGrid {
    origin: Vec3,
    inv_cell: f32,
    dims: [usize; 3],
    /// `start[c]..start[c + 1]` are the samples of cell `c`; length `cells + 1`.
    start: Vec<u32>,
    positions: Vec<Vec3>,
    orientations: Vec<Vec3>,
    r: f32,
    r2: f32,
    eps: f32,
}

impl SampleGrid {
    /// Builds the grid over `positions` (shape `[N]`, `N ≥ 1`) for blend radius `r > 0`.
    pub(crate) fn new(positions: &[Vec3], orientations: &[Vec3], r: f32) -> Self {
        let (lo, hi) = bounds(positions);
        let origin = lo - Vec3::splat(r);
        let extent = (hi + Vec3::splat(r)) - origin;
        let cell = grid_spacing(extent, r, MAX_GRID_CELLS);
        let dims = grid_dims(extent, cell);
        let inv_cell = 1.0 / cell;
        let ncells = dims[0] * dims[1] * dims[2];
        let cell_of = |p: Vec3| {
            let g = ((p - origin) * inv_cell).as_uvec3();
            let g = [
                (g.x as usize).min(dims[0] - 1),
                (g.y as usize).min(dims[1] - 1),
                (g.z as usize).min(dims[2] - 1),
            ];
            (g[2] * dims[1] + g[1]) * dims[0] + g[0]
        };
        let cells: Vec<usize> = positions.iter().map(|&p| cell_of(p)).collect();
        let mut start = vec![0u32; ncells + 1];
        for &c in &cells {
            start[c + 1] += 1;
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        let mut fill: Vec<u32> = start[..ncells].to_vec();
        let mut sorted_p = vec![Vec3::ZERO; positions.len()];
        let mut sorted_o = vec![Vec3::ZERO; positions.len()];
        for (i, &c) in cells.iter().enumerate() {
            let k = fill[c] as usize;
            fill[c] += 1;
            sorted_p[k] = positions[i];
            sorted_o[k] = orientations[i];
        }
        Self {
            origin,
            inv_cell,
            dims,
            start,
            positions: sorted_p,
            orientations: sorted_o,
            r,
            r2: r * r,
            eps: 1e-3 * r,
        }
    }

    /// Calls `f(position, orientation)` for every sample whose cell meets the ball of radius `r`
    /// around `x` (a superset of the samples within `r`).
    #[inline]
    fn for_candidates(&self, x: Vec3, mut f: impl FnMut(Vec3, Vec3)) {
        let lo = (x - Vec3::splat(self.r) - self.origin) * self.inv_cell;
        let hi = (x + Vec3::splat(self.r) - self.origin) * self.inv_cell;
        let max = [
            self.dims[0] as f32 - 1.0,
            self.dims[1] as f32 - 1.0,
            self.dims[2] as f32 - 1.0,
        ];
        if hi.x < 0.0 || hi.y < 0.0 || hi.z < 0.0 || lo.x > max[0] || lo.y > max[1] || lo.z > max[2]
        {
            return;
        }
        let clamp = |v: f32, m: f32| v.clamp(0.0, m) as usize;
        let (x0, x1) = (clamp(lo.x, max[0]), clamp(hi.x, max[0]));
        let (y0, y1) = (clamp(lo.y, max[1]), clamp(hi.y, max[1]));
        let (z0, z1) = (clamp(lo.z, max[2]), clamp(hi.z, max[2]));
        for z in z0..=z1 {
            for y in y0..=y1 {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let a = self.start[row + x0] as usize;
                let b = self.start[row + x1 + 1] as usize;
                for k in a..b {
                    f(self.positions[k], self.orientations[k]);
                }
            }
        }
    }

    /// The unnormalised blend `Σ wᵢ σᵢ oᵢ` at `x`, with `σᵢ` aligning each sample to `heading`
    /// when `align` (else `σᵢ = 1`: the samples' own orientation); `None` when no sample lies
    /// within `r`.
    #[inline]
    pub(crate) fn sum(&self, x: Vec3, heading: Vec3, align: bool) -> Option<Vec3> {
        let mut acc = Vec3::ZERO;
        let mut any = false;
        self.for_candidates(x, |p, o| {
            let d2 = (p - x).length_squared();
            if d2 <= self.r2 {
                let w = 1.0 / d2.sqrt().max(self.eps);
                let s = if align && o.dot(heading) < 0.0 { -w } else { w };
                acc += s * o;
                any = true;
            }
        });
        any.then_some(acc)
    }

    /// The blend at `x` (module docs), sign-aligned to `heading` ([`Blend::Aligned`]); `None`
    /// when no sample lies within `r` or the blend cancels.
    #[inline]
    pub(crate) fn blend(&self, x: Vec3, heading: Vec3) -> Option<Vec3> {
        self.sum(x, heading, true)?.try_normalize()
    }

    /// The paper's oriented blend at `x` ([`Blend::Oriented`]: every sample with its own sign);
    /// `None` when no sample lies within `r` or the blend cancels.
    #[inline]
    pub(crate) fn blend_oriented(&self, x: Vec3) -> Option<Vec3> {
        self.sum(x, Vec3::ZERO, false)?.try_normalize()
    }

    /// A baked node's value under [`Blend::Oriented`]: the oriented blend at `x`, or the nearest
    /// sample's orientation where it cancels; `None` when no sample is within `r`.
    fn node_oriented(&self, x: Vec3) -> Option<Vec3> {
        self.blend_oriented(x).or_else(|| self.nearest_within(x))
    }

    /// A baked node's value under [`Blend::Guided`]: the blend at `x` sign-aligned to the
    /// oriented blend there (so a node mixing samples that run along and across a strand keeps
    /// the oriented field's side), or [`SampleGrid::blend_self_aligned`] where the oriented
    /// blend cancels; `None` when no sample is within `r`.
    fn node_guided(&self, x: Vec3) -> Option<Vec3> {
        match self.blend_oriented(x) {
            Some(m) => Some(self.blend(x, m).unwrap_or(m)),
            None => self.blend_self_aligned(x),
        }
    }

    /// The blend at `x` sign-aligned to the nearest sample within `r` (the baked node value), or
    /// `None` when no sample is within `r`. One scan of the cells; a neighbourhood of more than
    /// [`BAKE_NEIGHBOURS`] samples falls back to two.
    pub(crate) fn blend_self_aligned(&self, x: Vec3) -> Option<Vec3> {
        let mut near = [(0.0f32, Vec3::ZERO); BAKE_NEIGHBOURS];
        let mut count = 0usize;
        self.for_candidates(x, |p, o| {
            let d2 = (p - x).length_squared();
            if d2 <= self.r2 {
                if count < BAKE_NEIGHBOURS {
                    near[count] = (d2, o);
                }
                count += 1;
            }
        });
        if count == 0 {
            return None;
        }
        if count > BAKE_NEIGHBOURS {
            let reference = self.nearest_within(x)?;
            return Some(self.blend(x, reference).unwrap_or(reference));
        }
        let near = &near[..count];
        let reference = near
            .iter()
            .fold((f32::INFINITY, Vec3::ZERO), |best, &(d2, o)| {
                if d2 <= best.0 { (d2, o) } else { best }
            })
            .1;
        let mut acc = Vec3::ZERO;
        for &(d2, o) in near {
            let w = 1.0 / d2.sqrt().max(self.eps);
            acc += if o.dot(reference) < 0.0 { -w } else { w } * o;
        }
        Some(acc.try_normalize().unwrap_or(reference))
    }

    /// The orientation of the nearest sample within `r` of `x`, if any.
    pub(crate) fn nearest_within(&self, x: Vec3) -> Option<Vec3> {
        let mut best = (self.r2, None);
        self.for_candidates(x, |p, o| {
            let d2 = (p - x).length_squared();
            if d2 <= best.0 {
                best = (d2, Some(o));
            }
        });
        best.1
    }
}

/// Component-wise bounds of a non-empty point set.
pub(crate) fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// Spacing `≥ wanted` such that a grid over `extent` has at most `max_cells` cells.
pub(crate) fn grid_spacing(extent: Vec3, wanted: f32, max_cells: usize) -> f32 {
    let mut spacing = wanted;
    while grid_dims(extent, spacing).iter().product::<usize>() > max_cells {
        spacing *= 1.25;
    }
    spacing
}

/// Number of cells per axis covering `extent` with the given spacing (at least 1).
pub(crate) fn grid_dims(extent: Vec3, spacing: f32) -> [usize; 3] {
    let n = |e: f32| ((e / spacing).floor() as usize).saturating_add(1).max(1);
    [n(extent.x), n(extent.y), n(extent.z)]
}

/// The exact blend ([`crate::Interpolation::Direct`]); see the module docs.
pub struct DirectField {
    grid: SampleGrid,
    /// With oriented scalp samples: the other samples' grid and the scalp samples' grid.
    split: Option<(SampleGrid, SampleGrid)>,
    tree: ImmutableKdTree<f32, 3>,
    orientations: Vec<Vec3>,
    fallback: Fallback,
    blend: Blend,
}

impl DirectField {
    /// Builds the evaluator for `field` (non-empty) with blend radius `r > 0` (metres).
    /// `oriented_scalp` applies under [`Blend::Aligned`] only.
    pub(crate) fn new(
        field: &OrientationField,
        r: f32,
        fallback: Fallback,
        blend: Blend,
        oriented_scalp: bool,
    ) -> Self {
        // `Guided` follows the aligned blend; its sign reference is the tracer's.
        let blend = if blend == Blend::Guided {
            Blend::Aligned
        } else {
            blend
        };
        let pts: Vec<[f32; 3]> = field.positions.iter().map(|p| p.to_array()).collect();
        let part = |scalp: bool| {
            let (p, o): (Vec<Vec3>, Vec<Vec3>) = (0..field.len())
                .filter(|&i| (field.kinds[i] == SampleKind::Scalp) == scalp)
                .map(|i| (field.positions[i], field.orientations[i]))
                .unzip();
            (!p.is_empty()).then(|| SampleGrid::new(&p, &o, r))
        };
        let split = if oriented_scalp && blend == Blend::Aligned {
            part(false).zip(part(true))
        } else {
            None
        };
        Self {
            split,
            grid: SampleGrid::new(&field.positions, &field.orientations, r),
            tree: ImmutableKdTree::new_from_slice(&pts)
                .expect("a k-d tree over a non-empty set of finite points builds"),
            orientations: field.orientations.clone(),
            fallback,
            blend,
        }
    }

    /// The orientation of the nearest sample (any distance).
    fn nearest(&self, x: Vec3) -> Vec3 {
        let hit = self
            .tree
            .query(&x.to_array())
            .nearest_one::<SquaredEuclidean<f32>>()
            .execute();
        self.orientations[hit.item as usize]
    }
}

impl FieldSampler for DirectField {
    #[inline]
    fn orientation_cached(&self, x: Vec3, heading: Vec3, cache: &mut FieldCache) -> Option<Vec3> {
        if let (true, Some((others, scalp))) = (cache.rooted, &self.split) {
            let a = others.sum(x, heading, true);
            let b = scalp.sum(x, heading, false);
            if a.is_some() || b.is_some() {
                return (a.unwrap_or(Vec3::ZERO) + b.unwrap_or(Vec3::ZERO)).try_normalize();
            }
        }
        self.orientation(x, heading)
    }

    #[inline]
    fn orientation(&self, x: Vec3, heading: Vec3) -> Option<Vec3> {
        let blended = match self.blend {
            Blend::Aligned | Blend::Guided => self.grid.blend(x, heading),
            Blend::Oriented => self.grid.blend_oriented(x),
        };
        match blended {
            Some(o) => Some(o),
            None => match self.fallback {
                Fallback::Nearest => {
                    let o = self.nearest(x);
                    Some(match self.blend {
                        Blend::Aligned if o.dot(heading) < 0.0 => -o,
                        _ => o,
                    })
                }
                Fallback::Stop => None,
            },
        }
    }
}

/// Node blocks are `BLOCK³` nodes (4 KiB of quantised values: one page).
const BLOCK_SHIFT: usize = 3;
const BLOCK: usize = 1 << BLOCK_SHIFT;
const BLOCK_NODES: usize = BLOCK * BLOCK * BLOCK;
/// Block-table entry of a block that holds no nodes (farther than `r + 2h` from every sample).
const FAR: u32 = u32::MAX;
/// Scale of the quantised node vectors (unit vectors → `i16`).
const QUANT: f32 = 32767.0;

/// The blend baked onto a regular grid ([`crate::Interpolation::Baked`]); see the module docs.
///
/// Sparse: the grid is split into blocks of `8³` nodes and only blocks that meet the
/// `r + 2h`-neighbourhood of some sample are stored (a thin hair shell fills a few percent of its
/// bounding box), each node as a unit vector quantised to `i16` (≤ 0.01° error). A query whose
/// cell touches an unstored block is farther than `r` from every sample: it takes the nearest
/// sample's orientation (k-d tree) under [`Fallback::Nearest`], "no field" under
/// [`Fallback::Stop`].
pub struct BakedField {
    origin: Vec3,
    inv_spacing: f32,
    spacing: f32,
    /// Nodes per axis, each ≥ 2.
    dims: [usize; 3],
    /// Blocks per axis.
    bdims: [usize; 3],
    /// Per block (x fastest): its index among the stored blocks, or [`FAR`].
    table: Vec<u32>,
    /// Stored blocks' node vectors (`BLOCK_NODES` per block, x fastest), `[x, y, z, 0]` scaled by
    /// [`QUANT`]; all-zero marks an empty node.
    values: Vec<[i16; 4]>,
    /// Whether any stored node is empty (only under [`Fallback::Stop`]).
    has_empty: bool,
    /// The samples for far queries under [`Fallback::Nearest`].
    nearest: Option<(ImmutableKdTree<f32, 3>, Vec<Vec3>)>,
    /// How nodes and queries blend.
    blend: Blend,
}

impl BakedField {
    /// Bakes `field` (non-empty) with blend radius `r` at node spacing `≈ spacing` (made coarser if
    /// more than [`MAX_BAKE_NODES`] nodes would be stored; see [`BakedField::spacing`]).
    pub(crate) fn new(
        field: &OrientationField,
        r: f32,
        spacing: f32,
        fallback: Fallback,
        blend: Blend,
    ) -> Self {
        // `Guided` nodes are baked aligned to the oriented blend, and queried as `Aligned`
        // (their sign reference is the tracer's).
        let bake = blend;
        let blend = if blend == Blend::Guided {
            Blend::Aligned
        } else {
            blend
        };
        let grid = SampleGrid::new(&field.positions, &field.orientations, r);
        let (lo, hi) = bounds(&field.positions);
        // A margin of r + 2 spacings: the outermost nodes are farther than r from every sample,
        // so a query clamped onto them sees the fallback, not a stretched blend.
        let mut spacing = spacing;
        let extent_for = |s: f32| (hi - lo) + Vec3::splat(2.0 * (r + 2.0 * s));
        let (origin, dims, bdims, table, blocks) = loop {
            let origin = lo - Vec3::splat(r + 2.0 * spacing);
            let dims = grid_dims(extent_for(spacing), spacing).map(|d| d.max(2));
            let bdims = dims.map(|d| d.div_ceil(BLOCK));
            let nblocks = bdims.iter().map(|&b| b as u128).product::<u128>();
            if nblocks <= MAX_BAKE_BLOCKS as u128 {
                // Blocks meeting the box of radius r + 2h around a sample.
                let reach = r + 2.0 * spacing;
                let inv = 1.0 / spacing;
                let mut table = vec![0u32; nblocks as usize];
                for &p in &field.positions {
                    let a = ((p - Vec3::splat(reach) - origin) * inv).max(Vec3::ZERO);
                    let b = ((p + Vec3::splat(reach) - origin) * inv).max(Vec3::ZERO);
                    let cl =
                        |v: f32, axis: usize| ((v as usize) >> BLOCK_SHIFT).min(bdims[axis] - 1);
                    for bz in cl(a.z, 2)..=cl(b.z, 2) {
                        for by in cl(a.y, 1)..=cl(b.y, 1) {
                            let row = (bz * bdims[1] + by) * bdims[0];
                            for bx in cl(a.x, 0)..=cl(b.x, 0) {
                                table[row + bx] = 1;
                            }
                        }
                    }
                }
                let mut blocks = Vec::new();
                for (i, t) in table.iter_mut().enumerate() {
                    if *t == 1 {
                        *t = blocks.len() as u32;
                        blocks.push(i);
                    } else {
                        *t = FAR;
                    }
                }
                if blocks.len() * BLOCK_NODES <= MAX_BAKE_NODES {
                    break (origin, dims, bdims, table, blocks);
                }
            }
            spacing *= 1.25;
        };
        let mut values = vec![[0i16; 4]; blocks.len() * BLOCK_NODES];
        values
            .par_chunks_mut(BLOCK_NODES)
            .zip(blocks.par_iter())
            .for_each(|(out, &b)| {
                let (bx, by, bz) = (
                    b % bdims[0],
                    (b / bdims[0]) % bdims[1],
                    b / (bdims[0] * bdims[1]),
                );
                for (k, slot) in out.iter_mut().enumerate() {
                    let x = (bx << BLOCK_SHIFT) + (k & (BLOCK - 1));
                    let y = (by << BLOCK_SHIFT) + ((k >> BLOCK_SHIFT) & (BLOCK - 1));
                    let z = (bz << BLOCK_SHIFT) + (k >> (2 * BLOCK_SHIFT));
                    let p = origin + Vec3::new(x as f32, y as f32, z as f32) * spacing;
                    let node = match bake {
                        Blend::Aligned => grid.blend_self_aligned(p),
                        Blend::Guided => grid.node_guided(p),
                        Blend::Oriented => grid.node_oriented(p),
                    };
                    if let Some(v) = node {
                        *slot = quantise(v);
                    }
                }
            });
        let mut baked = Self {
            origin,
            inv_spacing: 1.0 / spacing,
            spacing,
            dims,
            bdims,
            table,
            values,
            has_empty: false,
            nearest: None,
            blend,
        };
        if fallback == Fallback::Nearest {
            baked.flood_fill_empty(&blocks);
            let pts: Vec<[f32; 3]> = field.positions.iter().map(|p| p.to_array()).collect();
            baked.nearest = Some((
                ImmutableKdTree::new_from_slice(&pts)
                    .expect("a k-d tree over a non-empty set of finite points builds"),
                field.orientations.clone(),
            ));
        }
        baked.has_empty = baked.values.contains(&[0; 4]);
        baked
    }

    /// The node spacing actually used.
    ///
    /// # Units
    /// Metres.
    pub fn spacing(&self) -> f32 {
        self.spacing
    }

    /// Number of nodes per axis `[nx, ny, nz]` (of the whole grid; only blocks near the samples
    /// are stored).
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Number of stored nodes.
    pub fn stored_nodes(&self) -> usize {
        self.values.len()
    }

    /// Index into `values` of node `(x, y, z)` (in range), or `None` in an unstored block.
    #[inline]
    fn slot(&self, x: usize, y: usize, z: usize) -> Option<usize> {
        let b = ((z >> BLOCK_SHIFT) * self.bdims[1] + (y >> BLOCK_SHIFT)) * self.bdims[0]
            + (x >> BLOCK_SHIFT);
        let id = self.table[b];
        if id == FAR {
            return None;
        }
        let local = (((z & (BLOCK - 1)) << BLOCK_SHIFT) + (y & (BLOCK - 1))) << BLOCK_SHIFT
            | (x & (BLOCK - 1));
        Some(id as usize * BLOCK_NODES + local)
    }

    /// Gives every empty stored node the value of the nearest non-empty one, breadth-first over
    /// 6-connected stored nodes (ties broken by visiting order, which is deterministic).
    fn flood_fill_empty(&mut self, blocks: &[usize]) {
        let [nx, ny, nz] = self.dims;
        let bd = self.bdims;
        let coords = |slot: usize| {
            let b = blocks[slot / BLOCK_NODES];
            let k = slot % BLOCK_NODES;
            (
                ((b % bd[0]) << BLOCK_SHIFT) + (k & (BLOCK - 1)),
                (((b / bd[0]) % bd[1]) << BLOCK_SHIFT) + ((k >> BLOCK_SHIFT) & (BLOCK - 1)),
                ((b / (bd[0] * bd[1])) << BLOCK_SHIFT) + (k >> (2 * BLOCK_SHIFT)),
            )
        };
        let mut queue: VecDeque<u32> = (0..self.values.len())
            .filter(|&i| self.values[i] != [0; 4])
            .map(|i| i as u32)
            .collect();
        if queue.is_empty() {
            return;
        }
        while let Some(i) = queue.pop_front() {
            let i = i as usize;
            let v = self.values[i];
            let (x, y, z) = coords(i);
            let mut visit = |x: usize, y: usize, z: usize| {
                // Nodes past the grid's last one (blocks overhang it) are never queried.
                if x < nx
                    && y < ny
                    && z < nz
                    && let Some(j) = self.slot(x, y, z)
                    && self.values[j] == [0; 4]
                {
                    self.values[j] = v;
                    queue.push_back(j as u32);
                }
            };
            if x > 0 {
                visit(x - 1, y, z);
            }
            visit(x + 1, y, z);
            if y > 0 {
                visit(x, y - 1, z);
            }
            visit(x, y + 1, z);
            if z > 0 {
                visit(x, y, z - 1);
            }
            visit(x, y, z + 1);
        }
    }

    /// The orientation of the nearest sample (far queries under [`Fallback::Nearest`]; aligned
    /// to `heading` under [`Blend::Aligned`]), or `None` under [`Fallback::Stop`].
    #[cold]
    fn far(&self, x: Vec3, heading: Vec3) -> Option<Vec3> {
        let (tree, orientations) = self.nearest.as_ref()?;
        let hit = tree
            .query(&x.to_array())
            .nearest_one::<SquaredEuclidean<f32>>()
            .execute();
        let o = orientations[hit.item as usize];
        Some(match self.blend {
            Blend::Aligned if o.dot(heading) < 0.0 => -o,
            _ => o,
        })
    }
}

/// A unit vector as `i16` components scaled by [`QUANT`] (never all zero).
fn quantise(v: Vec3) -> [i16; 4] {
    let q = |c: f32| (c * QUANT).round().clamp(-QUANT, QUANT) as i16;
    [q(v.x), q(v.y), q(v.z), 0]
}

impl FieldSampler for BakedField {
    #[inline]
    fn orientation(&self, x: Vec3, heading: Vec3) -> Option<Vec3> {
        self.orientation_cached(x, heading, &mut FieldCache::default())
    }

    #[inline]
    fn orientation_cached(&self, x: Vec3, heading: Vec3, cache: &mut FieldCache) -> Option<Vec3> {
        let [nx, ny, nz] = self.dims;
        let max = Vec3::new(nx as f32 - 1.0, ny as f32 - 1.0, nz as f32 - 1.0);
        let g = ((x - self.origin) * self.inv_spacing).clamp(Vec3::ZERO, max);
        // g ≥ 0, so truncation is the floor (no libm call on baseline x86-64); every axis has
        // ≥ 2 nodes, so the cell's far corner exists.
        let (ix, iy, iz) = (
            (g.x as usize).min(nx - 2),
            (g.y as usize).min(ny - 2),
            (g.z as usize).min(nz - 2),
        );
        let cell = (iz * ny + iy) * nx + ix;
        if cache.cell != cell {
            cache.cell = usize::MAX;
            for (k, corner) in cache.corners.iter_mut().enumerate() {
                let Some(slot) = self.slot(ix + (k & 1), iy + ((k >> 1) & 1), iz + (k >> 2)) else {
                    // A cell touching an unstored block has no sample within r.
                    return self.far(x, heading);
                };
                let q = self.values[slot];
                *corner = Vec3A::new(f32::from(q[0]), f32::from(q[1]), f32::from(q[2]));
            }
            cache.cell = cell;
        }
        let f = g - Vec3::new(ix as f32, iy as f32, iz as f32);
        let h = Vec3A::from(heading);
        let aligned = self.blend == Blend::Aligned;
        let mut acc = Vec3A::ZERO;
        let mut valid_weight = 0.0f32;
        for (k, v) in cache.corners.iter().enumerate() {
            let wx = if k & 1 == 0 { 1.0 - f.x } else { f.x };
            let wy = if k & 2 == 0 { 1.0 - f.y } else { f.y };
            let wz = if k & 4 == 0 { 1.0 - f.z } else { f.z };
            let w = wx * wy * wz;
            // Aligned: each node sign-aligned to the heading, branch-free; oriented: as it is.
            acc += *v * if aligned { w.copysign(v.dot(h)) } else { w };
            if self.has_empty && *v != Vec3A::ZERO {
                valid_weight += w;
            }
        }
        if self.has_empty && valid_weight < 0.5 {
            return None;
        }
        acc.try_normalize().map(Vec3::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two clusters of samples 0.5 m apart: a thin slab of +X samples around the origin and one
    /// +Z sample far away.
    fn two_clusters() -> OrientationField {
        let mut positions = Vec::new();
        for i in 0..40 {
            for k in 0..40 {
                positions.push(Vec3::new(i as f32 * 0.005, 0.0, k as f32 * 0.005));
            }
        }
        let mut orientations = vec![Vec3::X; positions.len()];
        positions.push(Vec3::new(0.5, 0.5, 0.5));
        orientations.push(Vec3::Z);
        OrientationField::from_volume(positions, orientations).expect("valid")
    }

    #[test]
    fn sparse_bake_stores_only_blocks_near_samples() {
        let field = two_clusters();
        let r = 0.005;
        let baked = BakedField::new(&field, r, 0.5 * r, Fallback::Nearest, Blend::Aligned);
        let dense: usize = baked.dims().iter().product();
        // The slab's blocks and the lone sample's: a sliver of the 0.5 m box.
        assert!(
            baked.stored_nodes() * 50 < dense,
            "{} of {dense}",
            baked.stored_nodes()
        );
        // Near the slab: the baked blend (+X); in the empty middle of the box, far from both
        // clusters: the nearest sample's orientation, aligned to the heading.
        let near = baked.orientation(Vec3::new(0.1, 0.001, 0.1), Vec3::X);
        assert!(near.expect("defined").dot(Vec3::X) > 0.9999);
        let mid_slab_side = Vec3::new(0.2, 0.15, 0.2);
        assert_eq!(baked.orientation(mid_slab_side, -Vec3::X), Some(-Vec3::X));
        let mid_lone_side = Vec3::new(0.45, 0.4, 0.45);
        assert_eq!(baked.orientation(mid_lone_side, Vec3::Z), Some(Vec3::Z));
        // Under `Stop` the same far queries have no field, the near one keeps it.
        let stop = BakedField::new(&field, r, 0.5 * r, Fallback::Stop, Blend::Aligned);
        assert_eq!(stop.orientation(mid_slab_side, Vec3::X), None);
        assert_eq!(stop.orientation(mid_lone_side, Vec3::Z), None);
        assert!(
            stop.orientation(Vec3::new(0.1, 0.001, 0.1), Vec3::X)
                .is_some()
        );
    }

    #[test]
    fn cached_and_uncached_lookups_agree_along_a_path() {
        let field = two_clusters();
        let baked = BakedField::new(&field, 0.005, 0.0025, Fallback::Nearest, Blend::Aligned);
        let mut cache = FieldCache::default();
        for i in 0..2000 {
            let t = i as f32 / 2000.0;
            let x = Vec3::new(0.6 * t, 0.004 * (t * 40.0).sin(), 0.19 * t);
            let h = Vec3::new(1.0, 0.3, (t * 9.0).cos()).normalize();
            assert_eq!(
                baked.orientation_cached(x, h, &mut cache),
                baked.orientation(x, h),
                "at {x:?}"
            );
        }
    }
}

#[cfg(test)]
mod oriented_scalp_tests {
    use super::*;

    #[test]
    fn rooted_strands_keep_the_scalp_samples_sign() {
        // One scalp sample (+Y, outward) under the query, one volume sample (+X) beside it.
        let field = OrientationField::new(
            vec![
                Vec3::ZERO,
                Vec3::new(0.004, 0.0, 0.0),
                Vec3::new(0.1, 0.0, 0.0),
            ],
            vec![Vec3::Y, Vec3::X, Vec3::X],
            vec![SampleKind::Scalp, SampleKind::Volume, SampleKind::Volume],
        )
        .expect("valid");
        let r = 0.005;
        let x = Vec3::new(0.0005, 0.0, 0.0);
        // Heading along +X and slightly into the scalp (−Y).
        let h = Vec3::new(1.0, -0.2, 0.0).normalize();
        let plain = DirectField::new(&field, r, Fallback::Nearest, Blend::Aligned, false);
        let oriented = DirectField::new(&field, r, Fallback::Nearest, Blend::Aligned, true);
        // The aligned blend flips the scalp normal toward the heading: it points into the scalp.
        let a = plain
            .orientation_cached(x, h, &mut FieldCache::rooted())
            .expect("field");
        assert!(a.y < -0.5, "{a:?}");
        // Oriented scalp samples keep +Y for a strand traced from its root …
        let b = oriented
            .orientation_cached(x, h, &mut FieldCache::rooted())
            .expect("field");
        assert!(b.y > 0.5, "{b:?}");
        // … and are sign-aligned as usual when the direction of growth is unknown (gap halves).
        let c = oriented
            .orientation_cached(x, h, &mut FieldCache::default())
            .expect("field");
        assert_eq!(Some(c), plain.orientation(x, h));
    }
}
