//! Classical fallbacks without an image model: parting lines from a user hint, and a geometric
//! ponytail/bun detector.
//!
//! **Hint partings** ([`hint_partings`]). A sphere `(c, r)` is fitted to the scalp's vertices
//! (linear least squares on `‖p‖² = 2 c·p + k`, `r² = k + ‖c‖²`). `centre` is the scalp's
//! intersection with the sagittal plane `x = c.x`; `left`/`right` (the subject's left is +X)
//! use the plane `x = c.x ± r sin(hint_side_angle)`. The curve is traced by casting rays in the
//! plane from `(x_plane, c.y, c.z)` at elevations `hint_sweep_deg` (0° = toward the face, +Z;
//! 90° = up), from the forehead hairline back over the top; hits on the scalp form the curve.
//! A user polyline (JSON, world coordinates) is projected to the closest scalp points.
//! Curves are resampled at `resample_spacing`; the outer curve is where the outward normal
//! `(s − c)/‖s − c‖` leaves the hair mesh (first hit on the non-scalp faces), or
//! `default_hair_thickness` above the scalp when it does not.
//!
//! **Detector** ([`detect_constrained`]): every hair vertex gets its distance `d` to the head.
//! Vertices are binned in voxels of `detector_band`, linked 26-connected (robust to card soups:
//! cards need not share vertices). For thresholds `t = detector_min_start, + band, …,
//! detector_max_start` (a tie sits near the head) the voxels with `d > t` split into
//! components. A component `C` is a **ponytail/bun** when
//! - it holds ≥ `detector_min_fraction` and ≤ ½ of the hair vertices;
//! - it is thin: its width `w = √λ₂` (second principal standard deviation of its points) is
//!   below `detector_max_neck_ratio · head_radius`;
//! - it is a **tail**: `reach = max d − t ≥ 1.5 w` past a narrowing `w ≤`
//!   [`DETECTOR_MAX_NARROWING`] `·` the width of the whole connected hair mass it belongs to
//!   (a piece that is its own island is rejected); or a **bun**: a compact blob,
//!   `reach ≥` [`DETECTOR_BUN_MIN_REACH`] `· w`, past a strong narrowing
//!   (`≤` [`DETECTOR_BUN_MAX_NARROWING`]), separating at `t ≤` [`DETECTOR_BUN_MAX_START`].
//!
//! Thresholds are scanned upward and the first acceptance of a structure wins (its separation
//! level ≈ the tie). Confidence `= clamp(1 − (w/r_head)/max_ratio)^½ ·
//! clamp(1 − narrowing/0.7)^½ · clamp(reach / 3w)` for a tail, `clamp(1 − narrowing/0.7)^½ · clamp(reach / w)` for a bun, each
//! clamp to `[0, 1]`. Measured on the
//! bundled MakeHuman proxies: `ponytail01` gives one structure (confidence ≈ 0.39), `bob01`,
//! `long01`, `short02` none.

use std::collections::HashMap;

use glam::{DMat4, DVec4, Vec3};
use hair_mesh::topology::extract_faces;
use hair_mesh::{MeshQuery, TriMesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Diagnostic, DiagnosticCode, SemanticsError};
use crate::options::SemanticsOptions;
use crate::parting::{Parting, PartingSource, polyline_length};

/// A parting given without an image model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PartingHint {
    /// No parting at all.
    None,
    /// A centre parting (sagittal plane).
    Centre,
    /// A parting on the subject's left (+X).
    Left,
    /// A parting on the subject's right (−X).
    Right,
    /// A polyline in world coordinates (projected to the scalp).
    ///
    /// # Units
    /// Metres.
    Polyline(Vec<[f32; 3]>),
}

impl PartingHint {
    /// Parses `none | centre | center | left | right`.
    pub fn from_name(name: &str) -> Option<PartingHint> {
        match name.trim().to_ascii_lowercase().as_str() {
            "none" => Some(PartingHint::None),
            "centre" | "center" | "middle" => Some(PartingHint::Centre),
            "left" => Some(PartingHint::Left),
            "right" => Some(PartingHint::Right),
            _ => None,
        }
    }

