//! From an LRM mesh to a hair mesh: hair region, bust alignment, subtraction.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
