//! The triangle rasterizer: depth, face id, barycentrics and normals per pixel ([`GBuffer`]).
//!
//! # Method
//! 1. Every vertex is moved to camera space once and snapped to a fixed-point screen grid with
//!    [`SUBPIXEL_BITS`] bits of sub-pixel precision, in `f64` (when it lies in front of the near
//!    plane and inside a guard band of ±2¹⁵ pixels; other triangles are clipped in camera space
//!    against the near plane and the guard band first).
//! 2. Triangles are rasterized in parallel (rayon over chunks of faces) with exact integer edge
//!    functions evaluated at pixel centres `(i + 0.5, j + 0.5)` and the **top-left fill rule**, so
//!    a pixel centre on an edge shared by two triangles belongs to exactly one. Both windings are
//!    drawn (no back-face culling: LRM meshes are soups). The depth `z` comes from `1/z`, which is
//!    affine in screen space. Each covered pixel does an atomic `min` on the 64-bit key
//!    `(z bits << 32) | face`: positive `f32` bit patterns order like the values, so the nearest
//!    face wins, ties go to the smaller face id, and the result does not depend on thread timing.
//! 3. A resolve pass intersects the ray through each covered pixel centre with its winning face
//!    (Möller–Trumbore in `f64`, camera space), which gives perspective-correct barycentrics and
//!    the exact depth, and computes the face normal turned toward the camera.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::{DVec3, Vec3};
use hair_mesh::TriMesh;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::RenderError;

/// Sub-pixel precision of the fixed-point screen grid (1/16384 pixel).
pub const SUBPIXEL_BITS: u32 = 14;
const SUB: i64 = 1 << SUBPIXEL_BITS;
const HALF: i64 = SUB / 2;
/// Guard band half-width in pixels (2¹⁵): vertices farther off-screen are clipped geometrically.
/// Coordinates stay below 2²⁹ grid units, so every edge-function product fits in `i64`.
const GUARD_PX: f64 = (1u32 << 15) as f64;
/// Largest supported image side (pixels must lie inside the guard band).
pub const MAX_IMAGE_SIZE: u32 = 16384;
/// The key of an empty pixel.
const EMPTY_KEY: u64 = u64::MAX;
/// Face id of a pixel that no face covers.
pub const NO_FACE: u32 = u32::MAX;

/// Default near-plane distance: geometry closer than this to the camera is clipped.
///
/// # Units
/// Metres (1e-4 m = 0.1 mm; the depth buffer stores `z` itself, so this does not limit precision).
pub const DEFAULT_NEAR: f32 = 1e-4;

/// Options of [`rasterize`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct RasterOptions {
    /// Near-plane distance (see [`DEFAULT_NEAR`]).
    ///
    /// # Units
    /// Metres, > 0.
    pub near: f32,
}

impl Default for RasterOptions {
    fn default() -> Self {
        RasterOptions { near: DEFAULT_NEAR }
    }
}

impl RasterOptions {
    /// Sets [`RasterOptions::near`].
    pub fn with_near(mut self, near: f32) -> Self {
        self.near = near;
        self
    }
}

/// Per-pixel geometry of one view, row-major (`index = y · width + x`, row 0 at the top).
#[derive(Clone, Debug, PartialEq)]
pub struct GBuffer {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Camera-space depth `z` of the visible surface at the pixel centre; `f32::INFINITY` where
    /// no face covers the pixel. Shape `[width · height]`.
    ///
    /// # Units
    /// Metres.
    pub depth: Vec<f32>,
    /// Index of the visible face ([`NO_FACE`] = none). Shape `[width · height]`.
    pub face_id: Vec<u32>,
    /// Perspective-correct barycentrics `(b1, b2)` of the pixel-centre ray's hit on its face, for
    /// the face's vertices in [`TriMesh::triangles`] order: `p = (1 − b1 − b2)·v0 + b1·v1 + b2·v2`.
    /// Clamped into the triangle; `[0, 0]` where empty. Shape `[width · height]`.
    pub bary: Vec<[f32; 2]>,
    /// Unit geometric face normal in **world** coordinates, turned to face the camera
    /// (`n · (camera − p) ≥ 0`); zero where empty. Shape `[width · height]`.
    pub normal: Vec<Vec3>,
}

impl GBuffer {
    /// Row-major index of pixel `(x, y)`.
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    /// True where a face covers the pixel.
    pub fn is_covered(&self, i: usize) -> bool {
        self.face_id[i] != NO_FACE
    }

