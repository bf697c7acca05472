//! Diffusion option variants against the ground truth with perfect surface inputs (the setup
//! of the kit's diffusion accuracy tests, `hair_testkit::diffuse`): every style's case and graph
//! are built once and each variant is scored by both metrics (knn and coarse, see
//! `hair_testkit::diffuse`), over all scored volume nodes and per GT region (loose, gathering,
//! constrained).
//!
//! ```text
//! cargo xtask lab diffuse-sweep --help
//! cargo xtask lab diffuse-sweep --size full --samples 10000 --styles bob,bun \
//!     --variant default --variant edges=uniform --seeds 0,1,2
//! ```
//! A variant (`--variant`, repeatable) is `key=value,key=value` over the defaults (`default` =
//! no change): `lift` (°), `rim`, `root` (m) of [`ScalpBoundary::Gathered`], `normal=1` (the
//! paper's scalp normal), `wt` (`w_surface`), `wn` (`w_scalp`), `wobs` (`w_observed`), `seed`
//! (`seed_threshold`), `coil=rev`, `ramp` (`interface_trust_radius`, m), `edges=uniform` /
//! `edges=inv2` ([`EdgeWeights`]), `loose=vote` / `loose=seed` ([`LooseSigns`]). `--seeds 0,1,2`
//! repeats everything per node-sampler seed (the errors move by 1–2° between sample sets);
//! `--k 8,12` per graph `k` (kNN neighbours, [`hair_diffuse::GraphOptions::k`]). `--report`
//! prints Stage II's report; `--diag` adds the error of each variant by distance from the nearest
//! surface node (5 mm bins) and for surface-adjacent vs interior nodes (both on stderr).

use std::time::Instant;

use hair_diffuse::{
    CoilWrap, DiffusionOptions, EdgeWeights, LooseSigns, NodeOptions, ScalpBoundary,
};
use hair_synth::Style;
use hair_testkit::diffuse::{Ablation, Errors, Metric, Setup};

use super::diffuse_table::{GtFlags, case, style};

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
        default_value = "bob,ponytail,bun"
    )]
    styles: Vec<Style>,
    /// A variant of the diffusion options, `key=value,key=value` over the defaults, or
    /// `default`; repeat the flag for several. Keys: `lift` (°), `rim` (m), `root` (m) of the
    /// gathered scalp boundary; `normal=1` (the paper's scalp normal); `wt` (`w_surface`), `wn`
    /// (`w_scalp`), `wobs` (`w_observed`), `seed` (`seed_threshold`); `coil=rev` (reversed coil
    /// wrap); `ramp` (`interface_trust_radius`, m); `edges=uniform|inv2`; `loose=vote|seed`.
    #[arg(long = "variant", value_name = "SPEC", default_value = "default")]
    variants: Vec<String>,
    /// Node-sampler seeds, comma-separated: everything is repeated per seed.
    #[arg(long, value_delimiter = ',', default_value = "0")]
    seeds: Vec<u64>,
    /// Graph `k` values (kNN neighbours per node), comma-separated: everything is repeated per
    /// `k` [default: `hair_diffuse::GraphOptions::default().k`, 12].
    #[arg(long, value_delimiter = ',')]
    k: Vec<usize>,
    /// Prints Stage II's report of each variant (stderr).
    #[arg(long)]
    report: bool,
    /// Diagnostics of each variant on stderr: the error by distance from the outer surface and
    /// from the scalp, the surface stages against the coarse GT, Stage III with GT-signed
    /// surface directions, and the GT's own variation.
    #[arg(long)]
    diag: bool,
}

fn parse_variant(spec: &str) -> Result<DiffusionOptions, String> {
    let mut o = DiffusionOptions::default();
    if spec == "default" {
        return Ok(o);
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
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| format!("--variant {spec}: {kv:?} is not key=value"))?;
        let f = || {
            v.parse::<f64>()
                .map_err(|_| format!("--variant {spec}: {k}={v:?} is not a number"))
        };
        match k {
            "lift" => lift = f()? as f32,
            "rim" => rim = f()? as f32,
            "root" => root = f()? as f32,
            "normal" => normal = v == "1",
            "wt" => o.w_surface = f()?,
            "wobs" => o.w_observed = f()?,
            "wn" => o.w_scalp = f()?,
            "seed" => o.seed_threshold = f()? as f32,
            "coil" => o.coil_wrap = CoilWrap::Reverse,
            "ramp" => o.interface_trust_radius = f()? as f32,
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
            other => return Err(format!("--variant {spec}: unknown key {other:?}")),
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
    Ok(o)
}

fn cell(e: &Errors) -> String {
    if e.samples == 0 {
        "–".into()
    } else {
        format!("{:.1}/{:.1}", e.mean, e.p90)
    }
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    // Every variant parses before the first (long) case is built.
    let variants = a
        .variants
        .iter()
        .map(|spec| Ok((spec.as_str(), parse_variant(spec)?)))
        .collect::<Result<Vec<_>, String>>()?;
    let ks = if a.k.is_empty() {
        vec![hair_diffuse::GraphOptions::default().k]
    } else {
        a.k.clone()
    };
    println!(
        "preset {}, {} nodes; cells: mean/p90 °, all | loose | gathering | constrained\n",
        a.gt.size.name(),
        a.gt.samples
    );
    println!("| style | variant | knn | coarse | coarse L | coarse G | coarse C |");
    println!("|---|---|---|---|---|---|---|");
    for &style in &a.styles {
        let name = style.name();
        let t = Instant::now();
        let case = case(a.gt.size, style)?;
        for (&seed, &k) in a.seeds.iter().flat_map(|s| ks.iter().map(move |k| (s, k))) {
            let mut setup = Setup::with_node_options(
                &case,
                &NodeOptions::default()
                    .with_target_samples(a.gt.samples)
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
            for (spec, opts) in &variants {
                let s = setup.scored(Ablation::None, opts, None);
                let (_, parts) = s.by_region(Metric::Coarse);
                println!(
                    "| {name} | {spec} | {} | {} | {} | {} | {} |",
                    cell(&s.errors(Metric::Knn)),
                    cell(&s.errors(Metric::Coarse)),
                    cell(&parts[0]),
                    cell(&parts[1]),
                    cell(&parts[2])
                );
                if a.report {
                    let g = setup.graph(true, true);
                    let d = hair_diffuse::diffuse(&g, &setup.nodes.inputs, opts)
                        .map_err(|e| format!("diffuse: {e}"))?;
                    eprintln!("{name} {spec}: {:?}", d.stage2.report);
                }
                if a.diag {
                    diag(&setup, opts, spec);
                }
            }
        }
    }
    Ok(())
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
