//! Cameras, the six standard views, CPU triangle and strand rasterizers, PNG/EXR output.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
