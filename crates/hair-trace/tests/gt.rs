//! Tracing the ground-truth orientation field of the hair-synth fixtures reproduces the GT groom.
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
use hair_mesh::sampling::{
    PoissonOptions, poisson_in_sdf, poisson_surface, radius_for_area_count,
    radius_for_volume_count, surface_area,
};
use hair_mesh::{TriMesh, Validation};
use hair_synth::Bust;
use hair_trace::{FnDomain, OrientationField, SampleKind, Scalp, TraceOptions, TraceReport, trace};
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
            .nearest_n::<SquaredEuclidean<f32>>(std::num::NonZero::new(K).expect("K > 0"))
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

struct Outcome {
    f1: f64,
    precision: f64,
    recall: f64,
    coverage: f64,
    report: TraceReport,
}

fn run(full: &TriMesh, gt: &Groom) -> Outcome {
    let bust = bust();
    let vol = subtract_bust(full, &bust.mesh, &bust.scalp, &SubtractOptions::default()).expect("Ω");
    let reference = GtField::new(gt);
    let rv = radius_for_volume_count(vol.volume_m3, VOLUME_SAMPLES).expect("radius");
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
    for &p in &scalp_samples.points {
        positions.push(p);
        orientations.push(scalp.closest_point(p).0.normal);
        kinds.push(SampleKind::Scalp);
    }
    let field = OrientationField::new(positions, orientations, kinds).expect("field");
    let domain = FnDomain {
        hair: |p: Vec3| vol.sdf.sample(p) < 0.0,
        bust: |p: Vec3| vol.bust_sdf.sample(p) < 0.0,
    };
    let options = TraceOptions::default()
        .with_strands(gt.strand_count())
        .with_seed(SEED);
    let traced = trace(&field, &domain, &scalp, &options).expect("trace");
    let score = precision_recall_f1(
        &traced.groom,
        gt,
        1e-3,
        &[Threshold::from_mm_deg(3.0, 30.0)],
    )
    .expect("F1")[0];
    let points = OrientedPoints::from_groom(&traced.groom, 1e-3).expect("traced points");
    let coverage = volume_coverage(&volume, &points, traced.report.r)
        .expect("coverage")
        .covered_fraction;
    Outcome {
        f1: score.f1,
        precision: score.precision,
        recall: score.recall,
        coverage,
        report: traced.report,
    }
}

fn committed(style: &str) -> Outcome {
    let dir = fixtures().join("synth").join(style);
    let full = hair_mesh::io::read_mesh(&dir.join("full.glb"), Validation::Clean)
        .expect("full.glb")
        .0;
    let gt = hair_groom::read_groom(dir.join("gt.hair")).expect("gt.hair");
    let out = run(&full, &gt);
    eprintln!(
        "{style}: F1 {:.3} (P {:.3}, R {:.3}), coverage {:.3}; {:?}",
        out.f1, out.precision, out.recall, out.coverage, out.report
    );
    out
}

/// A generated case of `strands` strands (seed 7): its GT groom and its LRM-like surface
/// (the envelope ∪ bust of [`hair_synth::envelope::build`]).
fn generated(style: hair_synth::Style, strands: usize) -> Outcome {
    let opts = hair_synth::SynthOptions::small()
        .with_strands(strands)
        .with_build_inputs(false);
    let case = hair_synth::generate(style, &opts).expect("GT case");
    let full = hair_synth::envelope::build(&case, bust(), &opts)
        .expect("envelope")
        .mesh;
    let out = run(&full, &case.groom);
    eprintln!(
        "{} ({strands} strands, generated): F1 {:.3} (P {:.3}, R {:.3}), coverage {:.3}; {:?}",
        style.name(),
        out.f1,
        out.precision,
        out.recall,
        out.coverage,
        out.report
    );
    out
}

#[test]
fn ponytail_gt_field_reproduces_the_groom() {
    let out = committed("ponytail");
    assert!(out.f1 >= 0.9, "F1 {}", out.f1);
    assert!(out.coverage >= 0.95, "coverage {}", out.coverage);
}

/// The committed bob has 2000 strands; at that density two GT instances of the style (seeds 7
/// and 8, generated) score only F1 0.835 against each other at (3 mm, 30°): bob strands spread
/// farther apart than 3 mm, so F1 there measures root placement, not tracing. Coverage is
/// asserted here; F1 on a bob dense enough for the metric (5000 strands: GT-vs-GT 0.983) below.
#[test]
fn bob_gt_field_covers_the_volume() {
    let out = committed("bob");
    assert!(out.coverage >= 0.95, "coverage {}", out.coverage);
    assert!(out.report.gap_filled + out.report.traced >= 2000);
}

#[test]
fn dense_bob_gt_field_reproduces_the_groom() {
    let out = generated(hair_synth::Style::Bob, 5000);
    assert!(out.f1 >= 0.9, "F1 {}", out.f1);
    assert!(out.coverage >= 0.95, "coverage {}", out.coverage);
}
