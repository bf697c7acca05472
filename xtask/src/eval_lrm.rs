//! `cargo xtask eval-lrm [--cases DIR] [--only S] [--config FILE] [--dump DIR] [--out FILE]
//! [--no-write]`: the first stage
//! (`hairgen::pipeline::hair_volume`: canonical frame, hair region, scalp prior, bust ICP,
//! Ω = aligned input \ bust with its clean-up) on every LRM-like case of `cargo xtask lrm`
//! (generated into DIR, default `target/lrm`, when it holds none), scored against each case's
//! `truth.json` (hair-synth `score_first_stage`): face RMS of the alignment, hair-region IoU,
//! Ω volume over the true Ω in the crop, beard/shirt/eyebrow vertices kept as hair, the frame
//! found and the wall seconds. Prints one table and writes it to `docs/benchmark_lrm.md`.
//! `--config FILE` runs the stage with a hairgen configuration file instead of the defaults
//! (for trying an option; the committed table is the defaults'). `--dump DIR` writes per case
//! `DIR/<id>.png`: the case mesh brought to the bust frame by its truth, coloured per vertex by
//! the hair region's verdict (green: hair found and true; red: found, not hair — the part in
//! the title; blue: true hair missed; grey: neither), seen from the front, the back and both
//! sides.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use hair_synth::lrm::{CaseTruth, FrameTruth, read_lrm_truth, score_first_stage};
use hairgen::{BustTemplate, Config};

struct Row {
    id: String,
    faces: usize,
    up: String,
    facing: String,
    extent: String,
    face_score: f64,
    runner_up: f64,
    face_rms_mm: f64,
    iou: f64,
    omega_ratio: f64,
    kept: usize,
    seconds: f64,
    error: Option<String>,
}

/// Runs the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let root = crate::workspace_root();
    let mut cases = root.join("target/lrm");
    let mut out = Some(root.join("docs/benchmark_lrm.md"));
    let mut only: Option<String> = None;
    let mut cfg = Config::default();
    let mut dump: Option<PathBuf> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = |name: &str| it.next().cloned().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--cases" => cases = val("--cases")?.into(),
            "--only" => only = Some(val("--only")?),
            "--dump" => dump = Some(val("--dump")?.into()),
            "--config" => {
                cfg = Config::read(std::path::Path::new(&val("--config")?))
                    .map_err(|e| e.to_string())?
            }
            "--out" => out = Some(val("--out")?.into()),
            "--no-write" => out = None,
            other => return Err(format!("unknown option {other}; see xtask/src/eval_lrm.rs")),
        }
    }
    if !cases.is_dir() {
        println!(
            "xtask eval-lrm: no cases in {}; generating them (cargo xtask lrm)…",
            cases.display()
        );
        crate::lrm::run(&["--out".into(), cases.display().to_string()])?;
    }
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&cases)
        .map_err(|e| format!("{}: {e}", cases.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("truth.json").is_file() && p.join("mesh.glb").is_file())
        .filter(|p| {
            only.as_ref().is_none_or(|s| {
                p.file_name()
                    .is_some_and(|n| n.to_string_lossy().contains(s.as_str()))
            })
        })
        .collect();
    dirs.sort();
    if dirs.is_empty() {
        return Err(format!(
            "no LRM cases (mesh.glb + truth.json) in {}",
            cases.display()
        ));
    }
    let bust = BustTemplate::bundled().map_err(|e| e.to_string())?;
    let bref = bust.align_ref();
    let face: Vec<glam::Vec3> = bref
        .face_vertices()
        .iter()
        .map(|&i| bref.mesh.positions()[i as usize])
        .collect();
    let scalp = hairgen::mesh::MeshQuery::new(&bref.scalp_patch);
    let mut rows = Vec::new();
    for dir in &dirs {
        let id = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let truth = read_lrm_truth(&dir.join("truth.json")).map_err(|e| e.to_string())?;
        let parts = truth.parts().map_err(|e| e.to_string())?;
        let (mesh, _) =
            hairgen::mesh::io::read_mesh(&dir.join("mesh.glb"), hairgen::mesh::Validation::Clean)
                .map_err(|e| format!("{id}: {e}"))?;
        let t = Instant::now();
        let result = hairgen::pipeline::hair_volume(&mesh, &bust, &cfg);
        let seconds = t.elapsed().as_secs_f64();
        let mut row = Row {
            id: id.clone(),
            faces: mesh.face_count(),
            up: String::new(),
            facing: String::new(),
            extent: String::new(),
            face_score: f64::NAN,
            runner_up: f64::NAN,
            face_rms_mm: f64::NAN,
            iou: f64::NAN,
            omega_ratio: f64::NAN,
            kept: 0,
            seconds,
            error: None,
        };
        match result {
            Err(e) => row.error = Some(e.to_string()),
            Ok(stage) => {
                let s = &stage.summary;
                if let Some(f) = &s.frame {
                    row.up = f.up_axis.clone();
                    row.face_score = f.face_score;
                    row.runner_up = f.runner_up_score;
                    row.facing = f.facing_axis.clone();
                    row.extent = format!("{:?}", f.extent);
                }
                let found = FrameTruth {
                    scale: s.scale,
                    rotation: s.rotation,
                    translation: glam::DVec3::from_array(s.translation_m),
                };
                let score = score_first_stage(
                    CaseTruth {
                        parts: &parts,
                        input_from_bust: &truth.input_from_bust,
                        volumes: &truth.volumes,
                    },
                    mesh.positions(),
                    &found,
                    stage.input_hair.as_deref().unwrap_or(&[]),
                    stage.volume.volume_m3,
                    &face,
                    &scalp,
                )
                .map_err(|e| format!("{id}: {e}"))?;
                if let Some(d) = &dump {
                    let found = stage.input_hair.as_deref().unwrap_or(&[]);
                    dump_labels(d, &id, &mesh, &truth.input_from_bust, &parts, found)?;
                }
                row.face_rms_mm = score.face_rms_m * 1e3;
                row.iou = score.hair_iou;
                row.omega_ratio = score.omega_ratio;
                row.kept = score.kept_beard_shirt_brows;
            }
        }
        println!(
            "{id}: {} faces, {:.2} s, face RMS {:.2} mm, hair IoU {:.3}, Ω ratio {:.3}{}",
            row.faces,
            row.seconds,
            row.face_rms_mm,
            row.iou,
            row.omega_ratio,
            row.error
                .as_ref()
                .map(|e| format!(", ERROR {e}"))
                .unwrap_or_default()
        );
        rows.push(row);
    }
    let md = markdown(&rows);
    println!("\n{md}");
    if let Some(path) = out {
        std::fs::write(&path, md).map_err(|e| format!("{}: {e}", path.display()))?;
        println!("xtask eval-lrm: wrote {}", path.display());
    }
    Ok(())
}

