//! From the parts to the written mesh: the SDF grid, surface extraction, per-vertex parts and
//! colours, the damage an LRM soup shows, the texture atlas, the frame conversion and the GLB.

use glam::{DMat3, DQuat, DVec3, Vec2, Vec3};
use hair_mesh::volume::{
    Grid3, SdfGrid, SdfOptions, SurfaceOptions, VolumeError, extract_surface, sdf_on_grid,
};
use hair_mesh::{TriMesh, Validation};
use rayon::prelude::*;

use super::glb::{GlbNodes, GlbPrimitive};
use super::shapes::{Paint, Scene, Source, hash01, linear_of_srgb, mix64, sample_bilinear};
use super::{
    ColourStorage, FrameTruth, ImageFormat, Layout, LrmAssets, LrmSpec, LrmStats, Part, Units,
};
use crate::SynthError;

/// Fraction of faces whose winding is flipped.
pub const FLIP_FRACTION: f32 = 0.02;
/// Fraction of faces that get a non-manifold fin (a triangle on one of their edges).
pub const FIN_FRACTION: f32 = 0.0005;
/// Fraction of faces duplicated.
pub const DUPLICATE_FRACTION: f32 = 0.0005;
/// Side of the cubes that define the seam charts of a vertex-coloured soup.
///
/// # Units
/// Metres.
pub const CHART_M: f32 = 0.06;
/// Texels per side of a triangle's atlas cell.
pub const ATLAS_CELL: u32 = 4;
/// Taubin smoothing iterations of the extracted surfaces.
pub const SMOOTHING_ITERATIONS: usize = 2;
/// Value of the group SDFs far from their surfaces (they are clamped to it).
///
/// # Units
/// Metres.
const FAR_M: f32 = 1.0;
/// Largest grid (nodes).
pub const MAX_GRID_NODES: usize = 96 << 20;

/// The parts of each mesh of the [`Layout::Nodes`] layout.
const NODE_GROUPS: [&[Part]; 5] = [
    &[Part::Skin, Part::Shirt],
    &[Part::Hair],
    &[Part::Eyebrow],
    &[Part::Beard],
    &[Part::Floater, Part::Background],
];

/// The built output.
pub(crate) struct Built {
    pub mesh: TriMesh,
    pub parts: Vec<Part>,
    pub input_from_bust: FrameTruth,
    pub glb: Vec<u8>,
    pub stats: LrmStats,
}

/// One extracted surface with its per-vertex labels (bust frame).
struct Surface {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    parts: Vec<Part>,
    paints: Vec<Paint>,
}

fn vol_err(e: VolumeError) -> SynthError {
    SynthError::Volume(e.to_string())
}

