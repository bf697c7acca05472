//! Semantic partition: parting lines, constrained and gathering regions, barriers.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
#![warn(missing_docs)]

pub mod barrier;
pub mod error;
pub mod options;
pub mod overlay;
pub mod parting;
pub mod project;
pub mod regions;
pub mod region;

pub use barrier::BarrierSet;
pub use error::{Diagnostic, DiagnosticCode, SemanticsError};
pub use options::SemanticsOptions;
pub use region::Region;
