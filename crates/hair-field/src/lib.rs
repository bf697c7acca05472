//! Surface direction field (paper §"Direction Projection").
//!
//! - [`orient2d`]: per-pixel 2D hair direction from a grayscale guidance image with the
//!   structure tensor (Gaussian kernel 19 px at 256² views, scaled with the view width;
//!   eigenvector of the smaller eigenvalue), and the
//!   classical guidance image (difference of Gaussians + local contrast normalisation of the
//!   untextured render) for use without an LMM.
//! - [`lift`]: lifting pixel directions onto the hair mesh's tangent planes along the camera
//!   rays and the per-vertex inverse-distance aggregation of `d dᵀ` across views (views
//!   balanced, robustly re-weighted against their consensus and against the spatial consensus
//!   of their neighbourhood, projected onto the vertex tangent planes and smoothed over a few
//!   rings: [`LiftOptions`]).
//! - [`gabor`]: the Gabor filter bank estimator (180 orientations), selectable next to the
//!   structure tensor with [`OrientationOptions`].
//! - [`views`]: guidance images from a views folder ([`read_guidance`]).
//! - [`curl`]: the period, amplitude and handedness of curls finer than the field (beyond the
//!   paper): per-view tile estimates from the guidance, smoothed over the hair ([`CurlField`]).
//! - [`curvature_field`]: a purely geometric cue, the minimum principal curvature direction of
//!   the grooved hair surface.
//!
//! The output, [`VertexField`], carries per-vertex tensors, directions, confidences and
//! observed flags: what the diffusion stage anchors to.
#![warn(missing_docs)]

pub mod cue;
pub mod curl;
pub mod gabor;
pub mod lift;
pub mod orient2d;
pub mod views;

pub use cue::{CueImages, Guidance, ViewCue, view_orientation};
pub use curl::{CurlField, CurlOptions, CurlParams, CurlSample, CurlView, view_curl_samples};
pub use gabor::{
    GaborOptions, OrientationMethod, OrientationOptions, estimate_orientation, gabor_orientation,
};
pub use lift::{
    LiftDiagnostics, LiftOptions, VertexField, ViewEvidence, ViewStats, aggregate_views,
    lift_direction,
};
pub use orient2d::{
    GuidanceOptions, ImageF32, KernelScaling, Orientation2d, StructureTensorOptions,
    classical_guidance, structure_tensor_orientation,
};
pub use views::read_guidance;

use hair_mesh::{Sym3, TriMesh};

/// Errors of the field stage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FieldError {
    /// An image is malformed (size and buffer disagree, too small).
    #[error("invalid image: {0}")]
    InvalidImage(String),
    /// A guidance image does not have its camera's size.
    #[error("view `{view}`: guidance image is {}x{} but the camera is {}x{}; resize it to the camera's size", got.0, got.1, expected.0, expected.1)]
    ViewSize {
        /// View name.
        view: String,
        /// The camera's `(width, height)`.
        expected: (u32, u32),
        /// The image's `(width, height)`.
        got: (u32, u32),
    },
    /// A view's image could not be read or decoded.
    #[error("view `{view}`: cannot read its image: {message}")]
    ReadImage {
        /// View name (or `#index` when the index is out of range).
        view: String,
        /// What went wrong (file and cause).
        message: String,
    },
    /// An option is out of range.
    #[error("option `{name}` = {value} is invalid: expected {expected}")]
    InvalidOption {
        /// The option (as the config names it).
        name: String,
        /// Its value.
        value: String,
        /// What it must be.
        expected: String,
    },
}

impl FieldError {
    /// [`FieldError::InvalidOption`] from anything printable.
    pub fn option(
        name: impl std::fmt::Display,
        value: impl std::fmt::Display,
        expected: impl std::fmt::Display,
    ) -> FieldError {
        FieldError::InvalidOption {
            name: name.to_string(),
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }
}

/// The geometric cue: per vertex, `d dᵀ` of the minimum principal curvature direction (along a
/// groove the surface bends least), with confidence `(|k_max| − |k_min|)/(|k_max| + |k_min|)`.
/// Every vertex counts as observed where the curvature is anisotropic.
pub fn curvature_field(mesh: &TriMesh) -> VertexField {
    let pc = hair_mesh::differential::principal_curvatures(mesh);
    let mut out = VertexField::default();
    for i in 0..mesh.vertex_count() {
        let (a, b) = (pc.k_max[i].abs(), pc.k_min[i].abs());
        let c = if a + b > 0.0 {
            ((a - b).abs() / (a + b)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = pc.dir_min[i];
        let observed = c > 0.0 && d.is_finite() && d != glam::Vec3::ZERO;
        out.tensors.push(if observed {
            Sym3::from_direction(d)
        } else {
            Sym3::ZERO
        });
        out.directions.push(if observed {
            hair_mesh::tensor::canonical_sign(d.normalize())
        } else {
            glam::Vec3::ZERO
        });
        out.confidence.push(if observed { c } else { 0.0 });
        out.observed.push(observed);
        out.samples.push(u32::from(observed));
    }
    out
}
