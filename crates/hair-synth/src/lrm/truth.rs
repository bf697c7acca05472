//! The ground-truth hair volumes and the `truth.json` document.

use std::collections::BTreeMap;
use std::path::Path;

use glam::Vec3;
use hair_mesh::volume::{Grid3, SdfOptions, sdf_on_grid};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::shapes::Scene;
use super::{FaceLandmarks, FrameTruth, HairSource, LrmCase, LrmSpec, Part};
use crate::SynthError;

/// The `format` field of `truth.json`.
pub const TRUTH_FORMAT: &str = "hairgen-lrm-truth/1";
/// The default voxel of the truth volumes (see [`truth_voxel`]). Measured against 1 mm:
/// `vol(H \ B)` of the card proxies short02 / long01 / afro01 is within 0.05 % at 2 mm,
/// 0.07 % at 3 mm, 0.15 % at 4 mm and 0.33 % at 6 mm; the thin tips of
/// [`crate::lrm::HairSource::Spikes`] converge slower: 0.4 % at 2 mm, 1 % at 3 mm, 4 % at 6 mm.
///
/// # Units
/// Metres.
pub const TRUTH_VOXEL_M: f32 = 0.002;

/// The default truth voxel for a mesh voxel `mesh_voxel_m`: the smaller of the two and
/// [`TRUTH_VOXEL_M`] (never coarser than the mesh).
///
/// # Units
/// Metres.
pub fn truth_voxel(mesh_voxel_m: f32) -> f32 {
    mesh_voxel_m.min(TRUTH_VOXEL_M)
}

/// Volumes of the hair solid H (bust frame), computed on a grid of `voxel_m` over H's box:
/// `Σ clamp(½ − d/h, 0, 1)·h³` over the nodes of the set's SDF `d`, summed per grid layer in
/// a fixed order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HairVolumes {
    /// `vol(H)`.
    ///
    /// # Units
    /// Cubic metres.
    pub hair_m3: f64,
    /// `vol(H \ B)`, `B` the bust template (`d = max(d_H, −d_B)`): the pipeline's Ω.
    ///
    /// # Units
    /// Cubic metres.
    pub hair_minus_bust_m3: f64,
    /// `vol(H \ Body)`, the whole hm08 body: the hair visible in a full-body mesh.
    ///
    /// # Units
    /// Cubic metres.
    pub hair_minus_body_m3: f64,
    /// `vol((H \ B) ∩ {y ≥ cut})`: Ω inside the case's crop (layers of the grid weighted by
    /// their overlap with the half-space; equal to `hair_minus_bust_m3` for the full body).
    ///
    /// # Units
    /// Cubic metres.
    pub hair_minus_bust_in_extent_m3: f64,
    /// The grid's voxel.
    ///
    /// # Units
    /// Metres.
    pub voxel_m: f32,
}

/// Per-layer sums of the three indicators, cached per hair source and voxel.
struct LayerSums {
    y0: f32,
    voxel: f32,
    hair: Vec<f64>,
    minus_bust: Vec<f64>,
    minus_body: Vec<f64>,
}

fn indicator(d: f32, h: f32) -> f64 {
    f64::from((0.5 - d / h).clamp(0.0, 1.0))
}

/// The hair volumes of `scene` (see [`HairVolumes`]).
pub(crate) fn hair_volumes(
    assets: &super::LrmAssets,
    scene: &Scene<'_>,
    spec: &LrmSpec,
) -> Result<HairVolumes, SynthError> {
    hair_volumes_on(assets, scene, spec, spec.truth_voxel_m)
}

/// [`hair_volumes`] on a grid of voxel `h`.
pub(crate) fn hair_volumes_on(
    assets: &super::LrmAssets,
    scene: &Scene<'_>,
    spec: &LrmSpec,
    h: f32,
) -> Result<HairVolumes, SynthError> {
    let seed_part = match spec.hair {
        HairSource::Synth(_) => spec.seed.to_string(),
        _ => String::new(),
    };
    let key = format!("volumes/{}/{seed_part}/{h}", spec.hair.name());
    let sums = assets.cached(&key, || layer_sums(assets, scene, h))?;
    let total = |v: &[f64]| v.iter().sum::<f64>() * f64::from(h).powi(3);
    let in_extent = match scene.cut_y {
        None => total(&sums.minus_bust),
        Some(cut) => {
            let w: Vec<f64> = (0..sums.minus_bust.len())
                .map(|j| {
                    let y = sums.y0 + j as f32 * sums.voxel;
                    sums.minus_bust[j] * f64::from(((y - cut) / sums.voxel + 0.5).clamp(0.0, 1.0))
                })
                .collect();
            total(&w)
        }
    };
    Ok(HairVolumes {
        hair_m3: total(&sums.hair),
        hair_minus_bust_m3: total(&sums.minus_bust),
        hair_minus_body_m3: total(&sums.minus_body),
        hair_minus_bust_in_extent_m3: in_extent,
        voxel_m: h,
    })
}

