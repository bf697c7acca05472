//! Surface direction field: structure tensor, Gabor bank, lifting onto the mesh, per-vertex tensors.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
