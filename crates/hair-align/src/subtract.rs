//! `Ω = M_full \ M_bust` on a grid: signed distance fields (`max(d_full, −d_bust)`), the
//! watertight surface, Ω's scalp labels; and the clean-up of Ω that [`hair_volume_from_full`]
//! runs (non-hair nodes, the torso prism, pieces that touch no scalp).
//!
//! [`hair_volume_from_full`]: crate::hair_volume_from_full

use crate::{AlignError, BustRef, prior};
use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::query::{MeshQuery, QueryOptions};
use hair_mesh::volume::{Grid3, SdfGrid, SdfOptions, SurfaceOptions, extract_surface, sdf_on_grid};
use rayon::prelude::*;

/// Default voxel size of the subtraction grid (metres).
pub const DEFAULT_VOXEL: f32 = 0.003;
/// Default acceptance ratio `β` of the full mesh's winding-number expansion in the subtraction
/// (hair-mesh's default is 2). Only the nodes within about half a voxel of the surface take
/// their sign from their own winding number, and their nearest triangles are in the leaves
/// evaluated exactly; on the 44 LRM-like cases (`cargo xtask eval-lrm`) 1.0 gives the same
/// hair volumes as 1.5 to 0.1 % with the full mesh's shell signs twice as fast.
pub const DEFAULT_WINDING_BETA: f32 = 1.0;
/// Default scalp tolerance in voxels: Ω vertices closer than this to the scalp patch are scalp.
pub const DEFAULT_SCALP_TOLERANCE_VOXELS: f32 = 1.5;

/// Options of the subtraction.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct SubtractOptions {
    /// Voxel size of the SDF grid.
    ///
    /// # Units
    /// Metres (default [`DEFAULT_VOXEL`]).
    pub voxel: f32,
    /// Scalp tolerance in voxels (default [`DEFAULT_SCALP_TOLERANCE_VOXELS`]).
    pub scalp_tolerance_voxels: f32,
    /// Surface extraction options (smoothing).
    pub surface: SurfaceOptions,
    /// Acceptance ratio `β` of the full mesh's winding numbers (larger = slower, more
    /// accurate; at least 1; default [`DEFAULT_WINDING_BETA`]).
    pub winding_beta: f32,
}

impl Default for SubtractOptions {
    fn default() -> Self {
        SubtractOptions {
            voxel: DEFAULT_VOXEL,
            scalp_tolerance_voxels: DEFAULT_SCALP_TOLERANCE_VOXELS,
            surface: SurfaceOptions::default(),
            winding_beta: DEFAULT_WINDING_BETA,
        }
    }
}

impl SubtractOptions {
    /// Sets [`SubtractOptions::winding_beta`].
    pub fn with_winding_beta(mut self, beta: f32) -> Self {
        self.winding_beta = beta;
        self
    }
    /// Sets the voxel size (metres).
    pub fn with_voxel(mut self, voxel: f32) -> Self {
        self.voxel = voxel;
        self
    }
}

/// The hair volume Ω with what later stages need.
#[derive(Clone, Debug)]
pub struct HairVolume {
    /// Ω's closed, outward-oriented surface.
    pub mesh: TriMesh,
    /// Signed distance of Ω (negative inside) on the subtraction grid.
    pub sdf: SdfGrid,
    /// Signed distance of the bust on the same grid.
    pub bust_sdf: SdfGrid,
    /// Per vertex of `mesh`: lies on the bust's scalp patch.
    pub scalp: Vec<bool>,
    /// Volume of Ω (cubic metres).
    pub volume_m3: f64,
    /// Share of the scalp patch's vertices within the scalp tolerance of Ω, in `[0, 1]`.
    pub scalp_coverage: f64,
}

