//! The parts of an LRM-like case as implicit functions in the bust frame, and the colour of
//! each part at a surface point.
//!
//! Every part is a solid `{f < 0}`; `f` is a signed distance (exact or close to one).
//! - body: the hm08 body's SDF (exact within the grid's band);
//! - shells over the skin (beard, shirt): `d_body(p) − t(c(p))`, `c(p)` the closest body point
//!   and `t` a thickness given by a smooth mask of `c` (see [`beard_thickness`],
//!   [`shirt_thickness`]);
//! - hair: [`hair_solid_sdf`]; eyebrows: `|p − c_brow(p)| − 2 mm`;
//! - floaters: ellipsoids; background: a box.

use std::sync::Arc;

use glam::{Vec2, Vec3};
use hair_mesh::query::ClosestPoint;
use hair_mesh::{Texture, TriMesh};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::assets::{CardAsset, LrmAssets};
use super::{HairSource, LrmSpec, Part};
use crate::envelope::Envelope;
use crate::{SynthCase, SynthError, SynthOptions};

/// Half thickness of the solid around hair cards before the clump modulation (the same as
/// hairgen's default card envelope).
///
/// # Units
/// Metres.
pub const CARD_THICKNESS_M: f32 = 0.010;
/// Relative amplitude of the clump modulation of the card thickness: `t ∈ t₀·[1 − a, 1 + a]`.
pub const CLUMP_AMPLITUDE: f32 = 0.3;
/// Scale of the clump noise across (x, z) and along (y) the hair.
///
/// # Units
/// Metres.
pub const CLUMP_SCALE: [f32; 2] = [0.008, 0.03];
/// Half thickness of the eyebrow solid around the eyebrow cards.
///
/// # Units
/// Metres.
pub const BROW_THICKNESS_M: f32 = 0.002;
/// Peak beard thickness over the skin.
///
/// # Units
/// Metres.
pub const BEARD_THICKNESS_M: f32 = 0.009;
/// Shirt thickness over the skin.
///
/// # Units
/// Metres.
pub const SHIRT_THICKNESS_M: f32 = 0.004;
/// Voxel of the strand envelope of [`HairSource::Synth`] (fixed, so H does not depend on the
/// spec's voxel).
///
/// # Units
/// Metres.
pub const SYNTH_ENVELOPE_VOXEL_M: f32 = 0.003;

