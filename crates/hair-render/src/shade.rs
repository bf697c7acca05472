//! Shaded renders from a [`GBuffer`]: the untextured grey render sent to the LMM, and a
//! textured/vertex-coloured render for texture cues.
//!
//! # Grey shading model (linear, then sRGB-encoded)
//! With `N` the shading normal, `V` the unit vector to the camera, `L` the key-light direction
//! (camera space, default from the upper left front) and `A ∈ [0, 1]` the ambient occlusion:
//!
//! `c = albedo · (ambient · A + A_d · (headlight · max(0, N·V) + key · wrap(N·L)))`,
//! `wrap(x) = max(0, (x + w) / (1 + w))` with `w = 0.3` (a soft key), `A_d = 0.4 + 0.6·A`.
//!
//! Ambient occlusion is screen space, from the depth buffer: for each pixel at camera point `P`
//! with normal `N`, samples `Q` on [`AoOptions::directions`] rays in the image (rotated per pixel
//! by a fixed hash, so the result is deterministic) at [`AoOptions::steps`] distances up to
//! `R = radius · min(width, height)` pixels give
//! `A = 1 − strength · mean_i [max(0, N·(Q_i − P)/‖Q_i − P‖ − 0.1) · max(0, 1 − ‖Q_i − P‖²/R_w²)]`
//! with `R_w = R·z/fx` the radius in metres at `P`'s depth. Grooves and creases between sculpted
//! strand bundles darken; flat and convex regions do not. Scale-free: nothing depends on metres.

use glam::{Vec2, Vec3};
use hair_mesh::TriMesh;
use image::{Rgb, RgbImage};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::RenderError;
use crate::raster::{GBuffer, NO_FACE, RasterOptions, rasterize};

/// Which normal the shading uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum NormalSource {
    /// The mesh's vertex normals when it has them, otherwise face normals.
    #[default]
    Auto,
    /// Flat shading with the face normal.
    Face,
    /// Interpolated vertex normals: the mesh's, or area-weighted ones computed here.
    Vertex,
}

/// Screen-space ambient occlusion parameters (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct AoOptions {
    /// Occlusion strength in `[0, 2]`; 0 disables AO (see [`DEFAULT_AO_STRENGTH`]).
    pub strength: f32,
    /// Sampling radius as a fraction of `min(width, height)` (see [`DEFAULT_AO_RADIUS`]).
    pub radius: f32,
    /// Number of sampling directions (see [`DEFAULT_AO_DIRECTIONS`]).
    pub directions: u32,
    /// Samples per direction (see [`DEFAULT_AO_STEPS`]).
    pub steps: u32,
}

/// Default AO strength.
pub const DEFAULT_AO_STRENGTH: f32 = 2.0;
/// Default AO radius: 2.5 % of the image size (≈ 26 px at 1024²).
pub const DEFAULT_AO_RADIUS: f32 = 0.025;
/// Default number of AO directions.
pub const DEFAULT_AO_DIRECTIONS: u32 = 8;
/// Default AO samples per direction.
pub const DEFAULT_AO_STEPS: u32 = 3;

impl Default for AoOptions {
    fn default() -> Self {
        AoOptions {
            strength: DEFAULT_AO_STRENGTH,
            radius: DEFAULT_AO_RADIUS,
            directions: DEFAULT_AO_DIRECTIONS,
            steps: DEFAULT_AO_STEPS,
        }
    }
}

impl AoOptions {
    /// Sets [`AoOptions::strength`].
    pub fn with_strength(mut self, strength: f32) -> Self {
        self.strength = strength;
        self
    }
    /// Sets [`AoOptions::radius`].
    pub fn with_radius(mut self, radius: f32) -> Self {
        self.radius = radius;
        self
    }
}

