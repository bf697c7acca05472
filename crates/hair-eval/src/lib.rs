//! Metrics of a reconstructed groom against a reference groom or images.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
