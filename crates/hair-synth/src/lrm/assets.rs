//! The bundled assets an LRM-like case is built from ([`LrmAssets::load`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use glam::Vec3;
use hair_mesh::{MeshQuery, TriMesh, Validation};
use serde::{Deserialize, Serialize};

use crate::{Bust, SynthError};

/// The bust template's chest cut (`xtask/src/assets/bust.rs`, `CHEST_CUT_Y`).
///
/// # Units
/// Metres.
pub const BUST_CHEST_CUT_Y: f32 = 0.43;

/// hm08 joint centres used by the generator (`fixtures/body/body.json`).
///
/// # Units
/// Metres, bust frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyJoints {
    /// `joint-head` (skull base).
    pub head: Vec3,
    /// `joint-neck` (base of the neck).
    pub neck: Vec3,
    /// `joint-spine-2` (waist).
    pub spine_2: Vec3,
    /// `joint-pelvis`.
    pub pelvis: Vec3,
    /// `joint-l-shoulder` (subject's left, +X).
    pub left_shoulder: Vec3,
    /// `joint-l-elbow`.
    pub left_elbow: Vec3,
    /// `joint-r-shoulder`.
    pub right_shoulder: Vec3,
    /// `joint-r-elbow`.
    pub right_elbow: Vec3,
    /// `joint-l-hand`.
    pub left_hand: Vec3,
    /// `joint-r-hand`.
    pub right_hand: Vec3,
}

/// The bust template's landmarks (`fixtures/bust/landmarks.json`).
///
/// # Units
/// Metres, bust frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceLandmarks {
    /// Left eyeball centre (inside the head).
    pub left_eye: Vec3,
    /// Right eyeball centre.
    pub right_eye: Vec3,
    /// Nose tip (a surface point).
    pub nose_tip: Vec3,
    /// Chin, gnathion (a surface point).
    pub chin: Vec3,
}

impl FaceLandmarks {
    /// Midpoint of the eyes.
    pub fn mid_eye(&self) -> Vec3 {
        0.5 * (self.left_eye + self.right_eye)
    }
}

/// A textured card mesh (hair or eyebrow proxy) with its query structure.
#[derive(Clone, Debug)]
pub(crate) struct CardAsset {
    pub mesh: TriMesh,
    pub query: MeshQuery,
    /// Mean sRGB colour of the texels with alpha ≥ ½.
    pub mean_srgb: [f32; 3],
}

/// Everything [`crate::lrm::lrm_case`] reads, loaded once (see [`LrmAssets::load`]).
#[derive(Debug)]
pub struct LrmAssets {
    pub(crate) dir: PathBuf,
    pub(crate) body: TriMesh,
    pub(crate) body_query: MeshQuery,
    /// The body without the faces inside cavities (`body.json` `hidden_faces`): where skin
    /// colour is looked up.
    pub(crate) paint_body: TriMesh,
    pub(crate) paint_query: MeshQuery,
    pub(crate) joints: BodyJoints,
    pub(crate) landmarks: FaceLandmarks,
    pub(crate) bust: Bust,
    pub(crate) proxies: BTreeMap<String, CardAsset>,
    pub(crate) eyebrows: Option<CardAsset>,
    pub(crate) cache: Mutex<BTreeMap<String, Arc<dyn std::any::Any + Send + Sync>>>,
}

#[derive(Deserialize)]
struct BodyJson {
    joints: BTreeMap<String, [f32; 3]>,
    #[serde(default)]
    hidden_faces: Vec<u32>,
}

#[derive(Deserialize)]
struct LandmarksJson {
    left_eye: [f32; 3],
    right_eye: [f32; 3],
    nose_tip: [f32; 3],
    chin: [f32; 3],
}