/// Default background colour of renders (white, linear RGB).
pub const DEFAULT_BACKGROUND: [f32; 3] = [1.0, 1.0, 1.0];
/// Default surface albedo of the grey render.
pub const DEFAULT_ALBEDO: f32 = 0.6;
/// Default ambient weight.
pub const DEFAULT_AMBIENT: f32 = 0.15;
/// Default headlight weight.
pub const DEFAULT_HEADLIGHT: f32 = 0.35;
/// Default key-light weight.
pub const DEFAULT_KEY: f32 = 0.5;
/// Default key-light direction in camera space (x right, y down, z forward), pointing from the
/// surface toward the light: upper left, in front.
pub const DEFAULT_KEY_DIRECTION: [f32; 3] = [-0.5, -0.65, -0.55];

/// Options of [`shade_grey`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct ShadeOptions {
    /// Background colour, linear RGB in `[0, 1]`.
    pub background: [f32; 3],
    /// Surface albedo in `[0, 1]`.
    pub albedo: f32,
    /// Ambient weight.
    pub ambient: f32,
    /// Headlight weight.
    pub headlight: f32,
    /// Key-light weight.
    pub key: f32,
    /// Key-light direction in camera space (toward the light; normalised on use).
    pub key_direction: [f32; 3],
    /// Which normals to shade with.
    pub normals: NormalSource,
    /// Ambient occlusion.
    pub ao: AoOptions,
}

impl Default for ShadeOptions {
    fn default() -> Self {
        ShadeOptions {
            background: DEFAULT_BACKGROUND,
            albedo: DEFAULT_ALBEDO,
            ambient: DEFAULT_AMBIENT,
            headlight: DEFAULT_HEADLIGHT,
            key: DEFAULT_KEY,
            key_direction: DEFAULT_KEY_DIRECTION,
            normals: NormalSource::Auto,
            ao: AoOptions::default(),
        }
    }
}

impl ShadeOptions {
    /// Sets [`ShadeOptions::background`].
    pub fn with_background(mut self, background: [f32; 3]) -> Self {
        self.background = background;
        self
    }
    /// Sets [`ShadeOptions::normals`].
    pub fn with_normals(mut self, normals: NormalSource) -> Self {
        self.normals = normals;
        self
    }
    /// Sets [`ShadeOptions::ao`].
    pub fn with_ao(mut self, ao: AoOptions) -> Self {
        self.ao = ao;
        self
    }
    /// Sets [`ShadeOptions::albedo`].
    pub fn with_albedo(mut self, albedo: f32) -> Self {
        self.albedo = albedo;
        self
    }
}

/// Linear `[0, 1]` → 8-bit sRGB.
pub fn linear_to_srgb8(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

fn check_gbuffer(g: &GBuffer, camera: &Camera) -> Result<(), RenderError> {
    let n = camera.pixel_count();
    if (g.width, g.height) != (camera.width, camera.height) {
        return Err(RenderError::BufferSize {
            what: "gbuffer pixels (camera size differs)",
            expected: n,
            got: g.width as usize * g.height as usize,
        });
    }
    for (what, len) in [
        ("gbuffer depth", g.depth.len()),
        ("gbuffer face_id", g.face_id.len()),
        ("gbuffer bary", g.bary.len()),
        ("gbuffer normal", g.normal.len()),
    ] {
        if len != n {
            return Err(RenderError::BufferSize {
                what,
                expected: n,
                got: len,
            });
        }
    }
    Ok(())
}

/// Area-weighted vertex normals (`Σ (b−a)×(c−a)` over incident faces, normalised). Soups with
/// inconsistent winding give unreliable results; prefer [`NormalSource::Face`] for those.
pub fn vertex_normals(mesh: &TriMesh) -> Vec<Vec3> {
    let p = mesh.positions();
    let mut n = vec![Vec3::ZERO; p.len()];
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| p[i as usize]);
        let fnrm = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += fnrm;
        }
    }
    n.iter().map(|v| v.normalize_or_zero()).collect()
}

