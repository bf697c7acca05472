//! Option sweep against the ground truth with perfect surface inputs (as in `tests/gt.rs`):
//! every style's case and graph are built once and each variant is scored by both metrics
//! (knn and coarse, see `support/gt_case.rs`).
//!
//! ```text
//! cargo run --release -p hair-diffuse --example sweep -- <small|medium|full> <samples> <style,...> [variant ...]
//! ```
//! A variant is `key=value,key=value` over the defaults (`default` = no change): `lift` (°),
//! `rim`, `root` (m) of [`ScalpBoundary::Gathered`], `normal=1` (the paper's scalp normal),
//! `wt` (`w_surface`), `wn` (`w_scalp`), `wobs` (`w_observed`), `seed` (`seed_threshold`), `coil=rev`,
//! `ramp` (`interface_trust_radius`, m), `edges=uniform` / `edges=inv2` ([`EdgeWeights`]),
//! `loose=vote` / `loose=seed`
//! ([`LooseSigns`]). `SWEEP_SEEDS=0,1,2` repeats everything per node-sampler seed (the
//! errors move by 1–2° between sample sets); `SWEEP_K=8,12` per graph `k` (kNN neighbours,
//! [`hair_diffuse::GraphOptions::k`]). `SWEEP_REPORT=1` prints Stage II's report. `SWEEP_DIAG=1` adds the error of each variant by distance from the
//! nearest surface node (5 mm bins) and for surface-adjacent vs interior nodes.

#[path = "../tests/support/gt_case.rs"]
mod gt_case;

use std::path::PathBuf;
use std::time::Instant;

use gt_case::{Ablation, Case, Errors, Metric, Setup};
use hair_diffuse::{
    CoilWrap, DiffusionOptions, EdgeWeights, LooseSigns, NodeOptions, ScalpBoundary,
};
use hair_synth::{Style, SynthOptions};

fn parse_variant(spec: &str) -> DiffusionOptions {
    let mut o = DiffusionOptions::default();
    if spec == "default" {
        return o;
    }
    let (mut lift, mut rim, mut root) = (
        hair_diffuse::DEFAULT_GATHERED_LIFT_DEG,
        hair_diffuse::DEFAULT_HAIRLINE_RIM,
        hair_diffuse::DEFAULT_ROOT_LENGTH,
    );
    if let ScalpBoundary::Gathered {
        lift_deg,
        hairline_rim,
        root_length,
    } = o.scalp_boundary
    {
        (lift, rim, root) = (lift_deg, hairline_rim, root_length);
    }
    let mut normal = false;
    for kv in spec.split(',') {
        let (k, v) = kv.split_once('=').expect("key=value");
        let f = || v.parse::<f64>().expect("a number");
        match k {
            "lift" => lift = f() as f32,
            "rim" => rim = f() as f32,
            "root" => root = f() as f32,
            "normal" => normal = v == "1",
            "wt" => o.w_surface = f(),
            "wobs" => o.w_observed = f(),
            "wn" => o.w_scalp = f(),
            "seed" => o.seed_threshold = f() as f32,
            "coil" => o.coil_wrap = CoilWrap::Reverse,
            "ramp" => o.interface_trust_radius = f() as f32,
            "edges" => {
                o.edge_weights = match v {
                    "uniform" => EdgeWeights::Uniform,
                    _ => EdgeWeights::InverseSquare,
                }
            }
            "loose" => {
                o.loose_signs = match v {
                    "vote" => LooseSigns::PieceVote,
                    _ => LooseSigns::Seeds,
                }
            }
            other => panic!("unknown key {other}"),
        }
    }
    o.scalp_boundary = if normal {
        ScalpBoundary::Normal
    } else {
        ScalpBoundary::Gathered {
            lift_deg: lift,
            hairline_rim: rim,
            root_length: root,
        }
    };
    o
}