    /// Number of covered pixels.
    pub fn covered_count(&self) -> usize {
        self.face_id.iter().filter(|&&f| f != NO_FACE).count()
    }

    /// The silhouette: `true` where a face covers the pixel. Shape `[width · height]`.
    pub fn mask(&self) -> Vec<bool> {
        self.face_id.iter().map(|&f| f != NO_FACE).collect()
    }

    /// The world point seen at pixel `(x, y)` (`None` when empty), reconstructed from the depth.
    ///
    /// # Units
    /// Metres.
    pub fn world_point(&self, camera: &Camera, x: u32, y: u32) -> Option<Vec3> {
        let d = self.depth[self.index(x, y)];
        d.is_finite()
            .then(|| camera.unproject(Camera::pixel_center(x, y), d))
    }

    /// The world point at pixel index `i` interpolated from the face's corners with the stored
    /// barycentrics (`None` when empty).
    pub fn surface_point(&self, mesh: &TriMesh, i: usize) -> Option<Vec3> {
        let f = self.face_id[i];
        if f == NO_FACE {
            return None;
        }
        let [a, b, c] = mesh.face_positions(f as usize);
        let [b1, b2] = self.bary[i];
        Some(a * (1.0 - b1 - b2) + b * b1 + c * b2)
    }
}

#[derive(Clone, Copy)]
struct ScreenVertex {
    x: i64,
    y: i64,
    inv_z: f32,
}

/// Rasterizes `mesh` as seen by `camera`. See the module docs for the method.
///
/// Errors: an invalid camera or options. Cost: `O(faces + covered pixels)`, parallel.
pub fn rasterize(
    mesh: &TriMesh,
    camera: &Camera,
    opts: &RasterOptions,
) -> Result<GBuffer, RenderError> {
    camera.validate("camera")?;
    if !(opts.near.is_finite() && opts.near > 0.0) {
        return Err(RenderError::InvalidOption {
            option: "near",
            reason: format!(
                "must be a positive finite distance in metres, got {}",
                opts.near
            ),
        });
    }
    let (w, h) = (camera.width as usize, camera.height as usize);
    if camera.width > MAX_IMAGE_SIZE || camera.height > MAX_IMAGE_SIZE {
        return Err(RenderError::InvalidCamera {
            view: "camera".into(),
            field: if camera.width > MAX_IMAGE_SIZE {
                "width"
            } else {
                "height"
            },
            reason: format!("must be at most {MAX_IMAGE_SIZE} pixels for the rasterizer"),
        });
    }
    let cam_from_world = camera.camera_from_world_f64();
    let positions = mesh.positions();
    let (fx, fy, cx, cy) = (camera.fx, camera.fy, camera.cx, camera.cy);
    let near = opts.near;
    let proj = Projection {
        fx: fx as f64,
        fy: fy as f64,
        cx: cx as f64,
        cy: cy as f64,
        near: near as f64,
    };
    let (cam_pos, screen): (Vec<Vec3>, Vec<Option<ScreenVertex>>) = positions
        .par_iter()
        .with_min_len(4096)
        .map(|&p| {
            let c = cam_from_world.transform_point3(p.as_dvec3());
            (c.as_vec3(), proj.fixed(c))
        })
        .unzip();

    let keys: Vec<AtomicU64> = (0..w * h).map(|_| AtomicU64::new(EMPTY_KEY)).collect();
    let target = Target {
        keys: &keys,
        width: w as i64,
        height: h as i64,
    };
    let clip = ClipSpace { proj };
    let triangles = mesh.triangles();
    const CHUNK: usize = 4096;
    triangles
        .par_chunks(CHUNK)
        .enumerate()
        .for_each(|(ci, chunk)| {
            for (k, t) in chunk.iter().enumerate() {
                let face = (ci * CHUNK + k) as u32;
                let s = t.map(|i| screen[i as usize]);
                if let [Some(a), Some(b), Some(c)] = s {
                    target.triangle(a, b, c, face);
                } else {
                    let c3 = t.map(|i| cam_pos[i as usize]);
                    if c3.iter().all(|p| p.z <= near) {
                        continue;
                    }
                    clip.clip_and_draw(c3, &target, face);
                }
            }
        });

    // Resolve.
    let mut g = GBuffer {
        width: camera.width,
        height: camera.height,
        depth: vec![f32::INFINITY; w * h],
        face_id: vec![NO_FACE; w * h],
        bary: vec![[0.0; 2]; w * h],
        normal: vec![Vec3::ZERO; w * h],
    };
    let r_wc = camera.world_from_camera.matrix3;
    let (ifx, ify) = (1.0 / fx as f64, 1.0 / fy as f64);
    g.depth
        .par_chunks_mut(w)
        .zip(g.face_id.par_chunks_mut(w))
        .zip(g.bary.par_chunks_mut(w))
        .zip(g.normal.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (((depth, face_id), bary), normal))| {
            let row = &keys[y * w..(y + 1) * w];
            for x in 0..w {
                let key = row[x].load(Ordering::Relaxed);
                if key == EMPTY_KEY {
                    continue;
                }
                let f = (key & 0xffff_ffff) as u32;
                let z_raster = f32::from_bits((key >> 32) as u32);
                let t = triangles[f as usize];
                let [c0, c1, c2] = t.map(|i| cam_pos[i as usize].as_dvec3());
                let d = DVec3::new(
                    (x as f64 + 0.5 - cx as f64) * ifx,
                    (y as f64 + 0.5 - cy as f64) * ify,
                    1.0,
                );
                let (z, b1, b2) =
                    intersect(d, c0, c1, c2).unwrap_or((z_raster as f64, 1.0 / 3.0, 1.0 / 3.0));
                let mut n = (c1 - c0).cross(c2 - c0);
                if n.dot(c0) > 0.0 {
                    n = -n;
                }
                let n_world = r_wc.mul_vec3(n.as_vec3()).normalize_or_zero();
                depth[x] = if z.is_finite() && z > 0.0 {
                    z as f32
                } else {
                    z_raster
                };
                face_id[x] = f;
                bary[x] = [b1 as f32, b2 as f32];
                normal[x] = n_world;
            }
        });
    Ok(g)
}