/// Shading normals in world space, facing the camera, one per pixel (zero where empty).
pub fn shading_normals(mesh: &TriMesh, g: &GBuffer, source: NormalSource) -> Vec<Vec3> {
    let computed;
    let vn: Option<&[Vec3]> = match source {
        NormalSource::Face => None,
        NormalSource::Auto => mesh.normals(),
        NormalSource::Vertex => match mesh.normals() {
            Some(n) => Some(n),
            None => {
                computed = vertex_normals(mesh);
                Some(&computed)
            }
        },
    };
    let Some(vn) = vn else {
        return g.normal.clone();
    };
    let tris = mesh.triangles();
    g.face_id
        .par_iter()
        .zip(&g.bary)
        .zip(&g.normal)
        .map(|((&f, &[b1, b2]), &nf)| {
            if f == NO_FACE {
                return Vec3::ZERO;
            }
            let t = tris[f as usize];
            let n = vn[t[0] as usize] * (1.0 - b1 - b2)
                + vn[t[1] as usize] * b1
                + vn[t[2] as usize] * b2;
            let n = n.normalize_or_zero();
            if n == Vec3::ZERO {
                nf
            } else if n.dot(nf) < 0.0 {
                -n
            } else {
                n
            }
        })
        .collect()
}

/// Screen-space ambient occlusion `A ∈ [0, 1]` per pixel (1 = open; 1 where empty). `normals`
/// are world-space shading normals (see [`shading_normals`]). See the module docs.
pub fn ambient_occlusion(
    camera: &Camera,
    g: &GBuffer,
    normals: &[Vec3],
    opts: &AoOptions,
) -> Vec<f32> {
    let (w, h) = (g.width as usize, g.height as usize);
    let mut ao = vec![1.0f32; w * h];
    if opts.strength <= 0.0 || opts.directions == 0 || opts.steps == 0 {
        return ao;
    }
    let r_cw = camera.camera_from_world().matrix3;
    let (fx, fy, cx, cy) = (camera.fx, camera.fy, camera.cx, camera.cy);
    let radius_px = (opts.radius * w.min(h) as f32).max(1.0);
    let nd = opts.directions as usize;
    let ns = opts.steps as usize;
    let dirs: Vec<Vec2> = (0..nd)
        .map(|k| {
            let a = std::f32::consts::TAU * k as f32 / nd as f32;
            Vec2::new(a.cos(), a.sin())
        })
        .collect();
    let point = |x: f32, y: f32, z: f32| Vec3::new((x - cx) / fx * z, (y - cy) / fy * z, z);
    let inv_count = 1.0 / (nd * ns) as f32;
    ao.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let z = g.depth[i];
            if !z.is_finite() {
                continue;
            }
            let p = point(x as f32 + 0.5, y as f32 + 0.5, z);
            let n: Vec3 = r_cw.mul_vec3(normals[i]);
            let rw = radius_px * z / fx;
            let inv_rw2 = 1.0 / (rw * rw);
            // Interleaved gradient noise: a fixed per-pixel rotation and step jitter.
            let noise =
                (52.982_918 * (0.067_110_56 * x as f32 + 0.005_837_15 * y as f32).fract()).fract();
            let (s, c) = (noise * std::f32::consts::TAU / nd as f32).sin_cos();
            let mut occ = 0.0f32;
            for d in &dirs {
                let d = Vec2::new(d.x * c - d.y * s, d.x * s + d.y * c);
                for k in 0..ns {
                    let t = radius_px * (k as f32 + 0.5 + 0.5 * noise) / ns as f32;
                    let qx = x as f32 + 0.5 + d.x * t;
                    let qy = y as f32 + 0.5 + d.y * t;
                    if qx < 0.0 || qy < 0.0 || qx >= w as f32 || qy >= h as f32 {
                        continue;
                    }
                    let (ix, iy) = (qx as usize, qy as usize);
                    let zq = g.depth[iy * w + ix];
                    if !zq.is_finite() {
                        continue;
                    }
                    let v = point(ix as f32 + 0.5, iy as f32 + 0.5, zq) - p;
                    let vv = v.length_squared();
                    if vv <= 0.0 {
                        continue;
                    }
                    let falloff = 1.0 - vv * inv_rw2;
                    if falloff <= 0.0 {
                        continue;
                    }
                    let cos = n.dot(v) / vv.sqrt();
                    occ += (cos - 0.1).max(0.0) * falloff;
                }
            }
            *out = (1.0 - opts.strength * occ * inv_count).clamp(0.0, 1.0);
        }
    });
    ao
}

