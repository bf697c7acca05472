//! The diffusion's ground-truth table: the volume field with perfect surface inputs (the setup
//! of the kit's diffusion accuracy tests, `hair_testkit::diffuse`), per style and Stage III /
//! Stage II variant, split by the GT region of the nearest strand point.
//!
//! ```text
//! cargo xtask lab diffuse-table --help
//! cargo xtask lab diffuse-table --size full --samples 10000 --styles bob,ponytail,bun
//! ```
//! `--size small`: the committed fixtures (ponytail, bob) or `SynthOptions::small()`
//! generations; `medium`: `SynthOptions::medium()` generations; `full`: the full-size cases under
//! `target/synth/<style>/` (written by `cargo xtask fixtures`). Prints a Markdown table of mean /
//! p90 oriented errors (degrees, with the scored node count, then the share more than 90° off:
//! the field's sign is wrong there) over the scored volume nodes: all,
//! loose, gathering, constrained, by both metrics of `hair_testkit::diffuse` (knn: 8 nearest GT
//! tangents; coarse: `Reference::coarse(p, GT_FIELD_RADIUS)`). `--diag` adds diagnostics on
//! stderr (see [`diag`]); `--gathered-variants` adds variants of the gathered scalp boundary's
//! parameters.
//!
//! Measured with `cargo xtask lab diffuse-sweep` (full-size cases, 10k nodes, sampler seed 0,
//! unit edge weights; mean/p90 °, all scored volume nodes; knn = 8 nearest GT tangents, coarse =
//! `Reference::coarse(p, GT_FIELD_RADIUS)`). "w_t 10" = `w_t` 10, gathered lift 10°, root
//! 20 mm; "w_t 1000" = `w_t` 1000, lift 5°, root 30 mm (the defaults of these three); "coil
//! reversed" = "w_t 1000" with `CoilWrap::Reverse`. All columns are on the same samples; another
//! sample set moves single cases by up to ~2° (curly 63 → 68):
//!
//! | style | w_t 10 knn | w_t 10 coarse | w_t 1000 knn | w_t 1000 coarse | coil reversed knn | coil reversed coarse |
//! |---|---|---|---|---|---|---|
//! | bob | 11.7/23.8 | 11.8/23.8 | 9.8/19.9 | 9.8/20.1 | = | = |
//! | ponytail | 14.1/34.2 | 11.3/27.6 | 13.2/32.7 | 10.3/26.1 | = | = |
//! | bun | 17.9/41.3 | 15.1/36.0 | 16.9/39.0 | **14.1/33.7** | 22.9/46.5 | 20.5/41.5 |
//! | long_straight | 10.0/24.3 | 10.0/24.6 | 8.2/20.0 | 8.1/19.9 | = | = |
//! | half_up | 7.8/18.5 | 7.2/17.0 | 6.7/16.5 | 6.0/14.9 | = | = |
//! | short_crop | 12.1/25.0 | 11.6/24.4 | 10.5/20.4 | 9.7/19.1 | = | = |
//! | wavy | 19.4/34.5 | 19.1/33.8 | 15.9/30.2 | 15.5/29.1 | = | = |
//! | curly | 68.4/134.4 | 67.7/134.1 | 69.1/136.9 | 68.3/136.4 | = | = |
//!
//! Seeds 1 and 2 agree within 0.3° (bun w_t 1000 17.1–17.2/38.5–39.3 knn, 14.3/33.7–33.8
//! coarse; wavy 16.1/30.0–30.2 knn, 15.5–15.6/29.1–29.3 coarse).

use std::time::Instant;

use hair_diffuse::{CoilWrap, DiffusionOptions, ScalpBoundary};
use hair_synth::{Style, SynthOptions};
use hair_testkit::diffuse::{Ablation, Case, Errors, Metric, Setup};

/// The GT case's size and the sample graph's node count (shared by the diffusion experiments).
#[derive(clap::Args)]
pub struct GtFlags {
    /// The size of the GT cases.
    #[arg(long, value_enum, default_value_t = Size::Medium)]
    pub size: Size,
    /// Target node count of the sample graph (surface + volume nodes).
    #[arg(long, default_value_t = 10_000)]
    pub samples: usize,
}