fn layer_sums(
    assets: &super::LrmAssets,
    scene: &Scene<'_>,
    h: f32,
) -> Result<LayerSums, SynthError> {
    // A reach of its own (not the scene's, which follows the mesh voxel): the grid and so
    // the result depend on the hair source and `h` only.
    let reach = super::shapes::CARD_THICKNESS_M * (1.0 + super::shapes::CLUMP_AMPLITUDE) + 3.0 * h;
    let Some((lo, hi)) = scene.hair_box_reach(reach) else {
        return Err(SynthError::Internal("the hair has no bounding box".into()));
    };
    let grid = Grid3::around(lo, hi, h, 2, super::soup::MAX_GRID_NODES)
        .map_err(|e| SynthError::Volume(e.to_string()))?;
    let opts = SdfOptions::default().with_band_voxels(2.0);
    let (db, dbody) = rayon::join(
        || sdf_on_grid(&assets.bust.query, &grid, &opts),
        || sdf_on_grid(&assets.body_query, &grid, &opts),
    );
    let [nx, ny, nz] = grid.dims;
    // One task per (j, k) row; rows are summed into their layer j in a fixed order.
    let rows: Vec<[f64; 3]> = (0..ny * nz)
        .into_par_iter()
        .with_min_len(16)
        .map(|r| {
            let (j, k) = (r % ny, r / ny);
            let mut s = [0.0f64; 3];
            for i in 0..nx {
                let p = grid.position(i, j, k);
                let dh = scene.hair_value_reach(p, reach);
                if dh >= 0.5 * h {
                    continue;
                }
                let n = grid.index(i, j, k);
                s[0] += indicator(dh, h);
                s[1] += indicator(dh.max(-db.values()[n]), h);
                s[2] += indicator(dh.max(-dbody.values()[n]), h);
            }
            s
        })
        .collect();
    let mut hair = vec![0.0; ny];
    let mut minus_bust = vec![0.0; ny];
    let mut minus_body = vec![0.0; ny];
    for (r, s) in rows.iter().enumerate() {
        let j = r % ny;
        hair[j] += s[0];
        minus_bust[j] += s[1];
        minus_body[j] += s[2];
    }
    Ok(LayerSums {
        y0: grid.origin.y,
        voxel: h,
        hair,
        minus_bust,
        minus_body,
    })
}

/// The `truth.json` document.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct LrmTruth {
    /// [`TRUTH_FORMAT`].
    pub format: String,
    /// The spec the case was made from.
    pub spec: LrmSpec,
    /// `p_input = s·R·p_bust + t`.
    pub input_from_bust: FrameTruth,
    /// The same as a 4×4 matrix, row-major.
    pub input_from_bust_matrix: [f64; 16],
    /// The inverse.
    pub bust_from_input: FrameTruth,
    /// Height of the crop plane in the bust frame (`null`: full body).
    ///
    /// # Units
    /// Metres.
    pub cut_y_m: Option<f32>,
    /// The bust template's landmarks in the bust frame (metres).
    pub landmarks_bust: FaceLandmarks,
    /// The same landmarks in the input frame (input units): `left_eye`, `right_eye` (eyeball
    /// centres, inside the head), `nose_tip`, `chin` (surface points).
    pub landmarks_input: BTreeMap<String, [f64; 3]>,
    /// `vol(H \ B)`.
    ///
    /// # Units
    /// Cubic metres.
    pub hair_volume_m3: f64,
    /// All the volumes.
    pub volumes: HairVolumes,
    /// How the volumes were computed.
    pub volume_method: String,
    /// Vertices of `mesh.glb` as read by hair-mesh.
    pub vertices: usize,
    /// Faces of `mesh.glb`.
    pub faces: usize,
    /// `part_names[code]` is the name of part `code`.
    pub part_names: Vec<String>,
    /// Vertices per part name.
    pub part_vertices: BTreeMap<String, usize>,
    /// Per-vertex part codes in the read vertex order, run-length encoded: `[code, count]`.
    pub parts_rle: Vec<[u32; 2]>,
}

