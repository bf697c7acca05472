//! Accuracy tables of the direction field on hair-synth ground truth, per style × cue.
//!
//! Data (`--data`): `small` / `medium` (generated with `SynthOptions::small()` /
//! `SynthOptions::medium()`, degraded sets from `hair_synth::render::degraded_sets`) or `full`
//! (the case folders `target/synth/<style>/` written by `cargo xtask synth`: `full.glb`, `gt.*`,
//! `views/`, `degraded/<kind>/`, read as the pipeline reads them).
//!
//! Metrics (see `tests/common` `Score`): `plane` = mean unoriented angle between the vertex
//! direction and the nearest GT tangent projected onto the vertex's tangent plane, over the
//! observed vertices whose nearest GT point is within `OUTER_DISTANCE` (5 mm, the outer layer);
//! `raw` = the angle to the GT tangent as it is, over all observed vertices (the issue's
//! literal metric); `coarse` = the plane angle to the coarse-grained GT (`Reference::coarse` at
//! `GT_FIELD_RADIUS` 5 mm, its oriented mean sign-folded) over the outer layer; `coarse-dir` the
//! same with the coarse GT's principal direction. Four tables: `plane`, `coarse`,
//! `coarse-dir`, `raw`.
//!
//! Cues: `oracle` (GT tangents projected into each view, lifted and aggregated like guidance:
//! the floor of lifting + aggregation + metric), `gray` (perfect LMM-style guidance, structure
//! tensor), `blur_noise` / `wrong_orientation` / `missing_view` (the degraded gray sets), `dog`
//! (difference of Gaussians + local contrast of the untextured render), `curvature` (minimum
//! principal curvature direction of Ω); `--gabor` adds `gray-gabor`.
//!
//! Lifting options (default [`LiftOptions::default`]): `--incidence P`, `--robust N`,
//! `--scale S`, `--pooled` (no view balancing);
//! structure tensor kernel: `--kernel K` (a fixed K px; default: 19 px at 256² scaled with the
//! view width, 29 px at 384², 39 px at 512²). `--sweep K1,K2,..`: per fixed kernel size one line
//! per style with the gray and degraded cues' plane/coarse/raw means.
//!
//! Run: `cargo run --release -p hair-field --example field_table -- --data medium [style ...]`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::PathBuf;
use std::time::Instant;

use common::{CaseInputs, Prep, Score, cue_fields, field_from_images};
use hair_field::{GaborOptions, LiftOptions, OrientationMethod, OrientationOptions};
use hair_synth::{Style, SynthOptions};

