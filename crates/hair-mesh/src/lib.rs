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

/// Builder setters for an options struct: `setters!(Options { with_x: x: T, … })` writes
/// `pub fn with_x(mut self, value: T) -> Self`, documented "Sets [`Options::x`]." (the field's
/// own docs give the units). The workspace's options structs share it; hair-mesh is the crate
/// they all depend on.
#[macro_export]
macro_rules! setters {
    ($owner:ident { $($name:ident : $field:ident : $ty:ty),* $(,)? }) => {
        impl $owner {
            $(
                #[doc = concat!("Sets [`", stringify!($owner), "::", stringify!($field), "`].")]
                pub fn $name(mut self, value: $ty) -> Self {
                    self.$field = value;
                    self
                }
            )*
        }
    };
}
