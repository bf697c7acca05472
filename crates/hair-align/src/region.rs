//! The hair region of a coloured head+hair mesh, from colour cues only.
//!
//! 1. **Colour per vertex**: the vertex colours, else the base-colour texture sampled at the
//!    vertex UVs (nearest pixel); neither → [`AlignError::NoColours`].
//! 2. **Weld** vertices closer than `weld_relative · diag` (bounding-box diagonal), so soups
//!    (duplicated vertices) have connectivity; a welded vertex takes the mean colour of its
//!    copies.
//! 3. **Seeds** in the mesh's own frame, assumed roughly upright (+Y up, face toward +Z, as
//!    LRMs emit and as the bust frame is; tilts of a few tens of degrees are fine): the hair
//!    seed is the mean colour of the vertices in the top [`DEFAULT_TOP_FRACTION`] of the
//!    height (the crown); the skin seed the mean colour of the most frontal vertices (largest z,
//!    top [`DEFAULT_FRONT_FRACTION`]) of a central slab at face height (55–80 % of the height,
//!    `|x − x_c| < 15 %` of the width). A mesh of another orientation must be turned first.
//! 4. **2-means** in RGB from those seeds (10 Lloyd iterations); a vertex is hair when it is
//!    closer to the hair centroid. Clothes of any colour fall in whichever cluster is nearer;
//!    step 5 removes them when they do not touch the hair. Centroids closer than
//!    `min_separation` → [`AlignError::NoHair`] (one colour everywhere: nothing to tell apart).
//! 5. **Connected components** of the hair-labelled vertices (edges with both ends hair, on the
//!    welded mesh): the largest is kept, and with it every component of at least
//!    `min_component_share` of the largest's vertices (a centre parting splits the hair into two
//!    halves joined only by skin), and every component that is a whole piece of the mesh (a
//!    floating hair blob, common in LRM outputs and in the synth envelopes); smaller components
//!    embedded in non-hair surface (speckles on the face, small clothes patches) are relabelled
//!    non-hair.

use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::topology::weld_vertices;

use crate::AlignError;

/// Default share of the height, from the top, whose vertices seed the hair colour.
pub const DEFAULT_TOP_FRACTION: f32 = 0.05;
/// Default share of the face-height slab's vertices, most frontal first, that seed the skin colour.
pub const DEFAULT_FRONT_FRACTION: f32 = 0.05;
/// Default smallest RGB distance between the hair and skin centroids.
pub const DEFAULT_MIN_SEPARATION: f32 = 0.08;
/// Default smallest size of a kept hair component, relative to the largest.
pub const DEFAULT_MIN_COMPONENT_SHARE: f32 = 0.1;
/// Default weld tolerance relative to the bounding-box diagonal.
pub const DEFAULT_WELD_RELATIVE: f32 = 1e-5;

/// Options of [`hair_region`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct HairRegionOptions {
    /// Share of the height (from the top) seeding the hair colour ([`DEFAULT_TOP_FRACTION`]).
    pub top_fraction: f32,
    /// Share of the face slab's most frontal vertices seeding the skin colour
    /// ([`DEFAULT_FRONT_FRACTION`]).
    pub front_fraction: f32,
    /// Smallest RGB distance (colours in `[0, 1]`) between the two centroids
    /// ([`DEFAULT_MIN_SEPARATION`]).
    pub min_separation: f32,
    /// Weld tolerance relative to the bounding-box diagonal ([`DEFAULT_WELD_RELATIVE`]).
    pub weld_relative: f32,
    /// Smallest kept component relative to the largest, in vertices
    /// ([`DEFAULT_MIN_COMPONENT_SHARE`]; 1 keeps only the largest).
    pub min_component_share: f32,
}

impl Default for HairRegionOptions {
    fn default() -> Self {
        HairRegionOptions {
            top_fraction: DEFAULT_TOP_FRACTION,
            front_fraction: DEFAULT_FRONT_FRACTION,
            min_separation: DEFAULT_MIN_SEPARATION,
            weld_relative: DEFAULT_WELD_RELATIVE,
            min_component_share: DEFAULT_MIN_COMPONENT_SHARE,
        }
    }
}

