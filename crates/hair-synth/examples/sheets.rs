//! Contact sheets of every style (or the named ones): per style one sheet with four views
//! (front, left, back, top_left) in three rows: the GT strands over the bust, the grey render of
//! `full.glb`, and `gray.png`. Usage:
//! `cargo run -p hair-synth --example sheets -- OUT_DIR [STRANDS] [style ...]`.
use hair_render::{RasterOptions, ShadeOptions, StrandOptions, Strands};
use hair_synth::{Style, SynthOptions, generate_with_bust};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = std::path::PathBuf::from(args.first().ok_or("OUT_DIR")?);
    let strands: usize = args.get(1).map_or(Ok(4000), |s| s.parse())?;
    let styles: Vec<Style> = if args.len() > 2 {
        args[2..]
            .iter()
            .map(|a| Style::from_name(a).ok_or("unknown style"))
            .collect::<Result<_, _>>()?
    } else {
        Style::ALL.to_vec()
    };
    std::fs::create_dir_all(&out)?;
    let opts = SynthOptions::small()
        .with_strands(strands)
        .with_view_size(320);
    let bust = hair_synth::Bust::load(&opts.bust_dir, opts.collision_voxel)?;
    for style in styles {
        let t = std::time::Instant::now();
        let case = generate_with_bust(style, &bust, &opts)?;
        println!(
            "{}: {} strands {} points {} faces {:.2} s",
            style.name(),
            case.groom.strand_count(),
            case.groom.point_count(),
            case.full.face_count(),
            t.elapsed().as_secs_f32()
        );
        let s = Strands::new(case.groom.points(), case.groom.offsets())?;
        let names = ["front", "left", "back", "top_left"];
        let mut rows: [Vec<image::RgbImage>; 3] = Default::default();
        for name in names {
            let v = case
                .views
                .iter()
                .find(|v| v.view.name == name)
                .ok_or("view")?;
            let cam = &v.view.camera;
            let (g, under) = hair_render::render_grey(
                &bust.mesh,
                cam,
                &RasterOptions::default(),
                &ShadeOptions::default(),
            )?;
            let img =
                hair_render::rasterize_strands(&s, cam, Some(&g.depth), &StrandOptions::default())?;
            rows[0].push(img.composite_over(&under)?);
            rows[1].push(v.render.clone());
            rows[2].push(v.gray.clone());
        }
        let all: Vec<&image::RgbImage> = rows.iter().flatten().collect();
        let labels: Vec<String> = ["GT", "full.glb", "gray"]
            .iter()
            .flat_map(|r| {
                names
                    .iter()
                    .map(move |n| format!("{} {r} {n}", style.name()))
            })
            .collect();
        let lr: Vec<&str> = labels.iter().map(String::as_str).collect();
        let sheet = hair_render::io::contact_sheet(&all, Some(&lr), 4)?;
        hair_render::io::write_png_rgb8(&out.join(format!("{}.png", style.name())), &sheet)?;
    }
    Ok(())
}