    /// Parses a polyline JSON: `{"points": [[x,y,z], ...]}` or `[[x,y,z], ...]`, metres, at
    /// least 2 finite points.
    ///
    /// # Errors
    /// [`SemanticsError::PartingJson`] with the reason.
    pub fn from_polyline_json(text: &str) -> Result<PartingHint, SemanticsError> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Form {
            Obj { points: Vec<[f32; 3]> },
            Bare(Vec<[f32; 3]>),
        }
        let form: Form = serde_json::from_str(text).map_err(|e| SemanticsError::PartingJson {
            reason: e.to_string(),
        })?;
        let points = match form {
            Form::Obj { points } | Form::Bare(points) => points,
        };
        if points.len() < 2 {
            return Err(SemanticsError::PartingJson {
                reason: format!("{} point(s); a parting needs at least 2", points.len()),
            });
        }
        if let Some(i) = points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(SemanticsError::PartingJson {
                reason: format!("point {i} is not finite"),
            });
        }
        Ok(PartingHint::Polyline(points))
    }
}

/// Least-squares sphere through `points`: `(centre, radius)`, `None` for fewer than 4 points or a
/// degenerate (coplanar) set.
///
/// # Units
/// Metres.
pub fn fit_sphere(points: &[Vec3]) -> Option<(Vec3, f32)> {
    if points.len() < 4 {
        return None;
    }
    let mut ata = DMat4::ZERO;
    let mut atb = DVec4::ZERO;
    for p in points {
        let p = p.as_dvec3();
        let row = DVec4::new(2.0 * p.x, 2.0 * p.y, 2.0 * p.z, 1.0);
        ata += DMat4::from_cols(row * row.x, row * row.y, row * row.z, row * row.w);
        atb += row * p.length_squared();
    }
    if ata.determinant().abs() < 1e-30 {
        return None;
    }
    let x = ata.inverse() * atb;
    let c = x.truncate();
    let r2 = x.w + c.length_squared();
    (r2 > 0.0 && c.is_finite()).then(|| (c.as_vec3(), r2.sqrt() as f32))
}

/// Resamples a polyline at (about) uniform arclength `spacing`, keeping both ends.
///
/// # Units
/// Metres.
pub fn resample_polyline(points: &[Vec3], spacing: f32) -> Vec<Vec3> {
    let len = polyline_length(points);
    if points.len() < 2 || len <= 0.0 {
        return points.to_vec();
    }
    let n = ((len / spacing).ceil() as usize).max(1);
    let step = len / n as f32;
    let mut out = vec![points[0]];
    let (mut seg, mut acc) = (0usize, 0.0f32);
    for k in 1..n {
        let target = k as f32 * step;
        while seg + 1 < points.len() - 1 && acc + points[seg].distance(points[seg + 1]) < target {
            acc += points[seg].distance(points[seg + 1]);
            seg += 1;
        }
        let l = points[seg].distance(points[seg + 1]).max(1e-12);
        out.push(points[seg].lerp(points[seg + 1], ((target - acc) / l).clamp(0.0, 1.0)));
    }
    out.push(points[points.len() - 1]);
    out
}