/// A 64-bit mix (splitmix64's finaliser).
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A uniform number in `[0, 1)` determined by `(seed, a, b)`.
pub(crate) fn hash01(seed: u64, a: u64, b: u64) -> f32 {
    let h = mix64(seed ^ mix64(a ^ mix64(b.wrapping_add(0x51ed))));
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Smooth value noise in `[0, 1]`: hashed lattice values, trilinear with smoothstep weights.
pub(crate) fn value_noise(p: Vec3, seed: u64) -> f32 {
    let f = p.floor();
    let t = p - f;
    let w = t * t * (Vec3::splat(3.0) - 2.0 * t);
    let (ix, iy, iz) = (f.x as i64, f.y as i64, f.z as i64);
    let h = |dx: i64, dy: i64, dz: i64| {
        let key = ((ix + dx) as u64).wrapping_mul(0x9E37_79B1)
            ^ ((iy + dy) as u64).wrapping_mul(0x85EB_CA77_C2B2_AE63)
            ^ ((iz + dz) as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        hash01(seed, key, 0)
    };
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let x00 = lerp(h(0, 0, 0), h(1, 0, 0), w.x);
    let x10 = lerp(h(0, 1, 0), h(1, 1, 0), w.x);
    let x01 = lerp(h(0, 0, 1), h(1, 0, 1), w.x);
    let x11 = lerp(h(0, 1, 1), h(1, 1, 1), w.x);
    lerp(lerp(x00, x10, w.y), lerp(x01, x11, w.y), w.z)
}

pub(crate) fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Bilinear texture lookup (UV in the OBJ convention, v up; wrapping), as `[0, 1]` sRGB RGBA.
pub(crate) fn sample_bilinear(tex: &Texture, uv: Vec2) -> [f32; 4] {
    let (w, h) = (tex.width as i64, tex.height as i64);
    if w == 0 || h == 0 {
        return [0.0; 4];
    }
    let x = (uv.x - uv.x.floor()) * w as f32 - 0.5;
    let y = (1.0 - (uv.y - uv.y.floor())) * h as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let px = |xi: i64, yi: i64| {
        let xi = xi.rem_euclid(w);
        let yi = yi.clamp(0, h - 1);
        let i = ((yi * w + xi) * 4) as usize;
        [0, 1, 2, 3].map(|k| tex.rgba.get(i + k).copied().unwrap_or(0) as f32 / 255.0)
    };
    let (x0, y0) = (x0 as i64, y0 as i64);
    let (a, b, c, d) = (
        px(x0, y0),
        px(x0 + 1, y0),
        px(x0, y0 + 1),
        px(x0 + 1, y0 + 1),
    );
    [0, 1, 2, 3].map(|k| {
        let top = a[k] + (b[k] - a[k]) * fx;
        let bot = c[k] + (d[k] - c[k]) * fx;
        top + (bot - top) * fy
    })
}

/// UV of a closest point on a mesh with per-vertex UVs.
pub(crate) fn uv_at(mesh: &TriMesh, c: &ClosestPoint) -> Vec2 {
    let Some(uvs) = mesh.uvs() else {
        return Vec2::ZERO;
    };
    let t = mesh.triangles()[c.face as usize];
    let b = c.barycentric;
    uvs[t[0] as usize] * b[0] + uvs[t[1] as usize] * b[1] + uvs[t[2] as usize] * b[2]
}

/// The hair solid's function for a card proxy: `|p − c(p)| − t(p)` with `c(p)` the closest
/// card point and `t(p) = CARD_THICKNESS_M·(1 + CLUMP_AMPLITUDE·(2n − 1))`, `n` value noise
/// of `(x/8 mm, y/30 mm, z/8 mm)` seeded by the proxy name (vertical clumps and grooves).
/// Beyond `reach` of every card, `reach`.
///
/// # Units
/// `p`, `reach` and the result in metres (bust frame).
pub fn hair_solid_sdf(cards: &hair_mesh::MeshQuery, name: &str, p: Vec3, reach: f32) -> f32 {
    match cards.closest_point_within(p, reach) {
        Some(c) => c.distance - card_thickness(name_seed(name), p),
        None => reach,
    }
}

fn name_seed(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

fn card_thickness(seed: u64, p: Vec3) -> f32 {
    let q = Vec3::new(
        p.x / CLUMP_SCALE[0],
        p.y / CLUMP_SCALE[1],
        p.z / CLUMP_SCALE[0],
    );
    CARD_THICKNESS_M * (1.0 + CLUMP_AMPLITUDE * (2.0 * value_noise(q, seed) - 1.0))
}

/// The grown hair-synth groom, its envelope, and the envelope's SDF smoothed into a blob.
pub(crate) struct SynthHair {
    pub case: SynthCase,
    pub envelope: Envelope,
    /// [`smooth_sdf`] of the envelope's hair SDF: H.
    pub sdf: hair_mesh::volume::SdfGrid,
}

/// Half-width of the box filter of [`smooth_sdf`].
///
/// # Units
/// Grid voxels.
pub const SYNTH_SMOOTH_RADIUS: usize = 2;

/// The envelope's SDF with per-strand bumps smoothed away (as an image-to-3D model would):
/// two passes of a separable box filter of half-width [`SYNTH_SMOOTH_RADIUS`] voxels (≈ a
/// Gaussian of σ ≈ 2 voxels = 6 mm), clamped at the grid's border.
pub(crate) fn smooth_sdf(sdf: &hair_mesh::volume::SdfGrid) -> hair_mesh::volume::SdfGrid {
    use rayon::prelude::*;
    let g = *sdf.grid();
    let [nx, ny, nz] = g.dims;
    let r = SYNTH_SMOOTH_RADIUS as i64;
    let mut v = sdf.values().to_vec();
    for _pass in 0..2 {
        for axis in 0..3 {
            let src = v.clone();
            v.par_iter_mut()
                .enumerate()
                .with_min_len(4096)
                .for_each(|(n, out)| {
                    let [i, j, k] = g.coords(n);
                    let c = [i as i64, j as i64, k as i64];
                    let len = [nx, ny, nz][axis] as i64;
                    let mut sum = 0.0f32;
                    for d in -r..=r {
                        let mut q = c;
                        q[axis] = (c[axis] + d).clamp(0, len - 1);
                        sum += src[g.index(q[0] as usize, q[1] as usize, q[2] as usize)];
                    }
                    *out = sum / (2 * r + 1) as f32;
                });
        }
    }
    hair_mesh::volume::SdfGrid::from_values(g, v, sdf.band()).unwrap_or_else(|| sdf.clone())
}

/// A spike: the solid `{|p − q(s)| < r(s)}`, `q(s) = a + s(b − a)` the projection of `p`
/// onto the segment (clamped), `r` linear from `ra` at `a` to `rb` at `b`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Spike {
    pub a: Vec3,
    pub b: Vec3,
    pub ra: f32,
    pub rb: f32,
}

impl Spike {
    fn bounds(&self) -> (Vec3, Vec3) {
        let m = Vec3::splat(self.ra.max(self.rb));
        (self.a.min(self.b) - m, self.a.max(self.b) + m)
    }

    fn sdf(&self, p: Vec3) -> f32 {
        let ab = self.b - self.a;
        let s = ((p - self.a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
        (p - (self.a + ab * s)).length() - (self.ra + (self.rb - self.ra) * s)
    }
}

/// The hair solid of a case.
pub(crate) enum HairShape {
    Cards { name: String, seed: u64 },
    Synth(Arc<SynthHair>),
    Spikes(Vec<Spike>),
    Ringlets(Box<Ringlets>),
}

/// A hanging lock: a tube of radius `r` around a helix of radius `a` and pitch `pitch`
/// about an axis that falls from `root` and drifts outward along `out`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Lock {
    pub root: Vec3,
    pub out: Vec3,
    pub length: f32,
    pub phase: f32,
    lo: Vec3,
    hi: Vec3,
}

/// Helix radius of a ringlet.
///
/// # Units
/// Metres.
pub const RINGLET_HELIX_M: f32 = 0.01;
/// Tube radius of a ringlet.
///
/// # Units
/// Metres.
pub const RINGLET_TUBE_M: f32 = 0.008;
/// Pitch of a ringlet's helix.
///
/// # Units
/// Metres.
pub const RINGLET_PITCH_M: f32 = 0.034;
/// Thickness of the ringlets' cap over the scalp.
///
/// # Units
/// Metres.
pub const RINGLET_CAP_M: f32 = 0.009;

impl Lock {
    fn new(root: Vec3, out: Vec3, length: f32, phase: f32) -> Lock {
        let m = Vec3::splat(RINGLET_HELIX_M + RINGLET_TUBE_M);
        let end = root + Vec3::new(0.0, -length, 0.0) + out * 0.04;
        Lock {
            root,
            out,
            length,
            phase,
            lo: root.min(end) - m,
            hi: root.max(end) + m,
        }
    }

    /// The helix point at depth `s` below the root.
    fn helix(&self, s: f32) -> Vec3 {
        let axis = self.root + Vec3::new(0.0, -s, 0.0) + self.out * (0.01 + 0.03 * s / self.length);
        let th = std::f32::consts::TAU * s / RINGLET_PITCH_M + self.phase;
        let e2 = Vec3::Y.cross(self.out).normalize_or(Vec3::X);
        axis + (self.out * th.cos() + e2 * th.sin()) * RINGLET_HELIX_M
    }

    /// `|p − h(s)| − r` with `s` the depth of `p` below the root, clamped to the lock: a
    /// tube whose horizontal sections are discs around the helix point at their height.
    fn sdf(&self, p: Vec3) -> f32 {
        let s = (self.root.y - p.y).clamp(0.0, self.length);
        (p - self.helix(s)).length() - RINGLET_TUBE_M
    }
}

/// Procedural ringlets: a cap over the scalp and locks hanging around the head, two pairs
/// beside the cheeks framing the face.
pub(crate) struct Ringlets {
    pub locks: Vec<Lock>,
}

/// Where a surface colour came from (for texture baking by source UV).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Source {
    /// The body's skin texture at this UV.
    Skin(Vec2),
    /// The hair proxy's texture at this UV.
    HairCard(Vec2),
    /// A colour with no texture behind it.
    Flat,
}

/// The colour of a surface point: sRGB in `[0, 1]`, and its source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Paint {
    pub srgb: [f32; 3],
    pub source: Source,
}

/// A floating blob (an ellipsoid).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Floater {
    pub centre: Vec3,
    pub radii: Vec3,
    pub srgb: [f32; 3],
}