/// Flags.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    gt: GtFlags,
    /// Styles, comma-separated (hair-synth style names).
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = style,
        default_value = "bob,ponytail,bun,long_straight"
    )]
    styles: Vec<Style>,
    /// Diagnostics on stderr: the scalp shell's thickness and, per variant, the error by height
    /// above the scalp and an error histogram.
    #[arg(long)]
    diag: bool,
    /// Adds variants of the gathered scalp boundary's parameters (lift, hairline rim, root
    /// length).
    #[arg(long)]
    gathered_variants: bool,
}

/// The size of the GT cases (`--size`), shared by the diffusion experiments.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum Size {
    /// Committed fixtures (ponytail, bob) or `SynthOptions::small()` generations.
    Small,
    /// `SynthOptions::medium()` generations.
    Medium,
    /// The full-size cases under `target/synth/<style>/` (`cargo xtask fixtures`).
    Full,
}

impl Size {
    /// The preset's name as printed in the tables.
    pub(super) fn name(self) -> &'static str {
        match self {
            Size::Small => "small",
            Size::Medium => "medium",
            Size::Full => "full",
        }
    }
}

/// A hair-synth style by name (a `value_parser` of the style flags).
pub(super) fn style(name: &str) -> Result<Style, String> {
    Style::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Style::EVERY.iter().map(|s| s.name()).collect();
        format!("unknown style {name:?} (one of {})", names.join(", "))
    })
}

/// The diffusion's GT case of `style` at `size`.
pub(super) fn case(size: Size, style: Style) -> Result<Case, String> {
    let name = style.name();
    Ok(match size {
        Size::Small if matches!(style, Style::Ponytail | Style::Bob) => Case::fixture(name),
        Size::Small => Case::generated(style),
        Size::Medium => Case::generated_with(style, &SynthOptions::medium()),
        Size::Full => {
            let dir = crate::workspace_root().join("target/synth").join(name);
            if !dir.join("gt.hair").is_file() {
                return Err(format!(
                    "--size full: no case at {} (run `cargo xtask fixtures`)",
                    dir.display()
                ));
            }
            Case::from_dir(name, &dir)
        }
    })
}

fn variants(gathered: bool) -> Vec<(&'static str, DiffusionOptions)> {
    let mut paper = DiffusionOptions::default().with_scalp_boundary(ScalpBoundary::Normal);
    paper.w_surface = 10.0; // the paper's w_t (ours is 1000)
    let mut soft = paper.clone();
    soft.w_surface = 100.0;
    soft.w_scalp = 1.0;
    let mut out = vec![
        ("paper (scalp normal, w_t 10)", paper),
        ("w_t 100, w_n 1", soft),
        ("default (gathered scalp)", DiffusionOptions::default()),
        (
            "default, coil wrap reversed",
            DiffusionOptions::default().with_coil_wrap(CoilWrap::Reverse),
        ),
    ];
    if gathered {
        // Sensitivity of the gathered boundary to its parameters.
        for (label, lift_deg, hairline_rim, root_length) in [
            ("lift 10°, rim 8 mm, root 20 mm", 10.0, 0.008, 0.02),
            ("lift 10°, rim 10 mm, root 30 mm", 10.0, 0.010, 0.03),
            ("lift 5°, rim 10 mm, root 20 mm", 5.0, 0.010, 0.02),
            ("lift 15°, rim 10 mm, root 20 mm", 15.0, 0.010, 0.02),
        ] {
            out.push((
                label,
                DiffusionOptions::default().with_scalp_boundary(ScalpBoundary::Gathered {
                    lift_deg,
                    hairline_rim,
                    root_length,
                }),
            ));
        }
    }
    out
}