fn cell(e: &Errors) -> String {
    if e.samples == 0 {
        "–".into()
    } else {
        format!("{:.1}/{:.1}", e.mean, e.p90)
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (preset, samples) = gt_case::preset_and_samples(&mut args);
    let styles: Vec<String> = args
        .next()
        .unwrap_or_else(|| "bob,ponytail,bun".into())
        .split(',')
        .map(str::to_owned)
        .collect();
    let mut specs: Vec<String> = args.collect();
    if specs.is_empty() {
        specs.push("default".into());
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    println!(
        "preset {preset}, {samples} nodes; cells: mean/p90 °, all | loose | gathering | constrained\n"
    );
    println!("| style | variant | knn | coarse | coarse L | coarse G | coarse C |");
    println!("|---|---|---|---|---|---|---|");
    for name in &styles {
        let style = Style::from_name(name).expect("a hair-synth style name");
        let t = Instant::now();
        let case = match preset.as_str() {
            "small" if matches!(style, Style::Ponytail | Style::Bob) => Case::fixture(name),
            "small" => Case::generated(style),
            "medium" => Case::generated_with(style, &SynthOptions::medium()),
            "full" => Case::from_dir(name, &root.join("target/synth").join(name)),
            other => panic!("unknown preset {other} (small, medium, full)"),
        };
        let seeds: Vec<u64> = std::env::var("SWEEP_SEEDS")
            .map(|s| s.split(',').map(|v| v.parse().expect("a seed")).collect())
            .unwrap_or_else(|_| vec![0]);
        let ks: Vec<usize> = std::env::var("SWEEP_K")
            .map(|s| s.split(',').map(|v| v.parse().expect("a k")).collect())
            .unwrap_or_else(|_| vec![hair_diffuse::GraphOptions::default().k]);
        for (&seed, &k) in seeds.iter().flat_map(|s| ks.iter().map(move |k| (s, k))) {
            let mut setup = Setup::with_node_options(
                &case,
                &NodeOptions::default()
                    .with_target_samples(samples)
                    .with_seed(seed),
            );
            setup.graph_options = hair_diffuse::GraphOptions::default().with_k(k);
            eprintln!(
                "{name}: case + setup {:.1} s, radius {:.1} mm, {} surface + {} volume nodes",
                t.elapsed().as_secs_f32(),
                setup.nodes.radius * 1e3,
                setup.nodes.surface.len(),
                setup.nodes.volume.len()
            );
            let name = format!("{name} s{seed} k{k}");
            for spec in &specs {
                let opts = parse_variant(spec);
                let s = setup.scored(Ablation::None, &opts, None);
                let (_, parts) = s.by_region(Metric::Coarse);
                println!(
                    "| {name} | {spec} | {} | {} | {} | {} | {} |",
                    cell(&s.errors(Metric::Knn)),
                    cell(&s.errors(Metric::Coarse)),
                    cell(&parts[0]),
                    cell(&parts[1]),
                    cell(&parts[2])
                );
                if std::env::var_os("SWEEP_REPORT").is_some() {
                    let g = setup.graph(true, true);
                    let d = hair_diffuse::diffuse(&g, &setup.nodes.inputs, &opts).expect("diffuse");
                    eprintln!("{name} {spec}: {:?}", d.stage2.report);
                }
                if std::env::var_os("SWEEP_DIAG").is_some() {
                    diag(&setup, &opts, spec);
                }
            }
        }
    }
}

/// Coarse error by distance to the nearest surface node and to the scalp (5 mm bins), the
/// surface stages against the coarse GT, and the GT's own variation.
#[allow(clippy::needless_range_loop)] // diagnostics index several parallel arrays
fn diag(setup: &Setup, opts: &DiffusionOptions, spec: &str) {
    use hair_semantics::Region;
    let (g, f) = setup.run_with(Ablation::None, opts);
    let m = g.surface_count();
    let pos = g.positions();
    let inp = &setup.nodes.inputs;
    let outer: Vec<[f32; 3]> = (0..m)
        .filter(|&i| inp.regions[i] != Region::Scalp)
        .map(|i| pos[i].to_array())
        .collect();
    let scalp: Vec<[f32; 3]> = (0..m)
        .filter(|&i| inp.regions[i] == Region::Scalp)
        .map(|i| pos[i].to_array())
        .collect();
    let t_out = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&outer).expect("tree");
    let t_sc = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&scalp).expect("tree");
    let one = std::num::NonZero::new(1).expect("1");
    let dist = |t: &kiddo::ImmutableKdTree<f32, 3>, p: glam::Vec3| {
        t.query(&p.to_array())
            .nearest_n::<kiddo::SquaredEuclidean<f32>>(one)
            .execute()
            .first()
            .map_or(f32::INFINITY, |n| n.distance.sqrt())
    };
    let mut by_out = [(0.0f64, 0usize); 6];
    let mut by_sc = [(0.0f64, 0usize); 6];
    for i in m..g.len() {
        let Some(t) = setup.gt.coarse_at(pos[i]) else {
            continue;
        };
        let e = f64::from(f[i].dot(t).clamp(-1.0, 1.0)).acos().to_degrees();
        let b = ((dist(&t_out, pos[i]) / 0.005) as usize).min(5);
        by_out[b].0 += e;
        by_out[b].1 += 1;
        let b = ((dist(&t_sc, pos[i]) / 0.005) as usize).min(5);
        by_sc[b].0 += e;
        by_sc[b].1 += 1;
    }
    let fmt = |v: &[(f64, usize)]| {
        v.iter()
            .map(|(e, n)| format!("{:.1}°({n})", e / (*n).max(1) as f64))
            .collect::<Vec<_>>()
            .join(" ")
    };
    // Surface nodes: the input and Stage I directions sign-folded, Stage II / III oriented, vs
    // the coarse GT.
    let d = hair_diffuse::diffuse(&g, inp, opts).expect("diffuse");
    let (mut fin, mut fs1, mut fs2) = ((0.0f64, 0usize), (0.0f64, 0usize), (0.0f64, 0usize));
    let mut flips = [0usize; 5];
    let folded = |a: glam::Vec3, t: glam::Vec3| {
        f64::from(a.dot(t).abs().clamp(0.0, 1.0))
            .acos()
            .to_degrees()
    };
    for i in 0..m {
        if inp.regions[i] == Region::Scalp {
            continue;
        }
        let Some(t) = setup.gt.coarse_at(pos[i]) else {
            continue;
        };
        if inp.confidence[i] > 0.0 {
            fin.0 += folded(inp.tensors[i].principal().0, t);
            fin.1 += 1;
        }
        fs1.0 += folded(d.stage1.directions[i], t);
        fs1.1 += 1;
        fs2.0 += f64::from(d.stage2.orientations[i].dot(t).clamp(-1.0, 1.0))
            .acos()
            .to_degrees();
        fs2.1 += 1;
        let down = t.dot(opts.gravity);
        let o2 = d.stage2.orientations[i];
        let rule = d.stage1.directions[i] * d.stage1.directions[i].dot(opts.gravity).signum();
        flips[0] += usize::from(o2.dot(t) < 0.0);
        flips[1] += usize::from(rule.dot(t) < 0.0);
        flips[2] += usize::from(down.abs() < 0.3);
        flips[3] += usize::from(o2.dot(t) < 0.0 && rule.dot(t) > 0.0);
        flips[4] += 1;
    }
    eprintln!(
        "{spec}: surface sign: Stage II wrong {}, gravity rule wrong {}, |t·g| < 0.3 {}, \
         Stage II wrong where the rule is right {} of {}",
        flips[0], flips[1], flips[2], flips[3], flips[4]
    );
    eprintln!(
        "{spec}: surface vs coarse GT: inputs folded {:.1}°, Stage I folded {:.1}°, Stage II {:.1}°",
        fin.0 / fin.1.max(1) as f64,
        fs1.0 / fs1.1.max(1) as f64,
        fs2.0 / fs2.1.max(1) as f64
    );
    // Oracle signs: Stage I directions signed by the coarse GT (Stage II replaced), then Stage
    // III; the volume error that a perfect sign assignment would leave.
    let mut signed = d.stage2.clone();
    for i in 0..m {
        if inp.regions[i] == Region::Scalp {
            continue;
        }
        if let Some(t) = setup.gt.coarse_at(pos[i]) {
            let di = d.stage1.directions[i];
            signed.orientations[i] = if di.dot(t) < 0.0 { -di } else { di };
        }
    }
    let s3 = hair_diffuse::stage3_volume_orientations(&g, inp, &signed, opts).expect("stage III");
    let oracle: Errors = (m..g.len())
        .filter_map(|i| {
            let t = setup.gt.coarse_at(pos[i])?;
            Some(
                f64::from(s3.orientations[i].dot(t).clamp(-1.0, 1.0))
                    .acos()
                    .to_degrees(),
            )
        })
        .collect();
    eprintln!(
        "{spec}: volume with GT-signed surface directions (coarse): {}",
        cell(&oracle)
    );
    // Surface nodes too (their Stage III value vs coarse GT).
    let mut surf = (0.0f64, 0usize);
    for i in 0..m {
        if inp.regions[i] == Region::Scalp {
            continue;
        }
        if let Some(t) = setup.gt.coarse_at(pos[i]) {
            surf.0 += f64::from(f[i].dot(t).clamp(-1.0, 1.0)).acos().to_degrees();
            surf.1 += 1;
        }
    }
    // The GT's own variation: coarse GT across each volume-volume edge, its coherence, and
    // the 5 mm GT against a coarser one at the node spacing.
    let (mut edge, mut coh, mut wide) = ((0.0f64, 0usize), (0.0f64, 0usize), (0.0f64, 0usize));
    let r = setup.nodes.radius;
    for (i, j) in g.edges() {
        if i < m || j < m {
            continue;
        }
        if let (Some(a), Some(b)) = (setup.gt.coarse_at(pos[i]), setup.gt.coarse_at(pos[j])) {
            edge.0 += f64::from(a.dot(b).clamp(-1.0, 1.0)).acos().to_degrees();
            edge.1 += 1;
        }
    }
    for i in m..g.len() {
        if let Some(c) = setup.gt.coarse(pos[i]) {
            coh.0 += f64::from(c.coherence);
            coh.1 += 1;
            if let Some(w) = setup.gt.reference.coarse(pos[i], r)
                && w.orientation != glam::Vec3::ZERO
                && c.orientation != glam::Vec3::ZERO
            {
                wide.0 += f64::from(w.orientation.dot(c.orientation).clamp(-1.0, 1.0))
                    .acos()
                    .to_degrees();
                wide.1 += 1;
            }
        }
    }
    eprintln!(
        "{spec}: GT across volume edges {:.1}° ({}), coherence {:.2}, 5 mm vs {:.1} mm GT {:.1}°",
        edge.0 / edge.1.max(1) as f64,
        edge.1,
        coh.0 / coh.1.max(1) as f64,
        r * 1e3,
        wide.0 / wide.1.max(1) as f64
    );
    eprintln!(
        "{spec}: coarse by dist to outer surface (5 mm bins): {}",
        fmt(&by_out)
    );
    eprintln!(
        "{spec}: coarse by dist to scalp (5 mm bins): {}",
        fmt(&by_sc)
    );
    eprintln!(
        "{spec}: outer surface nodes' Stage III vs coarse: {:.1}° ({})",
        surf.0 / surf.1.max(1) as f64,
        surf.1
    );
}