impl HairRegionOptions {
    /// Sets [`HairRegionOptions::min_separation`].
    pub fn with_min_separation(mut self, v: f32) -> Self {
        self.min_separation = v;
        self
    }
    /// Sets [`HairRegionOptions::top_fraction`].
    pub fn with_top_fraction(mut self, v: f32) -> Self {
        self.top_fraction = v;
        self
    }
    /// Sets [`HairRegionOptions::front_fraction`].
    pub fn with_front_fraction(mut self, v: f32) -> Self {
        self.front_fraction = v;
        self
    }
    /// Sets [`HairRegionOptions::min_component_share`].
    pub fn with_min_component_share(mut self, v: f32) -> Self {
        self.min_component_share = v;
        self
    }
    /// Sets [`HairRegionOptions::weld_relative`].
    pub fn with_weld_relative(mut self, v: f32) -> Self {
        self.weld_relative = v;
        self
    }
}

/// Where the colours came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColourSource {
    /// Per-vertex colours.
    VertexColours,
    /// The base-colour texture sampled at the vertex UVs.
    Texture,
}

/// The hair region of a mesh.
#[derive(Clone, Debug)]
pub struct HairRegion {
    /// Per input vertex: part of the hair region. Shape `[full.vertex_count()]`.
    pub hair: Vec<bool>,
    /// Per input vertex: its welded vertex (`remap[old] = new`). Shape `[full.vertex_count()]`.
    pub weld_remap: Vec<u32>,
    /// The welded mesh the components were computed on.
    pub welded: TriMesh,
    /// Per welded vertex: part of the hair region. Shape `[welded.vertex_count()]`.
    pub welded_hair: Vec<bool>,
    /// The colour source used.
    pub source: ColourSource,
    /// Final hair centroid (RGB in `[0, 1]`).
    pub hair_colour: [f32; 3],
    /// Final skin/other centroid (RGB in `[0, 1]`).
    pub skin_colour: [f32; 3],
    /// Hair-labelled components before the size filter.
    pub components: usize,
    /// Components kept.
    pub kept_components: usize,
    /// Share of input vertices in the hair region, in `[0, 1]`.
    pub share: f64,
}

pub(crate) fn colour_of(mesh: &TriMesh) -> Result<(Vec<[f32; 3]>, ColourSource), AlignError> {
    if let Some(c) = mesh.colors() {
        return Ok((
            c.iter().map(|c| [c[0], c[1], c[2]]).collect(),
            ColourSource::VertexColours,
        ));
    }
    if let (Some(uv), Some(tex)) = (mesh.uvs(), mesh.texture()) {
        return Ok((
            uv.iter()
                .map(|uv| {
                    let c = tex.sample(*uv);
                    [c[0], c[1], c[2]]
                })
                .collect(),
            ColourSource::Texture,
        ));
    }
    Err(AlignError::NoColours {
        has_uvs: mesh.uvs().is_some(),
        has_texture: mesh.texture().is_some(),
    })
}

pub(crate) fn d2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

