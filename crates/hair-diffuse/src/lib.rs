//! Three-stage orientation diffusion on a hybrid surface/volume sample graph.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
