//! Pluggable image-to-3D (LRM) and image-editing (LMM) backends: HTTP, command, replay, cache.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