fn grid_around(lo: Vec3, hi: Vec3, opts: &SubtractOptions) -> Result<Grid3, AlignError> {
    if !(opts.voxel.is_finite() && opts.voxel > 0.0) {
        return Err(AlignError::InvalidOption {
            name: "subtract.voxel",
            value: opts.voxel.to_string(),
            expected: "a positive length in metres",
        });
    }
    let sdf_opts = SdfOptions::default();
    Grid3::around(
        lo,
        hi,
        opts.voxel,
        sdf_opts.padding_voxels.max(2),
        sdf_opts.max_nodes,
    )
    .map_err(AlignError::from)
}

fn finish(
    hair_sdf: SdfGrid,
    bust_sdf: SdfGrid,
    scalp_patch: &TriMesh,
    opts: &SubtractOptions,
) -> Result<HairVolume, AlignError> {
    let volume_m3 = hair_sdf.inside_volume();
    if volume_m3 <= 0.0 {
        return Err(AlignError::EmptyHair);
    }
    let mesh = extract_surface(&hair_sdf, &opts.surface).map_err(|_| AlignError::EmptyHair)?;
    let scalp_q = MeshQuery::new(scalp_patch);
    let tol = opts.scalp_tolerance_voxels * opts.voxel;
    let scalp: Vec<bool> = mesh
        .positions()
        .par_iter()
        .map(|p| scalp_q.closest_point_within(*p, tol).is_some())
        .collect();
    if !scalp.iter().any(|s| *s) {
        return Err(AlignError::NoScalpContact {
            vertices: mesh.vertex_count(),
            tolerance_m: tol,
        });
    }
    let omega_q = MeshQuery::new(&mesh);
    let covered = scalp_patch
        .positions()
        .par_iter()
        .filter(|p| omega_q.closest_point_within(**p, tol).is_some())
        .count();
    let scalp_coverage = covered as f64 / scalp_patch.vertex_count().max(1) as f64;
    Ok(HairVolume {
        mesh,
        sdf: hair_sdf,
        bust_sdf,
        scalp,
        volume_m3,
        scalp_coverage,
    })
}

/// `Ω = full \ bust` for a closed (or nearly closed: winding numbers tolerate holes) full mesh
/// already in the bust frame, on a grid around the full mesh's bounding box.
pub fn subtract_bust(
    full: &TriMesh,
    bust: &TriMesh,
    scalp_patch: &TriMesh,
    opts: &SubtractOptions,
) -> Result<HairVolume, AlignError> {
    let (qf, qb) = rayon::join(|| full_query(full, opts), || MeshQuery::new(bust));
    let (lo, hi) = full.bounding_box();
    let grid = grid_around(lo, hi, opts)?;
    subtract_on_grid(&qf, &qb, &grid, scalp_patch, opts)
}

/// `Ω = (full \ bust) ∩ box` like [`subtract_bust`], but on a grid covering only
/// `bounds ∩ bbox(full)` (plus the usual padding), with the bust given by its query structure
/// (e.g. [`BustRef::query`], so it is not rebuilt). Ω is closed at the box's faces. Use a box
/// around the hair region (a few voxels of margin): the SDFs cost in proportion to the grid and
/// to the surface inside it, and nothing outside the hair is part of the hair volume.
///
/// # Units
/// `bounds` (min corner, max corner) in metres, bust frame.
///
/// # Errors
/// [`AlignError::EmptyHair`] when the box misses the full mesh; else as [`subtract_bust`].
pub fn subtract_bust_within(
    full: &TriMesh,
    bust: &MeshQuery,
    scalp_patch: &TriMesh,
    bounds: (Vec3, Vec3),
    opts: &SubtractOptions,
) -> Result<HairVolume, AlignError> {
    let (grid, qf) = clipped_grid(full, bounds, opts)?;
    subtract_on_grid(&qf, bust, &grid, scalp_patch, opts)
}

