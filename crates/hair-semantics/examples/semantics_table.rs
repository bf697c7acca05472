//! Per-style accuracy table of the semantic stage against hair-synth ground truth, with
//! perfect overlays: per-vertex label accuracy (the tests' harness: Ω = full \ bust at 5 mm,
//! GT = nearest GT strand point within 1 cm), constrained-group count and the parting
//! Hausdorff distances.
//!
//! ```text
//! cargo run -p hair-semantics --example semantics_table [-- DIR]
//! ```
//!
//! `DIR` (default `target/synth`) holds one folder per style in the fixture layout, e.g. the
//! full-size cases written by `cargo xtask fixtures`; styles without a folder are skipped.
//! Prints a Markdown table.

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| common::fixtures().join("../target/synth"));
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
        let c = common::dir_case(&d, style.name());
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
}
