//! The hairgen workspace's test kit (unpublished): what the ground-truth accuracy tests, the
//! criterion benches and `cargo xtask lab` share, so that each is written once.
//!
//! - [`fixtures`]: the repository's `fixtures/` folder and the bundled bust;
//! - [`field`]: a hair-synth case's hair surface Ω and render scene, per-view evidence from a
//!   cue, and the unoriented angle between a vertex field and the GT tangents;
//! - [`semantics`]: a case turned into the semantic stage's inputs (Ω, occluded G-buffers, the
//!   overlays) with per-vertex GT regions and the visible GT parting;
//! - [`diffuse`]: a case turned into perfect surface inputs of the diffusion and the oriented
//!   error of the volume field by two metrics;
//! - [`trace`]: a case's GT orientation field over Ω (volume and scalp samples) and the
//!   tracer's domain, to trace it and score the strands against the GT groom.
//!
//! **Layering.** The kit depends on the stage crates (hair-mesh, hair-render, hair-align,
//! hair-field, hair-semantics, hair-diffuse, hair-trace, hair-eval, hair-synth) and on nothing
//! above them; no stage crate depends on it, not even as a dev-dependency, so there is no
//! dependency cycle. The tests that need a multi-stage harness (a synth case → Ω → G-buffers →
//! a stage → a score against the ground truth) therefore live here, in `tests/` (one binary, a
//! module per stage); each stage crate keeps the tests of its own API.

pub mod diffuse;
pub mod field;
pub mod fixtures;
pub mod semantics;
pub mod trace;