fn cell(e: &Errors) -> String {
    if e.samples == 0 {
        "–".into()
    } else {
        format!(
            "{:.1}/{:.1} ({}) {:.1}%",
            e.mean,
            e.p90,
            e.samples,
            100.0 * e.reversed
        )
    }
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    println!(
        "preset {}, {} nodes; cells: mean/p90 ° (scored nodes) share > 90° (wrong sign)\n",
        a.gt.size.name(),
        a.gt.samples
    );
    println!("| style | variant | metric | all | loose | gathering | constrained |");
    println!("|---|---|---|---|---|---|---|");
    let variants = variants(a.gathered_variants);
    for &style in &a.styles {
        let name = style.name();
        let t = Instant::now();
        let case = case(a.gt.size, style)?;
        let setup = Setup::with_samples(&case, a.gt.samples);
        eprintln!(
            "{name}: case + setup {:.1} s, radius {:.1} mm",
            t.elapsed().as_secs_f32(),
            setup.nodes.radius * 1e3
        );
        if a.diag {
            diag(&setup, &variants);
        }
        for (label, opts) in &variants {
            let scores = setup.scored(Ablation::None, opts, None);
            for (metric, mname) in [(Metric::Knn, "knn"), (Metric::Coarse, "coarse")] {
                let (all, parts) = scores.by_region(metric);
                println!(
                    "| {name} | {label} | {mname} | {} | {} | {} | {} |",
                    cell(&all),
                    cell(&parts[0]),
                    cell(&parts[1]),
                    cell(&parts[2])
                );
            }
        }
    }
    Ok(())
}

/// Diagnostics (`--diag`, printed to stderr): distance from each scalp node to the nearest
/// non-scalp surface node (shell thickness), and per variant the mean error by height above the
/// scalp (5 mm bins) and an error histogram (30° bins).
fn diag(setup: &Setup, variants: &[(&'static str, DiffusionOptions)]) {
    use glam::Vec3;
    use hair_diffuse::Region;
    let g = setup.graph(true, true);
    let m = g.surface_count();
    let pos = g.positions();
    let inp = &setup.nodes.inputs;
    let scalp: Vec<usize> = (0..m)
        .filter(|&i| inp.regions[i] == Region::Scalp)
        .collect();
    let outer: Vec<usize> = (0..m)
        .filter(|&i| inp.regions[i] != Region::Scalp)
        .collect();
    let near = |p: Vec3, set: &[usize]| {
        set.iter()
            .map(|&j| pos[j].distance(p))
            .fold(f32::INFINITY, f32::min)
    };
    let mut h: Vec<f32> = scalp.iter().map(|&i| near(pos[i], &outer)).collect();
    h.sort_by(f32::total_cmp);
    let q = |v: &[f32], f: f32| v[((v.len() as f32 * f) as usize).min(v.len() - 1)];
    eprintln!(
        "scalp nodes {}: thickness h quantiles 10/50/90%: {:.1} {:.1} {:.1} mm",
        h.len(),
        q(&h, 0.1) * 1e3,
        q(&h, 0.5) * 1e3,
        q(&h, 0.9) * 1e3
    );
    for (label, o) in variants {
        let (_, f) = setup.run_with(Ablation::None, o);
        let mut hist = [0usize; 6];
        let mut bins = [(0.0f64, 0usize); 6];
        for i in m..g.len() {
            let Some(t) = setup.gt.orientation_at(pos[i]) else {
                continue;
            };
            let d = near(pos[i], &scalp);
            let b = ((d / 0.005) as usize).min(5);
            let e = f64::from(f[i].dot(t).clamp(-1.0, 1.0)).acos().to_degrees();
            hist[((e / 30.0) as usize).min(5)] += 1;
            bins[b].0 += e;
            bins[b].1 += 1;
        }
        let s: Vec<String> = bins
            .iter()
            .map(|(e, n)| format!("{:.0}°({n})", e / (*n).max(1) as f64))
            .collect();
        eprintln!(
            "{label}: error by height above scalp, 5 mm bins: {}",
            s.join(" ")
        );
        eprintln!("{label}: error histogram, 30° bins: {hist:?}");
    }
}