/// Ray (origin 0, direction `d` with `d.z = 1`) against triangle `(c0, c1, c2)`: `(z, b1, b2)`
/// with the barycentrics clamped into the triangle. `None` when the ray is parallel to the plane.
fn intersect(d: DVec3, c0: DVec3, c1: DVec3, c2: DVec3) -> Option<(f64, f64, f64)> {
    let e1 = c1 - c0;
    let e2 = c2 - c0;
    let p = d.cross(e2);
    let det = e1.dot(p);
    let scale = e1.length() * e2.length() * d.length();
    if det.abs().is_nan() || det.abs() <= 1e-12 * scale {
        return None;
    }
    let inv = 1.0 / det;
    let tv = -c0;
    let b1 = tv.dot(p) * inv;
    let q = tv.cross(e1);
    let b2 = d.dot(q) * inv;
    let t = e2.dot(q) * inv;
    let (mut b0, mut b1, mut b2) = (1.0 - b1 - b2, b1, b2);
    if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
        b0 = b0.max(0.0);
        b1 = b1.max(0.0);
        b2 = b2.max(0.0);
        let s = b0 + b1 + b2;
        if s > 0.0 {
            b1 /= s;
            b2 /= s;
        }
    }
    Some((t * d.z, b1, b2))
}

#[derive(Clone, Copy)]
struct Projection {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    near: f64,
}

impl Projection {
    /// Snaps a camera-space point to the fixed-point grid; `None` behind the near plane or
    /// outside the guard band.
    fn fixed(&self, p: DVec3) -> Option<ScreenVertex> {
        if p.z.is_nan() || p.z <= self.near {
            return None;
        }
        let iz = 1.0 / p.z;
        let u = self.fx * p.x * iz + self.cx;
        let v = self.fy * p.y * iz + self.cy;
        if !(u.abs() < GUARD_PX && v.abs() < GUARD_PX) {
            return None;
        }
        Some(ScreenVertex {
            x: (u * SUB as f64).round() as i64,
            y: (v * SUB as f64).round() as i64,
            inv_z: iz as f32,
        })
    }
}

struct Target<'a> {
    keys: &'a [AtomicU64],
    width: i64,
    height: i64,
}

