//! Semantic partition: parting lines, constrained and gathering regions, barriers.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
#![warn(missing_docs)]

pub mod region;

pub use region::Region;
