//! `cargo xtask lab synth-timing`: the time hair-synth takes to generate each benchmark style
//! (`hair_synth::generate` for every style of `Style::ALL`, the whole case: strands, envelope,
//! `full` mesh, views), with the case's strand, point and face counts. `SynthOptions::small()`
//! by default (the committed fixtures' size), the full size of `cargo xtask fixtures`
//! (`SynthOptions::default()`) with `--full`.
//!
//! Run (`cargo xtask lab synth-timing --help` lists the flags; `cargo xtask` builds in release):
//!
//! ```text
//! cargo xtask lab synth-timing --full
//! ```

use hair_synth::{Style, SynthOptions, generate};

/// Flags of `cargo xtask lab synth-timing`.
#[derive(clap::Args)]
pub struct Args {
    /// Time the full-size cases (`SynthOptions::default()`) instead of the small ones
    /// (`SynthOptions::small()`).
    #[arg(long)]
    full: bool,
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let opts = if a.full {
        SynthOptions::default()
    } else {
        SynthOptions::small()
    };
    for style in Style::ALL {
        let t = std::time::Instant::now();
        let case = generate(style, &opts).map_err(|e| format!("generate {}: {e}", style.name()))?;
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
