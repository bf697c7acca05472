//! From an LRM mesh to a hair volume Ω (paper §"Image-to-Mesh").
//!
//! This crate will own the hair region from texture cues, the bust alignment (bounding box,
//! landmarks with IPD scale, ICP) and the subtraction. What exists now is the last step, for
//! inputs already in the bust frame:
//!
//! - [`subtract_bust`]: `Ω = M_full \ M_bust` by signed distance fields (`max(d_full, −d_bust)`)
//!   and a watertight surface extraction (hair-mesh's marching tetrahedra);
//! - [`envelope_minus_bust`]: for hair given as open *cards* (e.g. MakeHuman hair proxies), the
//!   envelope `{d_cards < thickness}` minus the bust;
//!
//! both label the vertices of Ω that lie on the bust's scalp patch ([`HairVolume::scalp`]).
#![warn(missing_docs)]

use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::query::MeshQuery;
use hair_mesh::volume::{Grid3, SdfGrid, SdfOptions, SurfaceOptions, extract_surface, sdf_on_grid};
use rayon::prelude::*;

/// Default voxel size of the subtraction grid (metres).
pub const DEFAULT_VOXEL: f32 = 0.003;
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
}

impl Default for SubtractOptions {
    fn default() -> Self {
        SubtractOptions {
            voxel: DEFAULT_VOXEL,
            scalp_tolerance_voxels: DEFAULT_SCALP_TOLERANCE_VOXELS,
            surface: SurfaceOptions::default(),
        }
    }
}

impl SubtractOptions {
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
    Ok(HairVolume {
        mesh,
        sdf: hair_sdf,
        bust_sdf,
        scalp,
        volume_m3,
    })
}

/// `Ω = full \ bust` for a closed (or nearly closed: winding numbers tolerate holes) full mesh
/// already in the bust frame.
pub fn subtract_bust(
    full: &TriMesh,
    bust: &TriMesh,
    scalp_patch: &TriMesh,
    opts: &SubtractOptions,
) -> Result<HairVolume, AlignError> {
    let (qf, qb) = rayon::join(|| MeshQuery::new(full), || MeshQuery::new(bust));
    let (lo, hi) = full.bounding_box();
    let grid = grid_around(lo, hi, opts)?;
    let sdf_opts = SdfOptions::default();
    let (df, db) = rayon::join(
        || sdf_on_grid(&qf, &grid, &sdf_opts),
        || sdf_on_grid(&qb, &grid, &sdf_opts),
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