impl Target<'_> {
    /// Draws one screen-space triangle (either winding) with the top-left rule.
    #[inline]
    fn triangle(&self, a: ScreenVertex, b: ScreenVertex, c: ScreenVertex, face: u32) {
        let mut area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        let (a, b, c) = if area < 0 {
            area = -area;
            (a, c, b)
        } else {
            (a, b, c)
        };
        if area == 0 {
            return;
        }
        let min_x = a.x.min(b.x).min(c.x);
        let max_x = a.x.max(b.x).max(c.x);
        let min_y = a.y.min(b.y).min(c.y);
        let max_y = a.y.max(b.y).max(c.y);
        // First/last pixel whose centre (i·SUB + HALF) lies in [min, max].
        let x0 = ((min_x - HALF + SUB - 1) >> SUBPIXEL_BITS).max(0);
        let x1 = ((max_x - HALF) >> SUBPIXEL_BITS).min(self.width - 1);
        let y0 = ((min_y - HALF + SUB - 1) >> SUBPIXEL_BITS).max(0);
        let y1 = ((max_y - HALF) >> SUBPIXEL_BITS).min(self.height - 1);
        if x0 > x1 || y0 > y1 {
            return;
        }
        // Edge e_k is opposite vertex k: e0 = E(b→c), e1 = E(c→a), e2 = E(a→b), where
        // E(p→q)(s) = (q.x − p.x)(s.y − p.y) − (q.y − p.y)(s.x − p.x).
        let edge = |p: ScreenVertex, q: ScreenVertex| {
            let dx = q.x - p.x;
            let dy = q.y - p.y;
            let top_left = dy < 0 || (dy == 0 && dx > 0);
            (p, dx, dy, if top_left { 0i64 } else { -1 })
        };
        let edges = [edge(b, c), edge(c, a), edge(a, b)];
        let sx = x0 * SUB + HALF;
        let sy = y0 * SUB + HALF;
        let mut row = [0i64; 3];
        let mut step_x = [0i64; 3];
        let mut step_y = [0i64; 3];
        for k in 0..3 {
            let (p, dx, dy, bias) = edges[k];
            row[k] = dx * (sy - p.y) - dy * (sx - p.x) + bias;
            step_x[k] = -dy * SUB;
            step_y[k] = dx * SUB;
        }
        let inv_area = 1.0 / area as f32;
        let (za, zb, zc) = (a.inv_z, b.inv_z, c.inv_z);
        let w = self.width as usize;
        for y in y0..=y1 {
            let mut e = row;
            let base = y as usize * w;
            for x in x0..=x1 {
                if (e[0] | e[1] | e[2]) >= 0 {
                    // The ±1 biases are negligible next to the edge values: ignore them here.
                    let iz = (e[0] as f32 * za + e[1] as f32 * zb + e[2] as f32 * zc) * inv_area;
                    let z = 1.0 / iz;
                    if z > 0.0 && z.is_finite() {
                        let key = ((z.to_bits() as u64) << 32) | face as u64;
                        let cell = &self.keys[base + x as usize];
                        let mut cur = cell.load(Ordering::Relaxed);
                        while key < cur {
                            match cell.compare_exchange_weak(
                                cur,
                                key,
                                Ordering::Relaxed,
                                Ordering::Relaxed,
                            ) {
                                Ok(_) => break,
                                Err(now) => cur = now,
                            }
                        }
                    }
                }
                e[0] += step_x[0];
                e[1] += step_x[1];
                e[2] += step_x[2];
            }
            row[0] += step_y[0];
            row[1] += step_y[1];
            row[2] += step_y[2];
        }
    }
}

/// Camera-space clipping against the near plane and the guard band.
struct ClipSpace {
    proj: Projection,
}

