//! `cargo xtask ablate [--cases DIR] [--styles a,b] [--samples N]`: which of the pipeline's own
//! inputs costs the diffused volume field its accuracy on the ground-truth cases.
//!
//! Per case (perfect LMM guidance, as `xtask eval`'s `lmm` mode) the pipeline's steps run once up
//! to the semantic partition; then the diffusion (`hairgen::orientation_field`) runs four times:
//! with the pipeline's surface field and partition, with the GT regions substituted for the
//! partition's non-scalp labels (`gt-regions`), with GT tangents substituted for the surface
//! field on every vertex (`gt-field`), and with both (`gt-both`, close to the test kit's
//! diffusion setup, `hair_testkit::diffuse`, but on the aligned Ω); and near the ponytail's tie only: GT within 4 cm
//! (`gt-tie4`), or the estimate dropped (unobserved, confidence 0) within 4 / 8 cm
//! (`unobs-tie4`, `unobs-tie8`). Each volume field is scored on its volume nodes
//! within 10 mm of a GT point, oriented, against (a) the mean of the 8 nearest GT tangents (the
//! hair-diffuse GT test's reference) and (b) the coarse-grained GT
//! ([`hair_synth::Reference::coarse`] at [`hair_synth::GT_FIELD_RADIUS`]).

use std::path::PathBuf;

use glam::Vec3;
use hair_synth::{GT_FIELD_RADIUS, Reference, Region as GtRegion};
use hairgen::mesh::Sym3;
use hairgen::pipeline::{
    Report, Shown, Silent, direction_field, hair_volume, orientation_field, read_guidance,
    render_views, semantic_partition, trace_strands,
};
use hairgen::render::ViewsDir;
use hairgen::semantics::Region;
use hairgen::trace::SampleKind;
use hairgen::{BustTemplate, Config, Guidance};

