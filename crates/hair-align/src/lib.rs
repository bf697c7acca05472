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
pub mod canonical;
pub mod prior;
pub mod region;
pub mod repair;
pub mod similarity;

pub use align::{
    AlignOptions, AlignReport, Alignment, BustRef, LandmarkInput, LandmarkSource, Landmarks, Start,
    ViewLandmarks, align_to_bust, align_to_bust_from, back_project, detect_landmarks,
};
pub use canonical::{BodyExtent, CanonicalFrame, CanonicalOptions, canonical_frame};
pub use prior::{ScalpPriorOptions, ScalpPriorReport, scalp_prior};
pub use region::{
    ColourSource, HairRegion, HairRegionOptions, SkinSeeds, hair_region, hair_region_seeded,
};
pub use similarity::Similarity;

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
    /// An option is out of range.
    #[error("option {name} = {value} is invalid: expected {expected}")]
    InvalidOption {
        /// The option's name (with its section, e.g. `canonical.samples`).
        name: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        expected: &'static str,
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

/// How [`hair_volume_from_full`] finds the frame of its input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameSearch {
    /// Any frame, any extent: [`canonical_frame`] finds up, facing, scale and the head, and
    /// the mesh is cropped to the bust's extent before the hair region and the bust ICP.
    #[default]
    Canonical,
    /// The mesh is a head (and neck) already roughly upright in its own frame (+Y up, face
    /// toward +Z, any scale, tilts of ±20°): the bust ICP starts from bounding-box guesses.
    Upright,
}

/// Options of [`hair_volume_from_full`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct FromFullOptions {
    /// How the input's frame is found.
    pub frame: FrameSearch,
    /// Canonical-frame options ([`FrameSearch::Canonical`]).
    pub canonical: CanonicalOptions,
    /// Hair region options.
    pub region: HairRegionOptions,
    /// The scalp prior that tells hair from beards, brows and shirts of the hair's colour.
    pub scalp_prior: ScalpPriorOptions,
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
    /// ([`subtract_bust`]).
    pub hair_box_margin_voxels: Option<f32>,
}

/// Default [`FromFullOptions::hair_box_margin_voxels`], in subtraction voxels.
pub const DEFAULT_HAIR_BOX_MARGIN_VOXELS: f32 = 4.0;

/// Default clustering cell of [`FromFullOptions::sdf_cell_voxels`], in subtraction voxels.
/// Coarser cells barely move Ω (0.75: within 0.5 % on the LRM-like cases; 1.0 loses 1–1.5 %
/// of ringlets and spikes) and save a tenth of the 1M-face stage, but they move the demo's
/// ponytail F1@2 mm by up to 0.09 through the strands that reach the tie: not worth it.
pub const DEFAULT_SDF_CELL_VOXELS: f32 = 0.5;

impl Default for FromFullOptions {
    fn default() -> Self {
        FromFullOptions {
            frame: FrameSearch::default(),
            canonical: CanonicalOptions::default(),
            region: HairRegionOptions::default(),
            scalp_prior: ScalpPriorOptions::default(),
            align: AlignOptions::default(),
            subtract: SubtractOptions::default(),
            sdf_cell_voxels: DEFAULT_SDF_CELL_VOXELS,
            hair_box_margin_voxels: Some(DEFAULT_HAIR_BOX_MARGIN_VOXELS),
        }
    }
}