impl Floater {
    fn sdf(&self, p: Vec3) -> f32 {
        let q = (p - self.centre) / self.radii;
        (q.length() - 1.0) * self.radii.min_element()
    }
}

/// The background slab (a box).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Slab {
    pub centre: Vec3,
    pub half: Vec3,
}

impl Slab {
    fn sdf(&self, p: Vec3) -> f32 {
        let q = (p - self.centre).abs() - self.half;
        q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
    }
}

/// All the parts of one case.
pub(crate) struct Scene<'a> {
    pub assets: &'a LrmAssets,
    pub cut_y: Option<f32>,
    pub hair: HairShape,
    /// Mean sRGB colour of the hair (beard, eyebrows and shirt take it).
    pub hair_srgb: [f32; 3],
    pub beard: bool,
    pub shirt: bool,
    pub brows: Option<&'a CardAsset>,
    pub floaters: Vec<Floater>,
    pub slab: Option<Slab>,
    /// How far from the cards the hair function is evaluated exactly.
    pub hair_reach: f32,
    /// Largest shell thickness (beard, shirt).
    pub shell_max: f32,
    hair_box_cached: Option<(Vec3, Vec3)>,
    brow_box: Option<(Vec3, Vec3)>,
}

/// Radius of the eyeballs added to the body (centred on the eye landmarks; the eyelid
/// openings are 12.2–13 mm from them).
///
/// # Units
/// Metres.
pub const EYE_RADIUS_M: f32 = 0.0125;

/// Per-part values at a point.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PartValues {
    /// `min(d_body, d_eyes)`: the skin part.
    pub body: f32,
    /// The eyeballs' SDF.
    pub eye: f32,
    pub shirt: f32,
    pub beard: f32,
    pub hair: f32,
    pub brow: f32,
    pub floater: f32,
    pub floater_index: usize,
    pub slab: f32,
}