/// Runs the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let root = crate::workspace_root();
    let mut cases = root.join("target/synth");
    let mut styles: Vec<String> = vec!["ponytail".into(), "bob".into()];
    let mut cfg = Config::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = |name: &str| it.next().cloned().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--cases" => cases = val("--cases")?.into(),
            "--styles" => styles = val("--styles")?.split(',').map(str::to_string).collect(),
            "--samples" => {
                let v = val("--samples")?;
                cfg.nodes.target_samples = v.parse().map_err(|e| format!("--samples {v}: {e}"))?;
            }
            other => return Err(format!("unknown option {other}; see xtask/src/ablate.rs")),
        }
    }
    cfg.guidance = Guidance::Auto;
    cfg.validate().map_err(|e| e.to_string())?;
    let bust = BustTemplate::bundled().map_err(|e| e.to_string())?;
    println!(
        "{:<14} {:<11} {:>7} {:>16} {:>16}",
        "case", "inputs", "nodes", "8-nearest °", "coarse 5 mm °"
    );
    for style in &styles {
        let dir: PathBuf = cases.join(style);
        let err = |e: &dyn std::fmt::Display| format!("{style}: {e}");
        let (full, _) =
            hairgen::mesh::io::read_mesh(&dir.join("full.glb"), hairgen::mesh::Validation::Clean)
                .map_err(|e| err(&e))?;
        let gt = Reference::load(&dir).map_err(|e| err(&e))?;
        let views = ViewsDir::open(&dir.join("views")).map_err(|e| err(&e))?;
        let stage1 = hair_volume(&full, &bust, &cfg).map_err(|e| err(&e))?;
        let scene = render_views(
            &stage1.volume.mesh,
            &bust.mesh,
            Shown::Mesh(&stage1.input),
            views.views(),
        )
        .map_err(|e| err(&e))?;
        let vol = stage1.volume;
        let guidance = read_guidance(&views, &scene, vol.mesh.face_count(), &cfg.answers)
            .map_err(|e| err(&e))?
            .guidance;
        let field = direction_field(&vol.mesh, &scene, &guidance, &cfg)
            .map_err(|e| err(&e))?
            .field;
        let part =
            semantic_partition(&vol, &bust, &scene, &guidance, None, &cfg).map_err(|e| err(&e))?;
        // GT per Ω vertex: nearest GT point's region and tangent.
        let nearest: Vec<_> = vol
            .mesh
            .positions()
            .iter()
            .map(|&p| gt.nearest(p))
            .collect();
        let mut gt_part = part.clone();
        for (v, r) in gt_part.regions.iter_mut().enumerate() {
            if *r == Region::Scalp {
                continue;
            }
            if let Some(s) = nearest[v] {
                *r = match s.region {
                    GtRegion::Loose => Region::Loose,
                    GtRegion::Gathering => Region::Gathering { group: 0 },
                    GtRegion::Constrained => Region::Constrained { group: 0 },
                };
            }
        }
        // GT tangents substituted on the vertices `pick` selects.
        let substitute = |pick: &dyn Fn(usize) -> bool| {
            let mut f = field.clone();
            for (v, s) in nearest.iter().enumerate() {
                if let Some(s) = s
                    && pick(v)
                {
                    f.tensors[v] = Sym3::from_direction(s.tangent);
                    f.confidence[v] = 1.0;
                    f.observed[v] = true;
                }
            }
            f
        };
        let gt_field = substitute(&|_| true);
        // GT tangents projected on Ω's tangent plane (what a surface estimator can represent).
        let normals = hairgen::mesh::differential::vertex_normals(&vol.mesh);
        let mut gt_projected = field.clone();
        for (v, s) in nearest.iter().enumerate() {
            if let Some(s) = s
                && field.observed[v]
            {
                let n = normals[v];
                gt_projected.tensors[v] = Sym3::from_direction(s.tangent - s.tangent.dot(n) * n);
                gt_projected.confidence[v] = 1.0;
            }
        }
        let gt_unobserved = substitute(&|v| !field.observed[v]);
        let gt_observed = substitute(&|v| field.observed[v]);
        let mut conf1 = field.clone();
        for (c, &o) in conf1.confidence.iter_mut().zip(&field.observed) {
            if o {
                *c = 1.0;
            }
        }
        let mut conf_stats: Vec<f64> = field
            .confidence
            .iter()
            .zip(&field.observed)
            .filter(|(_, o)| **o)
            .map(|(c, _)| f64::from(*c))
            .collect();
        let (cm, cp) = mean_p90(&mut conf_stats);
        println!("{style:<14} observed confidence mean {cm:.3}, p90 {cp:.3}");
        // Observed vertices whose estimate is far (> 25°) from the projected GT.
        let mut far = vec![false; field.observed.len()];
        let mut far_by_region = [0usize; 3];
        let mut obs_by_region = [0usize; 3];
        for (v, s) in nearest.iter().enumerate() {
            let (Some(s), true) = (s, field.observed[v]) else {
                continue;
            };
            let n = normals[v];
            let g = (s.tangent - s.tangent.dot(n) * n).normalize_or_zero();
            let k = s.region as usize;
            obs_by_region[k] += 1;
            if field.directions[v].normalize_or_zero().dot(g).abs() < 25f32.to_radians().cos() {
                far[v] = true;
                far_by_region[k] += 1;
            }
        }
        println!(
            "{style:<14} observed vertices > 25° off: loose {}/{}, gathering {}/{}, constrained {}/{}",
            far_by_region[0],
            obs_by_region[0],
            far_by_region[1],
            obs_by_region[1],
            far_by_region[2],
            obs_by_region[2]
        );
        // Where they are: distance to the tie (mean of the first constrained GT points).
        let (g, regs) = (gt.groom(), gt.regions());
        let mut tie = Vec3::ZERO;
        let mut nt = 0usize;
        for w in g.offsets().windows(2) {
            for k in w[0] + 1..w[1] {
                if regs[k] == GtRegion::Constrained && regs[k - 1] != GtRegion::Constrained {
                    tie += g.points()[k];
                    nt += 1;
                }
            }
        }
        if nt > 0 {
            tie /= nt as f32;
            let bins = [0.02f32, 0.04, 0.08, 0.16, f32::INFINITY];
            let mut far_bins = [0usize; 5];
            let mut obs_bins = [0usize; 5];
            for (v, p) in vol.mesh.positions().iter().enumerate() {
                if !field.observed[v] {
                    continue;
                }
                let b = bins.iter().position(|&e| p.distance(tie) < e).unwrap_or(4);
                obs_bins[b] += 1;
                if far[v] {
                    far_bins[b] += 1;
                }
            }
            println!(
                "{style:<14} far by distance to the tie (<2, <4, <8, <16, ≥16 cm): {:?} of {:?}",
                far_bins, obs_bins
            );
        }
        let gt_far = substitute(&|v| far[v]);
        // Near the tie only: GT within 4 cm; or the estimate dropped (unobserved) within 4 / 8 cm.
        let pos = vol.mesh.positions();
        let near_tie = |v: usize, r: f32| nt > 0 && pos[v].distance(tie) < r;
        let gt_tie = substitute(&|v| near_tie(v, 0.04));
        let unobserve = |r: f32| {
            let mut f = field.clone();
            for v in 0..f.observed.len() {
                if near_tie(v, r) {
                    f.observed[v] = false;
                    f.confidence[v] = 0.0;
                }
            }
            f
        };
        let (unobs_tie4, unobs_tie8) = (unobserve(0.04), unobserve(0.08));
        let observed = field.observed.iter().filter(|&&o| o).count();
        println!(
            "{style:<14} observed vertices {observed} of {}",
            field.observed.len()
        );
        for (label, f, p) in [
            ("pipeline", &field, &part),
            ("gt-regions", &field, &gt_part),
            ("gt-field", &gt_field, &part),
            ("gt-unobs", &gt_unobserved, &part),
            ("gt-obs", &gt_observed, &part),
            ("conf-1", &conf1, &part),
            ("gt-obs-proj", &gt_projected, &part),
            ("gt-far", &gt_far, &part),
            ("gt-tie4", &gt_tie, &part),
            ("unobs-tie4", &unobs_tie4, &part),
            ("unobs-tie8", &unobs_tie8, &part),
            ("gt-both", &gt_field, &gt_part),
        ] {
            let mut report = Report::for_config(&cfg);
            let samples =
                orientation_field(&vol, f, p, &cfg, &mut report, &Silent).map_err(|e| err(&e))?;
            let mut near = Vec::new();
            let mut coarse = Vec::new();
            for ((x, o), k) in samples
                .positions
                .iter()
                .zip(&samples.orientations)
                .zip(&samples.kinds)
            {
                if *k != SampleKind::Volume {
                    continue;
                }
                let Some(t) = gt.orientation_at(*x, 8, 0.01) else {
                    continue;
                };
                near.push(angle(*o, t));
                if let Some(c) = gt.coarse(*x, GT_FIELD_RADIUS)
                    && c.orientation != Vec3::ZERO
                {
                    coarse.push(angle(*o, c.orientation));
                }
            }
            let (nm, np) = mean_p90(&mut near);
            let (cm, cp) = mean_p90(&mut coarse);
            // Traced length over the GT length of the strand whose root is nearest, per GT region
            // of that root.
            let traced = trace_strands(&vol, &bust, samples, &cfg).map_err(|e| err(&e))?;
            let g = gt.groom();
            let roots = RootGrid::new(&g.roots());
            let mut ratios: [Vec<f64>; 3] = Default::default();
            let mut lens: [Vec<f64>; 3] = Default::default();
            let mut gt_lens: [Vec<f64>; 3] = Default::default();
            for i in 0..traced.groom.strand_count() {
                let Some(st) = traced.groom.strand(i) else {
                    continue;
                };
                let Some(j) = roots.nearest(st.root()) else {
                    continue;
                };
                let Some(gs) = g.strand(j) else { continue };
                let k = match gt.regions()[g.offsets()[j]] {
                    GtRegion::Loose => 0,
                    GtRegion::Gathering => 1,
                    GtRegion::Constrained => 2,
                };
                ratios[k].push(f64::from(st.length() / gs.length().max(1e-6)));
                lens[k].push(f64::from(st.length()));
                gt_lens[k].push(f64::from(gs.length()));
            }
            let med = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
            };
            // Where strands end: near the bust (inner boundary of the shell), or elsewhere; and
            // the angle between the last step and Ω's outward normal (SDF gradient).
            let (mut inner, mut n_tips) = (0usize, 0usize);
            let mut exit_cos = Vec::new();
            for i in 0..traced.groom.strand_count() {
                let Some(st) = traced.groom.strand(i) else {
                    continue;
                };
                let pts = st.points;
                if pts.len() < 2 {
                    continue;
                }
                let tip = pts[pts.len() - 1];
                let prev = pts[pts.len() - 2];
                n_tips += 1;
                if vol.bust_sdf.sample(tip) < 0.006 {
                    inner += 1;
                }
                let h = 0.5 * vol.sdf.grid().voxel;
                let grad = Vec3::new(
                    vol.sdf.sample(tip + Vec3::X * h) - vol.sdf.sample(tip - Vec3::X * h),
                    vol.sdf.sample(tip + Vec3::Y * h) - vol.sdf.sample(tip - Vec3::Y * h),
                    vol.sdf.sample(tip + Vec3::Z * h) - vol.sdf.sample(tip - Vec3::Z * h),
                )
                .normalize_or_zero();
                exit_cos.push(f64::from((tip - prev).normalize_or_zero().dot(grad)));
            }
            let (ec, _) = mean_p90(&mut exit_cos);
            let mut summary = vec![format!(
                "tips near bust {:.0}%, mean cos(step, outward) {:.2}",
                100.0 * inner as f64 / n_tips.max(1) as f64,
                ec
            )];
            for k in 0..3 {
                let r = &mut ratios[k];
                if r.is_empty() {
                    continue;
                }
                let short = r.iter().filter(|&&x| x < 0.5).count() as f64 / r.len() as f64;
                summary.push(format!(
                    "{} {}: median {:.2} ({:.0} vs {:.0} mm), <½ {:.0}%",
                    ["loose", "gathering", "constr"][k],
                    r.len(),
                    med(r),
                    1e3 * med(&mut lens[k]),
                    1e3 * med(&mut gt_lens[k]),
                    100.0 * short
                ));
            }
            println!(
                "{style:<14} {label:<11} {:>7} {:>7.1} / {:>6.1} {:>7.1} / {:>6.1}   length/GT: {}",
                near.len(),
                nm,
                np,
                cm,
                cp,
                summary.join("; ")
            );
        }
    }
    Ok(())
}

fn angle(a: Vec3, b: Vec3) -> f64 {
    f64::from(a.normalize_or_zero().dot(b.normalize_or_zero()))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// Mean and p90 of `v` (sorted in place): hair-eval's statistics, NaN when empty (a dev table
/// prints "NaN" for an empty class rather than a 0 that reads as a perfect score).
fn mean_p90(v: &mut [f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let s = hairgen::eval::stats::mean_p90(v);
    (s.mean, s.p90)
}

/// Nearest GT root (kiddo tree over the GT roots).
struct RootGrid {
    tree: Option<kiddo::ImmutableKdTree<f32, 3>>,
}

impl RootGrid {
    fn new(roots: &[Vec3]) -> RootGrid {
        let pts: Vec<[f32; 3]> = roots.iter().map(|r| r.to_array()).collect();
        RootGrid {
            tree: kiddo::ImmutableKdTree::new_from_slice(&pts).ok(),
        }
    }
    /// Index of the nearest root (`None` without roots).
    fn nearest(&self, p: Vec3) -> Option<usize> {
        let n = self
            .tree
            .as_ref()?
            .query(&p.to_array())
            .nearest_one::<kiddo::SquaredEuclidean<f32>>()
            .execute();
        Some(n.item as usize)
    }
}
