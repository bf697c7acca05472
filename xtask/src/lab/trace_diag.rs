//! How well tracing the GT orientation field of a hair-synth case reproduces the GT groom (the
//! kit's trace accuracy tests, `hair_testkit::trace`), with knobs the tests do not have.
//!
//! ```text
//! cargo xtask lab trace-diag --help
//! cargo xtask lab trace-diag --style ponytail --mode trace --scalp gt --no-bust
//! ```
//! `--mode trace` (default) scores a traced groom and prints precision/recall per 2 cm of arc
//! length; `ceiling` scores two generated GT instances (seeds 8 and 9 against the GT) against
//! each other (the density limit of F1); `vs` compares the committed `gt.hair` with a freshly
//! generated one (2000 and 10 000 strands). Everything is printed on stderr.
//!
//! Per style: Ω = `full.glb \ bust` ([`hair_align::subtract_bust`], `--voxel`); volume samples
//! are Poisson samples inside Ω, each carrying the GT oriented tangent there (here: the
//! distance-weighted mean of the [`trace::K`] nearest tangents of the GT groom resampled at 1 mm,
//! sign-aligned to the nearest one, root → tip); scalp samples are Poisson samples of the bust's
//! scalp patch carrying its outward normal (`--scalp`). The tracer then grows as many strands as
//! the GT has (fixed seed) and the result is scored against the GT groom: F1 at (3 mm, 30°) on
//! both grooms resampled every 1 mm, the volume coverage (fraction of volume samples with a
//! traced point within `r`) and the strands' direction (hair-eval's oriented strand error:
//! reversed %, overall and per arc-length third; `--blend` picks the tracer's blend).

use glam::Vec3;
use hair_align::SubtractOptions;
use hair_eval::{OrientedPoints, Threshold, precision_recall_f1};
use hair_groom::Groom;
use hair_synth::{Style, SynthOptions};
use hair_testkit::trace::{self, Case, FieldOptions, Setup};
use kiddo::{ImmutableKdTree, SquaredEuclidean};

use super::diffuse_table::style;
use super::trace_stops::Knobs;

/// The GT strand count that means "the committed fixture" (`--gt-strands`).
const COMMITTED: usize = 2000;

/// Flags.
#[derive(clap::Args)]
pub struct Args {
    /// The style (a hair-synth style name; its committed fixture `fixtures/synth/<style>/`).
    #[arg(long, value_parser = style, default_value = "ponytail")]
    style: Style,
    /// What to measure: `trace` (score a traced groom, precision/recall per 2 cm of arc),
    /// `ceiling` (two generated GT instances, seeds 8 and 9, against the GT) or `vs` (the
    /// committed GT against freshly generated ones).
    #[arg(long, value_enum, default_value_t = Mode::Trace)]
    mode: Mode,
    /// Voxel of the subtraction grid (metres).
    #[arg(long, default_value_t = 0.004)]
    voxel: f32,
    /// No bust: the tracer's domain has no obstacle.
    #[arg(long)]
    no_bust: bool,
    /// GT strands: 2000 keeps the committed fixture's GT (and surface); any other count
    /// generates a `SynthOptions::small()` GT of that many strands (with its envelope). Also
    /// the strand count of the generated instances of `--mode ceiling` and of `--generate`.
    #[arg(long, default_value_t = COMMITTED)]
    gt_strands: usize,
    /// Generates the case (`SynthOptions::small()` with `--gt-strands` strands, its envelope as
    /// the surface) instead of reading the committed fixture.
    #[arg(long)]
    generate: bool,
    /// The field and tracer settings.
    #[command(flatten)]
    knobs: Knobs,
}

/// `--mode`.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Mode {
    /// Score a traced groom against the GT.
    Trace,
    /// Generated GT instances (seeds 8, 9) against the GT: the density limit of F1.
    Ceiling,
    /// The committed `gt.hair` against freshly generated ones.
    Vs,
}

/// The GT groom's oriented tangent field: k-d tree over its points resampled at 1 mm.
struct GtField {
    tree: ImmutableKdTree<f32, 3>,
    tangents: Vec<Vec3>,
}

