//! Strand-based hairstyles from one portrait: the pipeline facade and the hairgen CLI.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
