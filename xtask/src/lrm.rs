//! `cargo xtask lrm [--out DIR] [--small] [--only SUBSTRING] [--faces-1m] [--no-sheets]
//! [--fixtures]`: the matrix of LRM-like test inputs (hair-synth `lrm`), one directory per
//! variant with `mesh.glb` and `truth.json`, plus in DIR:
//!
//! - `index.md`: per variant the spec, vertex and face counts, part shares, hair volume and
//!   generation time;
//! - `sheet.png`: a grey render of every variant in its own frame (camera on the input
//!   frame's +Z axis looking at the mesh, image up = the input frame's +Y);
//! - `sheet_front.png`: every variant brought back to the bust frame with its truth
//!   (`bust_from_input`), front view of the head, textured (or vertex colours).
//!
//! Options: `--small` every variant at the CI voxel (hair-synth `Extent::small_voxel_m`);
//! `--only S` variants whose id contains `S`; `--faces-1m` adds a half-body variant of about a
//! million faces for benchmarks; `--fixtures` writes the committed CI variants
//! (`hair_synth::lrm::fixture_specs`) to `fixtures/lrm` (or `--out`) and nothing else.
//! Default DIR: `target/lrm`.

use std::fmt::Write as _;
use std::path::PathBuf;

use glam::Vec3;
use hair_render::shade::{TextureLighting, TextureOptions};
use hair_render::views::{ViewOptions, frame_points};
use hair_render::{RasterOptions, ShadeOptions, rasterize, shade_grey, shade_textured};
use hair_synth::Style;
use hair_synth::lrm::{
    ColourStorage, Extent, FrameConvention, HairSource, ImageFormat, Layout, LrmAssets, LrmCase,
    LrmSpec, Part, Units, lrm_case, write_lrm_case,
};

/// The hair sources the matrix cycles through.
fn hairs() -> Vec<HairSource> {
    let p = |n: &str| HairSource::Proxy(n.into());
    vec![
        p("short02"),
        HairSource::Spikes,
        p("afro01"),
        HairSource::Ringlets,
        p("long01"),
        p("ponytail01"),
        p("bob01"),
        HairSource::Synth(Style::Curly),
    ]
}

/// The matrix: 4 frames × 3 units × 3 extents (36), hair styles spread over it, then the
/// extra variants.
pub fn matrix() -> Vec<(String, LrmSpec)> {
    let frames = [
        FrameConvention::Y_UP_FACE_PZ,
        FrameConvention::Y_UP_FACE_NZ,
        FrameConvention::Z_UP_FACE_NY,
        FrameConvention::Y_UP_FACE_PX,
    ];
    let units = [Units::Metres, Units::Centimetres, Units::UnitCube];
    let extents = [Extent::Head, Extent::HalfBody, Extent::FullBody];
    let colours = [
        ColourStorage::Texture,
        ColourStorage::VertexColours,
        ColourStorage::Texture,
        ColourStorage::Both,
    ];
    let hairs = hairs();
    let mut out = Vec::new();
    let mut k = 0usize;
    for (fi, frame) in frames.iter().enumerate() {
        for (ui, unit) in units.iter().enumerate() {
            for (ei, extent) in extents.iter().enumerate() {
                let seed = 1000 + k as u64;
                // Styles: a shift per frame and unit so that every style meets every extent.
                let hair = hairs[(ei + 3 * ui + 2 * fi) % hairs.len()].clone();
                let spec = LrmSpec::new(hair, *extent)
                    .with_frame(*frame)
                    .with_units(*unit)
                    .with_tilt_deg(5.0 + (k * 7 % 11) as f32)
                    .with_colour(colours[k % colours.len()])
                    .with_image(if k % 5 == 4 {
                        ImageFormat::Png
                    } else {
                        ImageFormat::Jpeg
                    })
                    .with_floaters(2 + k % 4)
                    .with_noise_m(0.0001 + 0.0001 * (k % 4) as f32)
                    .with_seed(seed);
                out.push((format!("{k:02}-{}", spec.id()), spec));
                k += 1;
            }
        }
    }
    let p = |n: &str| HairSource::Proxy(n.into());
    let extras = [
        (
            "beard",
            LrmSpec::new(p("short02"), Extent::Bust)
                .with_frame(FrameConvention::Z_UP_FACE_PY)
                .with_units(Units::Decimetres)
                .with_tilt_deg(9.0)
                .with_beard(true)
                .with_colour(ColourStorage::Texture),
        ),
        (
            "both",
            LrmSpec::new(p("long01"), Extent::HalfBody)
                .with_frame(FrameConvention::Y_UP_FACE_NX)
                .with_units(Units::Centimetres)
                .with_tilt_deg(7.0)
                .with_colour(ColourStorage::Both)
                .with_image(ImageFormat::Png),
        ),
        (
            "nodes",
            LrmSpec::new(p("afro01"), Extent::HalfBody)
                .with_frame(FrameConvention::Z_UP_FACE_NY)
                .with_units(Units::Metres)
                .with_tilt_deg(11.0)
                .with_layout(Layout::Nodes)
                .with_beard(true)
                .with_colour(ColourStorage::Texture),
        ),
        (
            "nodes_vc",
            LrmSpec::new(p("ponytail01"), Extent::Bust)
                .with_frame(FrameConvention::Y_UP_FACE_NZ)
                .with_units(Units::UnitCube)
                .with_tilt_deg(13.0)
                .with_layout(Layout::Nodes),
        ),
        (
            "background",
            LrmSpec::new(HairSource::Spikes, Extent::Head)
                .with_frame(FrameConvention::Y_UP_FACE_PZ)
                .with_units(Units::UnitCube)
                .with_tilt_deg(6.0)
                .with_background(true)
                .with_floaters(6)
                .with_colour(ColourStorage::Texture),
        ),
        (
            "synth_bob",
            LrmSpec::new(HairSource::Synth(Style::Bob), Extent::Bust)
                .with_frame(FrameConvention::Y_UP_FACE_PX)
                .with_units(Units::Centimetres)
                .with_tilt_deg(10.0),
        ),
        (
            "synth_ponytail",
            LrmSpec::new(HairSource::Synth(Style::Ponytail), Extent::Head)
                .with_frame(FrameConvention::Z_UP_FACE_NY)
                .with_units(Units::Metres)
                .with_tilt_deg(15.0)
                .with_colour(ColourStorage::Texture),
        ),
        (
            "triposr",
            LrmSpec::new(p("bob01"), Extent::Bust)
                .with_frame(FrameConvention::Z_UP_FACE_PX)
                .with_units(Units::UnitCube)
                .with_tilt_deg(8.0)
                .with_colour(ColourStorage::VertexColours),
        ),
    ];
    for (name, spec) in extras {
        let spec = spec.with_seed(2000 + k as u64);
        out.push((format!("{k:02}-{name}-{}", spec.id()), spec));
        k += 1;
    }
    out
}