fn read_err(path: &Path, e: impl std::fmt::Display) -> SynthError {
    SynthError::Read {
        path: path.to_path_buf(),
        message: format!("{e} (run `cargo xtask assets`)"),
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, SynthError> {
    let text = std::fs::read_to_string(path).map_err(|e| read_err(path, e))?;
    serde_json::from_str(&text).map_err(|e| read_err(path, e))
}

fn card_asset(path: &Path) -> Result<CardAsset, SynthError> {
    let (mesh, _) =
        hair_mesh::io::read_mesh(path, Validation::Clean).map_err(|e| read_err(path, e))?;
    let Some(tex) = mesh.texture() else {
        return Err(read_err(path, "the proxy has no texture"));
    };
    if mesh.uvs().is_none() {
        return Err(read_err(path, "the proxy has no UVs"));
    }
    let mut sum = [0.0f64; 3];
    let mut n = 0usize;
    for px in tex.rgba.chunks_exact(4) {
        if px[3] >= 128 {
            for k in 0..3 {
                sum[k] += f64::from(px[k]);
            }
            n += 1;
        }
    }
    if n == 0 {
        return Err(read_err(path, "the proxy texture has no opaque texel"));
    }
    let mean_srgb = sum.map(|s| (s / n as f64 / 255.0) as f32);
    let query = MeshQuery::new(&mesh);
    Ok(CardAsset {
        mesh,
        query,
        mean_srgb,
    })
}

impl LrmAssets {
    /// Loads the assets from a fixtures directory (the workspace's `fixtures/`):
    /// `body/body.glb` + `body/body.json`, `bust/` (template, scalp, landmarks), every
    /// `hair/<name>/hair.obj` (with its texture) and `eyebrows/eyebrow001/eyebrows.obj`.
    ///
    /// # Errors
    /// [`SynthError::Read`] or [`SynthError::Bust`] naming the file.
    pub fn load(fixtures_dir: &Path) -> Result<LrmAssets, SynthError> {
        let body_path = fixtures_dir.join("body/body.glb");
        let (body, _) = hair_mesh::io::read_mesh(&body_path, Validation::Strict)
            .map_err(|e| read_err(&body_path, e))?;
        if body.uvs().is_none() || body.texture().is_none() {
            return Err(read_err(&body_path, "the body has no UVs or no texture"));
        }
        let joints_path = fixtures_dir.join("body/body.json");
        let bj: BodyJson = read_json(&joints_path)?;
        let j = |k: &str| -> Result<Vec3, SynthError> {
            bj.joints
                .get(k)
                .map(|v| Vec3::from_array(*v))
                .ok_or_else(|| read_err(&joints_path, format!("no joint {k:?}")))
        };
        let joints = BodyJoints {
            head: j("head")?,
            neck: j("neck")?,
            spine_2: j("spine_2")?,
            pelvis: j("pelvis")?,
            left_shoulder: j("left_shoulder")?,
            left_elbow: j("left_elbow")?,
            right_shoulder: j("right_shoulder")?,
            right_elbow: j("right_elbow")?,
            left_hand: j("left_hand")?,
            right_hand: j("right_hand")?,
        };
        let lm_path = fixtures_dir.join("bust/landmarks.json");
        let lm: LandmarksJson = read_json(&lm_path)?;
        let landmarks = FaceLandmarks {
            left_eye: Vec3::from_array(lm.left_eye),
            right_eye: Vec3::from_array(lm.right_eye),
            nose_tip: Vec3::from_array(lm.nose_tip),
            chin: Vec3::from_array(lm.chin),
        };
        let bust = Bust::load(
            &fixtures_dir.join("bust"),
            crate::bust::DEFAULT_COLLISION_VOXEL,
        )?;
        let hair_dir = fixtures_dir.join("hair");
        let mut names: Vec<String> = std::fs::read_dir(&hair_dir)
            .map_err(|e| read_err(&hair_dir, e))?
            .filter_map(|e| e.ok())
            .filter(|e| e.path().join("hair.obj").is_file())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        let mut proxies = BTreeMap::new();
        for name in names {
            let asset = card_asset(&hair_dir.join(&name).join("hair.obj"))?;
            proxies.insert(name, asset);
        }
        let brow_path = fixtures_dir.join("eyebrows/eyebrow001/eyebrows.obj");
        let eyebrows = if brow_path.is_file() {
            Some(card_asset(&brow_path)?)
        } else {
            None
        };
        let body_query = MeshQuery::new(&body);
        let mut hidden = vec![false; body.face_count()];
        for &f in &bj.hidden_faces {
            match hidden.get_mut(f as usize) {
                Some(h) => *h = true,
                None => {
                    return Err(read_err(
                        &joints_path,
                        format!("hidden face {f} out of range"),
                    ));
                }
            }
        }
        let exposed: Vec<[u32; 3]> = body
            .triangles()
            .iter()
            .zip(&hidden)
            .filter(|(_, h)| !**h)
            .map(|(t, _)| *t)
            .collect();
        let (paint_body, _) = TriMesh::with_attributes(
            body.positions().to_vec(),
            exposed,
            hair_mesh::VertexAttributes {
                uvs: body.uvs().map(<[_]>::to_vec),
                texture: body.texture().cloned(),
                ..Default::default()
            },
            Validation::Strict,
        )
        .map_err(|e| read_err(&body_path, e))?;
        let paint_query = MeshQuery::new(&paint_body);
        Ok(LrmAssets {
            dir: fixtures_dir.to_path_buf(),
            body,
            body_query,
            paint_body,
            paint_query,
            joints,
            landmarks,
            bust,
            proxies,
            eyebrows,
            cache: Mutex::new(BTreeMap::new()),
        })
    }

    /// The fixtures directory this was loaded from.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Names of the hair proxies found (sorted).
    pub fn proxy_names(&self) -> Vec<String> {
        self.proxies.keys().cloned().collect()
    }

    /// The hm08 joints.
    pub fn joints(&self) -> &BodyJoints {
        &self.joints
    }

    /// The bust template's landmarks.
    pub fn landmarks(&self) -> &FaceLandmarks {
        &self.landmarks
    }

    /// The bust template (mesh, scalp, SDF).
    pub fn bust(&self) -> &Bust {
        &self.bust
    }

    /// The hm08 body (bust frame, metres, skin texture on its UVs).
    pub fn body(&self) -> &TriMesh {
        &self.body
    }

    /// A value computed once per key (hair volumes, synth envelopes).
    pub(crate) fn cached<T: Send + Sync + 'static>(
        &self,
        key: &str,
        make: impl FnOnce() -> Result<T, SynthError>,
    ) -> Result<Arc<T>, SynthError> {
        if let Some(v) = self
            .cache
            .lock()
            .map_err(|_| SynthError::Internal("the asset cache lock is poisoned".into()))?
            .get(key)
        {
            return v
                .clone()
                .downcast::<T>()
                .map_err(|_| SynthError::Internal(format!("cache entry {key} has another type")));
        }
        // Computed outside the lock: two threads may both compute it; the values are equal.
        let value = Arc::new(make()?);
        self.cache
            .lock()
            .map_err(|_| SynthError::Internal("the asset cache lock is poisoned".into()))?
            .insert(key.to_string(), value.clone());
        Ok(value)
    }
}
