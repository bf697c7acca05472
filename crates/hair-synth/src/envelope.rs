//! The LRM-like `full.glb`: strand occupancy dilated on a voxel grid, unioned with the bust,
//! surface-extracted (marching tetrahedra), lightly Taubin-smoothed, with strand-aligned
//! grooves embossed and vertex colours (hair brown, skin).
//!
//! Hair SDF at node `x`: `d_h(x) = min_q |x − q| − dilation` over strand samples `q` (points
//! and segment midpoints closer than a voxel), found through a bin grid; the bust SDF `d_b`
//! comes from [`hair_mesh::volume::sdf_on_grid`]; the solid is `min(d_h, d_b) < 0`. A surface
//! vertex `v` is hair when `d_h(v) < d_b(v)`; hair vertices move inward along the normal by
//! `depth · ½(1 − cos 2π φ / period) · w`, `φ` the groove phase of the nearest strand and
//! `w = smoothstep(0, 3 mm, d_b − d_h)` fading the grooves at the hairline.

use glam::Vec3;
use hair_mesh::volume::{Grid3, SdfGrid, SdfOptions, SurfaceOptions, extract_surface, sdf_on_grid};
use hair_mesh::{TriMesh, Validation, VertexAttributes};
use rayon::prelude::*;

use crate::bust::Bust;
use crate::{SynthCase, SynthError, SynthOptions};

/// Linear RGBA colour of hair vertices.
pub const HAIR_COLOR: [f32; 4] = [0.30, 0.18, 0.09, 1.0];
/// Linear RGBA colour of skin vertices.
pub const SKIN_COLOR: [f32; 4] = [0.80, 0.60, 0.50, 1.0];

/// Sentinel of "no strand sample near this node".
pub const NO_POINT: u32 = u32::MAX;

/// The envelope and its fields.
#[derive(Clone, Debug)]
pub struct Envelope {
    /// The surface: envelope ∪ bust, grooved, vertex-coloured.
    pub mesh: TriMesh,
    /// Per mesh vertex: `true` for hair.
    pub hair_vertex: Vec<bool>,
    /// The hair SDF (before the union).
    pub hair_sdf: SdfGrid,
    /// Per grid node: the groom point index nearest to it ([`NO_POINT`] if none within range).
    pub nearest_point: Vec<u32>,
}

