//! Diagnostics of Stage II on a constrained coil (the bun) and of the volume error, with
//! perfect surface inputs (the setup of the kit's diffusion accuracy tests,
//! `hair_testkit::diffuse`): per surface region, how many Stage II orientations disagree in sign
//! with the GT tangent of the nearest strand point; opposing coil edges; the gathered error by
//! distance from the bun and height above the scalp; the coil's error by distance from the bun
//! axis; the Stage I directions against the coarse GT (`Reference::coarse`, 5 mm) and the volume
//! error against it, oriented and sign-folded. Everything is printed on stderr.
//!
//! ```text
//! cargo xtask lab diffuse-coil --help
//! cargo xtask lab diffuse-coil --size full --samples 10000 --style bun --lift 5 --root 0.03
//! ```
//! `--lift` / `--rim` / `--root` set [`hair_diffuse::ScalpBoundary::Gathered`] (their defaults
//! here, 10° / 10 mm / 20 mm, are not the crate's); `--reverse` selects
//! [`hair_diffuse::CoilWrap::Reverse`].

#![allow(clippy::needless_range_loop)] // diagnostics index several parallel arrays

use hair_diffuse::Region;
use hair_diffuse::{DiffusionOptions, diffuse};
use hair_synth::Style;
use hair_testkit::diffuse::{Ablation, Setup};

use super::diffuse_table::{GtFlags, case, style};

