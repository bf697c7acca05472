//! The accuracy targets on hair-synth's `SynthOptions::medium()` cases (6000 strands, 5 mm
//! envelope voxels, 384² views): denser than the committed small fixtures, so that the parting
//! overlays are drawn dotted where the parting is only partly visible and the half-up's
//! gathered/loose boundary is resolved.

use hair_testkit::semantics as common;
use std::sync::OnceLock;

use common::{GtCase, generated_case_with};
use hair_semantics::{Region, SemanticsOptions};
use hair_synth::{Style, SynthOptions};

fn case(style: Style) -> &'static GtCase {
    static CASES: [OnceLock<GtCase>; 3] = [const { OnceLock::new() }; 3];
    let k = match style {
        Style::HalfUp => 0,
        Style::Bob => 1,
        Style::Bun => 2,
        _ => unreachable!("no medium case for {style:?}"),
    };
    CASES[k].get_or_init(|| generated_case_with(style, &SynthOptions::medium()))
}

/// Half-up (measured 98.58%): the below-the-tie rule finds the boundary between the gathered
/// top and the loose rest; one constrained group; the gathering sits above the loose hair.
#[test]
fn medium_half_up_perfect_and_degraded() {
    let c = case(Style::HalfUp);
    let out = c.run();
    let acc = c.accuracy(&out.regions);
    eprintln!("medium half_up perfect: {acc}");
    assert_eq!(out.group_count, 1, "{:?}", out.diagnostics);
    assert!(acc.all() >= 0.95, "{acc}");
    let p = c.omega.positions();
    let mean_y = |want: fn(&Region) -> bool| {
        let ys: Vec<f32> = (0..p.len())
            .filter(|&v| want(&out.regions[v]) && p[v].z < 0.0)
            .map(|v| p[v].y)
            .collect();
        ys.iter().sum::<f32>() / ys.len().max(1) as f32
    };
    let (g, l) = (
        mean_y(|r| matches!(r, Region::Gathering { .. })),
        mean_y(|r| *r == Region::Loose),
    );
    assert!(g > l + 0.05, "back gathering mean y {g} vs loose {l}");
    for (kind, set) in &c.degraded {
        let out = c.run_with(set, &SemanticsOptions::default());
        let acc = c.accuracy(&out.regions);
        eprintln!("medium half_up {kind}: {acc}");
        assert_eq!(out.group_count, 1, "{kind}");
        assert!(acc.all() >= 0.90, "{kind}: {acc}");
    }
}

/// Bob (measured 100%; parting 0.6 / 1.8 mm): the medium overlays draw the parting dotted in
/// the top views; the whole visible GT curve is within 1 cm of the fitted one.
#[test]
fn medium_bob_perfect_and_parting() {
    let c = case(Style::Bob);
    let out = c.run();
    let acc = c.accuracy(&out.regions);
    eprintln!("medium bob perfect: {acc}");
    assert_eq!(out.group_count, 0);
    assert!(acc.all() >= 0.95, "{acc}");
    assert_eq!(out.partings.len(), 1, "{:?}", out.diagnostics);
    let (a, b) = c.parting_hausdorff(&out);
    eprintln!("medium bob parting: fitted→GT {a:.4} m, visible GT→fitted {b:.4} m");
    assert!(a < 0.01 && b < 0.01, "{a} {b}");
}

/// Bun (measured 99.44%): one constrained group, accuracy ≥ 95%.
#[test]
fn medium_bun_perfect() {
    let c = case(Style::Bun);
    let out = c.run();
    let acc = c.accuracy(&out.regions);
    eprintln!("medium bun perfect: {acc}");
    assert_eq!(out.group_count, 1, "{:?}", out.diagnostics);
    assert!(acc.all() >= 0.95, "{acc}");
}
