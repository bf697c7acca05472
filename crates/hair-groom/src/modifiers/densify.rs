//! Densify: child strands interpolated from the k nearest guides.

use glam::{Vec2, Vec3};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{ModifierError, sample_at, strand_rng};
use crate::groom::{Groom, GroomBuilder, StrandAttributes, StrandOrigin, arc_lengths};
use crate::spatial::KdTree;

/// Which strands children are interpolated from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum DensifySources {
    /// The flagged guides ([`ModifierError::NoGuides`] if there are none).
    #[default]
    Guides,
    /// Every strand.
    AllStrands,
}

/// What [`densify`] returns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum DensifyOutput {
    /// The input groom followed by the children.
    #[default]
    InputAndChildren,
    /// Only the children.
    ChildrenOnly,
}

/// Options of [`interpolate_children`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct InterpolateOptions {
    /// Number of nearest sources (by root distance) blended into each child (≥ 1).
    pub k: usize,
    /// Points per child (≥ 2); `None`: as many as the nearest source.
    pub points_per_child: Option<usize>,
}

impl InterpolateOptions {
    /// Default [`InterpolateOptions::k`].
    pub const DEFAULT_K: usize = 3;
    /// Default [`InterpolateOptions::points_per_child`].
    pub const DEFAULT_POINTS_PER_CHILD: Option<usize> = None;

    /// Sets k.
    pub fn with_k(mut self, k: usize) -> Self {
        self.k = k;
        self
    }
    /// Sets the points per child.
    pub fn with_points_per_child(mut self, n: Option<usize>) -> Self {
        self.points_per_child = n;
        self
    }
}

impl Default for InterpolateOptions {
    fn default() -> Self {
        Self {
            k: Self::DEFAULT_K,
            points_per_child: Self::DEFAULT_POINTS_PER_CHILD,
        }
    }
}

/// Options of [`densify`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct DensifyOptions {
    /// Children made around each source strand.
    pub children_per_source: usize,
    /// How far child roots spread toward the source's neighbours, in `[0, 1]`: a child root is
    /// `r_g + spread · Σ_j w_j (r_j − r_g)` over the source `g`'s k nearest source roots `r_j`
    /// with random convex weights `w_j`.
    pub spread: f32,
    /// Which strands are sources.
    pub sources: DensifySources,
    /// What to return.
    pub output: DensifyOutput,
    /// Interpolation of each child from its nearest sources.
    pub interpolate: InterpolateOptions,
    /// Seed (child root placement).
    pub seed: u64,
}

impl DensifyOptions {
    /// Default [`DensifyOptions::children_per_source`].
    pub const DEFAULT_CHILDREN_PER_SOURCE: usize = 4;
    /// Default [`DensifyOptions::spread`].
    pub const DEFAULT_SPREAD: f32 = 0.5;
    /// Default [`DensifyOptions::seed`].
    pub const DEFAULT_SEED: u64 = 0;

