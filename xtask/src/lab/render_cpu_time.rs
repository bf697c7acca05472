//! `cargo xtask lab render-cpu-time`: runs one hair-render workload `--runs` times and prints
//! the mean wall time per run (stderr), for `perf stat`-style CPU-time measurement on a busy
//! machine (run it under `perf stat` or `/usr/bin/time` and read the CPU time).
//!
//! Workloads (procedural scenes of `hair_render::procedural`):
//! - `strands`: 50 000 strands × 100 points on a grooved head rasterised in the front view, with
//!   the head's depth as the occluder;
//! - `raster`: a grooved head (501 × 1000 grid, 36 grooves) rasterised in the six standard views;
//! - `shade`: the same, and grey-shaded.
//!
//! Run (`cargo xtask lab render-cpu-time --help` lists the flags):
//!
//! ```text
//! perf stat cargo xtask lab render-cpu-time --workload strands --runs 10
//! ```

use hair_render::procedural::{grooved_head, strands_on_head};
use hair_render::{
    RasterOptions, ShadeOptions, StrandOptions, Strands, ViewOptions, rasterize, rasterize_strands,
    shade_grey, standard_views,
};

/// A workload.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Workload {
    /// The strand rasteriser: 50 000 strands in the front view.
    Strands,
    /// The mesh rasteriser: six views of a grooved head.
    Raster,
    /// The mesh rasteriser and the grey shading: six views of a grooved head.
    Shade,
}

/// Flags of `cargo xtask lab render-cpu-time`.
#[derive(clap::Args)]
pub struct Args {
    /// The workload to time.
    #[arg(long, value_enum, default_value = "strands")]
    workload: Workload,
    /// How many times to run it.
    #[arg(long, default_value_t = 1)]
    runs: usize,
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let n = a.runs;
    let raster = RasterOptions::default();
    let err = |e: hair_render::RenderError| e.to_string();
    match a.workload {
        Workload::Strands => {
            let head = grooved_head(200, 400, 0, 0.0);
            let (lo, hi) = head.bounding_box();
            let front = standard_views(lo, hi, &ViewOptions::default())
                .map_err(err)?
                .swap_remove(0);
            let occ = rasterize(&head, &front.camera, &raster).map_err(err)?.depth;
            let (p, o) = strands_on_head(50_000, 100, 7);
            let s = Strands::new(&p, &o).map_err(err)?;
            let t = std::time::Instant::now();
            for _ in 0..n {
                std::hint::black_box(
                    rasterize_strands(&s, &front.camera, Some(&occ), &StrandOptions::default())
                        .map_err(err)?,
                );
            }
            eprintln!(
                "strands: {:.3} s wall per run",
                t.elapsed().as_secs_f64() / n.max(1) as f64
            );
        }
        Workload::Raster | Workload::Shade => {
            let what = if a.workload == Workload::Shade {
                "shade"
            } else {
                "raster"
            };
            let mesh = grooved_head(501, 1000, 36, 0.04);
            let (lo, hi) = mesh.bounding_box();
            let views = standard_views(lo, hi, &ViewOptions::default()).map_err(err)?;
            let t = std::time::Instant::now();
            for _ in 0..n {
                for v in &views {
                    let g = rasterize(&mesh, &v.camera, &raster).map_err(err)?;
                    if a.workload == Workload::Shade {
                        std::hint::black_box(
                            shade_grey(&mesh, &v.camera, &g, &ShadeOptions::default())
                                .map_err(err)?,
                        );
                    }
                    std::hint::black_box(g);
                }
            }
            eprintln!(
                "six views {what}: {:.3} s wall per run",
                t.elapsed().as_secs_f64() / n.max(1) as f64
            );
        }
    }
    Ok(())
}
