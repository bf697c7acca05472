//! hairgen: strand-based hairstyles from one portrait, assembled from the stage crates.
//!
//! This crate only assembles (docs/ARCHITECTURE.md): [`Config`] gathers every stage's options,
//! [`pipeline`] runs them in order, [`output`] writes the output folder atomically and
//! [`batch`] runs a manifest of many items, resumable and sharded onto a farm; [`viewer`] serves
//! a groom to the browser (`hairgen view`). The stage crates
//! are re-exported so a library user needs one dependency.
#![warn(missing_docs)]

pub use foundation_clients as clients;
pub use hair_align as align;
pub use hair_diffuse as diffuse;
pub use hair_eval as eval;
pub use hair_field as field;
pub use hair_groom as groom;
pub use hair_mesh as mesh;
pub use hair_render as render;
pub use hair_semantics as semantics;
pub use hair_trace as trace;

pub mod batch;
pub mod bust;
pub mod config;
pub mod error;
pub mod models;
pub mod output;
pub mod pipeline;
pub mod viewer;

pub use bust::BustTemplate;
pub use config::{Config, Guidance};
pub use error::{ErrorKind, PipelineError};
pub use pipeline::{Input, Progress, Reconstruction, Report, Silent, reconstruct};
