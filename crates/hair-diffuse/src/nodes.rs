//! Graph nodes from a hair volume Ω: Poisson-disk volume samples `S^Ω` and a Poisson
//! resampling of Ω's surface that carries the fine mesh's per-vertex field and labels.
//!
//! The paper uses the hair-mesh vertices as surface nodes; an LRM mesh has ~1M faces, so we
//! resample its surface with the same Poisson radius as the volume (docs/design.md §3) and
//! interpolate the per-vertex tensors barycentrically. One radius `r` serves both, chosen so
//! that `N_volume(r) + N_surface(r) ≈ target`, and is reported.

use crate::Region;
use glam::Vec3;
use hair_mesh::sampling::{
    DEFAULT_MAX_CELLS, PoissonOptions, face_areas, poisson_in_sdf_below,
    poisson_surface_with_areas, radius_for_area_count, radius_for_volume_count,
};
use hair_mesh::volume::SdfGrid;
use hair_mesh::{Sym3, TriMesh};

use crate::DiffuseError;
use crate::stages::SurfaceInputs;

/// Default total node count (paper: ~10k; 5k fails, 100k is no better).
pub const DEFAULT_TARGET_SAMPLES: usize = 10_000;

/// Options of [`sample_nodes`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct NodeOptions {
    /// Target total node count (volume + surface), default [`DEFAULT_TARGET_SAMPLES`].
    pub target_samples: usize,
    /// Seed of the Poisson samplers.
    pub seed: u64,
}

impl Default for NodeOptions {
    fn default() -> Self {
        NodeOptions {
            target_samples: DEFAULT_TARGET_SAMPLES,
            seed: 0,
        }
    }
}

impl NodeOptions {
    /// Sets the target node count.
    pub fn with_target_samples(mut self, n: usize) -> Self {
        self.target_samples = n;
        self
    }
    /// Sets the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

/// Per-vertex data of the hair mesh Ω (one entry per vertex of the mesh passed to
/// [`sample_nodes`]).
#[derive(Clone, Copy, Debug)]
pub struct VertexData<'a> {
    /// Direction tensors (zero where unobserved).
    pub tensors: &'a [Sym3],
    /// Confidence in `[0, 1]`.
    pub confidence: &'a [f32],
    /// Near-parting flags.
    pub parting: &'a [bool],
    /// Semantic regions.
    pub regions: &'a [Region],
}

/// Nodes for [`crate::build_graph`] and the matching [`SurfaceInputs`].
#[derive(Clone, Debug)]
pub struct Nodes {
    /// Surface node positions (on Ω's surface).
    pub surface: Vec<Vec3>,
    /// Hair-mesh face of each surface node.
    pub surface_faces: Vec<u32>,
    /// Volume node positions (inside Ω).
    pub volume: Vec<Vec3>,
    /// Inputs of the diffusion stages, one per surface node.
    pub inputs: SurfaceInputs,
    /// The Poisson radius used for both (metres).
    pub radius: f32,
}