/// The grid around `[lo, hi]` (plus padding) whose nodes are nodes of the grid that
/// [`subtract_bust`] uses for a mesh whose bounding box starts at `full_lo`: the same lattice,
/// so inside the box both give the same node values.
fn sub_grid(
    full_lo: Vec3,
    lo: Vec3,
    hi: Vec3,
    opts: &SubtractOptions,
) -> Result<Grid3, AlignError> {
    // Validates the voxel size.
    grid_around(lo, lo, opts)?;
    let v = opts.voxel;
    let sdf_opts = SdfOptions::default();
    let pad = Vec3::splat(sdf_opts.padding_voxels.max(2) as f32 * v);
    let origin0 = full_lo - pad;
    let i0 = ((lo - pad - origin0) / v).floor().max(Vec3::ZERO);
    let i1 = ((hi + pad - origin0) / v).ceil().max(i0 + Vec3::ONE);
    let dims = [0, 1, 2].map(|a| (i1[a] - i0[a]) as usize + 1);
    let nodes = dims.iter().fold(1usize, |n, d| n.saturating_mul(*d));
    if nodes > sdf_opts.max_nodes {
        return Err(AlignError::InvalidOption {
            name: "subtract.voxel",
            value: format!("{v} (a grid of {dims:?} nodes)"),
            expected: "a voxel whose grid has at most SdfOptions::max_nodes nodes (use a larger voxel)",
        });
    }
    Ok(Grid3 {
        origin: origin0 + i0 * v,
        voxel: v,
        dims,
    })
}

/// The lattice of `full`'s box clipped to `bounds`, and the full mesh's query.
fn clipped_grid(
    full: &TriMesh,
    bounds: (Vec3, Vec3),
    opts: &SubtractOptions,
) -> Result<(Grid3, MeshQuery), AlignError> {
    let (flo, fhi) = full.bounding_box();
    let (lo, hi) = (flo.max(bounds.0), fhi.min(bounds.1));
    if !(lo.cmple(hi).all() && lo.is_finite() && hi.is_finite()) {
        return Err(AlignError::EmptyHair);
    }
    Ok((sub_grid(flo, lo, hi, opts)?, full_query(full, opts)))
}

fn full_query(full: &TriMesh, opts: &SubtractOptions) -> MeshQuery {
    MeshQuery::with_options(full, &QueryOptions::default().with_beta(opts.winding_beta))
}

fn subtract_on_grid(
    qf: &MeshQuery,
    qb: &MeshQuery,
    grid: &Grid3,
    scalp_patch: &TriMesh,
    opts: &SubtractOptions,
) -> Result<HairVolume, AlignError> {
    let sdf_opts = SdfOptions::default();
    let (df, db) = rayon::join(
        || sdf_on_grid(qf, grid, &sdf_opts),
        || sdf_on_grid(qb, grid, &sdf_opts),
    );
    let hair = df.combine(&db, |a, b| a.max(-b))?;
    finish(hair, db, scalp_patch, opts)
}

/// `Ω = {p : d_cards(p) < thickness} \ bust` for hair given as open cards in the bust frame
/// (unsigned distance to the cards, so card orientation does not matter).
///
/// # Units
/// `thickness` in metres.
pub fn envelope_minus_bust(
    cards: &TriMesh,
    thickness: f32,
    bust: &TriMesh,
    scalp_patch: &TriMesh,
    opts: &SubtractOptions,
) -> Result<HairVolume, AlignError> {
    if !(thickness.is_finite() && thickness > 0.0) {
        return Err(AlignError::InvalidOption {
            name: "card_thickness",
            value: thickness.to_string(),
            expected: "a positive length in metres",
        });
    }
    let (qc, qb) = rayon::join(|| MeshQuery::new(cards), || MeshQuery::new(bust));
    let (lo, hi) = cards.bounding_box();
    let pad = Vec3::splat(thickness + 2.0 * opts.voxel);
    let grid = grid_around(lo - pad, hi + pad, opts)?;
    let band = 4.0 * opts.voxel;
    let db = sdf_on_grid(&qb, &grid, &SdfOptions::default());
    let dc = SdfGrid::from_fn(grid, band + thickness, |p| {
        match qc.closest_point_within(p, thickness + band) {
            Some(c) => c.distance - thickness,
            None => band,
        }
    });
    let hair = dc.combine(&db, |a, b| a.max(-b))?;
    finish(hair, db, scalp_patch, opts)
}

