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

/// Angle between unit vectors `a` and `b` (degrees); sign-folded (`|a·b|`) if `fold`.
fn angle(a: glam::Vec3, b: glam::Vec3, fold: bool) -> f64 {
    let c = a.dot(b);
    f64::from(if fold { c.abs() } else { c }.clamp(-1.0, 1.0))
        .acos()
        .to_degrees()
}

/// A running mean.
#[derive(Clone, Copy, Default)]
struct Mean(f64, usize);

impl Mean {
    fn add(&mut self, v: f64) {
        self.0 += v;
        self.1 += 1;
    }
    fn get(&self) -> f64 {
        self.0 / self.1.max(1) as f64
    }
}

/// Coarse error by distance to the nearest surface node and to the scalp (5 mm bins), the
/// surface stages against the coarse GT, Stage III with GT-signed surface directions, and the
/// GT's own variation.
#[allow(clippy::needless_range_loop)] // diagnostics index several parallel arrays
fn diag(setup: &Setup, opts: &DiffusionOptions, spec: &str) {
    use hair_diffuse::Region;
    let g = setup.graph(true, true);
    let inp = &setup.nodes.inputs;
    let d = hair_diffuse::diffuse(&g, inp, opts).expect("diffuse");
    let f = &d.stage3.orientations;
    let m = g.surface_count();
    let pos = g.positions();
    // The coarse GT of every node, once.
    let gt: Vec<Option<glam::Vec3>> = pos.iter().map(|&p| setup.gt.coarse_at(p)).collect();
    let outer_node = |i: usize| i < m && inp.regions[i] != Region::Scalp;
    let tree = |keep: &dyn Fn(usize) -> bool| {
        let pts: Vec<[f32; 3]> = (0..m)
            .filter(|&i| keep(i))
            .map(|i| pos[i].to_array())
            .collect();
        kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&pts).expect("tree")
    };
    let t_out = tree(&outer_node);
    let t_sc = tree(&|i| !outer_node(i));
    let one = std::num::NonZero::new(1).expect("1");
    let dist = |t: &kiddo::ImmutableKdTree<f32, 3>, p: glam::Vec3| {
        t.query(&p.to_array())
            .nearest_n::<kiddo::SquaredEuclidean<f32>>(one)
            .execute()
            .first()
            .map_or(f32::INFINITY, |n| n.distance.sqrt())
    };
    let bin = |t, p| ((dist(t, p) / 0.005) as usize).min(5);
    let (mut by_out, mut by_sc) = ([Mean::default(); 6], [Mean::default(); 6]);
    for i in m..g.len() {
        if let Some(t) = gt[i] {
            let e = angle(f[i], t, false);
            by_out[bin(&t_out, pos[i])].add(e);
            by_sc[bin(&t_sc, pos[i])].add(e);
        }
    }
    let fmt = |v: &[Mean]| {
        v.iter()
            .map(|e| format!("{:.1}°({})", e.get(), e.1))
            .collect::<Vec<_>>()
            .join(" ")
    };
    // Outer surface nodes: the inputs and Stage I sign-folded, Stage II / III oriented, against
    // the coarse GT; Stage II's signs against the gravity rule; and the GT-signed Stage I
    // directions (Stage II replaced by an oracle) for Stage III.
    let [mut fin, mut fs1, mut fs2, mut surf] = [Mean::default(); 4];
    let mut flips = [0usize; 5];
    let mut signed = d.stage2.clone();
    for i in (0..m).filter(|&i| outer_node(i)) {
        let Some(t) = gt[i] else {
            continue;
        };
        if inp.confidence[i] > 0.0 {
            fin.add(angle(inp.tensors[i].principal().0, t, true));
        }
        let (d1, o2) = (d.stage1.directions[i], d.stage2.orientations[i]);
        fs1.add(angle(d1, t, true));
        fs2.add(angle(o2, t, false));
        surf.add(angle(f[i], t, false));
        let rule = d1 * d1.dot(opts.gravity).signum();
        flips[0] += usize::from(o2.dot(t) < 0.0);
        flips[1] += usize::from(rule.dot(t) < 0.0);
        flips[2] += usize::from(t.dot(opts.gravity).abs() < 0.3);
        flips[3] += usize::from(o2.dot(t) < 0.0 && rule.dot(t) > 0.0);
        flips[4] += 1;
        signed.orientations[i] = if d1.dot(t) < 0.0 { -d1 } else { d1 };
    }
    eprintln!(
        "{spec}: surface sign: Stage II wrong {}, gravity rule wrong {}, |t·g| < 0.3 {}, \
         Stage II wrong where the rule is right {} of {}",
        flips[0], flips[1], flips[2], flips[3], flips[4]
    );
    eprintln!(
        "{spec}: surface vs coarse GT: inputs folded {:.1}°, Stage I folded {:.1}°, Stage II {:.1}°",
        fin.get(),
        fs1.get(),
        fs2.get()
    );
    let s3 = hair_diffuse::stage3_volume_orientations(&g, inp, &signed, opts).expect("stage III");
    let oracle: Errors = (m..g.len())
        .filter_map(|i| Some(angle(s3.orientations[i], gt[i]?, false)))
        .collect();
    eprintln!(
        "{spec}: volume with GT-signed surface directions (coarse): {}",
        cell(&oracle)
    );
    // The GT's own variation: coarse GT across each volume-volume edge, its coherence, and
    // the 5 mm GT against a coarser one at the node spacing.
    let (mut edge, mut coh, mut wide) = (Mean::default(), Mean::default(), Mean::default());
    let r = setup.nodes.radius;
    for (i, j) in g.edges() {
        if i >= m
            && j >= m
            && let (Some(a), Some(b)) = (gt[i], gt[j])
        {
            edge.add(angle(a, b, false));
        }
    }
    for i in m..g.len() {
        if let Some(c) = setup.gt.coarse(pos[i]) {
            coh.add(f64::from(c.coherence));
            if let (Some(t), Some(w)) = (gt[i], setup.gt.reference.coarse(pos[i], r))
                && w.orientation != glam::Vec3::ZERO
            {
                wide.add(angle(w.orientation, t, false));
            }
        }
    }
    eprintln!(
        "{spec}: GT across volume edges {:.1}° ({}), coherence {:.2}, 5 mm vs {:.1} mm GT {:.1}°",
        edge.get(),
        edge.1,
        coh.get(),
        r * 1e3,
        wide.get()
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
        surf.get(),
        surf.1
    );
}
