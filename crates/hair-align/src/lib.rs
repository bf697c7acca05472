//! From an LRM mesh to a hair volume Ω (paper §"Image-to-Mesh").
//!
//! Stages (each a free function with an options struct):
//!
//! - [`hair_region`] ([`region`]): hair vs skin/clothes from vertex colours or the base-colour
//!   texture, largest connected hair component;
//! - [`align_to_bust`] ([`align`]): similarity (scale, rotation, translation) from the mesh's own
//!   frame to the bust frame: bounding box / landmarks (user 3D points, or 2D points per view
//!   back-projected through face ids; IPD scale), then a trimmed point-to-plane ICP of the
//!   non-hair part onto the bust;
//! - [`subtract_bust`]: `Ω = M_full \ M_bust` by signed distance fields (`max(d_full, −d_bust)`)
//!   and a watertight surface extraction (hair-mesh's marching tetrahedra);
//! - [`envelope_minus_bust`]: for hair given as open *cards* (e.g. MakeHuman hair proxies), the
//!   envelope `{d_cards < thickness}` minus the bust;
//! - [`subtract_bust_within`]: the same on a grid restricted to a box (the hair region's),
//!   on the lattice [`subtract_bust`] would use, so node values inside the box are the same;
//! - [`hair_volume_from_full`]: region → align → subtract (within the hair region's box) in one
//!   call.
//!
//! The subtractions label the vertices of Ω that lie on the bust's scalp patch
//! ([`HairVolume::scalp`]) and measure the scalp coverage.
#![warn(missing_docs)]

pub mod align;
pub mod region;
pub mod repair;
pub mod similarity;

pub use align::{
    AlignOptions, AlignReport, Alignment, BustRef, LandmarkInput, LandmarkSource, Landmarks,
    ViewLandmarks, align_to_bust, back_project, detect_landmarks,
};
pub use region::{ColourSource, HairRegion, HairRegionOptions, hair_region};
pub use similarity::Similarity;

use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::query::{MeshQuery, QueryOptions};
use hair_mesh::volume::{Grid3, SdfGrid, SdfOptions, SurfaceOptions, extract_surface, sdf_on_grid};
use rayon::prelude::*;

/// Default voxel size of the subtraction grid (metres).
pub const DEFAULT_VOXEL: f32 = 0.003;
/// Default acceptance ratio `β` of the full mesh's winding-number expansion in the subtraction
/// (hair-mesh's default is 2): on the synth fixtures (ponytail, curly at 3 mm) 1.5 gives the
/// same inside/outside sign at every grid node and a ~25 % cheaper full-mesh SDF.
pub const DEFAULT_WINDING_BETA: f32 = 1.5;
/// Default scalp tolerance in voxels: Ω vertices closer than this to the scalp patch are scalp.
pub const DEFAULT_SCALP_TOLERANCE_VOXELS: f32 = 1.5;

