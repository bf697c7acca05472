//! Diagnostics behind `tests/gt.rs` (how well tracing the GT orientation field of a hair-synth
//! case reproduces the GT groom), with knobs the test does not have.
//!
//! `cargo run -p hair-trace --example gt_diag -- <style> [trace|ceiling|vs]`: `trace` (default)
//! scores a traced groom and prints precision/recall per 2 cm of arc length; `ceiling` scores
//! two generated GT instances (seeds 7 vs 8, 9) against each other (the density limit of F1);
//! `vs` compares the committed `gt.hair` with a freshly generated one. Environment knobs:
//! `VOXEL` (Ω grid, m), `NVOL` (volume samples), `SCALP=normal|gt|none`, `NOBUST`, `STEP`,
//! `TURN`, `GRACE`, `NOGAP`, `STRANDS`, `GTN` (generate a GT of that many strands), `GEN`.
//!
//! Per style: Ω = `full.glb \ bust` ([`hair_align::subtract_bust`]); volume samples are Poisson
//! samples inside Ω, each carrying the GT oriented tangent there (the distance-weighted mean of
//! the [`K`] nearest tangents of the GT groom resampled at 1 mm, sign-aligned to the nearest one,
//! root → tip); scalp samples are Poisson samples of the bust's scalp patch carrying its outward
//! normal. The tracer then grows as many strands as the GT has (fixed seed) and the result is
//! scored against the GT groom: F1 at (3 mm, 30°) on both grooms resampled every 1 mm, and the
//! volume coverage (fraction of volume samples with a traced point within `r`).

use std::path::PathBuf;
use std::sync::OnceLock;

use glam::Vec3;
use hair_align::{SubtractOptions, subtract_bust};
use hair_eval::{OrientedPoints, Threshold, precision_recall_f1, volume_coverage};
use hair_groom::Groom;
use hair_mesh::Validation;
use hair_mesh::sampling::{
    PoissonOptions, poisson_in_sdf, poisson_surface, radius_for_area_count,
    radius_for_volume_count, surface_area,
};
use hair_synth::Bust;
use hair_trace::{FnDomain, OrientationField, SampleKind, Scalp, TraceOptions, trace};
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// GT tangents averaged per volume sample.
const K: usize = 8;
/// Volume samples (the paper's ~10k samples in all).
const VOLUME_SAMPLES: usize = 8_000;
/// Scalp samples.
const SCALP_SAMPLES: usize = 1_000;
/// Seed of the root sampler.
const SEED: u64 = 11;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn bust() -> &'static Bust {
    static BUST: OnceLock<Bust> = OnceLock::new();
    BUST.get_or_init(|| {
        Bust::load(
            &fixtures().join("bust"),
            hair_synth::bust::DEFAULT_COLLISION_VOXEL,
        )
        .expect("bundled bust")
    })
}

/// The GT groom's oriented tangent field: k-d tree over its points resampled at 1 mm.
struct GtField {
    tree: ImmutableKdTree<f32, 3>,
    positions: Vec<Vec3>,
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
        Self {
            tree,
            positions,
            tangents,
        }
    }

    /// Distance-weighted mean of the `K` nearest GT tangents, sign-aligned to the nearest one.
    fn orientation_at(&self, p: Vec3) -> Vec3 {
        let hits = self
            .tree
            .query(&p.to_array())
            .nearest_n::<SquaredEuclidean<f32>>(std::num::NonZero::new(K).expect("K > 0"))
            .execute();
        let t0 = self.tangents[hits[0].item as usize];
        let mut sum = Vec3::ZERO;
        for h in &hits {
            let t = self.tangents[h.item as usize];
            let w = 1.0 / (h.distance.sqrt() + 1e-4);
            sum += w * t * t.dot(t0).signum();
        }
        let _ = &self.positions;
        sum.try_normalize().unwrap_or(t0)
    }
}