/// `--dump`: the verdict per vertex, four views of the head and shoulders.
fn dump_labels(
    dir: &std::path::Path,
    id: &str,
    mesh: &hairgen::mesh::TriMesh,
    input_from_bust: &FrameTruth,
    parts: &[hair_synth::lrm::Part],
    found: &[bool],
) -> Result<(), String> {
    use hair_render::views::{ViewOptions, frame_points};
    use hair_synth::lrm::Part;
    let pos: Vec<glam::Vec3> = mesh
        .positions()
        .iter()
        .map(|p| input_from_bust.apply_inverse(p.as_dvec3()).as_vec3())
        .collect();
    let mut wrong = [0usize; 7];
    let colors: Vec<[f32; 4]> = parts
        .iter()
        .zip(found.iter().chain(std::iter::repeat(&false)))
        .map(|(p, f)| match (*p == Part::Hair, *f) {
            (true, true) => [0.2, 0.75, 0.2, 1.0],
            (false, true) => {
                wrong[*p as usize] += 1;
                [0.9, 0.15, 0.1, 1.0]
            }
            (true, false) => [0.15, 0.3, 0.95, 1.0],
            (false, false) => [0.7, 0.7, 0.7, 1.0],
        })
        .collect();
    let attrs = hairgen::mesh::VertexAttributes {
        colors: Some(colors),
        ..Default::default()
    };
    let m = hairgen::mesh::TriMesh::with_attributes(
        pos,
        mesh.triangles().to_vec(),
        attrs,
        hairgen::mesh::Validation::Clean,
    )
    .map_err(|e| format!("{id}: {e}"))?
    .0;
    // Framed on the true and the found hair, 5 cm around.
    let (lo, hi) = m
        .positions()
        .iter()
        .zip(
            parts
                .iter()
                .zip(found.iter().chain(std::iter::repeat(&false))),
        )
        .filter(|(_, (p, f))| **p == Part::Hair || **f)
        .fold(
            (glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN)),
            |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)),
        );
    let near: Vec<glam::Vec3> = m
        .positions()
        .iter()
        .copied()
        .filter(|p| p.cmpge(lo - 0.05).all() && p.cmple(hi + 0.05).all())
        .collect();
    let framing = if near.len() > 100 {
        &near[..]
    } else {
        m.positions()
    };
    let own = hairgen::mesh::TriMesh::with_attributes(
        m.positions().to_vec(),
        mesh.triangles().to_vec(),
        hairgen::mesh::VertexAttributes {
            colors: mesh.colors().map(<[_]>::to_vec),
            uvs: mesh.uvs().map(<[_]>::to_vec),
            texture: mesh.texture().cloned(),
            ..Default::default()
        },
        hairgen::mesh::Validation::Clean,
    )
    .map_err(|e| format!("{id}: {e}"))?
    .0;
    let mut imgs = Vec::new();
    for (k, (name, d)) in [
        ("front", glam::Vec3::Z),
        ("back", -glam::Vec3::Z),
        ("left", glam::Vec3::X),
        ("right", -glam::Vec3::X),
        ("back, input colours", -glam::Vec3::Z),
    ]
    .into_iter()
    .enumerate()
    {
        let m = if k == 4 { &own } else { &m };
        let view = frame_points(
            name,
            framing,
            d,
            &ViewOptions::default().with_size(512).with_margin(0.03),
        )
        .map_err(|e| e.to_string())?;
        let g = hair_render::rasterize(m, &view.camera, &hair_render::RasterOptions::default())
            .map_err(|e| e.to_string())?;
        imgs.push(
            hair_render::shade::shade_textured(
                m,
                &view.camera,
                &g,
                &hair_render::shade::TextureOptions::default()
                    .with_lighting(hair_render::shade::TextureLighting::Headlight),
            )
            .map_err(|e| e.to_string())?,
        );
    }
    let refs: Vec<&image::RgbImage> = imgs.iter().collect();
    let fp: Vec<String> = Part::ALL
        .iter()
        .filter(|p| wrong[**p as usize] > 0)
        .map(|p| format!("{p:?} {}", wrong[*p as usize]))
        .collect();
    let title = format!("red: {}", fp.join(", "));
    let labels = ["front", "back", "left", "right", "back, input colours"];
    let mut l: Vec<&str> = labels.to_vec();
    l[0] = &title;
    let sheet = hair_render::io::contact_sheet(&refs, Some(&l), 5).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    hair_render::io::write_png_rgb8(&dir.join(format!("{id}.png")), &sheet)
        .map_err(|e| e.to_string())
}