impl LrmTruth {
    /// The per-vertex parts (decoded from [`LrmTruth::parts_rle`]).
    pub fn parts(&self) -> Result<Vec<Part>, SynthError> {
        let mut out = Vec::with_capacity(self.vertices);
        for &[code, n] in &self.parts_rle {
            let part = u8::try_from(code)
                .ok()
                .and_then(Part::from_code)
                .ok_or_else(|| SynthError::Internal(format!("unknown part code {code}")))?;
            out.extend(std::iter::repeat_n(part, n as usize));
        }
        if out.len() != self.vertices {
            return Err(SynthError::Internal(format!(
                "parts_rle has {} entries for {} vertices",
                out.len(),
                self.vertices
            )));
        }
        Ok(out)
    }
}

const VOLUME_METHOD: &str = "H: the hair solid (bust frame, the spec's hair source; beard and \
    eyebrows excluded). On a grid of `volumes.voxel_m` over H's box: Σ clamp(½ − d/h, 0, 1)·h³ \
    over the nodes of d = d_H (hair_m3), max(d_H, −d_B) with B the bust template \
    fixtures/bust/bust.obj (hair_minus_bust_m3 = hair_volume_m3), max(d_H, −d_body) with the \
    whole hm08 body (hair_minus_body_m3); hair_minus_bust_in_extent_m3 weights the grid's layers \
    by their overlap with y ≥ cut_y_m. d_B and d_body are exact within two voxels of their \
    surfaces.";

/// Builds the truth document of a case.
pub(crate) fn document(case: &LrmCase) -> LrmTruth {
    let mut parts_rle: Vec<[u32; 2]> = Vec::new();
    for p in &case.parts {
        let code = *p as u32;
        match parts_rle.last_mut() {
            Some([c, n]) if *c == code => *n += 1,
            _ => parts_rle.push([code, 1]),
        }
    }
    let mut part_vertices = BTreeMap::new();
    for p in Part::ALL {
        part_vertices.insert(
            p.name().to_string(),
            case.parts.iter().filter(|&&q| q == p).count(),
        );
    }
    let lm = case.landmarks;
    let t = case.input_from_bust;
    let to_input = |p: Vec3| t.apply(p.as_dvec3()).to_array();
    let landmarks_input = [
        ("left_eye", lm.left_eye),
        ("right_eye", lm.right_eye),
        ("nose_tip", lm.nose_tip),
        ("chin", lm.chin),
    ]
    .into_iter()
    .map(|(k, p)| (k.to_string(), to_input(p)))
    .collect();
    LrmTruth {
        format: TRUTH_FORMAT.into(),
        spec: case.spec.clone(),
        input_from_bust: t,
        input_from_bust_matrix: t.matrix().transpose().to_cols_array(),
        bust_from_input: t.inverse(),
        cut_y_m: case.cut_y_m,
        landmarks_bust: lm,
        landmarks_input,
        hair_volume_m3: case.hair_volume_m3,
        volumes: case.volumes.clone(),
        volume_method: VOLUME_METHOD.into(),
        vertices: case.mesh.vertex_count(),
        faces: case.mesh.face_count(),
        part_names: Part::ALL.iter().map(|p| p.name().to_string()).collect(),
        part_vertices,
        parts_rle,
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SynthError> {
    let err = |e: std::io::Error| SynthError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let tmp = path.with_extension(format!(
        "{}.tmp{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or(""),
        std::process::id()
    ));
    std::fs::write(&tmp, bytes).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}

/// Writes `mesh.glb` and `truth.json` (each atomically).
pub(crate) fn write(dir: &Path, case: &LrmCase) -> Result<(), SynthError> {
    std::fs::create_dir_all(dir).map_err(|e| SynthError::Write {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(&dir.join("mesh.glb"), &case.glb)?;
    let mut doc = document(case);
    let json = dir.join("truth.json");
    let werr = |e: serde_json::Error| SynthError::Write {
        path: json.clone(),
        message: e.to_string(),
    };
    // Pretty, except the (long) run-length list, which goes on one line.
    let rle = std::mem::take(&mut doc.parts_rle);
    let mut text = serde_json::to_string_pretty(&doc).map_err(werr)?;
    let compact = serde_json::to_string(&rle).map_err(werr)?;
    text = text.replacen("\"parts_rle\": []", &format!("\"parts_rle\": {compact}"), 1);
    text.push('\n');
    write_atomic(&json, text.as_bytes())
}

/// Reads a `truth.json` written by [`crate::lrm::write_lrm_case`].
pub fn read_lrm_truth(path: &Path) -> Result<LrmTruth, SynthError> {
    let err = |m: String| SynthError::Read {
        path: path.to_path_buf(),
        message: m,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    let doc: LrmTruth = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
    if doc.format != TRUTH_FORMAT {
        return Err(err(format!(
            "format {:?}, expected {TRUTH_FORMAT:?}",
            doc.format
        )));
    }
    doc.parts().map_err(|e| err(e.to_string()))?;
    Ok(doc)
}
