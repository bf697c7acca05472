//! `cargo xtask fixtures [--out DIR] [--small] [--no-sheets] [--styles a,b] [--extra] [--seed N]`:
//! generates the procedural ground-truth cases of hair-synth (the benchmark styles
//! `Style::ALL` by default, full size; `--extra` adds the outline-changing `Style::EXTRA`;
//! `--styles` names any of them) deterministically, one directory per style, plus contact sheets
//! (`grooms.png`: GT strands, `inputs.png`: grey renders of `full.glb`) in DIR unless
//! `--no-sheets`. Default DIR: `target/synth` (`fixtures/synth` is the small committed subset:
//! `--small --no-sheets --styles ponytail,bob --out fixtures/synth`).

use hair_synth::{Style, SynthOptions, generate_with_bust, write_case};

/// Runs the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let mut out = crate::workspace_root().join("target/synth");
    let mut opts = SynthOptions::default();
    let mut styles: Vec<Style> = Style::ALL.to_vec();
    let mut sheets = true;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = it.next().ok_or("--out needs a directory")?.into(),
            "--small" => {
                let seed = opts.seed;
                opts = SynthOptions::small().with_seed(seed);
            }
            "--no-sheets" => sheets = false,
            "--extra" => {
                for style in Style::EXTRA {
                    if !styles.contains(&style) {
                        styles.push(style);
                    }
                }
            }
            "--seed" => {
                let s = it.next().ok_or("--seed needs a number")?;
                opts = opts.with_seed(s.parse().map_err(|e| format!("--seed {s}: {e}"))?);
            }
            "--styles" => {
                let list = it.next().ok_or("--styles needs a comma list")?;
                styles = list
                    .split(',')
                    .map(|n| Style::from_name(n).ok_or(format!("unknown style {n}")))
                    .collect::<Result<_, _>>()?;
            }
            other => return Err(format!("unknown option {other}; see xtask/src/fixtures.rs")),
        }
    }
    let bust =
        hair_synth::Bust::load(&opts.bust_dir, opts.collision_voxel).map_err(|e| e.to_string())?;
    let mut grooms = Vec::new();
    let mut inputs = Vec::new();
    let mut labels = Vec::new();
    for style in styles {
        let t = std::time::Instant::now();
        let case = generate_with_bust(style, &bust, &opts).map_err(|e| e.to_string())?;
        write_case(&out.join(style.name()), &case).map_err(|e| e.to_string())?;
        println!(
            "{}: {} strands, {} points, {} faces, {:.1} s",
            style.name(),
            case.groom.strand_count(),
            case.groom.point_count(),
            case.full.face_count(),
            t.elapsed().as_secs_f32()
        );
        if !sheets {
            continue;
        }
        for name in ["front", "left", "back", "top_left"] {
            if let Some(v) = case.views.iter().find(|v| v.view.name == name) {
                grooms.push(strand_picture(&bust, &case, &v.view.camera)?);
                inputs.push(v.render.clone());
                labels.push(format!("{} {name}", style.name()));
            }
        }
    }
    if !sheets {
        return Ok(());
    }
    let refs: Vec<&str> = labels.iter().map(String::as_str).collect();
    for (file, imgs) in [("grooms.png", &grooms), ("inputs.png", &inputs)] {
        let r: Vec<&image::RgbImage> = imgs.iter().collect();
        let sheet =
            hair_render::io::contact_sheet(&r, Some(&refs), 4).map_err(|e| e.to_string())?;
        hair_render::io::write_png_rgb8(&out.join(file), &sheet).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The GT strands, Kajiya–Kay shaded over the bare bust's grey render.
fn strand_picture(
    bust: &hair_synth::Bust,
    case: &hair_synth::SynthCase,
    cam: &hair_render::Camera,
) -> Result<image::RgbImage, String> {
    let (g, under) = hair_render::render_grey(
        &bust.mesh,
        cam,
        &hair_render::RasterOptions::default(),
        &hair_render::ShadeOptions::default(),
    )
    .map_err(|e| e.to_string())?;
    let s = hair_render::Strands::new(case.groom.points(), case.groom.offsets())
        .map_err(|e| e.to_string())?;
    let img = hair_render::rasterize_strands(
        &s,
        cam,
        Some(&g.depth),
        &hair_render::StrandOptions::default(),
    )
    .map_err(|e| e.to_string())?;
    img.composite_over(&under).map_err(|e| e.to_string())
}
