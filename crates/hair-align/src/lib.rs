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

mod stage;
mod subtract;

pub use stage::{
    DEFAULT_HAIR_BOX_MARGIN_VOXELS, DEFAULT_SDF_CELL_VOXELS, FrameSearch, FromFull,
    FromFullOptions, hair_volume_from_full,
};
pub use subtract::{
    DEFAULT_SCALP_TOLERANCE_VOXELS, DEFAULT_VOXEL, DEFAULT_WINDING_BETA, HairVolume, OmegaCleanup,
    SubtractOptions, envelope_minus_bust, subtract_bust, subtract_bust_within,
};

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AlignError {
    /// The subtraction grid or its SDFs could not be built (a box that is not finite, too many
    /// nodes).
    #[error("subtraction grid: {0}")]
    Grid(#[from] hair_mesh::volume::VolumeError),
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
    #[error("invalid landmarks ({what}): {reason}")]
    Landmarks {
        /// Which landmarks: the JSON, or a view's.
        what: String,
        /// What is wrong with them.
        reason: String,
    },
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
    Mesh(#[from] hair_mesh::MeshError),
    /// A bug of hair-align's.
    #[error("internal error in hair-align (please report): {0}")]
    Internal(&'static str),
}