/// Flags.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    gt: GtFlags,
    /// The style (a hair-synth style name; the diagnostics assume a coil, i.e. the bun).
    #[arg(long, value_parser = style, default_value = "bun")]
    style: Style,
    /// Lift of the gathered scalp boundary (degrees).
    #[arg(long, default_value_t = 10.0)]
    lift: f32,
    /// Hairline rim of the gathered scalp boundary (metres).
    #[arg(long, default_value_t = 0.010)]
    rim: f32,
    /// Root length of the gathered scalp boundary (metres).
    #[arg(long, default_value_t = 0.02)]
    root: f32,
    /// Reverses Stage II's coil wrap (`CoilWrap::Reverse`).
    #[arg(long)]
    reverse: bool,
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let case = case(a.gt.size, a.style)?;
    let setup = Setup::with_samples(&case, a.gt.samples);
    let graph = setup.graph(true, true);
    let inputs = &setup.nodes.inputs;
    let opts =
        DiffusionOptions::default().with_scalp_boundary(hair_diffuse::ScalpBoundary::Gathered {
            lift_deg: a.lift,
            hairline_rim: a.rim,
            root_length: a.root,
        });
    let opts = if a.reverse {
        opts.with_coil_wrap(hair_diffuse::CoilWrap::Reverse)
    } else {
        opts
    };
    let d = diffuse(&graph, inputs, &opts).map_err(|e| format!("diffuse: {e}"))?;
    eprintln!("stage II report: {:?}", d.stage2.report);
    let m = graph.surface_count();
    let pos = graph.positions();
    let mut stats = std::collections::BTreeMap::<&str, [usize; 3]>::new();
    for i in 0..m {
        let key = match inputs.regions[i] {
            Region::Scalp => continue,
            Region::Loose => "loose",
            Region::Gathering { .. } => "gathering",
            Region::Constrained { .. } => "constrained",
        };
        let (j, _) = setup.gt.nearest(pos[i]);
        let t = setup.gt.tangents_of(j);
        let o = d.stage2.orientations[i];
        let e = stats.entry(key).or_default();
        e[0] += 1;
        if o.dot(t) < 0.0 {
            e[1] += 1;
        }
        if d.stage1.directions[i].dot(t).abs() < 0.7 {
            e[2] += 1;
        }
    }
    for (k, v) in &stats {
        eprintln!(
            "{k}: {} nodes, {} ({:.1} %) wrong sign, {} Stage I off by > 45°",
            v[0],
            v[1],
            100.0 * v[1] as f64 / v[0] as f64,
            v[2]
        );
    }
    // Constrained edges whose orientations oppose.
    let (mut edges, mut oppose) = (0usize, 0usize);
    for i in 0..m {
        if !matches!(inputs.regions[i], Region::Constrained { .. }) {
            continue;
        }
        for &j in graph.neighbors(i) {
            let j = j as usize;
            if j <= i || j >= m || !matches!(inputs.regions[j], Region::Constrained { .. }) {
                continue;
            }
            edges += 1;
            if d.stage2.orientations[i].dot(d.stage2.orientations[j]) < -0.5 {
                oppose += 1;
            }
        }
    }
    eprintln!("constrained surface edges {edges}, opposing (o·o < −0.5) {oppose}");
    // Bun centre: centroid of the constrained GT points.
    let cons: Vec<glam::Vec3> = case
        .points
        .iter()
        .zip(&case.regions)
        .filter(|(_, r)| **r == hair_synth::Region::Constrained)
        .map(|(p, _)| *p)
        .collect();
    let centre = cons.iter().copied().sum::<glam::Vec3>() / cons.len().max(1) as f32;
    eprintln!(
        "bun centre {centre:?} ({} constrained GT points)",
        cons.len()
    );
    // Gathering wrong-sign surface nodes by distance from the centre (1 cm bins).
    let mut bins = [[0usize; 2]; 12];
    for i in 0..m {
        if !matches!(inputs.regions[i], Region::Gathering { .. }) {
            continue;
        }
        let (j, _) = setup.gt.nearest(pos[i]);
        let t = setup.gt.tangents_of(j);
        let b = ((pos[i].distance(centre) / 0.01) as usize).min(11);
        bins[b][0] += 1;
        if d.stage2.orientations[i].dot(t) < 0.0 {
            bins[b][1] += 1;
        }
    }
    eprintln!(
        "gathering surface nodes by distance from the bun centre (1 cm bins) [n, wrong]: {bins:?}"
    );
    // Volume error of gathering nodes by distance from the centre and height above scalp.
    let scalp: Vec<usize> = (0..m)
        .filter(|&i| inputs.regions[i] == Region::Scalp)
        .collect();
    let mut vb = [(0.0f64, 0usize); 12];
    let mut hb = [(0.0f64, 0usize); 6];
    let mut hist = [0usize; 6];
    for i in m..graph.len() {
        let Some(t) = setup.gt.orientation_at(pos[i]) else {
            continue;
        };
        let (j, _) = setup.gt.nearest(pos[i]);
        if case.regions[j] != hair_synth::Region::Gathering {
            continue;
        }
        let e = f64::from(d.stage3.orientations[i].dot(t).clamp(-1.0, 1.0))
            .acos()
            .to_degrees();
        let b = ((pos[i].distance(centre) / 0.01) as usize).min(11);
        vb[b].0 += e;
        vb[b].1 += 1;
        let h = scalp
            .iter()
            .map(|&k| pos[k].distance(pos[i]))
            .fold(f32::INFINITY, f32::min);
        let hb_i = ((h / 0.005) as usize).min(5);
        hb[hb_i].0 += e;
        hb[hb_i].1 += 1;
        hist[((e / 30.0) as usize).min(5)] += 1;
    }
    {
        // Near-scalp gathering volume nodes: elevation vs azimuth error.
        let (mut el, mut elabs, mut az, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
        for i in m..graph.len() {
            let Some(t) = setup.gt.orientation_at(pos[i]) else {
                continue;
            };
            let (j, _) = setup.gt.nearest(pos[i]);
            if case.regions[j] != hair_synth::Region::Gathering {
                continue;
            }
            let (k, h) = scalp
                .iter()
                .map(|&k| (k, pos[k].distance(pos[i])))
                .fold((0, f32::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
            if h > 0.01 {
                continue;
            }
            let nn = inputs.normals[k];
            let o = d.stage3.orientations[i];
            let de = f64::from(o.dot(nn).clamp(-1.0, 1.0)).asin().to_degrees()
                - f64::from(t.dot(nn).clamp(-1.0, 1.0)).asin().to_degrees();
            el += de;
            elabs += de.abs();
            let (po, pt) = (
                (o - nn * o.dot(nn)).normalize_or_zero(),
                (t - nn * t.dot(nn)).normalize_or_zero(),
            );
            az += f64::from(po.dot(pt).clamp(-1.0, 1.0)).acos().to_degrees();
            n += 1;
        }
        let k = n.max(1) as f64;
        eprintln!(
            "gathering volume h < 10 mm ({n}): elevation ours − GT mean {:.1}° (|.| {:.1}°), azimuth error {:.1}°",
            el / k,
            elabs / k,
            az / k
        );
    }
    let f = |v: &[(f64, usize)]| {
        v.iter()
            .map(|(e, n)| format!("{:.0}°({n})", e / (*n).max(1) as f64))
            .collect::<Vec<_>>()
            .join(" ")
    };
    eprintln!(
        "gathering volume error by distance from the centre (1 cm): {}",
        f(&vb)
    );
    eprintln!(
        "gathering volume error by height above scalp (5 mm): {}",
        f(&hb)
    );
    eprintln!("gathering volume error histogram (30°): {hist:?}");
    // Scalp nodes: error of the Stage III orientation (≈ the scalp target) vs GT there, and
    // GT / our elevation above the tangent plane, by distance from the centre (2 cm bins).
    let mut sb = [(0.0f64, 0.0f64, 0.0f64, 0usize); 8];
    for &i in &scalp {
        let Some(t) = setup.gt.orientation_at(pos[i]) else {
            continue;
        };
        let o = d.stage3.orientations[i];
        let n = inputs.normals[i];
        let e = f64::from(o.dot(t).clamp(-1.0, 1.0)).acos().to_degrees();
        let b = ((pos[i].distance(centre) / 0.02) as usize).min(7);
        sb[b].0 += e;
        sb[b].1 += f64::from(t.dot(n).clamp(-1.0, 1.0)).asin().to_degrees();
        sb[b].2 += f64::from(o.dot(n).clamp(-1.0, 1.0)).asin().to_degrees();
        sb[b].3 += 1;
    }
    eprintln!(
        "scalp nodes by distance from the centre (2 cm): error / GT elevation / our elevation: {}",
        mean_bins(&sb, |e, g, o| format!("{e:.0}°/{g:.0}°/{o:.0}°"))
    );
    {
        // Coil volume nodes by radial distance ρ from the bun axis (5 mm bins): error, and the
        // mean θ̂ component of GT / ours.
        let ax = glam::Vec3::new(0.0, 0.15, -1.0).normalize();
        let mut rb = [(0.0f64, 0.0f64, 0.0f64, 0usize); 8];
        for i in m..graph.len() {
            let Some(t) = setup.gt.orientation_at(pos[i]) else {
                continue;
            };
            let (j, _) = setup.gt.nearest(pos[i]);
            if case.regions[j] != hair_synth::Region::Constrained {
                continue;
            }
            let r = pos[i] - centre;
            let radial = r - ax * r.dot(ax);
            let rho = radial.length();
            let th = ax.cross(radial).normalize_or_zero();
            let o = d.stage3.orientations[i];
            let e = f64::from(o.dot(t).clamp(-1.0, 1.0)).acos().to_degrees();
            let b = ((rho / 0.005) as usize).min(7);
            rb[b].0 += e;
            rb[b].1 += f64::from(t.dot(th));
            rb[b].2 += f64::from(o.dot(th));
            rb[b].3 += 1;
        }
        eprintln!(
            "coil volume by ρ (5 mm): error / GT θ̂ / ours θ̂: {}",
            mean_bins(&rb, |e, g, o| format!("{e:.0}°/{g:.2}/{o:.2}"))
        );
    }
    {
        // Surface nodes: unoriented angle of the Stage I direction to the coarse GT (5 mm),
        // and the coarse GT's coherence there; volume nodes of the coil by coarse coherence.
        let (mut a, mut coh, mut n) = (0.0f64, 0.0f64, 0usize);
        for i in 0..m {
            if inputs.regions[i] == Region::Scalp || d.stage1.directions[i] == glam::Vec3::ZERO {
                continue;
            }
            let Some(c) = setup.gt.coarse(pos[i]) else {
                continue;
            };
            if c.orientation == glam::Vec3::ZERO {
                continue;
            }
            a += f64::from(d.stage1.directions[i].dot(c.orientation).abs().min(1.0))
                .acos()
                .to_degrees();
            coh += f64::from(c.coherence);
            n += 1;
        }
        let k = n.max(1) as f64;
        eprintln!(
            "surface nodes ({n}): Stage I direction vs coarse GT (unoriented) {:.1}°, coarse coherence {:.2}",
            a / k,
            coh / k
        );
        {
            // All volume nodes: coarse error oriented / unoriented, coarse coherence.
            let (mut eo, mut eu, mut ch, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
            for i in m..graph.len() {
                let Some(c) = setup.gt.coarse(pos[i]) else {
                    continue;
                };
                if c.orientation == glam::Vec3::ZERO {
                    continue;
                }
                let e = f64::from(d.stage3.orientations[i].dot(c.orientation).clamp(-1.0, 1.0))
                    .acos()
                    .to_degrees();
                eo += e;
                eu += e.min(180.0 - e);
                ch += f64::from(c.coherence);
                n += 1;
            }
            let k = n.max(1) as f64;
            eprintln!(
                "volume nodes ({n}): coarse error {:.1}° oriented, {:.1}° unoriented; coarse coherence {:.2}",
                eo / k,
                eu / k,
                ch / k
            );
        }
        let mut cb = [(0.0f64, 0usize); 5];
        for i in m..graph.len() {
            let Some(c) = setup.gt.coarse(pos[i]) else {
                continue;
            };
            if c.orientation == glam::Vec3::ZERO {
                continue;
            }
            let (j, _) = setup.gt.nearest(pos[i]);
            if case.regions[j] != hair_synth::Region::Constrained {
                continue;
            }
            let e = f64::from(d.stage3.orientations[i].dot(c.orientation).clamp(-1.0, 1.0))
                .acos()
                .to_degrees();
            let b = ((c.coherence * 5.0) as usize).min(4);
            cb[b].0 += e;
            cb[b].1 += 1;
        }
        eprintln!(
            "constrained volume nodes by coarse coherence (0.2 bins): coarse error {}",
            cb.iter()
                .map(|(e, n)| format!("{:.0}°({n})", e / (*n).max(1) as f64))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    let (all, parts) = setup.errors_by_region(Ablation::None, &opts);
    eprintln!(
        "volume: all {all}\n loose {}\n gathering {}\n constrained {}",
        parts[0], parts[1], parts[2]
    );
    Ok(())
}

/// Per bin of `(Σa, Σb, Σc, n)`: the three means formatted by `f`, then `(n)`; space-separated.
fn mean_bins(bins: &[(f64, f64, f64, usize)], f: impl Fn(f64, f64, f64) -> String) -> String {
    bins.iter()
        .map(|(a, b, c, n)| {
            let k = (*n).max(1) as f64;
            format!("{}({n})", f(a / k, b / k, c / k))
        })
        .collect::<Vec<_>>()
        .join(" ")
}
