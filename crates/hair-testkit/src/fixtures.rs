//! The repository's committed fixtures.

use std::path::PathBuf;

use hair_mesh::io::read_mesh;
use hair_mesh::{TriMesh, Validation};

/// The repository's `fixtures/` folder.
pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

/// A committed hair-synth case's folder, `fixtures/synth/<style>`.
pub fn synth_case(style: &str) -> PathBuf {
    fixtures().join("synth").join(style)
}

/// Reads a mesh of the fixtures (`Validation::Clean`).
///
/// # Panics
/// When the file cannot be read: a fixture is part of the repository.
pub fn mesh(path: &std::path::Path) -> TriMesh {
    read_mesh(path, Validation::Clean)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .0
}

/// The bundled bust (`fixtures/bust/bust.obj`) and its scalp patch (`scalp.obj`).
///
/// # Panics
/// When the files cannot be read.
pub fn bust() -> (TriMesh, TriMesh) {
    let dir = fixtures().join("bust");
    (mesh(&dir.join("bust.obj")), mesh(&dir.join("scalp.obj")))
}