/// Options of the subtraction.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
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

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AlignError {
    /// The voxel size is not a positive length, or the grid would be too large.
    #[error("invalid subtraction grid: {0}")]
    Grid(String),
    /// Nothing of the hair lies outside the bust.
    #[error(
        "no hair volume remains after subtracting the bust; is the mesh aligned to the bust frame?"
    )]
    EmptyHair,
    /// The hair volume touches no part of the scalp patch.
    #[error(
        "the hair volume touches no part of the scalp (0 of {vertices} vertices within {tolerance_m} m); is the mesh aligned to the bust frame?"
    )]
    NoScalpContact {
        /// Vertices of Ω.
        vertices: usize,
        /// The tolerance used (metres).
        tolerance_m: f32,
    },
    /// The mesh carries neither vertex colours nor a texture with UVs.
    #[error(
        "the mesh has no colours (uvs: {has_uvs}, texture: {has_texture}): pass a mesh with vertex colours or a base-colour texture with UVs (e.g. the LRM's textured GLB)"
    )]
    NoColours {
        /// The mesh has UVs.
        has_uvs: bool,
        /// The mesh has a texture.
        has_texture: bool,
    },
    /// No hair region could be told apart.
    #[error("no hair found: {reason}")]
    NoHair {
        /// Why.
        reason: String,
    },
    /// The mesh does not align to the bust like a head.
    #[error("not a head: {reason}")]
    NotAHead {
        /// Why.
        reason: String,
    },
    /// Unusable landmarks.
    #[error("invalid landmarks: {0}")]
    Landmarks(String),
    /// The hair region was computed on another mesh.
    #[error(
        "the hair region has {region_vertices} vertices but the mesh {mesh_vertices}: compute hair_region on this mesh"
    )]
    Mismatch {
        /// Vertices of the region.
        region_vertices: usize,
        /// Vertices of the mesh.
        mesh_vertices: usize,
    },
    /// The mesh could not be processed (welding left no faces).
    #[error("mesh: {0}")]
    Mesh(String),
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
        return Err(AlignError::Grid(format!(
            "voxel must be a positive length in metres, got {}",
            opts.voxel
        )));
    }
    let sdf_opts = SdfOptions::default();
    Grid3::around(
        lo,
        hi,
        opts.voxel,
        sdf_opts.padding_voxels.max(2),
        sdf_opts.max_nodes,
    )
    .map_err(|e| AlignError::Grid(e.to_string()))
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
    let (flo, fhi) = full.bounding_box();
    let (lo, hi) = (flo.max(bounds.0), fhi.min(bounds.1));
    if !(lo.cmple(hi).all() && lo.is_finite() && hi.is_finite()) {
        return Err(AlignError::EmptyHair);
    }
    let grid = sub_grid(flo, lo, hi, opts)?;
    let qf = full_query(full, opts);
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
        return Err(AlignError::Grid(format!(
            "a grid of {dims:?} nodes exceeds {} nodes: use a larger voxel",
            sdf_opts.max_nodes
        )));
    }
    Ok(Grid3 {
        origin: origin0 + i0 * v,
        voxel: v,
        dims,
    })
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
    let hair = df
        .combine(&db, |a, b| a.max(-b))
        .map_err(|e| AlignError::Grid(e.to_string()))?;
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
        return Err(AlignError::Grid(format!(
            "thickness must be a positive length in metres, got {thickness}"
        )));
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
    let hair = dc
        .combine(&db, |a, b| a.max(-b))
        .map_err(|e| AlignError::Grid(e.to_string()))?;
    finish(hair, db, scalp_patch, opts)
}

/// Options of [`hair_volume_from_full`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct FromFullOptions {
    /// Hair region options.
    pub region: HairRegionOptions,
    /// Alignment options.
    pub align: AlignOptions,
    /// Subtraction options.
    pub subtract: SubtractOptions,
    /// Before the subtraction, vertices of the aligned mesh are clustered in cubes of
    /// `sdf_cell_voxels · subtract.voxel` ([`repair::cluster_vertices`]; default
    /// [`DEFAULT_SDF_CELL_VOXELS`], 0 = off): a 1M-face LRM mesh is far finer than the SDF grid.
    pub sdf_cell_voxels: f32,
    /// The subtraction grid covers the aligned hair region's bounding box grown by
    /// `hair_box_margin_voxels · subtract.voxel` on every side ([`subtract_bust_within`];
    /// default [`DEFAULT_HAIR_BOX_MARGIN_VOXELS`]); `None` = the whole aligned mesh's box
    /// ([`subtract_bust`]). Parts of `full \ bust` away from the hair (e.g. a torso the bust
    /// lacks) are then not part of Ω.
    pub hair_box_margin_voxels: Option<f32>,
}

/// Default [`FromFullOptions::hair_box_margin_voxels`], in subtraction voxels.
pub const DEFAULT_HAIR_BOX_MARGIN_VOXELS: f32 = 4.0;

/// Default clustering cell of [`FromFullOptions::sdf_cell_voxels`], in subtraction voxels.
pub const DEFAULT_SDF_CELL_VOXELS: f32 = 0.5;