fn f1(a: &Groom, b: &Groom) -> hair_eval::F1Score {
    precision_recall_f1(a, b, 1e-3, &[Threshold::from_mm_deg(3.0, 30.0)]).expect("F1")[0]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let style = args.get(1).map(String::as_str).unwrap_or("ponytail");
    let mode = args.get(2).map(String::as_str).unwrap_or("trace");
    let dir = fixtures().join("synth").join(style);
    let mut gt = hair_groom::read_groom(dir.join("gt.hair")).expect("gt.hair");
    let bust = bust();
    let gtn: usize = std::env::var("GTN")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    if gtn != 2000 {
        let st = hair_synth::Style::from_name(style).expect("style");
        gt = hair_synth::generate(
            st,
            &hair_synth::SynthOptions::small()
                .with_strands(gtn)
                .with_build_inputs(false),
        )
        .expect("gen")
        .groom;
    }
    if mode == "vs" {
        let st = hair_synth::Style::from_name(style).expect("style");
        let committed = hair_groom::read_groom(dir.join("gt.hair")).expect("gt.hair");
        for n in [2000usize, 10000] {
            let o = hair_synth::generate(
                st,
                &hair_synth::SynthOptions::small()
                    .with_strands(n)
                    .with_build_inputs(false),
            )
            .expect("gen")
            .groom;
            eprintln!(
                "committed vs generated seed 7 n {n}: {:?} pts {} vs {}",
                f1(&o, &committed),
                o.point_count(),
                committed.point_count()
            );
        }
        return;
    }
    if mode == "ceiling" {
        let st = hair_synth::Style::from_name(style).expect("style");
        for seed in [8u64, 9] {
            let other = hair_synth::generate(
                st,
                &hair_synth::SynthOptions::small()
                    .with_seed(seed)
                    .with_strands(gtn)
                    .with_build_inputs(false),
            )
            .expect("gen");
            let s = f1(&other.groom, &gt);
            eprintln!("{style} GT(seed 7) vs GT(seed {seed}): {s:?}");
        }
        return;
    }
    let t0 = std::time::Instant::now();
    let full = if gtn != 2000 || std::env::var("GEN").is_ok() {
        let st = hair_synth::Style::from_name(style).expect("style");
        let opts = hair_synth::SynthOptions::small()
            .with_strands(gtn)
            .with_build_inputs(false);
        let case = hair_synth::generate(st, &opts).expect("gen");
        gt = case.groom.clone();
        hair_synth::envelope::build(&case, bust, &opts)
            .expect("env")
            .mesh
    } else {
        hair_mesh::io::read_mesh(&dir.join("full.glb"), Validation::Clean)
            .expect("full.glb")
            .0
    };
    eprintln!("case {:?}", t0.elapsed());
    let vol = subtract_bust(
        &full,
        &bust.mesh,
        &bust.scalp,
        &SubtractOptions::default().with_voxel(
            std::env::var("VOXEL")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(0.004),
        ),
    )
    .expect("Ω");
    eprintln!("omega {:?}", t0.elapsed());
    let reference = GtField::new(&gt);
    let nvol: usize = std::env::var("NVOL")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(VOLUME_SAMPLES);
    let rv = radius_for_volume_count(vol.volume_m3, nvol).expect("radius");
    let volume = poisson_in_sdf(&vol.sdf, rv, &PoissonOptions::default().with_seed(1))
        .expect("volume samples");
    let scalp = Scalp::from_mesh(&bust.scalp).expect("scalp");
    let rs = radius_for_area_count(surface_area(&bust.scalp), SCALP_SAMPLES).expect("radius");
    let scalp_samples = poisson_surface(&bust.scalp, rs, &PoissonOptions::default().with_seed(2))
        .expect("scalp samples");
    let mut positions = volume.clone();
    let mut orientations: Vec<Vec3> = volume
        .iter()
        .map(|&p| reference.orientation_at(p))
        .collect();
    let mut kinds = vec![SampleKind::Volume; volume.len()];
    let scalp_mode = std::env::var("SCALP").unwrap_or_else(|_| "normal".into());
    if scalp_mode != "none" {
        for &p in &scalp_samples.points {
            positions.push(p);
            orientations.push(if scalp_mode == "gt" {
                reference.orientation_at(p)
            } else {
                scalp.closest_point(p).0.normal
            });
            kinds.push(SampleKind::Scalp);
        }
    }
    let field = OrientationField::new(positions, orientations, kinds).expect("field");
    eprintln!("field {:?}", t0.elapsed());
    let no_bust = std::env::var("NOBUST").is_ok();
    let domain = FnDomain {
        hair: |p: Vec3| vol.sdf.sample(p) < 0.0,
        bust: |p: Vec3| !no_bust && vol.bust_sdf.sample(p) < 0.0,
    };
    let env = |k: &str, d: f32| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let options = TraceOptions::default()
        .with_strands(env("STRANDS", gt.strand_count() as f32) as usize)
        .with_seed(SEED)
        .with_step_factor(env("STEP", 0.25))
        .with_max_turn_deg(env("TURN", 60.0))
        .with_root_grace_factor(env("GRACE", 1.0))
        .with_gap_fill(std::env::var("NOGAP").is_err());
    let t = std::time::Instant::now();
    let traced = trace(&field, &domain, &scalp, &options).expect("trace");
    eprintln!("trace {:?}", t.elapsed());
    let t1 = std::time::Instant::now();
    let s = f1(&traced.groom, &gt);
    eprintln!("f1 {:?}", t1.elapsed());
    let points = OrientedPoints::from_groom(&traced.groom, 1e-3).expect("traced points");
    let cov = volume_coverage(&volume, &points, traced.report.r)
        .expect("coverage")
        .covered_fraction;
    eprintln!(
        "{style}: F1 {:.3} P {:.3} R {:.3} cov {:.3}",
        s.f1, s.precision, s.recall, cov
    );
    eprintln!("{:?}", traced.report);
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
}