impl FromFullOptions {
    /// Sets [`FromFullOptions::frame`].
    pub fn with_frame(mut self, v: FrameSearch) -> Self {
        self.frame = v;
        self
    }
    /// Sets [`FromFullOptions::canonical`].
    pub fn with_canonical(mut self, v: CanonicalOptions) -> Self {
        self.canonical = v;
        self
    }
    /// Sets [`FromFullOptions::region`].
    pub fn with_region(mut self, v: HairRegionOptions) -> Self {
        self.region = v;
        self
    }
    /// Sets [`FromFullOptions::scalp_prior`].
    pub fn with_scalp_prior(mut self, v: ScalpPriorOptions) -> Self {
        self.scalp_prior = v;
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

/// What [`hair_volume_from_full`] produced.
#[derive(Clone, Debug)]
pub struct FromFull {
    /// Ω in the bust frame, its scalp labels, volume and scalp coverage.
    pub volume: HairVolume,
    /// The hair region on the input mesh after the scalp prior: `hair` per input vertex,
    /// `welded` the input welded (its frame), `welded_hair` per welded vertex; the colour
    /// centroids and component counts are those of the head's 2-means.
    pub region: HairRegion,
    /// The alignment input → bust frame (canonical frame and bust ICP composed).
    pub alignment: Alignment,
    /// The canonical frame found ([`FrameSearch::Canonical`]).
    pub frame: Option<CanonicalFrame>,
    /// What the scalp prior kept and excluded.
    pub prior: ScalpPriorReport,
    /// What the clean-up of Ω removed.
    pub cleanup: OmegaCleanup,
    /// What was subtracted: the input welded ([`HairRegion::welded`]), consistently re-oriented
    /// ([`repair::orient_outward`]) and moved into the bust frame, with its attributes (colours,
    /// UVs, texture).
    pub aligned: TriMesh,
    /// Faces the orientation repair flipped.
    pub flipped_faces: usize,
}

/// The whole stage: frame ([`canonical_frame`], crop) → [`hair_region`] → [`align_to_bust`] →
/// [`scalp_prior`] → `Ω = aligned \ bust` within the hair region's box, where the nearest
/// input surface is hair, in pieces that touch the scalp; Ω's scalp labels, volume and scalp
/// coverage.
///
/// `landmarks` are in the input's frame (points, or views whose cameras see the input).
///
/// # Errors
/// [`AlignError::NoColours`], [`AlignError::NoHair`] (no hair told apart, or none connected to
/// the scalp), [`AlignError::NotAHead`] (no face found: a cube, a chair, a head seen from the
/// back), [`AlignError::EmptyHair`] / [`AlignError::NoScalpContact`] (the hair does not reach
/// the scalp), [`AlignError::Grid`], [`AlignError::InvalidOption`].
pub fn hair_volume_from_full(
    full: &TriMesh,
    bust: &BustRef,
    landmarks: LandmarkInput,
    opts: &FromFullOptions,
) -> Result<FromFull, AlignError> {
    if full.colors().is_none() && (full.uvs().is_none() || full.texture().is_none()) {
        return Err(AlignError::NoColours {
            has_uvs: full.uvs().is_some(),
            has_texture: full.texture().is_some(),
        });
    }
    // Landmarks given on views are resolved on the input itself, in its frame (and reported
    // as coming from the views).
    let from_views = matches!(landmarks, LandmarkInput::Views(_));
    let landmarks = match landmarks {
        LandmarkInput::Views(v) => {
            let pts = back_project(full, &v)?;
            match (pts[0], pts[1]) {
                (Some(left_eye), Some(right_eye)) => LandmarkInput::Points(Landmarks {
                    left_eye,
                    right_eye,
                    nose_tip: pts[2],
                    chin: pts[3],
                }),
                _ => LandmarkInput::None,
            }
        }
        other => other,
    };
    let (lo, hi) = full.bounding_box();
    let diag = (hi - lo).length();
    let (welded, remap) =
        hair_mesh::topology::weld_vertices(full, opts.region.weld_relative.max(0.0) * diag)
            .map_err(|e| AlignError::Mesh(format!("welding: {e}")))?;
    // The head (cropped to the bust's extent) is what the colour seeds, the 2-means and the bust
    // ICP see; hair below the crop (long hair down the back) comes back with the whole mesh.
    let (frame, to_coarse, head) = match opts.frame {
        FrameSearch::Upright => (None, Similarity::IDENTITY, welded.clone()),
        FrameSearch::Canonical => {
            let frame = canonical_frame(&welded, bust, &opts.canonical)?;
            let coarse = frame.similarity.apply_mesh(&welded);
            let (head, _) =
                canonical::crop_below(&coarse, frame.crop_below_y_m, &frame.ignored_faces)?;
            let sim = frame.similarity;
            (Some(frame), sim, head)
        }
    };
    let landmarks = match landmarks {
        LandmarkInput::Points(l) => LandmarkInput::Points(Landmarks {
            left_eye: to_coarse.apply(l.left_eye),
            right_eye: to_coarse.apply(l.right_eye),
            nose_tip: l.nose_tip.map(|p| to_coarse.apply(p)),
            chin: l.chin.map(|p| to_coarse.apply(p)),
        }),
        other => other,
    };
    // The head is welded already: the region's weld must not merge further.
    let region_opts = opts.region.clone().with_weld_relative(0.0);
    let skin = match frame {
        Some(_) => region::SkinSeeds::BustFrame(bust),
        None => region::SkinSeeds::Relative,
    };
    let head_region = region::hair_region_seeded(&head, &region_opts, skin)?;
    let start = match frame {
        Some(_) => align::Start::Given(Similarity::IDENTITY),
        None => align::Start::BoundingBox,
    };
    let mut alignment =
        align::align_to_bust_from(&head, &head_region, bust, landmarks, start, &opts.align)?;
    alignment.similarity = alignment.similarity.after(&to_coarse);
    if from_views && alignment.landmark_source == LandmarkSource::Points {
        alignment.landmark_source = LandmarkSource::Views;
    }
    drop(head);
    // The whole welded input in the bust frame, labelled by the head's two colour centroids.
    let coloured =
        region::colour_labels(&welded, head_region.hair_colour, head_region.skin_colour)?;
    let (oriented, flipped_faces) = repair::orient_outward(&welded)?;
    let aligned = alignment.similarity.apply_mesh(&oriented);
    drop(oriented);
    let (aligned_hair, prior) = prior::scalp_prior(&aligned, &coloured, bust, &opts.scalp_prior)?;
    if prior.hair == 0 {
        return Err(AlignError::NoHair {
            reason: format!(
                "{} vertices have the hair's colour but none is connected to the scalp ({} on the beard zone, {} on the torso, {} elsewhere); is the head bald?",
                prior.coloured, prior.beard, prior.torso, prior.unconnected
            ),
        });
    }
    let thin = repair::cluster_vertices(&aligned, opts.sdf_cell_voxels * opts.subtract.voxel)?;
    let bounds = match opts.hair_box_margin_voxels {
        Some(m) => {
            let (lo, hi) = aligned
                .positions()
                .iter()
                .zip(&aligned_hair)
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
    let labels = HairLabels::new(aligned.positions(), &aligned_hair);
    let (volume, cleanup) = subtract_labelled(
        &thin,
        bust,
        bounds,
        &labels,
        &opts.subtract,
        opts.scalp_prior.bridge_m,
    )?;
    let hair: Vec<bool> = remap.iter().map(|&w| aligned_hair[w as usize]).collect();
    let share = hair.iter().filter(|h| **h).count() as f64 / hair.len().max(1) as f64;
    let region = HairRegion {
        hair,
        weld_remap: remap,
        welded,
        welded_hair: aligned_hair.clone(),
        share,
        ..head_region
    };
    Ok(FromFull {
        volume,
        region,
        alignment,
        frame,
        prior,
        cleanup,
        aligned,
        flipped_faces,
    })
}

/// Hair labels of a point set (the aligned input's vertices), for "is the input surface
/// nearest to this point hair?".
struct HairLabels {
    hair: Option<kiddo::ImmutableKdTree<f32, 3>>,
    other: Option<kiddo::ImmutableKdTree<f32, 3>>,
}

impl HairLabels {
    fn new(points: &[Vec3], hair: &[bool]) -> HairLabels {
        let tree = |want: bool| {
            let pts: Vec<[f32; 3]> = points
                .iter()
                .zip(hair)
                .filter(|(_, h)| **h == want)
                .map(|(p, _)| p.to_array())
                .collect();
            kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&pts).ok()
        };
        HairLabels {
            hair: tree(true),
            other: tree(false),
        }
    }
    fn distance(tree: &Option<kiddo::ImmutableKdTree<f32, 3>>, p: Vec3) -> f32 {
        tree.as_ref().map_or(f32::INFINITY, |t| {
            t.query(&p.to_array())
                .nearest_one::<kiddo::SquaredEuclidean<f32>>()
                .execute()
                .distance
                .sqrt()
        })
    }
    /// Whether a non-hair vertex is nearer to `p` than every hair vertex by more than `band`
    /// (metres): the hairline keeps a band of that width.
    fn is_other(&self, p: Vec3, band: f32) -> bool {
        Self::distance(&self.other, p) + band < Self::distance(&self.hair, p)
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
                let (d_o, d_h) = (
                    Self::distance(&self.other, centre),
                    Self::distance(&self.hair, centre),
                );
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
fn subtract_labelled(
    full: &TriMesh,
    bust_ref: &BustRef,
    bounds: (Vec3, Vec3),
    labels: &HairLabels,
    opts: &SubtractOptions,
    bridge_m: f32,
) -> Result<(HairVolume, OmegaCleanup), AlignError> {
    let (bust, scalp_patch) = (bust_ref.query(), &bust_ref.scalp_patch);
    let torso = prior::TorsoPrism::of(bust_ref);
    let (flo, fhi) = full.bounding_box();
    let (lo, hi) = (flo.max(bounds.0), fhi.min(bounds.1));
    if !(lo.cmple(hi).all() && lo.is_finite() && hi.is_finite()) {
        return Err(AlignError::EmptyHair);
    }
    let grid = sub_grid(flo, lo, hi, opts)?;
    let qf = full_query(full, opts);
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
    let hair = SdfGrid::from_values(grid, values, df.band())
        .ok_or_else(|| AlignError::Grid("the cleaned hair SDF has the wrong size".into()))?;
    Ok((finish(hair, db, scalp_patch, opts)?, cleanup))
}