    /// Sets the children per source.
    pub fn with_children_per_source(mut self, n: usize) -> Self {
        self.children_per_source = n;
        self
    }
    /// Sets the spread.
    pub fn with_spread(mut self, spread: f32) -> Self {
        self.spread = spread;
        self
    }
    /// Sets the sources.
    pub fn with_sources(mut self, sources: DensifySources) -> Self {
        self.sources = sources;
        self
    }
    /// Sets the output.
    pub fn with_output(mut self, output: DensifyOutput) -> Self {
        self.output = output;
        self
    }
    /// Sets the interpolation options.
    pub fn with_interpolate(mut self, interpolate: InterpolateOptions) -> Self {
        self.interpolate = interpolate;
        self
    }
    /// Sets the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

impl Default for DensifyOptions {
    fn default() -> Self {
        Self {
            children_per_source: Self::DEFAULT_CHILDREN_PER_SOURCE,
            spread: Self::DEFAULT_SPREAD,
            sources: DensifySources::default(),
            output: DensifyOutput::default(),
            interpolate: InterpolateOptions::default(),
            seed: Self::DEFAULT_SEED,
        }
    }
}

/// Inverse-distance weights `w_j ∝ 1 / (d_j + ε)²`, `ε` = 1 µm, normalised; a child exactly on a
/// source root takes that source alone.
fn idw(neighbours: &[(usize, f32)]) -> Vec<(usize, f64)> {
    const EPS: f64 = 1e-6;
    let raw: Vec<(usize, f64)> = neighbours
        .iter()
        .map(|&(j, d2)| (j, 1.0 / (f64::from(d2).sqrt() + EPS).powi(2)))
        .collect();
    let sum: f64 = raw.iter().map(|e| e.1).sum();
    raw.into_iter().map(|(j, w)| (j, w / sum)).collect()
}

/// Children at the given roots, each `root + Σ_j w_j (g_j(t) − g_j(0))` over its k nearest
/// `sources` (all strands of `sources`, by root distance, IDW weights), sampled at `n` uniform
/// fractions `t` of each source's length. Width, per-point widths and colours are blended with the
/// same weights. Children are [`StrandOrigin::Synthetic`], not guides; `root_uvs` (one per root)
/// become their root UVs and are required when `sources` has root UVs, as the groom must be
/// uniform.
pub fn interpolate_children(
    sources: &Groom,
    roots: &[Vec3],
    root_uvs: Option<&[Vec2]>,
    options: &InterpolateOptions,
) -> Result<Groom, ModifierError> {
    if options.k == 0 {
        return Err(ModifierError::BadOption {
            name: "k",
            value: 0.0,
            expected: "at least one source per child",
        });
    }
    if let Some(n) = options.points_per_child
        && n < 2
    {
        return Err(ModifierError::BadOption {
            name: "points_per_child",
            value: n as f64,
            expected: "at least 2 points per child",
        });
    }
    if sources.is_empty() {
        return Err(ModifierError::NoGuides);
    }
    if let Some(uv) = root_uvs
        && uv.len() != roots.len()
    {
        return Err(ModifierError::BadOption {
            name: "root_uvs",
            value: uv.len() as f64,
            expected: "one root UV per root",
        });
    }
    let tree = KdTree::new(&sources.roots());
    let arcs: Vec<Vec<f64>> = sources.strands().map(|s| arc_lengths(s.points)).collect();
    let mut b = GroomBuilder::with_capacity(roots.len(), 0);
    let (mut pts, mut pw, mut pc) = (Vec::new(), Vec::new(), Vec::new());
    for (c, &root) in roots.iter().enumerate() {
        if !root.is_finite() {
            return Err(ModifierError::BadOption {
                name: "roots",
                value: c as f64,
                expected: "finite root positions",
            });
        }
        let nb = tree.nearest(root, options.k);
        let weights = idw(&nb);
        let n = options
            .points_per_child
            .unwrap_or_else(|| sources.strand_len(nb[0].0));
        pts.clear();
        pw.clear();
        pc.clear();
        let mut width = 0.0f64;
        for &(j, w) in &weights {
            width += w * f64::from(sources.widths()[j]);
        }
        for k in 0..n {
            let t = k as f64 / (n - 1) as f64;
            let (mut p, mut wsum, mut col) = (glam::DVec3::ZERO, 0.0f64, glam::DVec3::ZERO);
            for &(j, w) in &weights {
                let s = sources.strand(j).expect("kd-tree index < strand_count");
                let arc = &arcs[j];
                let (q, seg, f) = sample_at(s.points, arc, t * arc[arc.len() - 1]);
                p += (q - s.points[0]).as_dvec3() * w;
                if let Some(pwj) = s.point_width {
                    wsum += w * f64::from(pwj[seg] + (pwj[seg + 1] - pwj[seg]) * f);
                }
                if let Some(cj) = s.point_color {
                    col += cj[seg].lerp(cj[seg + 1], f).as_dvec3() * w;
                }
            }
            pts.push(if k == 0 { root } else { root + p.as_vec3() });
            pw.push(wsum as f32);
            pc.push(col.as_vec3());
        }
        let attrs = StrandAttributes::default()
            .with_width(width as f32)
            .with_origin(StrandOrigin::Synthetic)
            .with_root_uv(root_uvs.map(|u| u[c]));
        b.push_strand_full(
            &pts,
            attrs,
            sources.point_widths().map(|_| &pw[..]),
            sources.point_colors().map(|_| &pc[..]),
        );
    }
    Ok(b.build()?)
}

/// Adds `children_per_source` children around every source strand (see [`DensifyOptions`]):
/// child roots are seeded random convex combinations of the source's root and its nearest source
/// roots (root UVs likewise), then shaped by [`interpolate_children`]. Child roots lie on the
/// chords between neighbouring roots, so on a curved scalp they sit slightly inside it (by about
/// `spacing² / (8 R)`; 0.03 mm for 5 mm spacing on a 10 cm head).
pub fn densify(groom: &Groom, options: &DensifyOptions) -> Result<Groom, ModifierError> {
    if !(0.0..=1.0).contains(&options.spread) {
        return Err(ModifierError::BadOption {
            name: "spread",
            value: f64::from(options.spread),
            expected: "a spread in [0, 1]",
        });
    }
    let sources = match options.sources {
        DensifySources::Guides => {
            let g = groom.filter(|s| s.attributes.guide);
            if g.is_empty() {
                return Err(ModifierError::NoGuides);
            }
            g
        }
        DensifySources::AllStrands => groom.clone(),
    };
    if sources.is_empty() {
        return Err(ModifierError::NoGuides);
    }
    let source_roots = sources.roots();
    let tree = KdTree::new(&source_roots);
    let k = options.interpolate.k.max(1);
    let total = sources
        .strand_count()
        .checked_mul(options.children_per_source)
        .ok_or(ModifierError::BadOption {
            name: "children_per_source",
            value: options.children_per_source as f64,
            expected: "a child count that fits in memory",
        })?;
    let mut roots = Vec::with_capacity(total);
    let mut uvs = sources.root_uvs().map(|_| Vec::with_capacity(total));
    for (g, &rg) in source_roots.iter().enumerate() {
        let nb = tree.nearest(rg, k.max(2));
        let mut rng = strand_rng(options.seed, g);
        for _ in 0..options.children_per_source {
            let w: Vec<f32> = nb.iter().map(|_| rng.random::<f32>() + 1e-6).collect();
            let sum: f32 = w.iter().sum();
            let mut off = Vec3::ZERO;
            let mut uv_off = Vec2::ZERO;
            for (&(j, _), &wj) in nb.iter().zip(&w) {
                off += (source_roots[j] - rg) * (wj / sum);
                if let Some(u) = sources.root_uvs() {
                    uv_off += (u[j] - u[g]) * (wj / sum);
                }
            }
            roots.push(rg + off * options.spread);
            if let (Some(out), Some(u)) = (uvs.as_mut(), sources.root_uvs()) {
                out.push(u[g] + uv_off * options.spread);
            }
        }
    }
    let children = interpolate_children(&sources, &roots, uvs.as_deref(), &options.interpolate)?;
    Ok(match options.output {
        DensifyOutput::ChildrenOnly => children,
        DensifyOutput::InputAndChildren => Groom::concat(&[groom, &children])?,
    })
}