fn render_own_frame(case: &LrmCase, size: u32) -> Result<image::RgbImage, String> {
    // Uniform rescale to about a metre (a scale changes nothing in the picture).
    let (lo, hi) = case.mesh.bounding_box();
    let s = 1.0 / (hi - lo).max_element().max(1e-9);
    let c = 0.5 * (lo + hi);
    let pos: Vec<Vec3> = case.mesh.positions().iter().map(|p| (*p - c) * s).collect();
    let mesh = hair_mesh::TriMesh::new(
        pos,
        case.mesh.triangles().to_vec(),
        hair_mesh::Validation::Clean,
    )
    .map_err(|e| e.to_string())?
    .0;
    let view = frame_points(
        "own",
        mesh.positions(),
        Vec3::Z,
        &ViewOptions::default().with_size(size).with_margin(0.04),
    )
    .map_err(|e| e.to_string())?;
    let g = rasterize(&mesh, &view.camera, &RasterOptions::default()).map_err(|e| e.to_string())?;
    shade_grey(&mesh, &view.camera, &g, &ShadeOptions::default()).map_err(|e| e.to_string())
}

fn render_front(case: &LrmCase, size: u32) -> Result<image::RgbImage, String> {
    let back = case.input_from_bust.inverse();
    let pos: Vec<Vec3> = case
        .mesh
        .positions()
        .iter()
        .map(|p| back.apply(p.as_dvec3()).as_vec3())
        .collect();
    let head = case.landmarks.mid_eye() + Vec3::new(0.0, 0.04, -0.06);
    let near: Vec<Vec3> = pos
        .iter()
        .copied()
        .filter(|p| (*p - head).length() < 0.2)
        .collect();
    let (tris, attrs) = (
        case.mesh.triangles().to_vec(),
        hair_mesh::VertexAttributes {
            colors: case.mesh.colors().map(<[_]>::to_vec),
            uvs: case.mesh.uvs().map(<[_]>::to_vec),
            texture: case.mesh.texture().cloned(),
            ..Default::default()
        },
    );
    let mesh = hair_mesh::TriMesh::with_attributes(pos, tris, attrs, hair_mesh::Validation::Clean)
        .map_err(|e| e.to_string())?
        .0;
    let framing: &[Vec3] = if near.len() > 100 {
        &near
    } else {
        mesh.positions()
    };
    let view = frame_points(
        "front",
        framing,
        Vec3::new(0.35, 0.1, 1.0),
        &ViewOptions::default().with_size(size).with_margin(0.03),
    )
    .map_err(|e| e.to_string())?;
    let g = rasterize(&mesh, &view.camera, &RasterOptions::default()).map_err(|e| e.to_string())?;
    shade_textured(
        &mesh,
        &view.camera,
        &g,
        &TextureOptions::default().with_lighting(TextureLighting::Headlight),
    )
    .map_err(|e| e.to_string())
}