/// Samples graph nodes in and on Ω.
///
/// `omega` is the closed hair mesh (outward-facing triangles), `sdf` its signed distance grid
/// (negative inside; e.g. the by-product of `full \ bust`), `vertex` its per-vertex field.
/// Surface-node tensors and confidences are barycentric blends of the face's vertices; region
/// and parting flag come from the vertex with the largest barycentric weight (parting: any).
/// Normals: for scalp nodes the outward *scalp* normal, which points from the head into Ω
/// (the opposite of Ω's outward normal there); for other nodes Ω's outward normal.
pub fn sample_nodes(
    omega: &TriMesh,
    sdf: &SdfGrid,
    vertex: VertexData<'_>,
    opts: &NodeOptions,
) -> Result<Nodes, DiffuseError> {
    let nv = omega.vertex_count();
    for (name, len) in [
        ("tensors", vertex.tensors.len()),
        ("confidence", vertex.confidence.len()),
        ("parting", vertex.parting.len()),
        ("regions", vertex.regions.len()),
    ] {
        if len != nv {
            return Err(DiffuseError::InvalidInput(format!(
                "per-vertex `{name}` has {len} entries, the hair mesh has {nv} vertices"
            )));
        }
    }
    if opts.target_samples < 16 {
        return Err(DiffuseError::InvalidOption {
            name: "nodes.target_samples",
            value: opts.target_samples.to_string(),
            expected: "at least 16 (the paper uses ~10000)",
        });
    }
    // Face areas once: their sum picks the radius, the surface sampler reuses them.
    let (volume_m3, areas) = rayon::join(|| sdf.inside_volume(), || face_areas(omega));
    let area_m2: f64 = areas.iter().sum();
    let bad = |what: &str, e: hair_mesh::sampling::SamplingError| {
        DiffuseError::InvalidInput(format!("{what}: {e}"))
    };
    // n_v(r) = (r_v1 / r)³ and n_s(r) = (r_s1 / r)², with r_x1 the radius for one sample.
    let rv1 = f64::from(radius_for_volume_count(volume_m3, 1).map_err(|e| bad("hair volume", e))?);
    let rs1 = f64::from(radius_for_area_count(area_m2, 1).map_err(|e| bad("hair surface", e))?);
    let target = opts.target_samples as f64;
    let count = |r: f64| (rv1 / r).powi(3) + (rs1 / r).powi(2);
    let (mut lo, mut hi) = (1e-6f64, rv1.max(rs1));
    for _ in 0..80 {
        let mid = (lo * hi).sqrt();
        if count(mid) > target {
            lo = mid
        } else {
            hi = mid
        }
    }
    let radius = hi as f32;
    // The background grid may grow with the target count (~400 cells per sample, capped at
    // 2^27 cells = 512 MiB of cell heads): it spans the SDF grid, i.e. the whole input mesh.
    let max_cells = (400 * opts.target_samples).clamp(DEFAULT_MAX_CELLS, 1 << 27);
    let popts = PoissonOptions::default()
        .with_seed(opts.seed)
        .with_max_cells(max_cells);
    // Volume samples at least r/4 inside Ω (over the SDF grid's box); the two samplers run
    // side by side.
    let surface_opts = popts.clone().with_seed(opts.seed ^ 0x5eed);
    let (volume, samples) = rayon::join(
        || poisson_in_sdf_below(sdf, -0.25 * radius, radius, &popts),
        || poisson_surface_with_areas(omega, &areas, radius, &surface_opts),
    );
    let volume = volume.map_err(|e| bad("volume sampling", e))?;
    let samples = samples.map_err(|e| bad("surface sampling", e))?;

    let tris = omega.triangles();
    let pos = omega.positions();
    let mut inputs = SurfaceInputs::default();
    for (k, &f) in samples.faces.iter().enumerate() {
        let t = tris[f as usize];
        let w = samples.barycentrics[k];
        let mut tensor = Sym3::ZERO;
        let mut conf = 0.0f32;
        for c in 0..3 {
            tensor = tensor.add_scaled(&vertex.tensors[t[c] as usize], w[c]);
            conf += w[c] * vertex.confidence[t[c] as usize];
        }
        let major = (0..3).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap_or(0);
        let region = vertex.regions[t[major] as usize];
        let parting = t.iter().any(|&v| vertex.parting[v as usize]);
        let [a, b, c] = t.map(|i| pos[i as usize]);
        let n = (b - a).cross(c - a).normalize_or_zero();
        inputs.tensors.push(tensor);
        inputs.confidence.push(conf.clamp(0.0, 1.0));
        inputs.parting.push(parting);
        inputs.regions.push(region);
        inputs
            .normals
            .push(if region == Region::Scalp { -n } else { n });
    }
    Ok(Nodes {
        surface: samples.points,
        surface_faces: samples.faces,
        volume,
        inputs,
        radius,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use hair_mesh::primitives::icosphere;
    use hair_mesh::query::MeshQuery;
    use hair_mesh::volume::{BooleanOp, SdfOptions, SurfaceOptions, boolean_sdf, extract_surface};

    /// Same seed ⇒ identical nodes with one worker thread and with the default pool.
    #[test]
    fn nodes_do_not_depend_on_the_thread_count() {
        let (outer, inner) = (icosphere(0.14, 3), icosphere(0.10, 3));
        let (qo, qi) = (MeshQuery::new(&outer), MeshQuery::new(&inner));
        let sdf = boolean_sdf(
            BooleanOp::Difference,
            &qo,
            &qi,
            0.005,
            &SdfOptions::default(),
        )
        .expect("sdf");
        let omega = extract_surface(&sdf, &SurfaceOptions::default()).expect("surface");
        let n = omega.vertex_count();
        let tensors: Vec<Sym3> = omega
            .positions()
            .iter()
            .map(|p| Sym3::from_direction(p.normalize()))
            .collect();
        let conf: Vec<f32> = (0..n).map(|i| (i % 10) as f32 / 10.0).collect();
        let parting: Vec<bool> = (0..n).map(|i| i % 31 == 0).collect();
        let regions = vec![Region::Loose; n];
        let v = VertexData {
            tensors: &tensors,
            confidence: &conf,
            parting: &parting,
            regions: &regions,
        };
        let opts = NodeOptions::default()
            .with_target_samples(3000)
            .with_seed(11);
        let a = sample_nodes(&omega, &sdf, v, &opts).expect("nodes");
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("pool");
        let b = pool
            .install(|| sample_nodes(&omega, &sdf, v, &opts))
            .expect("nodes");
        let total = a.volume.len() + a.surface.len();
        assert!((2000..=4000).contains(&total), "total {total}");
        assert_eq!(a.volume, b.volume);
        assert_eq!(a.surface, b.surface);
        assert_eq!(a.surface_faces, b.surface_faces);
        assert_eq!(a.inputs.tensors, b.inputs.tensors);
        assert_eq!(a.radius, b.radius);
        // Volume nodes lie at least r/4 inside Ω.
        assert!(a.volume.iter().all(|p| sdf.sample(*p) < -0.25 * a.radius));
    }
}