/// Builds partings from a hint (see the module docs).
///
/// # Errors
/// None at present beyond bad input already rejected by [`PartingHint::from_polyline_json`];
/// failures to trace a curve are diagnostics (the hint then gives no parting).
pub fn hint_partings(
    hint: &PartingHint,
    mesh: &TriMesh,
    scalp_flags: &[bool],
    scalp: &MeshQuery,
    opts: &SemanticsOptions,
    diagnostics: &mut Vec<Diagnostic>,
) -> Result<Vec<Parting>, SemanticsError> {
    let Some((c, r)) = fit_sphere(scalp.positions()) else {
        diagnostics.push(Diagnostic::global(
            DiagnosticCode::NoScalp,
            "parting hint ignored: the scalp has too few (or coplanar) vertices to fit a head sphere",
        ));
        return Ok(vec![]);
    };
    let (curve, source) = match hint {
        PartingHint::None => return Ok(vec![]),
        PartingHint::Polyline(pts) => {
            let p: Vec<Vec3> = pts.iter().map(|&a| Vec3::from(a)).collect();
            let dense = resample_polyline(&p, opts.resample_spacing * 0.5);
            let on: Vec<Vec3> = dense
                .iter()
                .map(|&q| scalp.closest_point(q).point)
                .collect();
            (
                resample_polyline(&on, opts.resample_spacing),
                PartingSource::Polyline,
            )
        }
        side => {
            let s = opts.hint_side_angle_deg.to_radians().sin() * r;
            let x = match side {
                PartingHint::Left => c.x + s,
                PartingHint::Right => c.x - s,
                _ => c.x,
            };
            let origin = Vec3::new(x, c.y, c.z);
            let [a0, a1] = opts.hint_sweep_deg.map(f32::to_radians);
            let steps = (((a1 - a0) * r / (opts.resample_spacing * 0.5)).ceil() as usize).max(2);
            let mut runs: Vec<Vec<Vec3>> = vec![vec![]];
            for k in 0..=steps {
                let a = a0 + (a1 - a0) * k as f32 / steps as f32;
                let dir = Vec3::new(0.0, a.sin(), a.cos());
                match scalp.ray_hit(origin, dir, 3.0 * r) {
                    Some(h) => runs.last_mut().expect("non-empty").push(h.point),
                    None if !runs.last().expect("non-empty").is_empty() => runs.push(vec![]),
                    None => {}
                }
            }
            let best = runs
                .into_iter()
                .max_by(|a, b| polyline_length(a).total_cmp(&polyline_length(b)))
                .unwrap_or_default();
            (
                resample_polyline(&best, opts.resample_spacing),
                PartingSource::Hint,
            )
        }
    };
    if curve.len() < 2 || polyline_length(&curve) < opts.min_parting_length {
        diagnostics.push(Diagnostic::global(
            DiagnosticCode::PartingComponentDropped,
            format!(
                "parting hint {hint:?} traced no scalp curve of at least {} m",
                opts.min_parting_length
            ),
        ));
        return Ok(vec![]);
    }
    // The outer surface: hair-mesh faces that are not all-scalp.
    let outer_faces: Vec<usize> = mesh
        .triangles()
        .iter()
        .enumerate()
        .filter(|(_, t)| !t.iter().all(|&v| scalp_flags[v as usize]))
        .map(|(f, _)| f)
        .collect();
    let outer_query = extract_faces(mesh, &outer_faces)
        .ok()
        .map(|(m, _)| MeshQuery::new(&m));
    let outer: Vec<Vec3> = curve
        .iter()
        .map(|&s| {
            let n = (s - c).normalize_or(Vec3::Y);
            outer_query
                .as_ref()
                .and_then(|q| q.ray_hit(s + n * 1e-4, n, 0.5))
                .map(|h| h.point)
                .unwrap_or(s + n * opts.default_hair_thickness)
        })
        .collect();
    Ok(vec![Parting {
        scalp: curve,
        outer,
        source,
    }])
}

/// Largest width ratio (structure width / width of the part one band closer to the head) that
/// still counts as past a narrowing.
pub const DETECTOR_MAX_NARROWING: f32 = 0.7;
/// A compact structure (bun) must narrow to at most this fraction of its hair mass's width
/// ([`detect_constrained`]).
pub const DETECTOR_BUN_MAX_NARROWING: f32 = 0.4;
/// ... reach at least this multiple of its own width past the narrowing ...
pub const DETECTOR_BUN_MIN_REACH: f32 = 0.8;
/// ... and separate from the hair mass within this distance of the head (a bun sits on the
/// head; hair ends hanging away from the neck separate farther out).
///
/// # Units
/// Metres.
pub const DETECTOR_BUN_MAX_START: f32 = 0.045;

