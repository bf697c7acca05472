//! Times `generate(style, &SynthOptions::small())` (or the default full size with `--full`) for
//! every style, in whatever profile it is built with. Usage:
//! `cargo run -p hair-synth --example timing [-- --full]`.
use hair_synth::{Style, SynthOptions, generate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let full = std::env::args().any(|a| a == "--full");
    let opts = if full {
        SynthOptions::default()
    } else {
        SynthOptions::small()
    };
    for style in Style::ALL {
        let t = std::time::Instant::now();
        let case = generate(style, &opts)?;
        println!(
            "{:14} {:6} strands {:8} points {:8} faces {:6.2} s",
            style.name(),
            case.groom.strand_count(),
            case.groom.point_count(),
            case.full.face_count(),
            t.elapsed().as_secs_f32()
        );
    }
    Ok(())
}