/// Bounding box of everything that can appear in the crop.
fn bounds(scene: &Scene<'_>, spec: &LrmSpec) -> (Vec3, Vec3) {
    let cut = scene.cut_y.unwrap_or(f32::NEG_INFINITY);
    let margin = 3.0 * spec.voxel_m;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in scene.assets.body.positions() {
        if p.y >= cut - margin {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    if let Some((hl, hh)) = scene.hair_box() {
        lo = lo.min(hl);
        hi = hi.max(hh);
    }
    for f in &scene.floaters {
        lo = lo.min(f.centre - f.radii);
        hi = hi.max(f.centre + f.radii);
    }
    if let Some(s) = scene.slab {
        lo = lo.min(s.centre - s.half);
        hi = hi.max(s.centre + s.half);
    }
    let pad = Vec3::splat(scene.shell_max + margin);
    lo -= pad;
    hi += pad;
    if scene.cut_y.is_some() {
        lo.y = lo.y.max(cut - 2.0 * margin);
    }
    (lo, hi)
}

/// The SDFs of the groups (one for the fused soup, [`NODE_GROUPS`] for nodes) on `grid`.
fn group_sdfs(
    scene: &Scene<'_>,
    spec: &LrmSpec,
    grid: &Grid3,
    body: &SdfGrid,
) -> Result<Vec<SdfGrid>, SynthError> {
    let h = spec.voxel_m;
    let shell_reach = scene.shell_max + 2.0 * h;
    let groups = match spec.layout {
        Layout::FusedSoup => 1,
        Layout::Nodes => NODE_GROUPS.len(),
    };
    let n = grid.node_count();
    let bv = body.values();
    let per_node: Vec<[f32; 5]> = (0..n)
        .into_par_iter()
        .with_min_len(2048)
        .map(|node| {
            let [i, j, k] = grid.coords(node);
            let p = grid.position(i, j, k);
            let db = bv[node];
            let cb = if scene.shell_max > 0.0 && db.abs() < shell_reach {
                scene
                    .assets
                    .body_query
                    .closest_point_within(p, shell_reach + h)
                    .map(|c| c.point)
            } else {
                None
            };
            let v = scene.values(p, db, cb);
            let body_group = v.body.min(v.shirt);
            let rest = v.floater.min(v.slab);
            let out = if groups == 1 {
                [
                    body_group.min(v.beard).min(v.hair).min(v.brow).min(rest),
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ]
            } else {
                [body_group, v.hair, v.brow, v.beard, rest]
            };
            // Finite values only: the extraction interpolates between neighbours.
            out.map(|d| scene.clip(p, d).min(FAR_M))
        })
        .collect();
    (0..groups)
        .map(|g| {
            let values: Vec<f32> = per_node.iter().map(|v| v[g]).collect();
            SdfGrid::from_values(*grid, values, body.band())
                .ok_or_else(|| SynthError::Internal("SDF value count".into()))
        })
        .collect()
}

/// Labels and colours of a surface's vertices (`allowed`: the parts this surface may show).
fn label(
    scene: &Scene<'_>,
    body: &SdfGrid,
    mesh: TriMesh,
    allowed: Option<&[Part]>,
    h: f32,
) -> Surface {
    let shell_reach = scene.shell_max + 2.0 * h;
    let labels: Vec<(Part, Paint)> = mesh
        .positions()
        .par_iter()
        .with_min_len(256)
        .map(|&v| {
            let cb = scene.assets.body_query.closest_point(v);
            let sign = if body.sample(v) < 0.0 { -1.0 } else { 1.0 };
            let db = sign * cb.distance;
            let vals = scene.values(v, db, (cb.distance < shell_reach).then_some(cb.point));
            let part = match allowed {
                None => scene.part_at(&vals),
                Some(parts) => {
                    let value = |p: Part| match p {
                        Part::Skin => vals.body,
                        Part::Hair => vals.hair,
                        Part::Eyebrow => vals.brow,
                        Part::Beard => vals.beard,
                        Part::Shirt => vals.shirt,
                        Part::Floater => vals.floater,
                        Part::Background => vals.slab,
                    };
                    parts
                        .iter()
                        .copied()
                        .fold((parts[0], f32::INFINITY), |a, p| {
                            let d = value(p);
                            if d < a.1 { (p, d) } else { a }
                        })
                        .0
                }
            };
            (part, scene.paint(part, v, &vals))
        })
        .collect();
    let (positions, triangles, _) = mesh.into_parts();
    let (parts, paints) = labels.into_iter().unzip();
    Surface {
        positions,
        triangles,
        parts,
        paints,
    }
}

/// A uniform random vector in the unit ball from three hashes.
fn ball(seed: u64, a: u64, b: u64) -> Vec3 {
    let u = hash01(seed, a, b);
    let v = hash01(seed, a, b ^ 0x5555);
    let w = hash01(seed, a, b ^ 0xaaaa);
    let z = 2.0 * u - 1.0;
    let phi = std::f32::consts::TAU * v;
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), z, r * phi.sin()) * w.cbrt()
}