/// A constrained structure (ponytail, bun) found by [`detect_constrained`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Hair-mesh vertices of the structure (past its neck), ascending.
    pub vertices: Vec<u32>,
    /// Head distance of the neck (the threshold `t`).
    ///
    /// # Units
    /// Metres.
    pub neck_distance: f32,
    /// RMS radius `ρ` of the neck cross-section.
    ///
    /// # Units
    /// Metres.
    pub neck_radius: f32,
    /// `max d − t`: how far the structure reaches beyond its neck.
    ///
    /// # Units
    /// Metres.
    pub length: f32,
    /// `ρ` divided by the cross-section radius one band closer to the head (< 1: a narrowing).
    pub narrowing: f32,
    /// Confidence in `[0, 1]` (formula in the module docs).
    pub confidence: f32,
}

/// `√λ₂`: the second-largest standard deviation of weighted points (the width of an elongated
/// cloud, across its long axis).
fn width(points: impl Iterator<Item = (Vec3, f32)> + Clone) -> f32 {
    let (s, n) = points
        .clone()
        .fold((glam::DVec3::ZERO, 0f64), |(s, n), (p, w)| {
            (s + p.as_dvec3() * f64::from(w), n + f64::from(w))
        });
    if n <= 0.0 {
        return 0.0;
    }
    let c = s / n;
    let mut m = glam::DMat3::ZERO;
    for (p, w) in points {
        let d = p.as_dvec3() - c;
        m += glam::DMat3::from_cols(d * d.x, d * d.y, d * d.z) * f64::from(w);
    }
    m *= 1.0 / n;
    let sym = hair_mesh::Sym3([
        m.x_axis.x as f32,
        m.y_axis.y as f32,
        m.z_axis.z as f32,
        m.y_axis.x as f32,
        m.z_axis.x as f32,
        m.z_axis.y as f32,
    ]);
    sym.eigen().0[1].max(0.0).sqrt() as f32
}

