//! `cargo xtask lab cards-table`: accuracy of the textured-render cue on the MakeHuman hair
//! proxies (`fixtures/hair/*`), as the facade's `reconstruct_cards` builds it.
//!
//! Ω = envelope(cards, 10 mm) \ bust (`hair_align::envelope_minus_bust`), six standard views of
//! Ω's bounding box, G-buffers of Ω ∪ bust, guidance = the luma of the cards' textured render,
//! mask = Ω pixels covered by a card, structure tensor (or Gabor), lifting and aggregation. GT
//! per card face: the direction of the texture's v axis, `∂p/∂v` (the strands run along v in
//! the MakeHuman textures), or the texture's own strand direction at the face (the "texture
//! flow", for textures whose strands do not follow v: caps, fanned cards); per observed Ω
//! vertex, the GT of the nearest card face. Columns: mean unoriented angle `raw / plane`
//! (plane: GT projected onto Ω's tangent plane) in degrees, observed vertices. Prints a
//! Markdown table (stdout) and the time per proxy (stderr).
//!
//! Run (`cargo xtask lab cards-table --help` lists the flags):
//!
//! ```text
//! cargo xtask lab cards-table --size 512 --proxies short02,bob01
//! ```

use std::time::Instant;

use glam::Vec3;
use hair_field::{
    GaborOptions, ImageF32, LiftOptions, OrientationMethod, OrientationOptions, ViewEvidence,
    aggregate_views, estimate_orientation,
};
use hair_mesh::query::MeshQuery;
use hair_mesh::{TriMesh, Validation};
use hair_render::{NO_FACE, RasterOptions, TextureOptions, rasterize, shade_textured};
use hair_testkit::fixtures;

/// Flags of `cargo xtask lab cards-table`.
#[derive(clap::Args)]
pub struct Args {
    /// Width and height of the six views, in pixels.
    #[arg(long, default_value_t = 512)]
    size: u32,
    /// Hair proxies (folders of `fixtures/hair/` with a `hair.obj`), comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "short02,bob01,long01,ponytail01"
    )]
    proxies: Vec<String>,
}

fn concat(a: &TriMesh, b: &TriMesh) -> Result<TriMesh, String> {
    let off = a.vertex_count() as u32;
    let mut p = a.positions().to_vec();
    p.extend_from_slice(b.positions());
    let mut t = a.triangles().to_vec();
    t.extend(b.triangles().iter().map(|f| f.map(|i| i + off)));
    Ok(TriMesh::new(p, t, Validation::Strict)
        .map_err(|e| format!("Ω ∪ bust: {e}"))?
        .0)
}

/// Per card face: its UV Jacobian `(∂p/∂u, ∂p/∂v)`; `None` when the UVs are degenerate.
fn uv_jacobian(cards: &TriMesh, uv: &[glam::Vec2], t: [u32; 3]) -> Option<(Vec3, Vec3)> {
    let p = cards.positions();
    let [a, b, c] = t.map(|i| i as usize);
    let (e1, e2) = (p[b] - p[a], p[c] - p[a]);
    let (d1, d2) = (uv[b] - uv[a], uv[c] - uv[a]);
    let det = d1.x * d2.y - d2.x * d1.y;
    if det.abs() < 1e-12 {
        return None;
    }
    // p(u, v): [e1 e2] = J [d1 d2]  ⇒  ∂p/∂u = (d2.y e1 − d1.y e2) / det,
    // ∂p/∂v = (−d2.x e1 + d1.x e2) / det.
    Some((
        (d2.y * e1 - d1.y * e2) / det,
        (-d2.x * e1 + d1.x * e2) / det,
    ))
}

/// Per card face: the unit 3D direction of the texture's v axis (zero when the UVs are
/// degenerate).
fn v_axis(cards: &TriMesh, uv: &[glam::Vec2]) -> Vec<Vec3> {
    cards
        .triangles()
        .iter()
        .map(|&t| {
            uv_jacobian(cards, uv, t).map_or(Vec3::ZERO, |(_, dpdv)| dpdv.normalize_or_zero())
        })
        .collect()
}