fn markdown(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Benchmark: the first stage on LRM-like inputs\n\nWritten by `cargo xtask eval-lrm` (xtask/src/eval_lrm.rs); do not edit by hand. Cases: `cargo xtask lrm` (hair-synth `lrm`: the hm08 body with hair, eyebrows, beards, shirts, floaters and background slabs, fused into one soup or packed as nodes, coloured by texture or vertex colours, in 7 frame conventions, 4 units and 4 extents, tilted 5–15°). Machine: {}. Stage: `hairgen::pipeline::hair_volume` with the default configuration (3 mm subtraction voxels), release build.\n",
        crate::eval::machine()
    );
    let ok: Vec<&Row> = rows.iter().filter(|r| r.error.is_none()).collect();
    let pass = ok
        .iter()
        .filter(|r| r.face_rms_mm <= 3.0 && r.iou >= 0.9 && (0.9..=1.1).contains(&r.omega_ratio))
        .count();
    let _ = writeln!(
        s,
        "Columns: face RMS = RMS distance over the bust's face vertices between the found and the true alignment; hair IoU over vertices (skin within 5 mm of the scalp patch left out: stubble painted on the scalp); Ω ratio = found Ω volume / true Ω = vol(H \\ bust) inside the crop; kept = beard, shirt and eyebrow vertices labelled hair; face score = the canonical frame's score of the frame found and of the best frame with another up or facing (a head needs 0.45).\n\n{} cases, {} reconstructed, {} within all three bounds (face RMS ≤ 3 mm, IoU ≥ 0.9, Ω within 10 %).\n",
        rows.len(),
        ok.len(),
        pass
    );
    let _ = writeln!(
        s,
        "| case | faces | up | facing | extent found | face score (runner-up) | face RMS mm | hair IoU | Ω ratio | kept | seconds |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        match &r.error {
            Some(e) => {
                let _ = writeln!(
                    s,
                    "| {} | {} | – | – | – | – | – | – | – | – | {:.2} (error: {}) |",
                    r.id, r.faces, r.seconds, e
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {:.2} ({:.2}) | {:.2} | {:.3} | {:.3} | {} | {:.2} |",
                    r.id,
                    r.faces,
                    r.up,
                    r.facing,
                    r.extent,
                    r.face_score,
                    r.runner_up,
                    r.face_rms_mm,
                    r.iou,
                    r.omega_ratio,
                    r.kept,
                    r.seconds
                );
            }
        }
    }
    s
}
