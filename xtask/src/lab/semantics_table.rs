//! `cargo xtask lab semantics-table`: per-style accuracy table of the semantic stage against
//! hair-synth ground truth, with perfect overlays.
//!
//! Columns: Ω's vertex count, the per-vertex label accuracy over all evaluated vertices and over
//! the hair ones (the accuracy tests' harness, `hair_testkit::semantics`: Ω = full \ bust at
//! 5 mm, GT = nearest GT strand point within 1 cm), the constrained-group count, the parting
//! count and the parting Hausdorff distances (fitted → GT, visible GT → fitted), and the stage's
//! time. Prints a Markdown table.
//!
//! `--dir` (default: the workspace's `target/synth`) holds one folder per style in the fixture
//! layout (`full.glb`, `gt.hair`, `gt.json`, `views/`), e.g. the full-size cases written by
//! `cargo xtask fixtures`; styles without a folder are skipped (with a note on stderr).
//!
//! Run (`cargo xtask lab semantics-table --help` lists the flags):
//!
//! ```text
//! cargo xtask lab semantics-table
//! cargo xtask lab semantics-table --dir fixtures/synth
//! ```

use std::path::PathBuf;
use std::time::Instant;

use hair_testkit::semantics;

/// Flags of `cargo xtask lab semantics-table`.
#[derive(clap::Args)]
pub struct Args {
    /// Folder of the case folders, one per style (default: the workspace's `target/synth`, where
    /// `cargo xtask fixtures` writes the full-size cases).
    #[arg(long)]
    dir: Option<PathBuf>,
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let dir = a
        .dir
        .unwrap_or_else(|| crate::workspace_root().join("target/synth"));
    if !dir.is_dir() {
        return Err(format!("--dir {}: not a folder", dir.display()));
    }
    println!(
        "| style | Ω vertices | accuracy | hair-only | groups | partings | fitted→GT | visible GT→fitted | time |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for style in hair_synth::Style::ALL {
        let d = dir.join(style.name());
        if !d.join("full.glb").is_file() {
            eprintln!("{}: no case in {}", style.name(), d.display());
            continue;
        }
        let c = semantics::dir_case(&d, style.name());
        let t = Instant::now();
        let out = c.run();
        let secs = t.elapsed().as_secs_f32();
        let acc = c.accuracy(&out.regions);
        let (a, b) = if c.gt_parting.is_some() && !out.partings.is_empty() {
            let (a, b) = c.parting_hausdorff(&out);
            (format!("{:.1} mm", a * 1e3), format!("{:.1} mm", b * 1e3))
        } else {
            ("–".into(), "–".into())
        };
        println!(
            "| {} | {} | {:.2}% | {:.2}% | {} | {} | {a} | {b} | {secs:.2} s |",
            style.name(),
            c.omega.vertex_count(),
            100.0 * acc.all(),
            100.0 * acc.hair(),
            out.group_count,
            out.partings.len(),
        );
    }
    Ok(())
}