/// The untextured shaded grey render of a rasterized view (see the module docs), as 8-bit sRGB.
pub fn shade_grey(
    mesh: &TriMesh,
    camera: &Camera,
    g: &GBuffer,
    opts: &ShadeOptions,
) -> Result<RgbImage, RenderError> {
    check_gbuffer(g, camera)?;
    let normals = shading_normals(mesh, g, opts.normals);
    let ao = ambient_occlusion(camera, g, &normals, &opts.ao);
    let r_cw = camera.camera_from_world().matrix3;
    let key = Vec3::from(opts.key_direction).normalize_or(Vec3::NEG_Z);
    let (fx, fy, cx, cy) = (camera.fx, camera.fy, camera.cx, camera.cy);
    let (w, h) = (g.width as usize, g.height as usize);
    let bg = opts.background.map(linear_to_srgb8);
    let mut buf = vec![0u8; w * h * 3];
    buf.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let i = y * w + x;
            let px = &mut row[3 * x..3 * x + 3];
            if g.face_id[i] == NO_FACE {
                px.copy_from_slice(&bg);
                continue;
            }
            let n: Vec3 = r_cw.mul_vec3(normals[i]);
            let view =
                -Vec3::new((x as f32 + 0.5 - cx) / fx, (y as f32 + 0.5 - cy) / fy, 1.0).normalize();
            let a = ao[i];
            let head = n.dot(view).max(0.0);
            let wrap = ((n.dot(key) + 0.3) / 1.3).max(0.0);
            let direct = opts.headlight * head + opts.key * wrap;
            let c = opts.albedo * (opts.ambient * a + (0.4 + 0.6 * a) * direct);
            let v = linear_to_srgb8(c);
            px.copy_from_slice(&[v, v, v]);
        }
    });
    Ok(RgbImage::from_raw(w as u32, h as u32, buf).expect("buffer has w·h·3 bytes"))
}

/// Rasterizes and shades in one call: `(gbuffer, grey render)`.
pub fn render_grey(
    mesh: &TriMesh,
    camera: &Camera,
    raster: &RasterOptions,
    shade: &ShadeOptions,
) -> Result<(GBuffer, RgbImage), RenderError> {
    let g = rasterize(mesh, camera, raster)?;
    let img = shade_grey(mesh, camera, &g, shade)?;
    Ok((g, img))
}

/// Lighting of [`shade_textured`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum TextureLighting {
    /// The base colour as is (for texture cues: hair-region detection).
    #[default]
    Unlit,
    /// Base colour times `0.35 + 0.65·max(0, N·V)` (a headlight; for looking at it).
    Headlight,
}

/// Options of [`shade_textured`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct TextureOptions {
    /// Background colour, linear RGB.
    pub background: [f32; 3],
    /// Colour of faces when the mesh has neither UVs + texture nor vertex colours (linear).
    pub fallback_color: [f32; 3],
    /// Lighting.
    pub lighting: TextureLighting,
}

impl Default for TextureOptions {
    fn default() -> Self {
        TextureOptions {
            background: DEFAULT_BACKGROUND,
            fallback_color: [DEFAULT_ALBEDO; 3],
            lighting: TextureLighting::Unlit,
        }
    }
}