impl Envelope {
    /// The groom point nearest to `p` (via the nearest grid node), if any within range.
    pub fn nearest_point_at(&self, p: Vec3) -> Option<usize> {
        let g = self.hair_sdf.grid();
        let f = (p - g.origin) / g.voxel;
        let idx = |a: f32, n: usize| (a.round().max(0.0) as usize).min(n - 1);
        let (i, j, k) = (
            idx(f.x, g.dims[0]),
            idx(f.y, g.dims[1]),
            idx(f.z, g.dims[2]),
        );
        let v = self.nearest_point[g.index(i, j, k)];
        (v != NO_POINT).then_some(v as usize)
    }
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Builds the envelope of `case.groom` on `bust`.
pub fn build(
    case: &SynthCase,
    bust: &Bust,
    options: &SynthOptions,
) -> Result<Envelope, SynthError> {
    let voxel = options.envelope_voxel;
    let dil = options.dilation;
    let pts = case.groom.points();
    let offs = case.groom.offsets();
    // Samples: points plus subdivisions of long segments; each sample keeps its point index.
    let mut samples: Vec<(Vec3, u32)> = Vec::with_capacity(pts.len() * 2);
    for w in offs.windows(2) {
        for i in w[0]..w[1] {
            samples.push((pts[i], i as u32));
            if i + 1 < w[1] {
                let (a, b) = (pts[i], pts[i + 1]);
                let m = ((b - a).length() / voxel).floor() as usize;
                for h in 1..=m {
                    let t = h as f32 / (m + 1) as f32;
                    samples.push((
                        a + (b - a) * t,
                        if t < 0.5 { i as u32 } else { i as u32 + 1 },
                    ));
                }
            }
        }
    }
    let (blo, bhi) = bust.mesh.bounding_box();
    let (mut lo, mut hi) = (blo, bhi);
    for &(p, _) in &samples {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let reach = dil + 2.0 * voxel;
    let grid =
        Grid3::around(lo, hi, voxel, 4, 64 << 20).map_err(|e| SynthError::Volume(e.to_string()))?;
    // Bin samples in cells of side `reach`.
    let bdim = |a: usize| (((hi[a] - lo[a]) / reach).ceil() as usize + 3).max(1);
    let bd = [bdim(0), bdim(1), bdim(2)];
    let bin_origin = lo - Vec3::splat(reach);
    let bin_of = |p: Vec3| -> [usize; 3] {
        let f = (p - bin_origin) / reach;
        [
            (f.x.max(0.0) as usize).min(bd[0] - 1),
            (f.y.max(0.0) as usize).min(bd[1] - 1),
            (f.z.max(0.0) as usize).min(bd[2] - 1),
        ]
    };
    let mut keyed: Vec<(usize, u32)> = samples
        .iter()
        .enumerate()
        .map(|(s, &(p, _))| {
            let [i, j, k] = bin_of(p);
            ((k * bd[1] + j) * bd[0] + i, s as u32)
        })
        .collect();
    keyed.sort_unstable();
    let mut start = vec![0u32; bd[0] * bd[1] * bd[2] + 1];
    for &(b, _) in &keyed {
        start[b + 1] += 1;
    }
    for b in 1..start.len() {
        start[b] += start[b - 1];
    }
    let order: Vec<u32> = keyed.iter().map(|&(_, s)| s).collect();
    let band = reach;
    let n = grid.node_count();
    let (values, nearest): (Vec<f32>, Vec<u32>) = (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .map(|node| {
            let [i, j, k] = grid.coords(node);
            let x = grid.position(i, j, k);
            let [bi, bj, bk] = bin_of(x);
            let mut best = reach * reach;
            let mut arg = NO_POINT;
            for dk in bk.saturating_sub(1)..=(bk + 1).min(bd[2] - 1) {
                for dj in bj.saturating_sub(1)..=(bj + 1).min(bd[1] - 1) {
                    for di in bi.saturating_sub(1)..=(bi + 1).min(bd[0] - 1) {
                        let b = (dk * bd[1] + dj) * bd[0] + di;
                        for &s in &order[start[b] as usize..start[b + 1] as usize] {
                            let (q, pi) = samples[s as usize];
                            let d2 = (x - q).length_squared();
                            if d2 < best || (d2 == best && pi < arg) {
                                best = d2;
                                arg = pi;
                            }
                        }
                    }
                }
            }
            ((best.sqrt() - dil).min(band), arg)
        })
        .unzip();
    let hair_sdf = SdfGrid::from_values(grid, values, band).expect("one value per node");
    let bust_sdf = sdf_on_grid(
        &bust.query,
        &grid,
        &SdfOptions::default().with_band_voxels(3.0),
    );
    let solid = hair_sdf
        .combine(&bust_sdf, f32::min)
        .map_err(|e| SynthError::Volume(e.to_string()))?;
    let raw = extract_surface(
        &solid,
        &SurfaceOptions::default().with_smoothing_iterations(options.smoothing),
    )
    .map_err(|e| SynthError::Volume(e.to_string()))?;
    let normals = hair_render::shade::vertex_normals(&raw);
    let env_tmp = Envelope {
        mesh: raw.clone(),
        hair_vertex: Vec::new(),
        hair_sdf,
        nearest_point: nearest,
    };
    // Strand of each point.
    let strand_of = |pi: usize| offs.partition_point(|&o| o <= pi) - 1;
    let (positions, triangles, _) = raw.into_parts();
    let per_vertex: Vec<(Vec3, bool)> = positions
        .par_iter()
        .zip(normals.par_iter())
        .map(|(&v, &nrm)| {
            let dh = env_tmp.hair_sdf.sample(v);
            let db = bust_sdf.sample(v);
            let hair = dh < db;
            if !hair {
                return (v, false);
            }
            let w = smoothstep(0.0, 0.003, db - dh);
            let depth = match env_tmp.nearest_point_at(v) {
                Some(pi) => {
                    let ph = case.phase[strand_of(pi)] / options.groove_period;
                    options.groove_depth * 0.5 * (1.0 - (std::f32::consts::TAU * ph).cos())
                }
                None => 0.0,
            };
            (v - nrm * depth * w, true)
        })
        .collect();
    let hair_vertex: Vec<bool> = per_vertex.iter().map(|&(_, h)| h).collect();
    let colors = hair_vertex
        .iter()
        .map(|&h| if h { HAIR_COLOR } else { SKIN_COLOR })
        .collect();
    let positions = per_vertex.into_iter().map(|(v, _)| v).collect();
    let (mesh, _) = TriMesh::with_attributes(
        positions,
        triangles,
        VertexAttributes {
            colors: Some(colors),
            ..VertexAttributes::default()
        },
        Validation::Clean,
    )
    .map_err(|e| SynthError::Volume(e.to_string()))?;
    if mesh.vertex_count() != hair_vertex.len() {
        return Err(SynthError::Volume(
            "grooving produced non-finite vertices".into(),
        ));
    }
    Ok(Envelope {
        mesh,
        hair_vertex,
        ..env_tmp
    })
}
