//! Triangle meshes for hair reconstruction.
//!
//! [`TriMesh`] (validated, possibly a soup), file IO ([`io`]: OBJ, glTF/GLB, PLY), topology
//! ([`topology`]), normals and curvature ([`differential`]), geometric queries ([`query`]: ray
//! casts, closest points, a robust inside test), volumes ([`volume`]: SDF grids, booleans,
//! surface extraction) and Poisson-disk sampling ([`sampling`]).
//!
//! Conventions (docs/design.md §1): metres, right-handed, +Y up, the face looks toward +Z.
//! Storage is `f32`; sums and solves are `f64`.
#![warn(missing_docs)]

pub mod differential;
pub mod io;
pub mod mesh;
pub mod primitives;
pub mod query;
pub mod sampling;
pub mod tensor;
pub mod topology;
pub mod volume;

pub use mesh::{MeshDiagnostics, MeshError, Texture, TriMesh, Validation, VertexAttributes};
pub use query::MeshQuery;
pub use tensor::Sym3;