impl TextureOptions {
    /// Sets [`TextureOptions::lighting`].
    pub fn with_lighting(mut self, lighting: TextureLighting) -> Self {
        self.lighting = lighting;
        self
    }
    /// Sets [`TextureOptions::background`].
    pub fn with_background(mut self, background: [f32; 3]) -> Self {
        self.background = background;
        self
    }
}

/// The textured render: per pixel the base colour from UVs + texture (nearest texel, alpha
/// composited over the background; texture values are sRGB and kept as such), else from vertex
/// colours (linear, sRGB-encoded here), else [`TextureOptions::fallback_color`].
pub fn shade_textured(
    mesh: &TriMesh,
    camera: &Camera,
    g: &GBuffer,
    opts: &TextureOptions,
) -> Result<RgbImage, RenderError> {
    check_gbuffer(g, camera)?;
    let tris = mesh.triangles();
    let uv_tex = mesh.uvs().zip(mesh.texture());
    let colors = mesh.colors();
    let r_cw = camera.camera_from_world().matrix3;
    let (fx, fy, cx, cy) = (camera.fx, camera.fy, camera.cx, camera.cy);
    let (w, h) = (g.width as usize, g.height as usize);
    let bg_srgb = opts.background.map(|c| linear_to_srgb8(c) as f32 / 255.0);
    let mut buf = vec![0u8; w * h * 3];
    buf.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let i = y * w + x;
            let px = &mut row[3 * x..3 * x + 3];
            let f = g.face_id[i];
            if f == NO_FACE {
                px.copy_from_slice(&bg_srgb.map(|c| (c * 255.0 + 0.5) as u8));
                continue;
            }
            let t = tris[f as usize];
            let [b1, b2] = g.bary[i];
            let b0 = 1.0 - b1 - b2;
            // Colour in sRGB [0, 1].
            let srgb: [f32; 3] = if let Some((uvs, tex)) = uv_tex {
                let uv =
                    uvs[t[0] as usize] * b0 + uvs[t[1] as usize] * b1 + uvs[t[2] as usize] * b2;
                let s = tex.sample(uv);
                [0, 1, 2].map(|k| s[k] * s[3] + bg_srgb[k] * (1.0 - s[3]))
            } else if let Some(cs) = colors {
                let [c0, c1, c2] = t.map(|v| cs[v as usize]);
                [0, 1, 2]
                    .map(|k| linear_to_srgb8(c0[k] * b0 + c1[k] * b1 + c2[k] * b2) as f32 / 255.0)
            } else {
                opts.fallback_color
                    .map(|c| linear_to_srgb8(c) as f32 / 255.0)
            };
            let shade = match opts.lighting {
                TextureLighting::Unlit => 1.0,
                TextureLighting::Headlight => {
                    let n: Vec3 = r_cw.mul_vec3(g.normal[i]);
                    let view =
                        -Vec3::new((x as f32 + 0.5 - cx) / fx, (y as f32 + 0.5 - cy) / fy, 1.0)
                            .normalize();
                    0.35 + 0.65 * n.dot(view).max(0.0)
                }
            };
            for k in 0..3 {
                px[k] = ((srgb[k] * shade).clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
            }
        }
    });
    Ok(RgbImage::from_raw(w as u32, h as u32, buf).expect("buffer has w·h·3 bytes"))
}

/// A false-colour image of the world normals (`0.5 + 0.5·n` as RGB; background white), for
/// debugging.
pub fn normal_image(g: &GBuffer) -> RgbImage {
    let mut img = RgbImage::from_pixel(g.width, g.height, Rgb([255, 255, 255]));
    for (i, p) in img.pixels_mut().enumerate() {
        if g.face_id[i] != NO_FACE {
            let n = g.normal[i] * 0.5 + Vec3::splat(0.5);
            *p = Rgb([n.x, n.y, n.z].map(|c| (c * 255.0 + 0.5) as u8));
        }
    }
    img
}