impl Default for FromFullOptions {
    fn default() -> Self {
        FromFullOptions {
            region: HairRegionOptions::default(),
            align: AlignOptions::default(),
            subtract: SubtractOptions::default(),
            sdf_cell_voxels: DEFAULT_SDF_CELL_VOXELS,
            hair_box_margin_voxels: Some(DEFAULT_HAIR_BOX_MARGIN_VOXELS),
        }
    }
}

impl FromFullOptions {
    /// Sets [`FromFullOptions::region`].
    pub fn with_region(mut self, v: HairRegionOptions) -> Self {
        self.region = v;
        self
    }
    /// Sets [`FromFullOptions::align`].
    pub fn with_align(mut self, v: AlignOptions) -> Self {
        self.align = v;
        self
    }
    /// Sets [`FromFullOptions::sdf_cell_voxels`].
    pub fn with_sdf_cell_voxels(mut self, v: f32) -> Self {
        self.sdf_cell_voxels = v;
        self
    }
    /// Sets [`FromFullOptions::hair_box_margin_voxels`] (`None` = the whole mesh's box).
    pub fn with_hair_box_margin_voxels(mut self, v: Option<f32>) -> Self {
        self.hair_box_margin_voxels = v;
        self
    }
    /// Sets [`FromFullOptions::subtract`].
    pub fn with_subtract(mut self, v: SubtractOptions) -> Self {
        self.subtract = v;
        self
    }
}

/// What [`hair_volume_from_full`] produced.
#[derive(Clone, Debug)]
pub struct FromFull {
    /// Ω in the bust frame, its scalp labels, volume and scalp coverage.
    pub volume: HairVolume,
    /// The hair region on the input mesh.
    pub region: HairRegion,
    /// The alignment input → bust frame.
    pub alignment: Alignment,
    /// What was subtracted: the input welded ([`HairRegion::welded`]), consistently re-oriented
    /// ([`repair::orient_outward`]) and moved into the bust frame.
    pub aligned: TriMesh,
    /// Faces the orientation repair flipped.
    pub flipped_faces: usize,
}

/// The whole stage: [`hair_region`] → [`align_to_bust`] → `Ω = aligned full \ bust` within
/// the hair region's box ([`subtract_bust_within`]), Ω's scalp labels, volume and scalp
/// coverage.
///
/// # Errors
/// [`AlignError::NoColours`], [`AlignError::NoHair`] (no hair told apart),
/// [`AlignError::NotAHead`] (e.g. a cube), [`AlignError::EmptyHair`] /
/// [`AlignError::NoScalpContact`] (the hair does not reach the scalp), [`AlignError::Grid`].
pub fn hair_volume_from_full(
    full: &TriMesh,
    bust: &BustRef,
    landmarks: LandmarkInput,
    opts: &FromFullOptions,
) -> Result<FromFull, AlignError> {
    let region = hair_region(full, &opts.region)?;
    let alignment = align_to_bust(full, &region, bust, landmarks, &opts.align)?;
    let (oriented, flipped_faces) = repair::orient_outward(&region.welded)?;
    let aligned = alignment.similarity.apply_mesh(&oriented);
    drop(oriented);
    let thin = repair::cluster_vertices(&aligned, opts.sdf_cell_voxels * opts.subtract.voxel)?;
    let bounds = match opts.hair_box_margin_voxels {
        Some(m) => {
            // `aligned` keeps the welded vertex order, so `welded_hair` indexes it.
            let (lo, hi) = aligned
                .positions()
                .iter()
                .zip(&region.welded_hair)
                .filter(|(_, h)| **h)
                .fold(
                    (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
                    |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)),
                );
            let pad = Vec3::splat(m.max(0.0) * opts.subtract.voxel);
            (lo - pad, hi + pad)
        }
        None => thin.bounding_box(),
    };
    let volume = subtract_bust_within(
        &thin,
        bust.query(),
        &bust.scalp_patch,
        bounds,
        &opts.subtract,
    )?;
    Ok(FromFull {
        volume,
        region,
        alignment,
        aligned,
        flipped_faces,
    })
}