/// What the clean-up of Ω removed ([`hair_volume_from_full`]).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OmegaCleanup {
    /// Grid nodes of `full \ bust` whose nearest input surface is not hair (face, ears, neck,
    /// torso, clothes poking out of the bust), removed.
    pub non_hair_nodes: usize,
    /// Their volume (cubic metres).
    pub non_hair_m3: f64,
    /// Grid nodes of `full \ bust` below the bust inside its torso prism (the bust's bottom
    /// section continued down: the torso of a half or full body, which hair lying on the back
    /// would otherwise claim), removed.
    #[serde(default)]
    pub torso_nodes: usize,
    /// Their volume (cubic metres).
    #[serde(default)]
    pub torso_m3: f64,
    /// Connected pieces of Ω that touch no part of the scalp patch and come within the scalp
    /// prior's `bridge_m` of no kept piece, removed.
    pub dropped_pieces: usize,
    /// Their volume (cubic metres).
    pub dropped_m3: f64,
    /// Pieces kept across a bridge (fragments of locks that touch no scalp).
    #[serde(default)]
    pub bridged_pieces: usize,
    /// Their volume (cubic metres).
    #[serde(default)]
    pub bridged_m3: f64,
}

/// Hair labels of a point set (the aligned input's vertices), for "is the input surface
/// nearest to this point hair?".
///
/// Distances come from two kd-trees: one of every vertex (the nearest vertex and its label)
/// and one of the label the nearest is not, searched only within the radius the tests below can
/// tell apart. A point deep in a torso is near a torso vertex and far from every hair vertex: an
/// unbounded search of the hair tree would visit most of it, the bounded one stops at once.
pub(crate) struct HairLabels {
    all: Option<kiddo::ImmutableKdTree<f32, 3>>,
    hair: Option<kiddo::ImmutableKdTree<f32, 3>>,
    other: Option<kiddo::ImmutableKdTree<f32, 3>>,
    /// Per vertex of `all`: hair?
    labels: Vec<bool>,
}

