//! `cargo xtask lab <name> [flags]`: the research sweeps behind the numbers in
//! `docs/decisions/` and `docs/benchmark.md`. Each experiment is a subcommand with its flags and
//! their help (`cargo xtask lab <name> --help`); they build their cases with the test kit
//! (`hair-testkit`), print tables and write nothing unless a flag names a file.
//!
//! Build them in release: `cargo xtask` runs the xtask binary of the `release` profile (see
//! `.cargo/config.toml`).

use clap::{Parser, Subcommand};

mod cards_table;
mod diffuse_coil;
mod diffuse_slice;
mod diffuse_sweep;
mod diffuse_table;
mod field_diag;
mod field_table;
mod render_cpu_time;
mod semantics_table;
mod synth_timing;
mod trace_diag;
mod trace_loops;
mod trace_stops;

/// The experiments.
#[derive(Parser)]
#[command(
    name = "cargo xtask lab",
    about = "Research sweeps over the stages (see xtask/src/lab/)"
)]
struct Lab {
    #[command(subcommand)]
    experiment: Experiment,
}

#[derive(Subcommand)]
enum Experiment {
    /// The textured-render cue on the hair-card proxies: field error per proxy and estimator.
    CardsTable(cards_table::Args),
    /// Stage II's signs and the volume error on the bun's coil, by region, distance and height.
    DiffuseCoil(diffuse_coil::Args),
    /// A slice of the ponytail's volume field against the GT (PNG) and the field as a PLY.
    DiffuseSlice(diffuse_slice::Args),
    /// Diffusion option variants scored against the GT with perfect surface inputs.
    DiffuseSweep(diffuse_sweep::Args),
    /// The diffusion's GT table per style and variant, by GT region (knn and coarse metrics).
    DiffuseTable(diffuse_table::Args),
    /// Where the surface direction field's error comes from, per view and vertex class.
    FieldDiag(field_diag::Args),
    /// The surface direction field's error per style, cue and degraded guidance set.
    FieldTable(field_table::Args),
    /// Wall time per run of a rasteriser workload (strands, mesh raster, shading), for CPU time.
    RenderCpuTime(render_cpu_time::Args),
    /// The semantic stage's accuracy table per style on hair-synth case folders.
    SemanticsTable(semantics_table::Args),
    /// Time hair-synth takes to generate each style (small or full size).
    SynthTiming(synth_timing::Args),
    /// The GT field traced against the GT groom: F1, coverage, recall/precision by arc length.
    TraceDiag(trace_diag::Args),
    /// Strands of a `.hair` groom that turn back on themselves: how many, how long, where.
    TraceLoops(trace_loops::Args),
    /// Why and where strands traced on a GT field stop, with F1, coverage and trace time.
    TraceStops(trace_stops::Args),
}

/// Runs `cargo xtask lab …` (`args`: what follows `lab`).
pub fn run(args: &[String]) -> Result<(), String> {
    let lab = match Lab::try_parse_from(
        std::iter::once("cargo xtask lab".to_string()).chain(args.iter().cloned()),
    ) {
        Ok(l) => l,
        Err(e) if !e.use_stderr() => {
            // --help / --version
            print!("{e}");
            return Ok(());
        }
        Err(e) => return Err(e.to_string()),
    };
    match lab.experiment {
        Experiment::CardsTable(a) => cards_table::run(a),
        Experiment::DiffuseCoil(a) => diffuse_coil::run(a),
        Experiment::DiffuseSlice(a) => diffuse_slice::run(a),
        Experiment::DiffuseSweep(a) => diffuse_sweep::run(a),
        Experiment::DiffuseTable(a) => diffuse_table::run(a),
        Experiment::FieldDiag(a) => field_diag::run(a),
        Experiment::FieldTable(a) => field_table::run(a),
        Experiment::RenderCpuTime(a) => render_cpu_time::run(a),
        Experiment::SemanticsTable(a) => semantics_table::run(a),
        Experiment::SynthTiming(a) => synth_timing::run(a),
        Experiment::TraceDiag(a) => trace_diag::run(a),
        Experiment::TraceLoops(a) => trace_loops::run(a),
        Experiment::TraceStops(a) => trace_stops::run(a),
    }
}