/// Per card face: the strand direction of the texture itself at the face's UV centroid (the
/// structure tensor of the texture's luma over its opaque texels, kernel 19), mapped to 3D by
/// the face's UV Jacobian; zero where the texture has no coherent direction or the UVs are
/// degenerate. For textures whose strands do not follow v (caps, fanned cards).
fn texture_flow(cards: &TriMesh, uv: &[glam::Vec2]) -> Result<Vec<Vec3>, String> {
    let tex = cards.texture().ok_or("the cards have no texture")?;
    let (w, h) = (tex.width, tex.height);
    let mut img = ImageF32::zeros(w, h);
    let mut mask = vec![false; (w * h) as usize];
    for ((v, m), p) in img
        .data
        .iter_mut()
        .zip(mask.iter_mut())
        .zip(tex.rgba.chunks_exact(4))
    {
        *v = (0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])) / 255.0;
        *m = p[3] > 127;
    }
    let o = hair_field::structure_tensor_orientation(
        &img,
        Some(&mask),
        &hair_field::StructureTensorOptions::default().with_kernel_size(19),
    )
    .map_err(|e| format!("texture orientation: {e}"))?;
    Ok(cards
        .triangles()
        .iter()
        .map(|&t| {
            let Some((dpdu, dpdv)) = uv_jacobian(cards, uv, t) else {
                return Vec3::ZERO;
            };
            let [a, b, c] = t.map(|i| i as usize);
            let m = (uv[a] + uv[b] + uv[c]) / 3.0;
            let (u, v) = (m.x - m.x.floor(), m.y - m.y.floor());
            let x = ((u * w as f32) as u32).min(w - 1);
            let y = (((1.0 - v) * h as f32) as u32).min(h - 1);
            let i = (y * w + x) as usize;
            if o.coherence[i] < 0.05 {
                return Vec3::ZERO;
            }
            let [dx, dy] = o.direction[i];
            (dpdu * (dx / w as f32) - dpdv * (dy / h as f32)).normalize_or_zero()
        })
        .collect())
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let size = a.size;
    let fx = fixtures::fixtures();
    let (bust, scalp) = fixtures::bust();
    println!("views {size}²");
    println!(
        "| proxy | ST vs v-axis | Gabor vs v-axis | ST vs texture flow | Gabor vs texture flow | observed / Ω vertices |"
    );
    println!("|---|---|---|---|---|---|");
    for name in &a.proxies {
        let t0 = Instant::now();
        let path = fx.join("hair").join(name).join("hair.obj");
        let cards = hair_mesh::io::read_mesh(&path, Validation::Clean)
            .map_err(|e| format!("--proxies {name}: {e}"))?
            .0;
        let uv = cards
            .uvs()
            .ok_or_else(|| format!("--proxies {name}: the cards have no UVs"))?;
        let vol = hair_align::envelope_minus_bust(
            &cards,
            0.010,
            &bust,
            &scalp,
            &hair_align::SubtractOptions::default(),
        )
        .map_err(|e| format!("{name}: envelope minus bust: {e}"))?;
        let omega = &vol.mesh;
        let (lo, hi) = omega.bounding_box();
        let views = hair_render::standard_views(
            lo,
            hi,
            &hair_render::views::ViewOptions::default().with_size(size),
        )
        .map_err(|e| format!("--size {size}: views: {e}"))?;
        let scene = concat(omega, &bust)?;
        let nf = omega.face_count() as u32;
        let raster = RasterOptions::default();
        let per_view = views
            .iter()
            .map(|v| {
                let g = rasterize(&scene, &v.camera, &raster).map_err(|e| e.to_string())?;
                let gc = rasterize(&cards, &v.camera, &raster).map_err(|e| e.to_string())?;
                let tex = shade_textured(&cards, &v.camera, &gc, &TextureOptions::default())
                    .map_err(|e| e.to_string())?;
                let gray = ImageF32::from_dynamic(&image::DynamicImage::ImageRgb8(tex));
                let mask: Vec<bool> = (0..g.face_id.len())
                    .map(|i| g.face_id[i] < nf && gc.face_id[i] != NO_FACE)
                    .collect();
                Ok((g, gray, mask))
            })
            .collect::<Result<Vec<_>, String>>()
            .map_err(|e| format!("{name}: render: {e}"))?;
        let gt_face = v_axis(&cards, uv);
        let q = MeshQuery::new(&cards);
        let nrm = hair_mesh::differential::vertex_normals(omega);
        let flow_face = texture_flow(&cards, uv).map_err(|e| format!("{name}: {e}"))?;
        let nearest = q.closest_points(omega.positions());
        let gt: Vec<Vec3> = nearest.iter().map(|c| gt_face[c.face as usize]).collect();
        let flow: Vec<Vec3> = nearest.iter().map(|c| flow_face[c.face as usize]).collect();
        let mut cells = Vec::new();
        let mut flow_cells = Vec::new();
        let mut observed = 0;
        for method in [OrientationMethod::StructureTensor, OrientationMethod::Gabor] {
            let opts = OrientationOptions::default()
                .with_method(method)
                .with_gabor(GaborOptions::default());
            let orient = per_view
                .iter()
                .map(|(_, gray, mask)| estimate_orientation(gray, Some(mask), &opts))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| format!("{name}: 2D orientation: {e}"))?;
            let ev: Vec<ViewEvidence> = views
                .iter()
                .zip(per_view.iter().zip(&orient))
                .map(|(v, ((g, _, _), o))| ViewEvidence {
                    name: &v.name,
                    camera: &v.camera,
                    gbuffer: g,
                    orientation: o,
                })
                .collect();
            let (field, _) = aggregate_views(omega, &ev, &LiftOptions::default())
                .map_err(|e| format!("{name}: lift: {e}"))?;
            let ang = |a: Vec3, b: Vec3| {
                f64::from(a.normalize_or_zero().dot(b.normalize_or_zero()).abs())
                    .min(1.0)
                    .acos()
                    .to_degrees()
            };
            let table = |gt: &[Vec3]| {
                let (mut raw, mut plane, mut n) = (0.0, 0.0, 0usize);
                for i in 0..omega.vertex_count() {
                    if !field.observed[i] || gt[i] == Vec3::ZERO {
                        continue;
                    }
                    let d = field.directions[i];
                    raw += ang(d, gt[i]);
                    plane += ang(d, gt[i] - gt[i].dot(nrm[i]) * nrm[i]);
                    n += 1;
                }
                (
                    format!("{:.1} / {:.1}", raw / n as f64, plane / n as f64),
                    n,
                )
            };
            let (c, n) = table(&gt);
            observed = n;
            cells.push(c);
            flow_cells.push(table(&flow).0);
        }
        cells.extend(flow_cells);
        println!(
            "| {name} | {} | {observed} / {} |",
            cells.join(" | "),
            omega.vertex_count()
        );
        eprintln!("{name}: {:.1} s", t0.elapsed().as_secs_f64());
    }
    Ok(())
}
