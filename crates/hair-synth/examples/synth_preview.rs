//! Generates the named styles (small options) into `target/synth_preview/` with a contact sheet.
use hair_synth::{Style, SynthOptions, generate_with_bust, write_case};
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let opts = SynthOptions::small();
    let bust = hair_synth::Bust::load(&opts.bust_dir, opts.collision_voxel)?;
    let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/synth_preview");
    for a in &args {
        let style = Style::from_name(a).ok_or("unknown style")?;
        let t = std::time::Instant::now();
        let case = generate_with_bust(style, &bust, &opts)?;
        println!(
            "{a}: {} strands {} points {} faces {:?}",
            case.groom.strand_count(),
            case.groom.point_count(),
            case.full.face_count(),
            t.elapsed()
        );
        write_case(&out.join(a), &case)?;
        let imgs: Vec<&image::RgbImage> = case
            .views
            .iter()
            .flat_map(|v| [&v.render, &v.gray, &v.parting, &v.constrained])
            .collect();
        let sheet = hair_render::io::contact_sheet(&imgs, None, 8)?;
        sheet.save(out.join(format!("{a}_sheet.png")))?;
    }
    Ok(())
}