fn main() {
    let mut data = "medium".to_string();
    let mut gabor = false;
    let mut styles = Vec::new();
    let mut st = OrientationOptions::default();
    let mut lift = LiftOptions::default();
    let mut sweep: Vec<usize> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--data" => data = args.next().expect("--data small|medium|full"),
            "--gabor" => gabor = true,
            "--incidence" => {
                lift = lift.with_incidence_power(args.next().expect("p").parse().expect("p"))
            }
            "--robust" => {
                lift = lift.with_robust_iterations(args.next().expect("n").parse().expect("n"))
            }
            "--kernel" => {
                st = st.with_structure_tensor(
                    hair_field::StructureTensorOptions::default()
                        .with_kernel_size(args.next().expect("k").parse().expect("k")),
                )
            }
            "--n0" => {
                lift = lift.with_view_saturation(args.next().expect("n0").parse().expect("n0"))
            }
            "--sweep" => {
                sweep = args
                    .next()
                    .expect("--sweep K1,K2,...")
                    .split(',')
                    .map(|k| k.parse().expect("kernel size"))
                    .collect()
            }
            "--pooled" => lift = lift.with_balance_views(false),
            "--scale" => lift = lift.with_robust_scale(args.next().expect("s").parse().expect("s")),
            s => styles.push(Style::from_name(s).unwrap_or_else(|| panic!("unknown style {s}"))),
        }
    }
    if styles.is_empty() {
        styles = Style::ALL.to_vec();
    }
    let mut rows: Vec<(String, Vec<(&'static str, Score)>)> = Vec::new();
    for style in styles {
        let t0 = Instant::now();
        let c: CaseInputs = match data.as_str() {
            "small" | "medium" => {
                let o = if data == "small" {
                    SynthOptions::small()
                } else {
                    SynthOptions::medium()
                };
                common::generated_inputs(&hair_synth::generate(style, &o).expect("generate"))
            }
            "full" => {
                let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                    .join("../../target/synth")
                    .join(style.name());
                common::folder_inputs(&dir)
            }
            d => panic!("unknown --data {d}"),
        };
        let t_in = t0.elapsed().as_secs_f64();
        if !sweep.is_empty() {
            sweep_kernels(style.name(), &data, &c, &st, &lift, &sweep);
            continue;
        }
        let mut cells: Vec<(&'static str, Score)> = cue_fields(&c, &st, &lift)
            .into_iter()
            .map(|(k, f)| (k, c.score(&f)))
            .collect();
        if gabor {
            let g = OrientationOptions::default()
                .with_method(OrientationMethod::Gabor)
                .with_gabor(GaborOptions::default());
            let f = field_from_images(&c.scene, &c.rendered, &c.gray, Prep::Direct, &g);
            cells.push(("gray-gabor", c.score(&f)));
        }
        let g = cells[1].1;
        eprintln!(
            "{} ({data}): {} vertices, {} observed, {} in the outer layer; inputs {t_in:.1} s, total {:.1} s",
            style.name(),
            g.vertices,
            g.observed,
            g.outer,
            t0.elapsed().as_secs_f64()
        );
        for (k, s) in &cells {
            eprintln!(
                "  {k:>17}: plane(outer) {:.2}°  coarse {:.2}°  coarse-dir {:.2}°  raw(outer) {:.2}°  plane(all) {:.2}°  raw(all) {:.2}° (median {:.2}°)",
                s.outer_plane_deg,
                s.coarse_deg,
                s.coarse_dir_deg,
                s.outer_raw_deg,
                s.plane_mean_deg,
                s.mean_deg,
                s.median_deg
            );
        }
        rows.push((style.name().to_string(), cells));
    }
    let Some((_, first)) = rows.first() else {
        return;
    };
    let header: Vec<&str> = first.iter().map(|(k, _)| *k).collect();
    for (title, pick) in [
        (
            "plane (outer layer, GT ≤ 5 mm)",
            (|s: &Score| s.outer_plane_deg) as fn(&Score) -> f64,
        ),
        (
            "coarse (GT averaged over 5 mm, oriented mean; outer layer)",
            |s: &Score| s.coarse_deg,
        ),
        (
            "coarse-dir (GT averaged over 5 mm, principal direction; outer layer)",
            |s: &Score| s.coarse_dir_deg,
        ),
        ("raw (all observed)", |s: &Score| s.mean_deg),
    ] {
        println!("\n{data}: {title}, degrees\n");
        println!("| style | {} | observed | outer |", header.join(" | "));
        println!("|---|{}---|---|", "---|".repeat(header.len()));
        for (name, cells) in &rows {
            let v: Vec<String> = cells
                .iter()
                .map(|(_, s)| format!("{:.1}", pick(s)))
                .collect();
            let g = cells[1].1;
            println!(
                "| {name} | {} | {}/{} | {} |",
                v.join(" | "),
                g.observed,
                g.vertices,
                g.outer
            );
        }
    }
}

/// `--sweep`: per kernel size, the gray and degraded cues' scores (both metrics), one line per
/// (style, kernel): `sweep <style> <data> k <K>: <cue> plane/raw ...`.
fn sweep_kernels(
    name: &str,
    data: &str,
    c: &CaseInputs,
    base: &OrientationOptions,
    lift: &LiftOptions,
    kernels: &[usize],
) {
    for &k in kernels {
        let st = base.clone().with_structure_tensor(
            hair_field::StructureTensorOptions::default().with_kernel_size(k),
        );
        let mut sets: Vec<(&str, &common::Images)> = vec![("gray", &c.gray)];
        for (kind, imgs) in &c.degraded {
            sets.push((kind, imgs));
        }
        let cells: Vec<String> = sets
            .iter()
            .map(|(kind, imgs)| {
                let f = common::field_from_images_with(
                    &c.scene,
                    &c.rendered,
                    imgs,
                    Prep::Direct,
                    &st,
                    lift,
                );
                let s = c.score(&f);
                format!(
                    "{kind} {:.2}/{:.2}/{:.2}",
                    s.outer_plane_deg, s.coarse_deg, s.mean_deg
                )
            })
            .collect();
        println!(
            "sweep {name} {data} k {k} (plane/coarse/raw): {}",
            cells.join("  ")
        );
    }
}