pub(crate) fn mean(cols: impl Iterator<Item = [f32; 3]>) -> Option<[f32; 3]> {
    let (mut s, mut n) = ([0f64; 3], 0usize);
    for c in cols {
        for k in 0..3 {
            s[k] += c[k] as f64;
        }
        n += 1;
    }
    (n > 0).then(|| s.map(|v| (v / n as f64) as f32))
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

/// The hair region of `mesh` (see the module docs for the method).
///
/// # Errors
/// [`AlignError::NoColours`] without vertex colours or a texture with UVs;
/// [`AlignError::NoHair`] when the crown and the face have the same colour or nothing is hair.
pub fn hair_region(mesh: &TriMesh, opts: &HairRegionOptions) -> Result<HairRegion, AlignError> {
    hair_region_seeded(mesh, opts, SkinSeeds::Relative)
}

/// Where [`hair_region_seeded`] takes the skin colour's seed.
#[derive(Clone, Copy, Debug)]
pub enum SkinSeeds<'a> {
    /// The most frontal vertices of a central slab at 55–80 % of the height (the module docs,
    /// step 3): the nose and cheeks of an upright head and neck.
    Relative,
    /// The mesh is (roughly) in this bust's frame: the vertices within 1 cm of the bust below
    /// the eyes and above the nose tip, in front of the eyes' depth minus half an IPD (cheeks
    /// and the nose: skin even under a moustache, brows or a fringe); the relative slab when
    /// none is found.
    BustFrame(&'a crate::align::BustRef),
}

/// [`hair_region`] with the skin colour seeded by `skin` (the hair seed stays the crown).
///
/// # Errors
/// As [`hair_region`].
pub fn hair_region_seeded(
    mesh: &TriMesh,
    opts: &HairRegionOptions,
    skin: SkinSeeds<'_>,
) -> Result<HairRegion, AlignError> {
    let (colours, source) = colour_of(mesh)?;
    let (lo, hi) = mesh.bounding_box();
    let diag = (hi - lo).length();
    let (welded, remap) = weld_vertices(mesh, opts.weld_relative.max(0.0) * diag)?;
    let nw = welded.vertex_count();
    let mut acc = vec![([0f32; 3], 0u32); nw];
    for (i, &r) in remap.iter().enumerate() {
        let a = &mut acc[r as usize];
        for (s, c) in a.0.iter_mut().zip(colours[i]) {
            *s += c;
        }
        a.1 += 1;
    }
    let wc: Vec<[f32; 3]> = acc
        .iter()
        .map(|(s, n)| s.map(|v| v / (*n).max(1) as f32))
        .collect();
    let wp = welded.positions();
    // Only vertices used by faces count (a soup may carry unused ones).
    let mut used = vec![false; nw];
    for t in welded.triangles() {
        for &i in t {
            used[i as usize] = true;
        }
    }
    let (lo, hi) = welded.bounding_box();
    let h = (hi.y - lo.y).max(f32::MIN_POSITIVE);
    let w = (hi.x - lo.x).max(f32::MIN_POSITIVE);
    let top_y = hi.y - opts.top_fraction.clamp(1e-4, 1.0) * h;
    let hair_seed = mean(
        (0..nw)
            .filter(|&i| used[i] && wp[i].y >= top_y)
            .map(|i| wc[i]),
    );
    let xc = 0.5 * (lo.x + hi.x);
    let mut slab: Vec<usize> = (0..nw)
        .filter(|&i| {
            let p = wp[i];
            let fy = (p.y - lo.y) / h;
            used[i] && (0.55..=0.80).contains(&fy) && (p.x - xc).abs() < 0.15 * w
        })
        .collect();
    slab.sort_by(|&a, &b| wp[b].z.total_cmp(&wp[a].z));
    let take = ((slab.len() as f32 * opts.front_fraction.clamp(1e-4, 1.0)).ceil() as usize)
        .clamp(1.min(slab.len()), slab.len());
    let bust_seeds: Vec<usize> = match skin {
        SkinSeeds::Relative => Vec::new(),
        SkinSeeds::BustFrame(b) => {
            let l = &b.landmarks;
            let ipd = l.ipd();
            let eyes = 0.5 * (l.left_eye + l.right_eye);
            let nose_y = l.nose_tip.map_or(eyes.y - 0.6 * ipd, |n| n.y);
            let q = b.query();
            (0..nw)
                .filter(|&i| {
                    let p = wp[i];
                    used[i]
                        && p.y < eyes.y - 0.15 * ipd
                        && p.y > nose_y
                        && p.z > eyes.z - 0.5 * ipd
                        && q.closest_point_within(p, 0.01).is_some()
                })
                .collect()
        }
    };
    let skin_seed = if bust_seeds.is_empty() {
        mean(slab[..take].iter().map(|&i| wc[i]))
    } else {
        mean(bust_seeds.iter().map(|&i| wc[i]))
    };
    let (Some(mut ch), Some(mut cs)) = (hair_seed, skin_seed) else {
        return Err(AlignError::NoHair {
            reason: "the mesh has no vertices at the crown or at face height".into(),
        });
    };
    let mut label = vec![false; nw];
    for _ in 0..10 {
        for i in 0..nw {
            label[i] = d2(wc[i], ch) < d2(wc[i], cs);
        }
        let nh = mean((0..nw).filter(|&i| used[i] && label[i]).map(|i| wc[i]));
        let ns = mean((0..nw).filter(|&i| used[i] && !label[i]).map(|i| wc[i]));
        match (nh, ns) {
            (Some(a), Some(b)) => {
                ch = a;
                cs = b;
            }
            _ => break,
        }
    }
    let sep = d2(ch, cs).sqrt();
    if sep.is_nan() || sep < opts.min_separation {
        return Err(AlignError::NoHair {
            reason: format!(
                "the crown colour {ch:.2?} and the face colour {cs:.2?} differ by {sep:.3} < min_separation {}: is the head bald, or the hair the skin's colour? (the mesh must be roughly upright here: +Y up, face +Z)",
                opts.min_separation
            ),
        });
    }
    // Components of hair vertices over hair-hair edges.
    let mut parent: Vec<u32> = (0..nw as u32).collect();
    for t in welded.triangles() {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            if label[a as usize] && label[b as usize] {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                if ra != rb {
                    parent[ra.max(rb) as usize] = ra.min(rb);
                }
            }
        }
    }
    let mut size = vec![0usize; nw];
    for i in 0..nw {
        if used[i] && label[i] {
            let r = find(&mut parent, i as u32);
            size[r as usize] += 1;
        }
    }
    let components = size.iter().filter(|s| **s > 0).count();
    let best = (0..nw).max_by_key(|&i| (size[i], std::cmp::Reverse(i)));
    let Some(best) = best.filter(|&b| size[b] > 0) else {
        return Err(AlignError::NoHair {
            reason: "no vertex has the crown's colour".into(),
        });
    };
    let min_size = ((size[best] as f64 * opts.min_component_share.clamp(0.0, 1.0) as f64).ceil()
        as usize)
        .max(1);
    // Mesh components (all edges): a hair component alone in its mesh piece is kept whatever
    // its size.
    let mut piece: Vec<u32> = (0..nw as u32).collect();
    for t in welded.triangles() {
        for (a, b) in [(t[0], t[1]), (t[1], t[2])] {
            let (ra, rb) = (find(&mut piece, a), find(&mut piece, b));
            if ra != rb {
                piece[ra.max(rb) as usize] = ra.min(rb);
            }
        }
    }
    let mut piece_non_hair = vec![0usize; nw];
    for i in 0..nw {
        if used[i] && !label[i] {
            let r = find(&mut piece, i as u32);
            piece_non_hair[r as usize] += 1;
        }
    }
    let mut keep = vec![false; nw];
    for i in 0..nw {
        if used[i] && label[i] {
            let r = find(&mut parent, i as u32) as usize;
            let alone = piece_non_hair[find(&mut piece, i as u32) as usize] == 0;
            if size[r] >= min_size || alone {
                keep[r] = true;
            }
        }
    }
    let kept_components = keep.iter().filter(|k| **k).count();
    let welded_hair: Vec<bool> = (0..nw)
        .map(|i| used[i] && label[i] && keep[find(&mut parent, i as u32) as usize])
        .collect();
    let hair: Vec<bool> = remap.iter().map(|&r| welded_hair[r as usize]).collect();
    let share = hair.iter().filter(|h| **h).count() as f64 / hair.len().max(1) as f64;
    Ok(HairRegion {
        hair,
        weld_remap: remap,
        welded,
        welded_hair,
        source,
        hair_colour: ch,
        skin_colour: cs,
        components,
        kept_components,
        share,
    })
}

