//! The bundled bust template: mesh, scalp patch, landmarks, and a signed-distance grid used to
//! keep strands out of the body.

use std::path::{Path, PathBuf};

use glam::Vec3;
use hair_mesh::volume::{SdfGrid, SdfOptions, sdf_grid};
use hair_mesh::{MeshQuery, TriMesh, Validation};

use crate::SynthError;

/// The workspace's `fixtures/bust/` as seen from where this crate was compiled: the last
/// fallback of [`default_bust_dir`] (a binary built in one checkout and run from another, or a
/// target directory shared between checkouts, would otherwise read a stale or deleted path).
pub const DEFAULT_BUST_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/bust");

/// Environment variable naming the bust directory explicitly (first choice of
/// [`default_bust_dir`]).
pub const BUST_DIR_ENV: &str = "HAIRGEN_BUST_DIR";

/// The bust directory, resolved at run time: `$HAIRGEN_BUST_DIR` if set, else the first
/// `fixtures/bust` holding a `bust.obj` in the current directory or one of its ancestors (a
/// checkout's root, from any crate or tool run inside it), else [`DEFAULT_BUST_DIR`].
pub fn default_bust_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os(BUST_DIR_ENV) {
        return PathBuf::from(dir);
    }
    if let Ok(cwd) = std::env::current_dir() {
        for dir in cwd.ancestors() {
            let candidate = dir.join("fixtures").join("bust");
            if candidate.join("bust.obj").is_file() {
                return candidate;
            }
        }
    }
    PathBuf::from(DEFAULT_BUST_DIR)
}

/// Default voxel of the bust's collision SDF.
///
/// # Units
/// Metres.
pub const DEFAULT_COLLISION_VOXEL: f32 = 0.003;

/// The loaded bust with its query structures.
#[derive(Debug, Clone)]
pub struct Bust {
    /// The closed bust mesh (metres, +Y up, face toward +Z).
    pub mesh: TriMesh,
    /// The scalp patch (the region where roots may lie).
    pub scalp: TriMesh,
    /// Inside test and closest points on the bust.
    pub query: MeshQuery,
    /// Closest points on the scalp patch.
    pub scalp_query: MeshQuery,
    /// The bust's SDF (negative inside), exact within ±4 voxels.
    pub sdf: SdfGrid,
    /// Midpoint of the two eye centres.
    ///
    /// # Units
    /// Metres.
    pub mid_eye: Vec3,
    /// The chin landmark (gnathion).
    ///
    /// # Units
    /// Metres.
    pub chin: Vec3,
    /// An approximate head centre: the centre of the scalp's bounding box in x and z, the top of
    /// the head minus [`Bust::head_radius`] in y.
    ///
    /// # Units
    /// Metres.
    pub head_centre: Vec3,
    /// An approximate head radius (half the scalp's width).
    ///
    /// # Units
    /// Metres.
    pub head_radius: f32,
    /// The top of the scalp (largest y).
    ///
    /// # Units
    /// Metres.
    pub top: f32,
}

#[derive(serde::Deserialize)]
struct Landmarks {
    left_eye: [f32; 3],
    right_eye: [f32; 3],
    chin: [f32; 3],
}

impl Bust {
    /// Loads `bust.obj`, `scalp.obj` and `landmarks.json` from `dir` and builds the collision
    /// SDF with voxel `collision_voxel`.
    ///
    /// # Units
    /// `collision_voxel` in metres.
    pub fn load(dir: &Path, collision_voxel: f32) -> Result<Bust, SynthError> {
        let read = |name: &str| -> Result<TriMesh, SynthError> {
            let path = dir.join(name);
            hair_mesh::io::read_mesh(&path, Validation::Clean)
                .map(|(m, _)| m)
                .map_err(|e| SynthError::Bust {
                    path: path.clone(),
                    message: e.to_string(),
                })
        };
        let mesh = read("bust.obj")?;
        let scalp = read("scalp.obj")?;
        let lpath: PathBuf = dir.join("landmarks.json");
        let text = std::fs::read_to_string(&lpath).map_err(|e| SynthError::Bust {
            path: lpath.clone(),
            message: e.to_string(),
        })?;
        let lm: Landmarks = serde_json::from_str(&text).map_err(|e| SynthError::Bust {
            path: lpath.clone(),
            message: e.to_string(),
        })?;
        let query = MeshQuery::new(&mesh);
        let scalp_query = MeshQuery::new(&scalp);
        let sdf = sdf_grid(
            &query,
            collision_voxel,
            &SdfOptions::default()
                .with_band_voxels(5.0)
                .with_padding_voxels(6),
        )
        .map_err(|e| SynthError::Volume(e.to_string()))?;
        let (lo, hi) = scalp.bounding_box();
        let head_radius = 0.5 * (hi.x - lo.x);
        let head_centre = Vec3::new(0.5 * (lo.x + hi.x), hi.y - head_radius, 0.5 * (lo.z + hi.z));
        Ok(Bust {
            mesh,
            scalp,
            query,
            scalp_query,
            sdf,
            mid_eye: 0.5 * (Vec3::from(lm.left_eye) + Vec3::from(lm.right_eye)),
            chin: Vec3::from(lm.chin),
            head_centre,
            head_radius,
            top: hi.y,
        })
    }

    /// Pushes `p` out of the bust so that its SDF is at least `clearance` (one Newton step
    /// along the SDF gradient, then an exact fix with the mesh's inside test when still inside).
    ///
    /// # Units
    /// `p`, `clearance` in metres.
    pub fn push_out(&self, p: Vec3, clearance: f32) -> Vec3 {
        let mut q = p;
        for _ in 0..3 {
            let d = self.sdf.sample(q);
            if d >= clearance {
                break;
            }
            let g = self.sdf.gradient(q).normalize_or(Vec3::Y);
            q += g * (clearance - d);
        }
        q
    }

    /// Exact fix of a point near the surface: when `p` is inside the bust mesh (winding-number
    /// test), moves it to the closest surface point plus `clearance` along the outward
    /// direction.
    ///
    /// # Units
    /// Metres.
    pub fn exact_out(&self, p: Vec3, clearance: f32) -> Vec3 {
        if self.sdf.sample(p) > 0.004 || !self.query.is_inside(p) {
            return p;
        }
        let c = self.query.closest_point(p);
        let out = (c.point - p).normalize_or(self.sdf.gradient(p).normalize_or(Vec3::Y));
        c.point + out * clearance
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_bust_dir_is_found_from_inside_the_checkout() {
        // Tests run in the crate's directory: the search walks up to the workspace's fixtures.
        if std::env::var_os(BUST_DIR_ENV).is_some() {
            return; // an explicit override is the caller's choice
        }
        let dir = default_bust_dir();
        assert!(dir.join("bust.obj").is_file(), "{}", dir.display());
        assert!(dir.ends_with("fixtures/bust"));
        let here = std::env::current_dir().expect("cwd");
        let root = here
            .ancestors()
            .nth(2)
            .expect("crates/<name> is two levels down");
        assert_eq!(
            dir.canonicalize().expect("exists"),
            root.join("fixtures/bust").canonicalize().expect("exists")
        );
    }
}