/// Jitter, degenerate faces, flips, fins, duplicates, seams. Returns the new surface and
/// `(flipped, fins, duplicated, dropped)`.
fn damage(s: Surface, index: u64, spec: &LrmSpec, per_triangle: bool) -> (Surface, [usize; 4]) {
    let seed = mix64(spec.seed ^ 0xda3a_6e00 ^ index);
    let h = spec.voxel_m;
    let mut positions: Vec<Vec3> = s
        .positions
        .par_iter()
        .enumerate()
        .map(|(i, &p)| p + ball(seed, 1, i as u64) * spec.noise_m)
        .collect();
    let mut parts = s.parts;
    let mut paints = s.paints;
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(s.triangles.len() + 16);
    let (mut flipped, mut fins, mut dups, mut dropped) = (0, 0, 0, 0);
    let mut extra: Vec<[u32; 3]> = Vec::new();
    for (ti, t) in s.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let cross = (b - a).cross(c - a);
        if cross.length() < 1e-12 {
            dropped += 1;
            continue;
        }
        let key = ti as u64;
        if hash01(seed, 2, key) < FLIP_FRACTION {
            tris.push([t[0], t[2], t[1]]);
            flipped += 1;
        } else {
            tris.push(*t);
        }
        if hash01(seed, 3, key) < FIN_FRACTION {
            let tip = 0.5 * (a + b) + cross.normalize() * h;
            let new = positions.len() as u32;
            positions.push(tip);
            parts.push(parts[t[0] as usize]);
            paints.push(paints[t[0] as usize]);
            extra.push([t[1], t[0], new]);
            fins += 1;
        }
        if hash01(seed, 4, key) < DUPLICATE_FRACTION {
            extra.push(*t);
            dups += 1;
        }
    }
    tris.extend(extra);
    // Seams: per-triangle vertices for an atlas, else charts of CHART_M cubes.
    let (positions, parts, paints, tris) = if per_triangle {
        let mut p2 = Vec::with_capacity(tris.len() * 3);
        let mut q2 = Vec::with_capacity(tris.len() * 3);
        let mut c2 = Vec::with_capacity(tris.len() * 3);
        let mut t2 = Vec::with_capacity(tris.len());
        for t in &tris {
            let base = p2.len() as u32;
            for &i in t {
                p2.push(positions[i as usize]);
                q2.push(parts[i as usize]);
                c2.push(paints[i as usize]);
            }
            t2.push([base, base + 1, base + 2]);
        }
        (p2, q2, c2, t2)
    } else {
        let mut index: std::collections::HashMap<(u32, u64), u32> = Default::default();
        let mut p2 = Vec::with_capacity(positions.len() + positions.len() / 8);
        let mut q2 = Vec::with_capacity(p2.capacity());
        let mut c2 = Vec::with_capacity(p2.capacity());
        let mut t2 = Vec::with_capacity(tris.len());
        for t in &tris {
            let centroid =
                (positions[t[0] as usize] + positions[t[1] as usize] + positions[t[2] as usize])
                    / 3.0;
            let cell = (centroid / CHART_M).floor();
            let chart = mix64(
                (cell.x as i64 as u64) ^ mix64(cell.y as i64 as u64 ^ mix64(cell.z as i64 as u64)),
            );
            t2.push(t.map(|i| {
                *index.entry((i, chart)).or_insert_with(|| {
                    p2.push(positions[i as usize]);
                    q2.push(parts[i as usize]);
                    c2.push(paints[i as usize]);
                    (p2.len() - 1) as u32
                })
            }));
        }
        (p2, q2, c2, t2)
    };
    (
        Surface {
            positions,
            triangles: tris,
            parts,
            paints,
        },
        [flipped, fins, dups, dropped],
    )
}

/// The colour at barycentrics `b` of a triangle with corner paints `c`: the source texture at
/// the interpolated source UV when the three corners come from the same texture chart, else
/// the interpolated colours.
fn texel_colour(scene: &Scene<'_>, c: [&Paint; 3], b: [f32; 3]) -> [f32; 3] {
    let near = |u: [Vec2; 3]| {
        (u[0] - u[1]).abs().max_element() < 0.03
            && (u[0] - u[2]).abs().max_element() < 0.03
            && (u[1] - u[2]).abs().max_element() < 0.03
    };
    let interp = |u: [Vec2; 3]| u[0] * b[0] + u[1] * b[1] + u[2] * b[2];
    match (c[0].source, c[1].source, c[2].source) {
        (Source::Skin(a), Source::Skin(d), Source::Skin(e)) if near([a, d, e]) => {
            if let Some(t) = scene.assets.body.texture() {
                let s = sample_bilinear(t, interp([a, d, e]));
                return [s[0], s[1], s[2]];
            }
        }
        (Source::HairCard(a), Source::HairCard(d), Source::HairCard(e)) if near([a, d, e]) => {
            if let Some((tex, mean)) = scene.hair_texture() {
                let s = sample_bilinear(tex, interp([a, d, e]));
                return [0, 1, 2].map(|k| s[3] * s[k] + (1.0 - s[3]) * mean[k]);
            }
        }
        _ => {}
    }
    [0, 1, 2].map(|k| c[0].srgb[k] * b[0] + c[1].srgb[k] * b[1] + c[2].srgb[k] * b[2])
}

