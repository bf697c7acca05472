//! The bust template (docs/design.md §2): a closed mesh, its scalp (vertex list JSON),
//! landmarks JSON.

use std::path::{Path, PathBuf};

pub use hair_align::Landmarks;
use hair_mesh::{TriMesh, Validation};

use crate::pipeline::PipelineError;

/// A bust template in our frame (metres, +Y up, face toward +Z).
#[derive(Clone, Debug)]
pub struct BustTemplate {
    /// The closed bust mesh.
    pub mesh: TriMesh,
    /// Indices of the bust vertices where hair may grow.
    pub scalp_vertices: Vec<u32>,
    /// The scalp patch: the bust faces whose corners are all scalp vertices.
    pub scalp_patch: TriMesh,
    /// Eye centres (subject's left = +X) and, when given, nose tip and chin.
    pub landmarks: Landmarks,
}

#[derive(serde::Deserialize)]
struct ScalpJson {
    vertices: Vec<u32>,
}

/// The folder of the bundled bust (`fixtures/bust` of the source tree this binary was built from).
pub fn bundled_fixtures_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

impl BustTemplate {
    /// Loads a bust from a mesh file, a scalp JSON (`{"vertices":[...]}`) and a landmarks JSON.
    pub fn load(
        mesh: &Path,
        scalp: &Path,
        landmarks: &Path,
    ) -> Result<BustTemplate, PipelineError> {
        let (mesh_data, _) = hair_mesh::io::read_mesh(mesh, Validation::Strict)
            .map_err(|e| PipelineError::input(mesh.display(), e))?;
        let read =
            |p: &Path| std::fs::read_to_string(p).map_err(|e| PipelineError::input(p.display(), e));
        let scalp_json: ScalpJson = serde_json::from_str(&read(scalp)?).map_err(|e| {
            PipelineError::input(
                scalp.display(),
                format!("{e} (expected {{\"vertices\":[...]}})"),
            )
        })?;
        let landmarks = Landmarks::from_json(&read(landmarks)?)
            .map_err(|e| PipelineError::input(landmarks.display(), e))?;
        let n = mesh_data.vertex_count() as u32;
        if let Some(bad) = scalp_json.vertices.iter().find(|&&v| v >= n) {
            return Err(PipelineError::input(
                scalp.display(),
                format!("scalp vertex {bad} is out of range (the bust has {n} vertices)"),
            ));
        }
        let mut is_scalp = vec![false; n as usize];
        for &v in &scalp_json.vertices {
            is_scalp[v as usize] = true;
        }
        let faces: Vec<usize> = (0..mesh_data.face_count())
            .filter(|&f| {
                mesh_data.triangles()[f]
                    .iter()
                    .all(|&v| is_scalp[v as usize])
            })
            .collect();
        if faces.is_empty() {
            return Err(PipelineError::input(
                scalp.display(),
                "the scalp vertices span no bust face",
            ));
        }
        let (scalp_patch, _) = hair_mesh::topology::extract_faces(&mesh_data, &faces)
            .map_err(|e| PipelineError::Internal(format!("scalp patch: {e}")))?;
        Ok(BustTemplate {
            mesh: mesh_data,
            scalp_vertices: scalp_json.vertices,
            scalp_patch,
            landmarks,
        })
    }

    /// The bust as the alignment stage wants it (builds its spatial index).
    pub fn align_ref(&self) -> hair_align::BustRef {
        hair_align::BustRef::new(self.mesh.clone(), self.scalp_patch.clone(), self.landmarks)
    }

    /// Loads the bundled MakeHuman hm08 bust (CC0; fixtures/PROVENANCE.md).
    pub fn bundled() -> Result<BustTemplate, PipelineError> {
        let dir = bundled_fixtures_dir().join("bust");
        Self::load(
            &dir.join("bust.obj"),
            &dir.join("scalp.json"),
            &dir.join("landmarks.json"),
        )
    }
}