impl GtField {
    fn new(gt: &Groom) -> Self {
        let g = gt.resampled(1e-3).expect("1 mm resampling");
        let mut positions = Vec::with_capacity(g.point_count());
        let mut tangents = Vec::with_capacity(g.point_count());
        for w in g.offsets().windows(2) {
            let s = &g.points()[w[0]..w[1]];
            for i in 0..s.len() {
                let (a, b) = (s[i.saturating_sub(1)], s[(i + 1).min(s.len() - 1)]);
                if let Some(t) = (b - a).try_normalize() {
                    positions.push(s[i]);
                    tangents.push(t);
                }
            }
        }
        let arr: Vec<[f32; 3]> = positions.iter().map(|p| p.to_array()).collect();
        let tree = ImmutableKdTree::new_from_slice(&arr).expect("GT points");
        Self { tree, tangents }
    }

    /// Distance-weighted mean of the `K` nearest GT tangents, sign-aligned to the nearest one.
    fn orientation_at(&self, p: Vec3) -> Vec3 {
        let hits = self
            .tree
            .query(&p.to_array())
            .nearest_n::<SquaredEuclidean<f32>>(std::num::NonZero::new(trace::K).expect("K > 0"))
            .execute();
        let t0 = self.tangents[hits[0].item as usize];
        let mut sum = Vec3::ZERO;
        for h in &hits {
            let t = self.tangents[h.item as usize];
            let w = 1.0 / (h.distance.sqrt() + 1e-4);
            sum += w * t * t.dot(t0).signum();
        }
        sum.try_normalize().unwrap_or(t0)
    }
}

fn f1(a: &Groom, b: &Groom) -> hair_eval::F1Score {
    precision_recall_f1(a, b, 1e-3, &[Threshold::from_mm_deg(3.0, 30.0)]).expect("F1")[0]
}