/// Bakes the per-triangle atlas: triangle `i` (over all surfaces, in order) gets cell
/// `(i mod cols, i div cols)` of [`ATLAS_CELL`]² texels, its corners at the texel centres of the
/// cell's top-left, top-right and bottom-left texels; every texel of the cell takes the colour
/// at its centre's barycentrics (clamped into the triangle). Returns the RGB image and the
/// per-vertex glTF UVs of each surface.
fn bake_atlas(scene: &Scene<'_>, surfaces: &[Surface]) -> (image::RgbImage, Vec<Vec<[f32; 2]>>) {
    let total: usize = surfaces.iter().map(|s| s.triangles.len()).sum();
    let cols = (total as f64).sqrt().ceil().max(1.0) as u32;
    let rows = (total as u32).div_ceil(cols).max(1);
    let (w, h) = (cols * ATLAS_CELL, rows * ATLAS_CELL);
    let c = ATLAS_CELL as f32;
    let corner_px = |cell: u32| {
        let (x0, y0) = ((cell % cols) as f32 * c, (cell / cols) as f32 * c);
        [
            Vec2::new(x0 + 0.5, y0 + 0.5),
            Vec2::new(x0 + c - 0.5, y0 + 0.5),
            Vec2::new(x0 + 0.5, y0 + c - 0.5),
        ]
    };
    let mut uvs = Vec::with_capacity(surfaces.len());
    let mut first = 0u32;
    let mut tri_refs: Vec<(usize, usize)> = Vec::with_capacity(total);
    for (si, s) in surfaces.iter().enumerate() {
        let mut uv = vec![[0.0f32; 2]; s.positions.len()];
        for (ti, t) in s.triangles.iter().enumerate() {
            let px = corner_px(first + ti as u32);
            for k in 0..3 {
                uv[t[k] as usize] = [px[k].x / w as f32, px[k].y / h as f32];
            }
            tri_refs.push((si, ti));
        }
        first += s.triangles.len() as u32;
        uvs.push(uv);
    }
    // Paint cell by cell (rows of cells in parallel).
    let cell = ATLAS_CELL as usize;
    let row_bytes = w as usize * 3 * cell;
    let mut buf = vec![0u8; row_bytes * rows as usize];
    buf.par_chunks_mut(row_bytes)
        .enumerate()
        .for_each(|(r, chunk)| {
            for col in 0..cols as usize {
                let i = r * cols as usize + col;
                let Some(&(si, ti)) = tri_refs.get(i) else {
                    break;
                };
                let s = &surfaces[si];
                let t = s.triangles[ti];
                let paints = t.map(|v| &s.paints[v as usize]);
                let [a, b, cpx] = corner_px(i as u32);
                for dy in 0..cell {
                    for dx in 0..cell {
                        let p =
                            Vec2::new((col * cell + dx) as f32 + 0.5, (r * cell + dy) as f32 + 0.5);
                        // Barycentrics in the right triangle (a, b, c), clamped.
                        let u = ((p.x - a.x) / (b.x - a.x)).clamp(0.0, 1.0);
                        let v = ((p.y - a.y) / (cpx.y - a.y)).clamp(0.0, 1.0);
                        let (u, v) = if u + v > 1.0 {
                            let sum = u + v;
                            (u / sum, v / sum)
                        } else {
                            (u, v)
                        };
                        let rgb = texel_colour(scene, paints, [1.0 - u - v, u, v]);
                        let o = dy * w as usize * 3 + (col * cell + dx) * 3;
                        for k in 0..3 {
                            chunk[o + k] = (rgb[k].clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                        }
                    }
                }
            }
        });
    let img = image::RgbImage::from_raw(w, h, buf).unwrap_or_else(|| image::RgbImage::new(w, h));
    (img, uvs)
}

fn encode_image(
    img: &image::RgbImage,
    format: ImageFormat,
) -> Result<(Vec<u8>, &'static str), SynthError> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    fn write(img: &image::RgbImage, e: impl ImageEncoder) -> Result<(), SynthError> {
        e.write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| SynthError::Internal(format!("texture encoding: {e}")))
    }
    match format {
        ImageFormat::Jpeg => {
            write(
                img,
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90),
            )?;
            Ok((out, "image/jpeg"))
        }
        ImageFormat::Png => {
            write(img, image::codecs::png::PngEncoder::new(&mut out))?;
            Ok((out, "image/png"))
        }
    }
}