/// The geometric ponytail/bun detector (see the module docs). `head` gives distances;
/// `head_radius` (e.g. from [`fit_sphere`] on the scalp) scales the neck test. Returns every
/// candidate (also below `detector_min_confidence`), by decreasing confidence.
///
/// # Units
/// `head_radius` in metres.
pub fn detect_constrained(
    mesh: &TriMesh,
    scalp_flags: &[bool],
    head: &MeshQuery,
    head_radius: f32,
    opts: &SemanticsOptions,
) -> Vec<Detection> {
    let pos = mesh.positions();
    let verts: Vec<u32> = (0..pos.len() as u32)
        .filter(|&v| !scalp_flags[v as usize])
        .collect();
    let d: Vec<f32> = verts
        .par_iter()
        .map(|&v| head.closest_point(pos[v as usize]).distance)
        .collect();
    // Voxels of one band, 26-connected.
    let size = opts.detector_band;
    let key = |p: Vec3| {
        let c = (p / size).floor();
        (c.x as i32, c.y as i32, c.z as i32)
    };
    let mut index: HashMap<(i32, i32, i32), u32> = HashMap::new();
    let mut keys = Vec::new();
    let mut vox_of = Vec::with_capacity(verts.len());
    for &v in &verts {
        let k = key(pos[v as usize]);
        let id = *index.entry(k).or_insert_with(|| {
            keys.push(k);
            keys.len() as u32 - 1
        });
        vox_of.push(id);
    }
    let nvox = keys.len();
    let (mut vsum, mut vcount, mut vd) =
        (vec![Vec3::ZERO; nvox], vec![0u32; nvox], vec![0f32; nvox]);
    for (i, &v) in verts.iter().enumerate() {
        let x = vox_of[i] as usize;
        vsum[x] += pos[v as usize];
        vcount[x] += 1;
        vd[x] += d[i];
    }
    let centre: Vec<Vec3> = (0..nvox).map(|x| vsum[x] / vcount[x] as f32).collect();
    for x in 0..nvox {
        vd[x] /= vcount[x] as f32;
    }
    let adj: Vec<Vec<u32>> = keys
        .iter()
        .map(|&(x, y, z)| {
            let mut out = Vec::new();
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if (dx, dy, dz) != (0, 0, 0)
                            && let Some(&j) = index.get(&(x + dx, y + dy, z + dz))
                        {
                            out.push(j);
                        }
                    }
                }
            }
            out
        })
        .collect();
    let total: u32 = vcount.iter().sum();
    let min_size = ((opts.detector_min_fraction * total as f32).ceil() as u32).max(1);
    let band = opts.detector_band;
    let components = |t: f32| -> (Vec<u32>, Vec<Vec<u32>>) {
        let mut comp = vec![u32::MAX; nvox];
        let mut members: Vec<Vec<u32>> = Vec::new();
        let mut stack = Vec::new();
        for s in 0..nvox {
            if vd[s] <= t || comp[s] != u32::MAX {
                continue;
            }
            let id = members.len() as u32;
            let mut m = vec![s as u32];
            comp[s] = id;
            stack.push(s as u32);
            while let Some(u) = stack.pop() {
                for &v in &adj[u as usize] {
                    if vd[v as usize] > t && comp[v as usize] == u32::MAX {
                        comp[v as usize] = id;
                        m.push(v);
                        stack.push(v);
                    }
                }
            }
            members.push(m);
        }
        (comp, members)
    };
    let cloud_width = |m: &[u32]| {
        width(
            m.iter()
                .map(|&x| (centre[x as usize], vcount[x as usize] as f32)),
        )
    };
    let mut taken = vec![false; nvox];
    let mut accepted: Vec<(Vec<u32>, Detection)> = Vec::new();
    let mut t = opts.detector_min_start;
    // The hair mass each structure separates from: the components of all hair voxels.
    let (root_comp, root_members) = components(f32::NEG_INFINITY);
    let root_width: Vec<f32> = root_members.iter().map(|m| cloud_width(m)).collect();
    while t <= opts.detector_max_start + 1e-6 {
        let (_, members) = components(t);
        for m in &members {
            let size: u32 = m.iter().map(|&x| vcount[x as usize]).sum();
            if size < min_size || 2 * size > total || m.iter().any(|&x| taken[x as usize]) {
                continue;
            }
            let w = cloud_width(m);
            let reach = m.iter().map(|&x| vd[x as usize]).fold(0.0, f32::max) - t;
            let parent_w = root_width[root_comp[m[0] as usize] as usize];
            let narrowing = if parent_w > 0.0 {
                (w / parent_w).min(1.0)
            } else {
                1.0
            };
            let ratio = w / head_radius;
            // A tail (ponytail) is long for its width; a bun is a compact blob that protrudes
            // past a strong narrowing.
            let tail = reach >= 1.5 * w && narrowing <= DETECTOR_MAX_NARROWING;
            let bun = reach >= DETECTOR_BUN_MIN_REACH * w
                && narrowing <= DETECTOR_BUN_MAX_NARROWING
                && t <= DETECTOR_BUN_MAX_START + 1e-6;
            if w <= 0.0 || ratio >= opts.detector_max_neck_ratio || !(tail || bun) {
                continue;
            }
            let narrow_score = (1.0 - narrowing / DETECTOR_MAX_NARROWING)
                .clamp(0.0, 1.0)
                .sqrt();
            let confidence = if tail {
                (1.0 - ratio / opts.detector_max_neck_ratio)
                    .clamp(0.0, 1.0)
                    .sqrt()
                    * narrow_score
                    * (reach / (3.0 * w)).clamp(0.0, 1.0)
            } else {
                narrow_score * (reach / w).clamp(0.0, 1.0)
            };
            for &x in m {
                taken[x as usize] = true;
            }
            accepted.push((
                m.clone(),
                Detection {
                    vertices: vec![],
                    neck_distance: t,
                    neck_radius: w,
                    length: reach,
                    narrowing,
                    confidence,
                },
            ));
        }
        t += band;
    }
    let mut out: Vec<Detection> = accepted
        .into_iter()
        .map(|(m, mut det)| {
            let mut inside = vec![false; nvox];
            for x in m {
                inside[x as usize] = true;
            }
            det.vertices = verts
                .iter()
                .enumerate()
                .filter(|&(i, _)| inside[vox_of[i] as usize])
                .map(|(_, &v)| v)
                .collect();
            det
        })
        .collect();
    out.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
    out
}