impl HairLabels {
    pub(crate) fn new(points: &[Vec3], hair: &[bool]) -> HairLabels {
        let tree = |want: Option<bool>| {
            let pts: Vec<[f32; 3]> = points
                .iter()
                .zip(hair)
                .filter(|(_, h)| want.is_none_or(|w| **h == w))
                .map(|(p, _)| p.to_array())
                .collect();
            kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&pts).ok()
        };
        HairLabels {
            all: tree(None),
            hair: tree(Some(true)),
            other: tree(Some(false)),
            labels: hair.to_vec(),
        }
    }

    /// `(d_other, d_hair)` at `p`, the distances to the nearest non-hair and hair vertex, where
    /// the farther of the two is exact only when it lies within `reach` (metres) of the nearer;
    /// beyond that it is `f32::INFINITY`. Both are infinite without points.
    fn distances(&self, p: Vec3, reach: f32) -> (f32, f32) {
        let q = p.to_array();
        let Some(nearest) = self.all.as_ref().map(|t| {
            t.query(&q)
                .nearest_one::<kiddo::SquaredEuclidean<f32>>()
                .execute()
        }) else {
            return (f32::INFINITY, f32::INFINITY);
        };
        let d = nearest.distance.sqrt();
        let is_hair = self.labels[nearest.item as usize];
        let far_tree = if is_hair { &self.other } else { &self.hair };
        // A little more than `d + reach`, so that rounding cannot hide a vertex at the edge.
        let r = (d + reach.max(0.0)) * (1.0 + 1e-5) + 1e-9;
        let far = far_tree.as_ref().and_then(|t| {
            t.query(&q)
                .nearest_n::<kiddo::SquaredEuclidean<f32>>(std::num::NonZero::<usize>::MIN)
                .within(r * r)
                .execute()
                .first()
                .map(|n| n.distance.sqrt())
        });
        let far = far.unwrap_or(f32::INFINITY);
        if is_hair { (far, d) } else { (d, far) }
    }

    /// Whether a non-hair vertex is nearer to `p` than every hair vertex by more than `band`
    /// (metres): the hairline keeps a band of that width.
    fn is_other(&self, p: Vec3, band: f32) -> bool {
        let (d_o, d_h) = self.distances(p, band);
        d_o + band < d_h
    }

    /// The inside nodes (`values < 0`) of `grid` that are [`Self::is_other`] with a band of one
    /// `voxel`, ascending. Exact, with two queries per 2×2×2 block of nodes instead of two per
    /// node: the distances at the block's centre bound those at its nodes (within `√3/2` of a
    /// voxel, the triangle inequality), so only blocks near the hairline query their nodes.
    fn other_nodes(&self, grid: &Grid3, values: &[f32], voxel: f32) -> Vec<usize> {
        let [nx, ny, nz] = grid.dims;
        let (bx, by, bz) = (nx.div_ceil(2), ny.div_ceil(2), nz.div_ceil(2));
        // Slightly more than √3/2 voxel, for the rounding of positions.
        let delta = 0.8661 * voxel + 1e-6;
        let mut out: Vec<usize> = (0..bx * by * bz)
            .into_par_iter()
            .flat_map_iter(|b| {
                let (bi, bj, bk) = (b % bx, (b / bx) % by, b / (bx * by));
                let nodes: Vec<usize> = (0..8)
                    .filter_map(|c| {
                        let (i, j, k) =
                            (2 * bi + (c & 1), 2 * bj + ((c >> 1) & 1), 2 * bk + (c >> 2));
                        (i < nx && j < ny && k < nz).then(|| grid.index(i, j, k))
                    })
                    .filter(|&n| values[n] < 0.0)
                    .collect();
                if nodes.is_empty() {
                    return Vec::new();
                }
                let centre = grid.position(2 * bi, 2 * bj, 2 * bk) + Vec3::splat(0.5 * voxel);
                // The tests below tell apart differences of at most `voxel + 2·delta`.
                let (d_o, d_h) = self.distances(centre, voxel + 2.0 * delta);
                if d_o + delta + voxel < d_h - delta {
                    nodes
                } else if d_o - delta + voxel >= d_h + delta {
                    Vec::new()
                } else {
                    nodes
                        .into_iter()
                        .filter(|&n| {
                            let [i, j, k] = grid.coords(n);
                            self.is_other(grid.position(i, j, k), voxel)
                        })
                        .collect()
                }
            })
            .collect();
        out.sort_unstable();
        out
    }
}

/// Per piece of Ω (`piece` per grid node, `pieces` (touches the scalp, nodes)): kept when it
/// touches the scalp or, repeatedly, has a node within `bridge_m` plus two voxels of a kept
/// piece's node.
fn bridge_pieces(
    grid: &Grid3,
    piece: &[u32],
    pieces: &[(bool, usize)],
    bridge_m: f32,
    voxel: f32,
) -> Vec<bool> {
    let mut kept: Vec<bool> = pieces.iter().map(|p| p.0).collect();
    if bridge_m.is_nan() || bridge_m <= 0.0 || kept.iter().all(|k| *k) {
        return kept;
    }
    // Inside nodes sit up to a voxel inside each of the two surfaces the bridge spans.
    let r = (bridge_m / voxel + 2.0).floor() as i64;
    let r2 = r * r;
    let [nx, ny, nz] = grid.dims.map(|d| d as i64);
    let mut nodes: Vec<Vec<usize>> = vec![Vec::new(); pieces.len()];
    for (n, &p) in piece.iter().enumerate() {
        if p != u32::MAX && !kept[p as usize] {
            nodes[p as usize].push(n);
        }
    }
    loop {
        let reach: Vec<usize> = (0..pieces.len())
            .into_par_iter()
            .filter(|&k| {
                !kept[k]
                    && nodes[k].iter().any(|&n| {
                        let [i, j, l] = grid.coords(n).map(|c| c as i64);
                        (-r..=r).any(|di| {
                            (-r..=r).any(|dj| {
                                (-r..=r).any(|dl| {
                                    let (a, b, c) = (i + di, j + dj, l + dl);
                                    di * di + dj * dj + dl * dl <= r2
                                        && (0..nx).contains(&a)
                                        && (0..ny).contains(&b)
                                        && (0..nz).contains(&c)
                                        && {
                                            let m = grid.index(a as usize, b as usize, c as usize);
                                            piece[m] != u32::MAX && kept[piece[m] as usize]
                                        }
                                })
                            })
                        })
                    })
            })
            .collect();
        if reach.is_empty() {
            return kept;
        }
        for k in reach {
            kept[k] = true;
        }
    }
}