/// A `SynthOptions::small()` GT groom of `strands` strands (seed `seed`), without inputs.
fn generated_groom(style: Style, strands: usize, seed: Option<u64>) -> Groom {
    let mut opts = SynthOptions::small()
        .with_strands(strands)
        .with_build_inputs(false);
    if let Some(seed) = seed {
        opts = opts.with_seed(seed);
    }
    hair_synth::generate_with_bust(style, trace::bust(), &opts)
        .expect("gen")
        .groom
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let style = a.style;
    let name = style.name();
    let dir = hair_testkit::fixtures::synth_case(name);
    // The committed GT groom (`fixtures/synth/<style>/gt.hair`).
    let committed_gt = || {
        hair_groom::read_groom(dir.join("gt.hair"))
            .map_err(|e| format!("--style {name}: no committed fixture: {e}"))
    };
    let gtn = a.gt_strands;
    if a.mode == Mode::Vs {
        let committed = committed_gt()?;
        for n in [2000usize, 10000] {
            let o = generated_groom(style, n, None);
            eprintln!(
                "committed vs generated seed 7 n {n}: {:?} pts {} vs {}",
                f1(&o, &committed),
                o.point_count(),
                committed.point_count()
            );
        }
        return Ok(());
    }
    if a.mode == Mode::Ceiling {
        // The GT: the committed one, or a generated one of another strand count.
        let gt = if gtn != COMMITTED {
            generated_groom(style, gtn, None)
        } else {
            committed_gt()?
        };
        for seed in [8u64, 9] {
            let other = generated_groom(style, gtn, Some(seed));
            let s = f1(&other, &gt);
            eprintln!("{name} GT(seed 7) vs GT(seed {seed}): {s:?}");
        }
        return Ok(());
    }
    let t0 = std::time::Instant::now();
    // The committed case, or (another strand count, `--generate`) a generated one.
    let (full, gt) = if gtn != COMMITTED || a.generate {
        let opts = SynthOptions::small()
            .with_strands(gtn)
            .with_build_inputs(false);
        let case = Case::generated(style, &opts);
        (case.full, case.reference.groom().clone())
    } else {
        let gt = committed_gt()?;
        (hair_testkit::fixtures::mesh(&dir.join("full.glb")), gt)
    };
    eprintln!("case {:?}", t0.elapsed());
    let vol = trace::omega(&full, &SubtractOptions::default().with_voxel(a.voxel));
    eprintln!("omega {:?}", t0.elapsed());
    let reference = GtField::new(&gt);
    let setup = Setup::with_orientations(
        vol,
        &FieldOptions {
            volume_samples: a.knobs.volume_samples,
            scalp: a.knobs.scalp.samples(),
            ..FieldOptions::default()
        },
        |p| reference.orientation_at(p),
        |p| Some(reference.orientation_at(p)),
    );
    eprintln!("field {:?}", t0.elapsed());
    let domain = setup.domain((!a.no_bust).then_some(0.0));
    let options = a.knobs.trace_options(gt.strand_count());
    let t = std::time::Instant::now();
    let traced = hair_trace::trace(&setup.field, &domain, &setup.scalp, &options)
        .map_err(|e| format!("trace: {e}"))?;
    eprintln!("trace {:?}", t.elapsed());
    let t1 = std::time::Instant::now();
    let s = f1(&traced.groom, &gt);
    eprintln!("f1 {:?}", t1.elapsed());
    let points = OrientedPoints::from_groom(&traced.groom, 1e-3).expect("traced points");
    let cov = setup.coverage(&points, traced.report.r);
    eprintln!(
        "{name}: F1 {:.3} P {:.3} R {:.3} cov {:.3}",
        s.f1, s.precision, s.recall, cov
    );
    eprintln!("{:?}", traced.report);
    // Strand direction against the GT's root → tip: with the GT field every sample's sign is
    // right, so what is reversed here is the tracer's (its blend, ends, slides, gap filling).
    let o = hair_eval::oriented_strand_error(
        &traced.groom,
        &gt,
        None,
        1e-3,
        &hair_eval::OrientedOptions::default(),
    )
    .map_err(|e| format!("oriented error: {e}"))?;
    let pct = |s: &hair_eval::OrientedStats| {
        s.reversed_fraction
            .map_or("–".to_string(), |f| format!("{:.1}%", 100.0 * f))
    };
    let t = &o.by_arc_length;
    eprintln!(
        "{name}: matched {:.1}%, reversed {} (by arc-length third {} / {} / {}), oriented mean {}",
        100.0 * o.overall.matched_fraction,
        pct(&o.overall),
        pct(&t.first),
        pct(&t.middle),
        pct(&t.last),
        o.overall
            .oriented_deg
            .map_or("–".to_string(), |m| format!("{:.1}°", m.mean))
    );
    // Breakdown by arc length: recall of GT points and precision of traced points, per 2 cm bin.
    let gtp = OrientedPoints::from_groom(&gt, 1e-3).expect("gt");
    let bins = |g: &Groom, other: &OrientedPoints, label: &str| {
        let r = g.resampled(1e-3).expect("res");
        let mut hit = vec![0usize; 40];
        let mut tot = vec![0usize; 40];
        let mut near = vec![0usize; 40];
        for w in r.offsets().windows(2) {
            let s = &r.points()[w[0]..w[1]];
            let mut len = 0.0f32;
            for i in 0..s.len() {
                if i > 0 {
                    len += s[i].distance(s[i - 1]);
                }
                let (a, b) = (s[i.saturating_sub(1)], s[(i + 1).min(s.len() - 1)]);
                let Some(t) = (b - a).try_normalize() else {
                    continue;
                };
                let bin = ((len / 0.02) as usize).min(39);
                tot[bin] += 1;
                if other.has_match(s[i], t, 3e-3, 30f32.to_radians().cos()) {
                    hit[bin] += 1;
                }
                if other.any_within(s[i], 3e-3) {
                    near[bin] += 1;
                }
            }
        }
        let mut line = format!(
            "{label} by 2cm arc bins (frac matched / frac within 3mm any angle / count):\n"
        );
        for b in 0..40 {
            if tot[b] > 0 {
                line += &format!(
                    "  {:>3}cm {:.2} {:.2} {}\n",
                    b * 2,
                    hit[b] as f64 / tot[b] as f64,
                    near[b] as f64 / tot[b] as f64,
                    tot[b]
                );
            }
        }
        eprint!("{line}");
    };
    bins(&gt, &points, "recall (GT points)");
    bins(&traced.groom, &gtp, "precision (traced points)");
    Ok(())
}