impl ClipSpace {
    fn clip_and_draw(&self, tri: [Vec3; 3], target: &Target<'_>, face: u32) {
        let Projection {
            fx,
            fy,
            cx,
            cy,
            near,
        } = self.proj;
        // Planes as (normal, offset): keep points with n·p + o ≥ 0.
        // u ≤ G ⇔ fx·x + (cx − G)·z ≤ 0 (for z > 0), and so on; the guard planes sit inside the
        // guard band so clipped vertices always project inside it.
        let g = GUARD_PX * 0.5;
        let planes = [
            (DVec3::Z, -near * 1.0001),
            (DVec3::new(-fx, 0.0, g - cx), 0.0),
            (DVec3::new(fx, 0.0, g + cx), 0.0),
            (DVec3::new(0.0, -fy, g - cy), 0.0),
            (DVec3::new(0.0, fy, g + cy), 0.0),
        ];
        let mut poly: Vec<DVec3> = tri.iter().map(|p| p.as_dvec3()).collect();
        let mut next = Vec::with_capacity(8);
        for (n, o) in planes {
            next.clear();
            for i in 0..poly.len() {
                let p = poly[i];
                let q = poly[(i + 1) % poly.len()];
                let dp = n.dot(p) + o;
                let dq = n.dot(q) + o;
                if dp >= 0.0 {
                    next.push(p);
                }
                if (dp >= 0.0) != (dq >= 0.0) {
                    let t = dp / (dp - dq);
                    next.push(p + (q - p) * t);
                }
            }
            std::mem::swap(&mut poly, &mut next);
            if poly.len() < 3 {
                return;
            }
        }
        let sv: Vec<Option<ScreenVertex>> = poly.iter().map(|&p| self.proj.fixed(p)).collect();
        for i in 1..sv.len() - 1 {
            if let (Some(a), Some(b), Some(c)) = (sv[0], sv[i], sv[i + 1]) {
                target.triangle(a, b, c, face);
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use glam::{Affine3A, Vec2};
    use hair_mesh::Validation;

    /// Camera at +Z = 1 looking down −Z at the unit square, 100 px per metre at depth 1,
    /// principal point at the centre.
    pub(crate) fn ortho_cam(w: u32, h: u32) -> Camera {
        Camera::new(
            w,
            h,
            100.0,
            100.0,
            w as f32 / 2.0,
            h as f32 / 2.0,
            Affine3A::from_mat3_translation(
                glam::Mat3::from_cols(Vec3::X, -Vec3::Y, -Vec3::Z),
                Vec3::new(0.0, 0.0, 1.0),
            ),
        )
        .unwrap()
    }

    fn grid_mesh(n: usize, z: f32, jitter: f32) -> TriMesh {
        // An n×n grid of quads over [-0.4, 0.4]², split into triangles, with irregular vertices.
        let mut p = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let h = ((i * 7919 + j * 104729) % 1000) as f32 / 1000.0 - 0.5;
                let interior = i > 0 && j > 0 && i < n && j < n;
                let dj = if interior { jitter * h / n as f32 } else { 0.0 };
                p.push(Vec3::new(
                    -0.4 + 0.8 * i as f32 / n as f32 + dj,
                    -0.4 + 0.8 * j as f32 / n as f32 - dj,
                    z,
                ));
            }
        }
        let mut t = Vec::new();
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        for j in 0..n {
            for i in 0..n {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                // Reverse winding on half the triangles: a soup.
                if (i + j) % 2 == 0 {
                    t.push([id(i, j), id(i, j + 1), id(i + 1, j + 1)]);
                } else {
                    t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
        }
        TriMesh::new(p, t, Validation::Strict).unwrap().0
    }

    #[test]
    fn shared_edges_are_watertight_and_exclusive() {
        // Count how many faces cover each pixel centre: with the top-left rule every pixel
        // inside the grid is covered exactly once, whatever the winding.
        let mesh = grid_mesh(13, 0.0, 0.6);
        let cam = ortho_cam(120, 100);
        let keys = {
            let g = rasterize(&mesh, &cam, &RasterOptions::default()).unwrap();
            g.face_id
        };
        // Square spans u in [60-40, 60+40] = [20, 100], v in [10, 90].
        for y in 0..100u32 {
            for x in 0..120u32 {
                let c = Camera::pixel_center(x, y);
                let inside = c.x > 20.0 && c.x < 100.0 && c.y > 10.0 && c.y < 90.0;
                let f = keys[(y * 120 + x) as usize];
                assert_eq!(f != NO_FACE, inside, "pixel {x},{y}");
            }
        }
        // Exactly-once coverage: draw each face alone and count.
        let mut count = vec![0u32; 120 * 100];
        for f in 0..mesh.face_count() {
            let t = mesh.triangles()[f];
            let single = TriMesh::new(mesh.positions().to_vec(), vec![t], Validation::Clean)
                .unwrap()
                .0;
            let g = rasterize(&single, &cam, &RasterOptions::default()).unwrap();
            for (c, &id) in count.iter_mut().zip(&g.face_id) {
                *c += (id != NO_FACE) as u32;
            }
        }
        assert!(count.iter().all(|&c| c <= 1), "a pixel drawn twice");
        assert_eq!(
            count.iter().filter(|&&c| c == 1).count(),
            80 * 80,
            "every inside pixel drawn once"
        );
    }

    #[test]
    fn depth_bary_and_normal_are_exact_on_a_tilted_plane() {
        // Plane z = 0.2 x − 0.1 y, seen from (0,0,1) looking −Z.
        let mut mesh = grid_mesh(6, 0.0, 0.0);
        mesh.transform(|p| Vec3::new(p.x, p.y, 0.2 * p.x - 0.1 * p.y), None);
        let cam = ortho_cam(90, 90);
        let g = rasterize(&mesh, &cam, &RasterOptions::default()).unwrap();
        let n_expected = Vec3::new(-0.2, 0.1, 1.0).normalize();
        let mut checked = 0;
        for y in 0..90 {
            for x in 0..90 {
                let i = g.index(x, y);
                if !g.is_covered(i) {
                    continue;
                }
                let p = g.world_point(&cam, x, y).unwrap();
                assert!((p.z - (0.2 * p.x - 0.1 * p.y)).abs() < 1e-5, "{p:?}");
                let q = g.surface_point(&mesh, i).unwrap();
                assert!((p - q).length() < 1e-5, "{p:?} vs {q:?}");
                assert!((g.normal[i] - n_expected).length() < 1e-5);
                let (px, _) = cam.project(q).unwrap();
                assert!((px - Camera::pixel_center(x, y)).length() < 1e-3);
                checked += 1;
            }
        }
        assert!(checked > 2000, "{checked}");
    }

    #[test]
    fn nearer_face_wins_and_normals_face_the_camera() {
        // Two overlapping squares: z = 0 (back) and z = 0.3 (front, reversed winding).
        let back = grid_mesh(2, 0.0, 0.0);
        let (mut p, mut t, _) = back.clone().into_parts();
        let n = p.len() as u32;
        let (p2, t2, _) = grid_mesh(2, 0.3, 0.0).into_parts();
        p.extend(p2.iter().map(|q| Vec3::new(q.x * 0.5, q.y * 0.5, q.z)));
        t.extend(t2.iter().map(|f| [f[0] + n, f[2] + n, f[1] + n]));
        let front_faces = back.face_count() as u32;
        let mesh = TriMesh::new(p, t, Validation::Strict).unwrap().0;
        let cam = ortho_cam(100, 100);
        let g = rasterize(&mesh, &cam, &RasterOptions::default()).unwrap();
        let centre = g.index(50, 50);
        assert!(g.face_id[centre] >= front_faces);
        assert!((g.depth[centre] - 0.7).abs() < 1e-6);
        assert!((g.normal[centre] - Vec3::Z).length() < 1e-6);
        let corner = g.index(15, 15);
        assert!(g.face_id[corner] < front_faces);
        assert!((g.depth[corner] - 1.0).abs() < 1e-6);
        assert!((g.normal[corner] - Vec3::Z).length() < 1e-6);
        assert_eq!(g.depth[g.index(2, 2)], f32::INFINITY);
        assert_eq!(g.face_id[g.index(2, 2)], NO_FACE);
    }

    #[test]
    fn triangles_crossing_the_near_plane_are_clipped() {
        // A big floor triangle that passes under and behind the camera.
        let p = vec![
            Vec3::new(-5.0, -0.2, 3.0),
            Vec3::new(5.0, -0.2, 3.0),
            Vec3::new(0.0, -0.2, -20.0),
        ];
        let mesh = TriMesh::new(p, vec![[0, 1, 2]], Validation::Strict)
            .unwrap()
            .0;
        let cam = ortho_cam(64, 64);
        let g = rasterize(&mesh, &cam, &RasterOptions::default()).unwrap();
        // Rows below the horizon (v > cy) see the floor, rows above do not.
        for y in 0..64u32 {
            let i = g.index(32, y);
            let v = y as f32 + 0.5;
            if v < 32.0 {
                assert!(!g.is_covered(i), "row {y} is above the horizon");
            }
            // The far end of the floor is at camera z = 21, i.e. v = 32 + 20/21.
            if v > 33.0 {
                assert!(g.is_covered(i), "row {y} sees the floor");
                // Depth of the floor along this row: z = 0.2·fy/(v − cy).
                let z = 0.2 * 100.0 / (v - 32.0);
                if z < 4.0 {
                    assert!(
                        (g.depth[i] - z).abs() < 1e-4 * z,
                        "row {y}: {} vs {z}",
                        g.depth[i]
                    );
                }
            }
        }
        let _ = Vec2::ZERO;
    }

    #[test]
    fn rejects_bad_options() {
        let mesh = grid_mesh(2, 0.0, 0.0);
        let cam = ortho_cam(10, 10);
        assert!(rasterize(&mesh, &cam, &RasterOptions::default().with_near(0.0)).is_err());
        let mut bad = cam;
        bad.fx = -1.0;
        assert!(rasterize(&mesh, &bad, &RasterOptions::default()).is_err());
    }
}