/// [`subtract_bust_within`], then the clean-up: nodes nearer to a non-hair input vertex than
/// to every hair vertex by more than a voxel leave Ω, and so do the connected pieces of Ω
/// (6-connected inside nodes) that come within the scalp tolerance of no scalp-patch point,
/// and the nodes inside the torso prism below the bust ([`prior::TorsoPrism`]),
/// unless they come within `bridge_m` of a kept piece (repeatedly; the scalp prior's bridges).
pub(crate) fn subtract_labelled(
    full: &TriMesh,
    bust_ref: &BustRef,
    bounds: (Vec3, Vec3),
    labels: &HairLabels,
    opts: &SubtractOptions,
    bridge_m: f32,
) -> Result<(HairVolume, OmegaCleanup), AlignError> {
    let (bust, scalp_patch) = (bust_ref.query(), &bust_ref.scalp_patch);
    let torso = prior::TorsoPrism::of(bust_ref);
    let (grid, qf) = clipped_grid(full, bounds, opts)?;
    let sdf_opts = SdfOptions::default();
    let (df, db) = rayon::join(
        || sdf_on_grid(&qf, &grid, &sdf_opts),
        || sdf_on_grid(bust, &grid, &sdf_opts),
    );
    let mut values: Vec<f32> = df
        .values()
        .par_iter()
        .zip(db.values().par_iter())
        .map(|(a, b)| a.max(-b))
        .collect();
    let cut = 0.5 * opts.voxel;
    let node_m3 = (opts.voxel as f64).powi(3);
    // Nodes inside Ω whose nearest input surface is not hair.
    let non_hair = labels.other_nodes(&grid, &values, opts.voxel);
    for &n in &non_hair {
        values[n] = cut;
    }
    // Nodes inside the torso below the bust.
    let in_torso: Vec<usize> = values
        .par_iter()
        .enumerate()
        .filter(|(n, v)| {
            **v < 0.0 && {
                let [i, j, k] = grid.coords(*n);
                torso.contains(grid.position(i, j, k))
            }
        })
        .map(|(n, _)| n)
        .collect();
    for &n in &in_torso {
        values[n] = cut;
    }
    let mut cleanup = OmegaCleanup {
        non_hair_nodes: non_hair.len(),
        non_hair_m3: non_hair.len() as f64 * node_m3,
        torso_nodes: in_torso.len(),
        torso_m3: in_torso.len() as f64 * node_m3,
        ..OmegaCleanup::default()
    };
    // Pieces of inside nodes; a piece is kept when one of its nodes lies within the scalp
    // tolerance (plus a voxel: nodes sit up to a voxel off the surface) of the scalp patch.
    let [nx, ny, nz] = grid.dims;
    let scalp_q = MeshQuery::new(scalp_patch);
    let reach = (opts.scalp_tolerance_voxels + 1.0) * opts.voxel;
    let mut piece = vec![u32::MAX; values.len()];
    let mut pieces: Vec<(bool, usize)> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    for s in 0..values.len() {
        if values[s] >= 0.0 || piece[s] != u32::MAX {
            continue;
        }
        let id = pieces.len() as u32;
        let (mut touches, mut count) = (false, 0usize);
        piece[s] = id;
        stack.push(s);
        while let Some(n) = stack.pop() {
            count += 1;
            let [i, j, k] = grid.coords(n);
            if !touches && db.values()[n].abs() <= reach {
                touches = scalp_q
                    .closest_point_within(grid.position(i, j, k), reach)
                    .is_some();
            }
            let mut visit = |m: usize| {
                if values[m] < 0.0 && piece[m] == u32::MAX {
                    piece[m] = id;
                    stack.push(m);
                }
            };
            if i > 0 {
                visit(grid.index(i - 1, j, k));
            }
            if i + 1 < nx {
                visit(grid.index(i + 1, j, k));
            }
            if j > 0 {
                visit(grid.index(i, j - 1, k));
            }
            if j + 1 < ny {
                visit(grid.index(i, j + 1, k));
            }
            if k > 0 {
                visit(grid.index(i, j, k - 1));
            }
            if k + 1 < nz {
                visit(grid.index(i, j, k + 1));
            }
        }
        pieces.push((touches, count));
    }
    let kept = bridge_pieces(&grid, &piece, &pieces, bridge_m, opts.voxel);
    for (n, v) in values.iter_mut().enumerate() {
        if piece[n] != u32::MAX && !kept[piece[n] as usize] {
            *v = cut;
        }
    }
    for ((touches, count), k) in pieces.iter().zip(&kept) {
        if !k {
            cleanup.dropped_pieces += 1;
            cleanup.dropped_m3 += *count as f64 * node_m3;
        } else if !touches {
            cleanup.bridged_pieces += 1;
            cleanup.bridged_m3 += *count as f64 * node_m3;
        }
    }
    if !pieces.is_empty() && pieces.iter().all(|(t, _)| !t) {
        return Err(AlignError::NoScalpContact {
            vertices: pieces.iter().map(|p| p.1).sum(),
            tolerance_m: opts.scalp_tolerance_voxels * opts.voxel,
        });
    }
    let hair = SdfGrid::from_values(grid, values, df.band()).ok_or(AlignError::Internal(
        "the cleaned hair SDF has the wrong size",
    ))?;
    Ok((finish(hair, db, scalp_patch, opts)?, cleanup))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The unbounded nearest distance in one label's tree (the definition).
    fn unbounded(tree: &Option<kiddo::ImmutableKdTree<f32, 3>>, p: Vec3) -> f32 {
        tree.as_ref().map_or(f32::INFINITY, |t| {
            t.query(&p.to_array())
                .nearest_one::<kiddo::SquaredEuclidean<f32>>()
                .execute()
                .distance
                .sqrt()
        })
    }

    fn point() -> impl Strategy<Value = Vec3> {
        (-0.1f32..0.1, -0.1f32..0.1, -0.1f32..0.1).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The bounded search gives the unbounded distances wherever they matter: the nearer
        /// exactly, the farther exactly within `reach` of it and only then, and the same
        /// hairline test.
        #[test]
        fn bounded_label_distances_are_the_unbounded_ones(
            labelled in prop::collection::vec((point(), any::<bool>()), 1..120),
            queries in prop::collection::vec(point(), 1..40),
            reach in 0.0f32..0.05,
        ) {
            let (pts, hair): (Vec<Vec3>, Vec<bool>) = labelled.into_iter().unzip();
            let labels = HairLabels::new(&pts, &hair);
            for q in queries {
                let (d_o, d_h) = labels.distances(q, reach);
                let (u_o, u_h) = (unbounded(&labels.other, q), unbounded(&labels.hair, q));
                let (near, far, u_far) = if u_h <= u_o { (d_h, d_o, u_o) } else { (d_o, d_h, u_h) };
                prop_assert_eq!(near, u_h.min(u_o));
                if far.is_finite() {
                    prop_assert_eq!(far, u_far);
                } else {
                    prop_assert!(u_far > near + reach, "{} within {} of {}", u_far, reach, near);
                }
                prop_assert_eq!(labels.is_other(q, reach), u_o + reach < u_h);
            }
        }
    }
}