impl<'a> Scene<'a> {
    /// Builds the parts of `spec` (floaters are placed here, from the seed).
    pub fn new(assets: &'a LrmAssets, spec: &LrmSpec) -> Result<Scene<'a>, SynthError> {
        let cut_y = spec.extent.cut_y(&assets.joints);
        let voxel = spec.voxel_m;
        let (hair, hair_srgb) = match &spec.hair {
            HairSource::Proxy(name) => {
                let Some(card) = assets.proxies.get(name) else {
                    return Err(SynthError::UnknownProxy {
                        name: name.clone(),
                        available: assets.proxy_names(),
                    });
                };
                (
                    HairShape::Cards {
                        name: name.clone(),
                        seed: name_seed(name),
                    },
                    card.mean_srgb,
                )
            }
            HairSource::Synth(style) => {
                let style = *style;
                let seed = spec.seed;
                let key = format!("synth/{}/{seed}", style.name());
                let synth = assets.cached(&key, || {
                    let opts = SynthOptions::medium()
                        .with_seed(seed)
                        .with_envelope_voxel(SYNTH_ENVELOPE_VOXEL_M)
                        .with_build_inputs(false)
                        .with_bust_dir(assets.dir.join("bust"));
                    let case = crate::generate_with_bust(style, &assets.bust, &opts)?;
                    let envelope = crate::envelope::build(&case, &assets.bust, &opts)?;
                    let sdf = smooth_sdf(&envelope.hair_sdf);
                    Ok(SynthHair {
                        case,
                        envelope,
                        sdf,
                    })
                })?;
                (
                    HairShape::Synth(synth),
                    srgb_of_linear(crate::envelope::HAIR_COLOR),
                )
            }
            HairSource::Spikes => (HairShape::Spikes(spikes(assets)), [0.12, 0.09, 0.08]),
            HairSource::Ringlets => (
                HairShape::Ringlets(Box::new(ringlets(assets))),
                [0.55, 0.36, 0.2],
            ),
        };
        let hair_reach = CARD_THICKNESS_M * (1.0 + CLUMP_AMPLITUDE) + 3.0 * voxel;
        let shell_max = if spec.beard {
            BEARD_THICKNESS_M * 1.3
        } else {
            0.0
        }
        .max(if spec.shirt {
            SHIRT_THICKNESS_M * 1.4
        } else {
            0.0
        });
        let mut scene = Scene {
            assets,
            cut_y,
            hair,
            hair_srgb,
            beard: spec.beard,
            shirt: spec.shirt,
            brows: if spec.eyebrows {
                assets.eyebrows.as_ref()
            } else {
                None
            },
            floaters: Vec::new(),
            slab: None,
            hair_reach,
            shell_max,
            hair_box_cached: None,
            brow_box: None,
        };
        scene.hair_box_cached = scene.hair_box();
        scene.brow_box = scene.brows.map(|b| {
            let (lo, hi) = b.mesh.bounding_box();
            let r = Vec3::splat(BROW_THICKNESS_M + hair_reach);
            (lo - r, hi + r)
        });
        scene.slab = spec.background.then(|| scene.background_slab());
        scene.floaters = scene.place_floaters(spec);
        Ok(scene)
    }

    /// The head's approximate centre and radius (the bust's).
    fn head(&self) -> (Vec3, f32) {
        (self.assets.bust.head_centre, self.assets.bust.head_radius)
    }

    fn background_slab(&self) -> Slab {
        let (c, r) = self.head();
        let (blo, _) = self.assets.bust.mesh.bounding_box();
        Slab {
            centre: Vec3::new(c.x, c.y - 0.02, blo.z.min(c.z - r) - 0.07),
            half: Vec3::new(0.2, 0.17, 0.006),
        }
    }

    fn place_floaters(&self, spec: &LrmSpec) -> Vec<Floater> {
        let mut rng = Pcg64Mcg::seed_from_u64(spec.seed ^ 0xf10a_7e55);
        let (hc, hr) = self.head();
        let (blo, bhi) = self.assets.body.bounding_box();
        let lo_y = self.cut_y.unwrap_or(blo.y);
        let (lo, hi) = (
            Vec3::new(blo.x - 0.08, lo_y + 0.03, blo.z - 0.08),
            Vec3::new(bhi.x + 0.08, bhi.y + 0.08, bhi.z + 0.08),
        );
        let mut out = Vec::with_capacity(spec.floaters);
        for k in 0..spec.floaters {
            // 1–3 cm across, never thinner than 2.4 voxels (or the grid would lose it).
            let radius = (0.005 + 0.01 * rng.random::<f32>()).max(1.2 * spec.voxel_m);
            let radii = Vec3::new(
                radius,
                radius * (0.6 + 0.4 * rng.random::<f32>()),
                radius * (0.7 + 0.3 * rng.random::<f32>()),
            );
            let dark = k % 2 == 0;
            let srgb = if dark {
                self.hair_srgb
            } else {
                [rng.random(), rng.random(), rng.random()]
            };
            for _attempt in 0..64 {
                let centre = if k % 3 == 0 {
                    // Near the head: 3–8 cm off its surface, upper front half.
                    let mut d = Vec3::new(
                        rng.random::<f32>() * 2.0 - 1.0,
                        rng.random::<f32>() * 1.2 - 0.2,
                        rng.random::<f32>() * 2.0 - 0.6,
                    );
                    d = d.normalize_or(Vec3::Y);
                    hc + d * (hr + 0.05 + 0.06 * rng.random::<f32>())
                } else {
                    lo + (hi - lo) * Vec3::new(rng.random(), rng.random(), rng.random())
                };
                if self.cut_y.is_some_and(|c| centre.y - radius < c + 0.01) {
                    continue;
                }
                let clear = 0.02 + radius;
                let body = self.assets.body_query.closest_point(centre);
                if body.distance < clear || self.assets.body_query.is_inside(centre) {
                    continue;
                }
                if self.hair_value(centre) < clear || self.brow_value(centre) < clear {
                    continue;
                }
                if out
                    .iter()
                    .any(|f: &Floater| (f.centre - centre).length() < f.radii.max_element() + clear)
                {
                    continue;
                }
                out.push(Floater {
                    centre,
                    radii,
                    srgb,
                });
                break;
            }
        }
        out
    }

    /// The bounding box of the hair solid grown by `hair_reach` (nothing of H lies outside).
    pub fn hair_box(&self) -> Option<(Vec3, Vec3)> {
        self.hair_box_reach(self.hair_reach)
    }

    /// The bounding box of the hair solid grown by `reach`.
    pub fn hair_box_reach(&self, reach: f32) -> Option<(Vec3, Vec3)> {
        let r = Vec3::splat(reach);
        match &self.hair {
            HairShape::Cards { name, .. } => {
                let (lo, hi) = self.assets.proxies[name].mesh.bounding_box();
                Some((lo - r, hi + r))
            }
            HairShape::Synth(s) => {
                let g = s.sdf.grid();
                Some((g.origin, g.max_corner()))
            }
            HairShape::Spikes(sp) => sp.iter().fold(None, |acc, s| {
                let (lo, hi) = s.bounds();
                let (lo, hi) = (lo - r, hi + r);
                Some(match acc {
                    None => (lo, hi),
                    Some((a, b)) => (a.min(lo), b.max(hi)),
                })
            }),
            HairShape::Ringlets(rl) => {
                let (slo, shi) = self.assets.bust.scalp.bounding_box();
                let cap = Vec3::splat(RINGLET_CAP_M + 0.006);
                let init = (slo - cap - r, shi + cap + r);
                Some(
                    rl.locks
                        .iter()
                        .fold(init, |(a, b), l| (a.min(l.lo - r), b.max(l.hi + r))),
                )
            }
        }
    }

    /// The hair proxy's texture and mean opaque colour (card proxies only).
    pub fn hair_texture(&self) -> Option<(&Texture, [f32; 3])> {
        match &self.hair {
            HairShape::Cards { name, .. } => {
                let card = &self.assets.proxies[name];
                card.mesh.texture().map(|t| (t, card.mean_srgb))
            }
            _ => None,
        }
    }

    /// The hair solid's function at `p` (bust frame), clamped to `hair_reach` far away.
    pub fn hair_value(&self, p: Vec3) -> f32 {
        if let Some((lo, hi)) = self.hair_box_cached
            && (p.cmplt(lo).any() || p.cmpgt(hi).any())
        {
            return self.hair_reach;
        }
        self.hair_value_reach(p, self.hair_reach)
    }

    /// The hair solid's function at `p`, exact within `reach` of H and clamped to `reach`
    /// beyond (the zero set does not depend on `reach`).
    pub fn hair_value_reach(&self, p: Vec3, reach: f32) -> f32 {
        match &self.hair {
            HairShape::Cards { name, seed } => {
                let q = &self.assets.proxies[name].query;
                match q.closest_point_within(p, reach) {
                    Some(c) => c.distance - card_thickness(*seed, p),
                    None => reach,
                }
            }
            HairShape::Synth(s) => s.sdf.sample(p).min(reach),
            HairShape::Spikes(sp) => sp
                .iter()
                .filter(|s| {
                    let (lo, hi) = s.bounds();
                    p.cmpge(lo - reach).all() && p.cmple(hi + reach).all()
                })
                .map(|s| s.sdf(p))
                .fold(reach, f32::min),
            HairShape::Ringlets(rl) => {
                let locks = rl
                    .locks
                    .iter()
                    .filter(|l| p.cmpge(l.lo - reach).all() && p.cmple(l.hi + reach).all())
                    .map(|l| l.sdf(p))
                    .fold(reach, f32::min);
                locks.min(self.ringlet_cap(p, reach))
            }
        }
    }

    /// The ringlets' cap: `max(d_B − T, −d_B − 4 mm, d_scalp − 6 mm)`, `d_B` the bust's SDF
    /// (the collision grid) and `d_scalp` the distance to the scalp patch.
    fn ringlet_cap(&self, p: Vec3, reach: f32) -> f32 {
        let bust = &self.assets.bust;
        let db = bust.sdf.sample(p);
        if db > RINGLET_CAP_M + reach {
            return reach;
        }
        let ds = bust
            .scalp_query
            .closest_point_within(p, reach + 0.006)
            .map_or(reach + 0.006, |c| c.distance);
        (db - RINGLET_CAP_M)
            .max(-db - 0.004)
            .max(ds - 0.006)
            .min(reach)
    }

    /// The eyebrows' function at `p`.
    pub fn brow_value(&self, p: Vec3) -> f32 {
        let reach = BROW_THICKNESS_M + self.hair_reach;
        if let Some((lo, hi)) = self.brow_box
            && (p.cmplt(lo).any() || p.cmpgt(hi).any())
        {
            return reach;
        }
        match self.brows {
            Some(b) => match b.query.closest_point_within(p, reach) {
                Some(c) => c.distance - BROW_THICKNESS_M,
                None => reach,
            },
            None => reach,
        }
    }

    /// The smallest floater value and its index (`(∞, 0)` without floaters).
    fn floater_value(&self, p: Vec3) -> (f32, usize) {
        self.floaters
            .iter()
            .enumerate()
            .map(|(i, f)| (f.sdf(p), i))
            .fold((f32::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a })
    }

    /// Shell thicknesses `(beard, shirt)` over the body point `c`.
    pub fn shells(&self, c: Vec3, p: Vec3) -> (f32, f32) {
        let beard = if self.beard {
            beard_thickness(&self.assets.landmarks, c, p)
        } else {
            0.0
        };
        let shirt = if self.shirt {
            shirt_thickness(&self.assets.joints, c, p)
        } else {
            0.0
        };
        (beard, shirt)
    }

    /// The crop: `max(d, cut − y)`.
    pub fn clip(&self, p: Vec3, d: f32) -> f32 {
        match self.cut_y {
            Some(c) => d.max(c - p.y),
            None => d,
        }
    }

    /// Every part's value at `p`, given the body's signed distance there and, when `p` is
    /// within the shell reach, its closest body point.
    pub fn values(&self, p: Vec3, d_body: f32, closest_body: Option<Vec3>) -> PartValues {
        let (tb, ts) = match closest_body {
            Some(c) => self.shells(c, p),
            None => (0.0, 0.0),
        };
        let (floater, floater_index) = self.floater_value(p);
        let lm = &self.assets.landmarks;
        let eye = ((p - lm.left_eye).length().min((p - lm.right_eye).length())) - EYE_RADIUS_M;
        PartValues {
            body: d_body.min(eye),
            eye,
            shirt: if ts > 0.0 { d_body - ts } else { f32::INFINITY },
            beard: if tb > 0.0 {
                (d_body - tb).max(-d_body - tb.min(0.002))
            } else {
                f32::INFINITY
            },
            hair: self.hair_value(p),
            brow: self.brow_value(p),
            floater,
            floater_index,
            slab: self.slab.map_or(f32::INFINITY, |s| s.sdf(p)),
        }
    }

    /// The part whose surface `p` lies on: the smallest value (ties in [`Part`] order).
    pub fn part_at(&self, v: &PartValues) -> Part {
        let cands = [
            (Part::Skin, v.body),
            (Part::Hair, v.hair),
            (Part::Eyebrow, v.brow),
            (Part::Beard, v.beard),
            (Part::Shirt, v.shirt),
            (Part::Floater, v.floater),
            (Part::Background, v.slab),
        ];
        cands
            .iter()
            .fold((Part::Skin, f32::INFINITY), |a, &(p, d)| {
                if d < a.1 { (p, d) } else { a }
            })
            .0
    }

    /// The colour of part `part` at the surface point `p`.
    pub fn paint(&self, part: Part, p: Vec3, v: &PartValues) -> Paint {
        let flat = |srgb: [f32; 3]| Paint {
            srgb,
            source: Source::Flat,
        };
        let streak = |seed: u64, scale: [f32; 2]| {
            let q = Vec3::new(p.x / scale[0], p.y / scale[1], p.z / scale[0]);
            0.8 + 0.4 * value_noise(q, seed)
        };
        match part {
            Part::Skin if v.eye <= v.body => flat(eye_colour(&self.assets.landmarks, p)),
            Part::Skin => {
                let c = self.assets.paint_query.closest_point(p);
                let uv = uv_at(&self.assets.paint_body, &c);
                let tex = self
                    .assets
                    .body
                    .texture()
                    .map_or([0.8; 4], |t| sample_bilinear(t, uv));
                Paint {
                    srgb: [tex[0], tex[1], tex[2]],
                    source: Source::Skin(uv),
                }
            }
            Part::Hair => match &self.hair {
                HairShape::Cards { name, .. } => {
                    let card = &self.assets.proxies[name];
                    let c = card.query.closest_point(p);
                    let uv = uv_at(&card.mesh, &c);
                    let t = card
                        .mesh
                        .texture()
                        .map_or([0.0; 4], |t| sample_bilinear(t, uv));
                    let a = t[3];
                    Paint {
                        srgb: [0, 1, 2].map(|k| a * t[k] + (1.0 - a) * card.mean_srgb[k]),
                        source: Source::HairCard(uv),
                    }
                }
                HairShape::Synth(s) => {
                    let b = match s.envelope.nearest_point_at(p) {
                        Some(pi) => {
                            let offs = s.case.groom.offsets();
                            let strand = offs.partition_point(|&o| o <= pi).saturating_sub(1);
                            0.7 + 0.6 * hash01(0x5eed, strand as u64, 1)
                        }
                        None => 1.0,
                    };
                    flat(self.hair_srgb.map(|c| (c * b).min(1.0)))
                }
                HairShape::Spikes(_) => {
                    let b = streak(0x591e, [0.004, 0.004]);
                    flat(self.hair_srgb.map(|c| (c * b).min(1.0)))
                }
                HairShape::Ringlets(_) => {
                    let b = streak(0x7191, [0.003, 0.012]);
                    flat(self.hair_srgb.map(|c| (c * b).min(1.0)))
                }
            },
            Part::Eyebrow | Part::Beard => {
                let b = streak(0xbea4, [0.002, 0.006]);
                flat(self.hair_srgb.map(|c| (0.85 * c * b).min(1.0)))
            }
            Part::Shirt => {
                let b = 0.9 + 0.2 * value_noise(p / 0.003, 0x5417);
                flat(self.hair_srgb.map(|c| (c * b).min(1.0)))
            }
            Part::Floater => flat(
                self.floaters
                    .get(v.floater_index)
                    .map_or([0.5; 3], |f| f.srgb),
            ),
            Part::Background => {
                let g = 0.78 + 0.1 * value_noise(p / 0.05, 0xbac6);
                flat([g * 0.95, g, g * 0.97])
            }
        }
    }
}

/// The painted eyeball at `p`: pupil, iris (hazel, darker at the limbus) and sclera by the
/// angle from the gaze (straight ahead, 4.5° down).
fn eye_colour(lm: &super::FaceLandmarks, p: Vec3) -> [f32; 3] {
    let c = if (p - lm.left_eye).length() < (p - lm.right_eye).length() {
        lm.left_eye
    } else {
        lm.right_eye
    };
    let gaze = Vec3::new(0.0, -0.08, 1.0).normalize();
    let th = (p - c).normalize_or(gaze).dot(gaze).clamp(-1.0, 1.0).acos();
    if th < 0.16 {
        [0.04, 0.03, 0.03]
    } else if th < 0.42 {
        let t = (th - 0.16) / 0.26;
        [0.36 - 0.1 * t, 0.24 - 0.08 * t, 0.12 - 0.04 * t]
    } else if th < 0.46 {
        [0.15, 0.11, 0.08]
    } else {
        let pink = smoothstep(0.9, 1.4, th);
        [0.92, 0.88 - 0.12 * pink, 0.86 - 0.14 * pink]
    }
}

/// sRGB encoding of a linear colour.
pub(crate) fn srgb_of_linear(c: [f32; 4]) -> [f32; 3] {
    [c[0], c[1], c[2]].map(|x| hair_render::shade::linear_to_srgb8(x) as f32 / 255.0)
}

/// Linear value of an sRGB-encoded one (`[0, 1]`).
pub(crate) fn linear_of_srgb(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The procedural mohawk: a crest of spheres along the scalp's midline (protruding ~8 mm) and
/// nine tapered spikes standing on it (7–10 cm long, 16 mm → 3 mm radius).
fn spikes(assets: &LrmAssets) -> Vec<Spike> {
    let bust = &assets.bust;
    let c = bust.head_centre;
    // Midline scalp vertices, ordered by their angle in the side view (0 = top, + = front).
    let mut mid: Vec<(f32, Vec3)> = bust
        .scalp
        .positions()
        .iter()
        .filter(|p| p.x.abs() < 0.006)
        .map(|&p| ((p.z - c.z).atan2(p.y - c.y), p))
        .collect();
    mid.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Vec::new();
    if mid.len() < 2 {
        return out;
    }
    let normal = |p: Vec3| {
        bust.sdf
            .gradient(p)
            .normalize_or((p - c).normalize_or(Vec3::Y))
    };
    // Crest: capsule-like spheres every ~12 mm of arc.
    let (a0, a1) = (mid[0].0, mid[mid.len() - 1].0);
    let at = |angle: f32| {
        let i = mid.partition_point(|m| m.0 < angle).min(mid.len() - 1);
        mid[i].1
    };
    let steps = 24;
    for k in 0..=steps {
        let ang = a0 + (a1 - a0) * k as f32 / steps as f32;
        let s = at(ang);
        let n = normal(s);
        out.push(Spike {
            a: s - n * 0.012,
            b: s - n * 0.011,
            ra: 0.02,
            rb: 0.02,
        });
    }
    let spikes = 9;
    for k in 0..spikes {
        let ang = a0 + 0.08 + (a1 - a0 - 0.2) * k as f32 / (spikes - 1) as f32;
        let s = at(ang);
        let n = normal(s);
        let len = 0.07 + 0.03 * hash01(0x5b1e, k as u64, 0);
        out.push(Spike {
            a: s - n * 0.006,
            b: s + n * len,
            ra: 0.016,
            rb: 0.003,
        });
    }
    out
}

/// The ringlets' locks: 14 around the head below the hairline (azimuth from the face, the
/// face itself left free: two locks each side at 45°–75° beside the cheeks, the rest from
/// 95° round the back), 13–22 cm long, phases and lengths from a fixed hash.
fn ringlets(assets: &LrmAssets) -> Ringlets {
    let bust = &assets.bust;
    let c = bust.head_centre;
    let eye = assets.landmarks.mid_eye();
    let azimuths_deg = [
        48.0f32, 70.0, -48.0, -70.0, 95.0, 115.0, 135.0, 155.0, 175.0, -95.0, -115.0, -135.0,
        -155.0, -175.0,
    ];
    let locks = azimuths_deg
        .iter()
        .enumerate()
        .map(|(k, &az)| {
            let a = az.to_radians();
            let out = Vec3::new(a.sin(), 0.0, a.cos());
            // On the head's surface at eye height + 3 cm (front) to + 1 cm (back), lifted by
            // the cap.
            let y = eye.y + 0.03 - 0.02 * (az.abs() / 180.0);
            let start = Vec3::new(c.x, y, c.z) + out * (bust.head_radius + 0.02);
            let hit = bust.query.closest_point(start).point;
            let root = hit + out * (RINGLET_CAP_M * 0.5);
            let length = 0.13 + 0.09 * hash01(0x7191, k as u64, 0);
            let phase = std::f32::consts::TAU * hash01(0x7191, k as u64, 1);
            Lock::new(root, out, length, phase)
        })
        .collect();
    Ringlets { locks }
}

/// Beard thickness over the body point `c` (the landmarks' frame): a full beard from the
/// sideburns along the jaw, over the chin and 2.5 cm under it, with a moustache; the lips
/// stay bare. `BEARD_THICKNESS_M` at the centre of the mask, fading over ~5 mm at its edges,
/// modulated by ±30 % clump noise of `p`.
pub(crate) fn beard_thickness(lm: &super::FaceLandmarks, c: Vec3, p: Vec3) -> f32 {
    let e = lm.mid_eye();
    let n = lm.nose_tip;
    let ch = lm.chin;
    let ax = c.x.abs();
    // Behind the sideburns: the ears.
    let front = smoothstep(e.z - 0.1, e.z - 0.085, c.z);
    // Top: under the nose in front, rising to the cheekbones at the sides.
    let top = n.y - 0.016 + (e.y - 0.02 - (n.y - 0.016)) * smoothstep(0.03, 0.06, ax);
    let below_top = 1.0 - smoothstep(top - 0.004, top + 0.004, c.y);
    // Bottom: 2.5 cm under the chin in front, up along the jaw toward the ears.
    let back = smoothstep(ch.z - 0.02, e.z - 0.09, c.z);
    let bottom = ch.y - 0.025 + 0.05 * back;
    let above_bottom = smoothstep(bottom - 0.004, bottom + 0.004, c.y);
    // The lips (and the mouth between them) stay bare.
    let lips = (1.0 - smoothstep(0.022, 0.028, ax))
        * smoothstep(ch.y + 0.016, ch.y + 0.022, c.y)
        * (1.0 - smoothstep(n.y - 0.022, n.y - 0.017, c.y))
        * smoothstep(ch.z - 0.025, ch.z - 0.01, c.z);
    let w = front * below_top * above_bottom * (1.0 - lips);
    if w <= 0.0 {
        return 0.0;
    }
    let clump = 1.0 + CLUMP_AMPLITUDE * (2.0 * value_noise(p / 0.006, 0xbea7) - 1.0);
    BEARD_THICKNESS_M * w * clump
}

/// Shirt thickness over the body point `c`: a short-sleeved top from a crew neckline to the
/// hips, sleeves to 12 cm below the shoulder joints; `SHIRT_THICKNESS_M` with ±40 % fold noise.
pub(crate) fn shirt_thickness(j: &super::BodyJoints, c: Vec3, p: Vec3) -> f32 {
    // Arms: within 7.5 cm of the shoulder → elbow → hand polyline, past the shoulder joint.
    for (s, e, h) in [
        (j.left_shoulder, j.left_elbow, j.left_hand),
        (j.right_shoulder, j.right_elbow, j.right_hand),
    ] {
        let upper = (e - s).normalize_or(Vec3::NEG_Y);
        let along = (c - s).dot(upper);
        let upper_len = (e - s).length();
        let off_upper = (c - s - upper * along.clamp(0.0, upper_len)).length();
        let fore = (h - e).normalize_or(Vec3::NEG_Y);
        let along_fore = (c - e).dot(fore).clamp(0.0, (h - e).length());
        let off_fore = (c - e - fore * along_fore).length();
        if along > 0.02 && off_upper.min(off_fore) < 0.075 {
            if off_fore < off_upper {
                return 0.0;
            }
            let w = 1.0 - smoothstep(0.11, 0.125, along);
            return shirt_fold(w, p);
        }
    }
    // Torso: neckline lower in front (crew neck), hips at the bottom.
    let neck = j.neck;
    let front = smoothstep(neck.z - 0.02, neck.z + 0.06, c.z);
    let neckline = neck.y - 0.015 - 0.04 * front;
    let w = (1.0 - smoothstep(neckline - 0.004, neckline + 0.004, c.y))
        * smoothstep(j.pelvis.y - 0.03, j.pelvis.y - 0.02, c.y);
    shirt_fold(w, p)
}

fn shirt_fold(w: f32, p: Vec3) -> f32 {
    if w <= 0.0 {
        return 0.0;
    }
    let fold = 1.0
        + 0.4 * (2.0 * value_noise(Vec3::new(p.x / 0.03, p.y / 0.012, p.z / 0.03), 0x5f01) - 1.0);
    SHIRT_THICKNESS_M * w * fold
}