/// Runs the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let mut out = crate::workspace_root().join("target/lrm");
    let mut small = false;
    let mut only: Option<String> = None;
    let mut faces_1m = false;
    let mut sheets = true;
    let mut fixtures = false;
    let mut out_set = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => {
                out = PathBuf::from(it.next().ok_or("--out needs a directory")?);
                out_set = true;
            }
            "--small" => small = true,
            "--only" => only = Some(it.next().ok_or("--only needs a substring")?.clone()),
            "--faces-1m" => faces_1m = true,
            "--no-sheets" => sheets = false,
            "--fixtures" => fixtures = true,
            other => return Err(format!("lrm: unknown option {other}; see xtask/src/lrm.rs")),
        }
    }
    let fixtures_dir = crate::workspace_root().join("fixtures");
    let t_load = std::time::Instant::now();
    let assets = LrmAssets::load(&fixtures_dir).map_err(|e| e.to_string())?;
    eprintln!(
        "lrm: assets loaded in {:.2} s",
        t_load.elapsed().as_secs_f32()
    );
    if fixtures {
        if !out_set {
            out = fixtures_dir.join("lrm");
        }
        for (id, spec) in hair_synth::lrm::fixture_specs() {
            let t = std::time::Instant::now();
            let case = lrm_case(&assets, &spec).map_err(|e| format!("{id}: {e}"))?;
            write_lrm_case(&out.join(&id), &case).map_err(|e| format!("{id}: {e}"))?;
            println!(
                "{id}: {} vertices, {} faces, {} bytes, {:.2} s",
                case.mesh.vertex_count(),
                case.mesh.face_count(),
                case.glb.len(),
                t.elapsed().as_secs_f32()
            );
        }
        return Ok(());
    }
    let mut variants = matrix();
    if faces_1m {
        variants.push(hair_synth::lrm::million_face_spec());
    }
    if small {
        variants = variants
            .into_iter()
            .map(|(id, s)| {
                let v = s.extent.small_voxel_m();
                (id, s.with_voxel_m(v))
            })
            .collect();
    }
    if let Some(o) = &only {
        variants.retain(|(id, _)| id.contains(o.as_str()));
    }
    let mut md = String::from(
        "# LRM-like test inputs\n\nGenerated by `cargo xtask lrm` (xtask/src/lrm.rs). Times: \
         wall clock of `lrm_case` on this machine (hair volumes and synth grooms are computed \
         once per hair source and reused: the first variant of a source pays for them).\n\n\
         | id | hair | extent | frame | units | tilt° | colour | layout | voxel mm | vertices | \
         faces | hair % | beard % | Ω = vol(H∖B) L | Ω in crop L | texture | s |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut grey = Vec::new();
    let mut front = Vec::new();
    let mut labels = Vec::new();
    for (id, spec) in &variants {
        let t = std::time::Instant::now();
        let case = lrm_case(&assets, spec).map_err(|e| format!("{id}: {e}"))?;
        let secs = t.elapsed().as_secs_f32();
        write_lrm_case(&out.join(id), &case).map_err(|e| format!("{id}: {e}"))?;
        let n = case.parts.len().max(1) as f32;
        let share = |p: Part| 100.0 * case.parts.iter().filter(|&&q| q == p).count() as f32 / n;
        let _ = writeln!(
            md,
            "| `{id}` | {} | {} | {} | {} | {:.0} | {:?} | {:?} | {:.1} | {} | {} | {:.1} | {:.1} \
             | {:.3} | {:.3} | {} | {:.1} |",
            spec.hair.name(),
            spec.extent.name(),
            spec.frame.name(),
            spec.units.short_name(),
            spec.tilt_deg,
            spec.colour,
            spec.layout,
            spec.voxel_m * 1000.0,
            case.mesh.vertex_count(),
            case.mesh.face_count(),
            share(Part::Hair),
            share(Part::Beard),
            case.hair_volume_m3 * 1000.0,
            case.volumes.hair_minus_bust_in_extent_m3 * 1000.0,
            case.stats
                .texture_size
                .map_or("-".to_string(), |[w, h]| format!("{w}×{h}")),
            secs
        );
        println!(
            "{id}: {} vertices, {} faces, hair {:.1}%, Ω {:.3} L, {:.1} s",
            case.mesh.vertex_count(),
            case.mesh.face_count(),
            share(Part::Hair),
            case.hair_volume_m3 * 1000.0,
            secs
        );
        if sheets {
            grey.push(render_own_frame(&case, 256)?);
            front.push(render_front(&case, 256)?);
            labels.push(id.split('-').next().unwrap_or("").to_string());
        }
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    std::fs::write(out.join("index.md"), md).map_err(|e| format!("{}: {e}", out.display()))?;
    if sheets && !grey.is_empty() {
        let l: Vec<&str> = labels.iter().map(String::as_str).collect();
        for (name, imgs) in [("sheet.png", &grey), ("sheet_front.png", &front)] {
            let refs: Vec<&image::RgbImage> = imgs.iter().collect();
            let sheet =
                hair_render::io::contact_sheet(&refs, Some(&l), 8).map_err(|e| e.to_string())?;
            hair_render::io::write_png_rgb8(&out.join(name), &sheet).map_err(|e| e.to_string())?;
        }
    }
    eprintln!("lrm: wrote {}", out.display());
    Ok(())
}
