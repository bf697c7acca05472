//! Procedural ground-truth grooms and the LRM/LMM-like inputs built from them.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
