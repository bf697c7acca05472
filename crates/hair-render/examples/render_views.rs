//! Renders the six standard views of a mesh (or of the procedural grooved head) to a folder:
//! `<name>.render.png`, `<name>.textured.png`, `cameras.json`, `contact_sheet.png`, plus a strand
//! preview of procedural strands over the procedural head.
//!
//! ```text
//! cargo run --release -p hair-render --example render_views -- OUT_DIR [MESH ...] [--size N]
//! ```
//! Several meshes are merged into one scene (e.g. a bust and a hair mesh); the views frame the
//! last mesh's bounding box (the hair).

use std::path::PathBuf;

use hair_mesh::{TriMesh, Validation};
use hair_render::io::{contact_sheet, write_png_rgb8};
use hair_render::procedural::{grooved_head, strands_on_head};
use hair_render::shade::{TextureLighting, TextureOptions};
use hair_render::strands::{StrandShading, StrandWidth};
use hair_render::{
    RasterOptions, ShadeOptions, StrandOptions, Strands, ViewOptions, rasterize, rasterize_strands,
    shade_grey, shade_textured, standard_views, write_cameras_json,
};

fn merge(meshes: Vec<TriMesh>) -> TriMesh {
    let mut p = Vec::new();
    let mut t = Vec::new();
    let mut n = Vec::new();
    let all_normals = meshes.iter().all(|m| m.normals().is_some());
    for m in meshes {
        let base = p.len() as u32;
        if let Some(nn) = m.normals() {
            n.extend_from_slice(nn);
        }
        p.extend_from_slice(m.positions());
        t.extend(m.triangles().iter().map(|f| f.map(|i| i + base)));
    }
    let attrs = hair_mesh::VertexAttributes {
        normals: all_normals.then_some(n),
        ..Default::default()
    };
    TriMesh::with_attributes(p, t, attrs, Validation::Clean)
        .expect("merged valid meshes")
        .0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut size = 1024;
    if let Some(k) = args.iter().position(|a| a == "--size") {
        size = args.get(k + 1).ok_or("--size needs a value")?.parse()?;
        args.drain(k..k + 2);
    }
    let out = PathBuf::from(
        args.first()
            .ok_or("usage: render_views OUT_DIR [MESH ...]")?,
    );
    std::fs::create_dir_all(&out)?;
    let meshes: Vec<TriMesh> = args[1..]
        .iter()
        .map(|p| hair_mesh::io::read_mesh(p.as_ref(), Validation::Clean).map(|m| m.0))
        .collect::<Result<_, _>>()?;
    let procedural = meshes.is_empty();
    let (mesh, frame) = if procedural {
        let m = grooved_head(400, 800, 36, 0.04);
        let b = m.bounding_box();
        (m, b)
    } else {
        let b = meshes.last().expect("non-empty").bounding_box();
        (merge(meshes), b)
    };
    eprintln!("{} faces", mesh.face_count());
    let views = standard_views(frame.0, frame.1, &ViewOptions::default().with_size(size))?;
    write_cameras_json(&out.join("cameras.json"), &views)?;
    let mut renders = Vec::new();
    for v in &views {
        let t0 = std::time::Instant::now();
        let g = rasterize(&mesh, &v.camera, &RasterOptions::default())?;
        let t1 = t0.elapsed();
        let img = shade_grey(&mesh, &v.camera, &g, &ShadeOptions::default())?;
        eprintln!(
            "{}: raster {:.1} ms, raster+shade {:.1} ms, {} px covered",
            v.name,
            t1.as_secs_f64() * 1e3,
            t0.elapsed().as_secs_f64() * 1e3,
            g.covered_count()
        );
        write_png_rgb8(&out.join(format!("{}.render.png", v.name)), &img)?;
        let tex = shade_textured(
            &mesh,
            &v.camera,
            &g,
            &TextureOptions::default().with_lighting(TextureLighting::Headlight),
        )?;
        write_png_rgb8(&out.join(format!("{}.textured.png", v.name)), &tex)?;
        renders.push(img);
    }
    let refs: Vec<_> = renders.iter().collect();
    let names: Vec<&str> = views.iter().map(|v| v.name.as_str()).collect();
    write_png_rgb8(
        &out.join("contact_sheet.png"),
        &contact_sheet(&refs, Some(&names), 3)?,
    )?;

    if procedural {
        let (points, offsets) = strands_on_head(20_000, 60, 1);
        let strands = Strands::new(&points, &offsets)?;
        let head = grooved_head(100, 200, 0, 0.0);
        for (k, v) in views.iter().enumerate().take(2) {
            let g = rasterize(&head, &v.camera, &RasterOptions::default())?;
            let under = shade_grey(&head, &v.camera, &g, &ShadeOptions::default())?;
            for (shading, tag) in [
                (StrandShading::KajiyaKay, "kk"),
                (StrandShading::TangentAbs, "tangent"),
            ] {
                let t0 = std::time::Instant::now();
                let s = rasterize_strands(
                    &strands,
                    &v.camera,
                    Some(&g.depth),
                    &StrandOptions::default()
                        .with_shading(shading)
                        .with_width(StrandWidth::Pixels(1.0)),
                )?;
                eprintln!(
                    "strands {} {tag}: {:.1} ms",
                    v.name,
                    t0.elapsed().as_secs_f64() * 1e3
                );
                write_png_rgb8(
                    &out.join(format!("{}.strands_{tag}.png", v.name)),
                    &s.composite_over(&under)?,
                )?;
                let _ = k;
            }
        }
    }
    Ok(())
}
