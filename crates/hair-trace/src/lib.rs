//! Strand tracing through a volumetric orientation field (paper §"Strand Tracing";
//! docs/design.md §3).
//!
//! Input: an [`OrientationField`] (oriented unit vectors at volume, surface and scalp samples —
//! the output of diffusion Stage III), a [`Domain`] (inside tests of the hair volume Ω and of the
//! bust) and the [`Scalp`] patch. Output: a [`hair_groom::Groom`] plus a [`TraceReport`].
//!
//! - [`field`]: the inverse-distance blend within `r` (the volume samples' mean nearest-neighbour
//!   distance), with every sample's own sign as the paper blends ([`Blend::Oriented`]) or
//!   sign-aligned to the strand's heading ([`Blend::Aligned`], the default; a departure), or
//!   aligned to the heading turned toward the oriented field's side ([`Blend::Guided`]), exact
//!   ([`Interpolation::Direct`]) or baked on a grid ([`Interpolation::Baked`]).
//! - [`integrate`]: RK2 streamlines and the stop rules ([`StopReason`]; under
//!   [`Blend::Oriented`] a strand stops where the field reverses under it).
//! - [`domain`]: [`Domain`], [`FnDomain`] (predicates), [`GridDomain`] ([`OccupancyGrid`]s).
//! - [`scalp`]: root sampling uniform by area, closest points.
//! - [`trace`]: the stage — forward tracing from the scalp, gap filling from uncovered volume
//!   samples, guides, coverage.
//!
//! # Units
//! Metres, right-handed, +Y up, the face toward +Z; angles in options are degrees.
#![warn(missing_docs)]

mod coverage;
pub mod domain;
pub mod field;
pub mod integrate;
mod options;
pub mod scalp;
mod stage;

pub use domain::{Domain, FnDomain, GridDomain, GridError, Lookup, OccupancyGrid, SdfDomain};
pub use field::{FieldCache, FieldError, FieldSampler, OrientationField, SampleKind};
pub use integrate::{StopCounts, StopReason};
pub use options::*;
pub use scalp::{Scalp, ScalpError, ScalpPoint};
pub use stage::{
    MAX_STEPS_PER_STRAND, MAX_STRANDS, TraceError, TraceReport, Traced, field_sampler, trace,
};