/// Builds everything (see the module docs).
pub(crate) fn build(
    assets: &LrmAssets,
    scene: &Scene<'_>,
    spec: &LrmSpec,
) -> Result<Built, SynthError> {
    let h = spec.voxel_m;
    let (lo, hi) = bounds(scene, spec);
    let grid = Grid3::around(lo, hi, h, 2, MAX_GRID_NODES).map_err(vol_err)?;
    let band_voxels = ((scene.shell_max + 3.0 * h) / h).max(3.0);
    let body = sdf_on_grid(
        &assets.body_query,
        &grid,
        &SdfOptions::default().with_band_voxels(band_voxels),
    );
    let sdfs = group_sdfs(scene, spec, &grid, &body)?;
    let surface_opts = SurfaceOptions::default().with_smoothing_iterations(SMOOTHING_ITERATIONS);
    let mut surfaces: Vec<Surface> = Vec::new();
    let mut surface_faces = 0;
    for (g, sdf) in sdfs.iter().enumerate() {
        let mesh = match extract_surface(sdf, &surface_opts) {
            Ok(m) => m,
            Err(VolumeError::EmptySurface) if spec.layout == Layout::Nodes => continue,
            Err(e) => return Err(vol_err(e)),
        };
        surface_faces += mesh.face_count();
        let allowed = match spec.layout {
            Layout::FusedSoup => None,
            Layout::Nodes => Some(NODE_GROUPS[g]),
        };
        surfaces.push(label(scene, &body, mesh, allowed, h));
    }
    let per_triangle = spec.colour != ColourStorage::VertexColours;
    let mut stats = LrmStats {
        grid_nodes: grid.node_count(),
        surface_faces,
        ..LrmStats::default()
    };
    let surfaces: Vec<Surface> = surfaces
        .into_iter()
        .enumerate()
        .map(|(k, s)| {
            let (s, [f, fi, d, dr]) = damage(s, k as u64, spec, per_triangle);
            stats.flipped_faces += f;
            stats.fins += fi;
            stats.duplicated_faces += d;
            stats.dropped_faces += dr;
            s
        })
        .collect();

    // Frame conversion.
    let r_conv = spec.frame.rotation()?;
    let r_tilt = DMat3::from_quat(super::tilt_rotation(spec.tilt_deg as f64, spec.seed));
    let r = r_conv * r_tilt;
    let rotation = DQuat::from_mat3(&r).normalize();
    let (mut blo, mut bhi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let (mut rlo, mut rhi) = (blo, bhi);
    for s in &surfaces {
        for p in &s.positions {
            let p = p.as_dvec3();
            blo = blo.min(p);
            bhi = bhi.max(p);
            let q = rotation * p;
            rlo = rlo.min(q);
            rhi = rhi.max(q);
        }
    }
    let (scale, translation) = match spec.units {
        Units::UnitCube => {
            let s = 1.0 / (rhi - rlo).max_element();
            (s, -(rlo + rhi) * 0.5 * s)
        }
        u => {
            let s = match u {
                Units::Metres => 1.0,
                Units::Decimetres => 10.0,
                _ => 100.0,
            };
            let jitter = DVec3::new(
                hash01(spec.seed, 0x7a, 0) as f64 - 0.5,
                hash01(spec.seed, 0x7a, 1) as f64 - 0.5,
                hash01(spec.seed, 0x7a, 2) as f64 - 0.5,
            ) * 0.1;
            (s, (-(rotation * ((blo + bhi) * 0.5)) + jitter) * s)
        }
    };
    let truth = FrameTruth {
        scale,
        rotation,
        translation,
    };

    // Texture.
    let (image, uvs) = if per_triangle {
        let (img, uvs) = bake_atlas(scene, &surfaces);
        stats.texture_size = Some([img.width(), img.height()]);
        (Some(encode_image(&img, spec.image)?), Some(uvs))
    } else {
        (None, None)
    };
    let with_colours = spec.colour != ColourStorage::Texture;
    let colour_u8 = |p: &Paint| {
        let c = p
            .srgb
            .map(|x| (linear_of_srgb(x.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8);
        [c[0], c[1], c[2], 255]
    };
    // Primitives and the expected positions in the input frame.
    let mut prims = Vec::with_capacity(surfaces.len());
    let mut translations = Vec::new();
    let mut expected: Vec<Vec<Vec3>> = Vec::with_capacity(surfaces.len());
    for (k, s) in surfaces.iter().enumerate() {
        let world: Vec<Vec3> = s
            .positions
            .iter()
            .map(|p| truth.apply(p.as_dvec3()).as_vec3())
            .collect();
        let positions: Vec<[f32; 3]> = match spec.layout {
            Layout::FusedSoup => world.iter().map(|p| p.to_array()).collect(),
            Layout::Nodes => {
                let n = s.positions.len().max(1) as f64;
                let c: DVec3 = s.positions.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n;
                let o = (c * 1000.0).round() / 1000.0;
                translations.push(o.as_vec3().to_array());
                s.positions
                    .iter()
                    .map(|p| (p.as_dvec3() - o).as_vec3().to_array())
                    .collect()
            }
        };
        prims.push(GlbPrimitive {
            positions,
            triangles: s.triangles.clone(),
            colours: with_colours.then(|| s.paints.iter().map(colour_u8).collect()),
            uvs: uvs.as_ref().map(|u| u[k].clone()),
        });
        expected.push(world);
    }
    let nodes = match spec.layout {
        Layout::FusedSoup => GlbNodes::Single,
        Layout::Nodes => {
            let m = glam::DMat4::from_scale_rotation_translation(
                DVec3::splat(scale),
                DQuat::IDENTITY,
                translation,
            );
            GlbNodes::Hierarchy {
                root_matrix: m.as_mat4().to_cols_array(),
                rotation: rotation.as_quat().to_array(),
                translations,
            }
        }
    };
    let glb = super::glb::encode(
        &prims,
        &nodes,
        image.as_ref().map(|(b, m)| (b.as_slice(), *m)),
    )?;
    let (mesh, _) = hair_mesh::io::read_gltf_from_slice(&glb, Validation::Strict)
        .map_err(|e| SynthError::Internal(format!("reading the written GLB back: {e}")))?;
    let parts = parts_in_read_order(&mesh, &surfaces, &expected)?;
    let mut counts = vec![0usize; Part::ALL.len()];
    for p in &parts {
        counts[*p as usize] += 1;
    }
    stats.part_vertices = counts;
    Ok(Built {
        mesh,
        parts,
        input_from_bust: truth,
        glb,
        stats,
    })
}

/// The parts of the read mesh's vertices: the primitives are matched to the read vertex
/// blocks by position (whatever order the reader visits the nodes in), then every vertex is
/// checked against its expected input-frame position.
fn parts_in_read_order(
    mesh: &TriMesh,
    surfaces: &[Surface],
    expected: &[Vec<Vec3>],
) -> Result<Vec<Part>, SynthError> {
    let read = mesh.positions();
    let total: usize = expected.iter().map(Vec::len).sum();
    if read.len() != total {
        return Err(SynthError::Internal(format!(
            "the GLB reads back with {} vertices, {} were written",
            read.len(),
            total
        )));
    }
    let (lo, hi) = mesh.bounding_box();
    let tol = 1e-5 * (hi - lo).length().max(1e-6);
    let close = |a: Vec3, b: Vec3| (a - b).abs().max_element() <= tol;
    let mut used = vec![false; surfaces.len()];
    let mut parts = Vec::with_capacity(total);
    let mut at = 0usize;
    while at < read.len() {
        let found = (0..surfaces.len()).find(|&k| {
            let e = &expected[k];
            !used[k]
                && !e.is_empty()
                && at + e.len() <= read.len()
                && close(read[at], e[0])
                && close(read[at + e.len() - 1], e[e.len() - 1])
                && close(read[at + e.len() / 2], e[e.len() / 2])
        });
        let Some(k) = found else {
            return Err(SynthError::Internal(format!(
                "no written primitive matches the read vertices from {at}"
            )));
        };
        used[k] = true;
        if let Some(i) = (0..expected[k].len()).find(|&i| !close(read[at + i], expected[k][i])) {
            return Err(SynthError::Internal(format!(
                "vertex {} reads back at {} instead of {}",
                at + i,
                read[at + i],
                expected[k][i]
            )));
        }
        parts.extend_from_slice(&surfaces[k].parts);
        at += expected[k].len();
    }
    Ok(parts)
}