/// Per vertex of `mesh`: its colour (vertex colours, else the texture at its UV) is nearer to
/// `hair` than to `skin` (RGB in `[0, 1]`), the assignment rule of [`hair_region`]'s 2-means.
///
/// # Errors
/// [`AlignError::NoColours`] without vertex colours or a texture with UVs.
pub fn colour_labels(
    mesh: &TriMesh,
    hair: [f32; 3],
    skin: [f32; 3],
) -> Result<Vec<bool>, AlignError> {
    let (colours, _) = colour_of(mesh)?;
    Ok(colours
        .iter()
        .map(|c| d2(*c, hair) < d2(*c, skin))
        .collect())
}

/// Two colour clusters of `colours` without seeds (frame-free): 2-means started at the colour
/// farthest from the mean and the colour farthest from that one, 10 Lloyd iterations. Per
/// colour: in the second cluster. `None` when the two starts coincide (one colour).
pub(crate) fn two_clusters(colours: &[[f32; 3]]) -> Option<Vec<bool>> {
    let m = mean(colours.iter().copied())?;
    let far = |from: [f32; 3]| {
        colours
            .iter()
            .copied()
            .max_by(|a, b| d2(*a, from).total_cmp(&d2(*b, from)))
    };
    let mut a = far(m)?;
    let mut b = far(a)?;
    if d2(a, b) < 1e-6 {
        return None;
    }
    let mut label = vec![false; colours.len()];
    for _ in 0..10 {
        for (l, c) in label.iter_mut().zip(colours) {
            *l = d2(*c, b) < d2(*c, a);
        }
        let na = mean(
            colours
                .iter()
                .zip(&label)
                .filter(|(_, l)| !**l)
                .map(|(c, _)| *c),
        );
        let nb = mean(
            colours
                .iter()
                .zip(&label)
                .filter(|(_, l)| **l)
                .map(|(c, _)| *c),
        );
        match (na, nb) {
            (Some(x), Some(y)) => (a, b) = (x, y),
            _ => break,
        }
    }
    Some(label)
}

/// The centroid of points (f64 sum); `None` when empty.
pub(crate) fn centroid(points: impl Iterator<Item = Vec3>) -> Option<Vec3> {
    let (mut s, mut n) = (glam::DVec3::ZERO, 0usize);
    for p in points {
        s += p.as_dvec3();
        n += 1;
    }
    (n > 0).then(|| (s / n as f64).as_vec3())
}
