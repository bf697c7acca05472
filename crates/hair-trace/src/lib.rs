//! Strand tracing through a volumetric orientation field.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
