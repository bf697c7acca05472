//! `cargo xtask lab field-table`: accuracy tables of the surface direction field on hair-synth
//! ground truth, per style × cue.
//!
//! Data (`--data`): `small` / `medium` (generated with `SynthOptions::small()` /
//! `SynthOptions::medium()`, degraded sets from `hair_synth::render::degraded_sets`) or `full`
//! (the case folders `<--dir>/<style>/`, default `target/synth/<style>/`, written by
//! `cargo xtask fixtures`: `full.glb`, `gt.*`, `views/`, `degraded/<kind>/`, read as the pipeline
//! reads them).
//!
//! Metrics (see `hair_testkit::field::Score`): `plane` = mean unoriented angle between the
//! vertex direction and the nearest GT tangent projected onto the vertex's tangent plane, over
//! the observed vertices whose nearest GT point is within `OUTER_DISTANCE` (5 mm, the outer
//! layer); `raw` = the angle to the GT tangent as it is, over all observed vertices (the
//! issue's literal metric); `coarse` = the plane angle to the coarse-grained GT
//! (`Reference::coarse` at `GT_FIELD_RADIUS` 5 mm, its oriented mean sign-folded) over the outer
//! layer; `coarse-dir` the same with the coarse GT's principal direction. Four tables: `plane`,
//! `coarse`, `coarse-dir`, `raw` (stdout, Markdown); per style a line per cue with every metric
//! (stderr).
//!
//! Cues: `oracle` (GT tangents projected into each view, lifted and aggregated like guidance:
//! the floor of lifting + aggregation + metric), `gray` (perfect LMM-style guidance, structure
//! tensor), `blur_noise` / `wrong_orientation` / `missing_view` (the degraded gray sets), `dog`
//! (difference of Gaussians + local contrast of the untextured render), `curvature` (minimum
//! principal curvature direction of Ω); `--gabor` adds `gray-gabor`.
//!
//! Lifting options (default `LiftOptions::default()`): `--incidence P`, `--robust N`,
//! `--scale S`, `--n0 N0`, `--pooled` (no view balancing), `--spatial MM` (σ of the spatial
//! consensus, 0 = off), `--rings N` (smoothing rings), `--no-project` (no tangent-plane
//! projection); structure tensor kernel: `--kernel K` (a fixed K px; default: 19 px at 256²
//! scaled with the view width, 29 px at 384², 39 px at 512²). `--sweep K1,K2,..`: per fixed
//! kernel size one line per style with the gray and degraded cues' plane/coarse/raw means
//! (instead of the tables).
//!
//! Perfect gray (`hair_synth::render::gray_image`): `--regen-gray` redraws the gray images and
//! the degraded gray sets from the case's GT with the current `gray_image` (for case folders
//! whose gray images another `gray_image` drew: the full-size data under target/synth);
//! `--gray-sweep T1,T2,..` (mm, `inf` = no top-layer test: every strand is drawn) with
//! `--gray-window R` (px, default `GRAY_TOP_WINDOW`) prints per top-layer tolerance the oracle,
//! gray and degraded cues' plane/coarse/raw means (instead of the tables). `--tie` prints, for
//! the oracle and gray fields, how many observed vertices are > 25° off (nearest GT tangent on
//! the tangent plane; and the coarse GT) by distance to the tie (styles with a tie), and how
//! the gray field's error near the tie relates to the views' disagreement.
//!
//! Run (`cargo xtask lab field-table --help` lists the flags):
//!
//! ```text
//! cargo xtask lab field-table --data medium --styles bob,ponytail
//! cargo xtask lab field-table --data medium --gray-sweep 1,2,inf --gray-window 1
//! ```

use std::path::PathBuf;
use std::time::Instant;

use glam::Vec3;
use hair_field::{
    GaborOptions, LiftOptions, OrientationMethod, OrientationOptions, StructureTensorOptions,
    VertexField,
};
use hair_synth::{Style, SynthOptions};
use hair_testkit::field::{
    self as common, CaseInputs, Images, Prep, Score, cue_fields, field_from_images,
};

/// The case data a table is measured on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Data {
    /// Generated with `SynthOptions::small()` (256² views).
    Small,
    /// Generated with `SynthOptions::medium()` (384² views).
    Medium,
    /// The full-size case folders of `cargo xtask fixtures` (`--dir`).
    Full,
}

impl Data {
    /// The name printed in the tables.
    fn name(self) -> &'static str {
        match self {
            Data::Small => "small",
            Data::Medium => "medium",
            Data::Full => "full",
        }
    }
}

/// A hair-synth style by name (`Style::from_name`).
pub(super) fn parse_style(s: &str) -> Result<Style, String> {
    Style::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Style::EVERY.iter().map(|s| s.name()).collect();
        format!("unknown style {s} (one of {})", names.join(", "))
    })
}

/// Flags of `cargo xtask lab field-table`.
#[derive(clap::Args)]
pub struct Args {
    /// Case data: generated small / medium cases, or the full-size case folders under --dir.
    #[arg(long, value_enum, default_value = "medium")]
    data: Data,
    /// Styles, comma-separated (default: every benchmark style, `Style::ALL`).
    #[arg(long, value_delimiter = ',', value_parser = parse_style)]
    styles: Vec<Style>,
    /// Folder of the full-size case folders (one per style), read with --data full (default:
    /// the workspace's `target/synth`, where `cargo xtask fixtures` writes them).
    #[arg(long)]
    dir: Option<PathBuf>,
    /// Add the gray guidance through the Gabor estimator (`gray-gabor` column).
    #[arg(long)]
    gabor: bool,
    /// Exponent p of the lifting's incidence weight |l·n|^p (default 0: no incidence weight).
    #[arg(long, value_name = "P")]
    incidence: Option<f32>,
    /// Robust re-weighting iterations of the lifting (default 2; 0 = plain weighted mean).
    #[arg(long, value_name = "N")]
    robust: Option<usize>,
    /// Scale of the lifting's robust weight, as the sine of an angle (default 0.5).
    #[arg(long, value_name = "S")]
    scale: Option<f32>,
    /// Samples n₀ at which a view's vote reaches half its weight (default 4).
    #[arg(long, value_name = "N0")]
    n0: Option<f32>,
    /// No view balancing: pool every view's samples.
    #[arg(long)]
    pooled: bool,
    /// σ of the lifting's spatial consensus in millimetres, 0 = off (default 20 mm).
    #[arg(long, value_name = "MM")]
    spatial: Option<f32>,
    /// Smoothing rings of the vertex field (default 3).
    #[arg(long, value_name = "N")]
    rings: Option<usize>,
    /// No projection of the vertex tensors onto the tangent planes (default: projected).
    #[arg(long)]
    no_project: bool,
    /// A fixed structure tensor kernel of K pixels at every view size (default: 19 px at 256²,
    /// scaled with the view width).
    #[arg(long, value_name = "K")]
    kernel: Option<usize>,
    /// Kernel sweep: per fixed kernel size (pixels, comma-separated) one line per style with the
    /// gray and degraded cues' plane/coarse/raw means, instead of the tables.
    #[arg(long, value_delimiter = ',', value_name = "K1,K2,..")]
    sweep: Vec<usize>,
    /// Redraw the gray images and degraded gray sets from the case's GT with the current
    /// `gray_image` (top layer 2 mm, window 1 px) before measuring.
    #[arg(long)]
    regen_gray: bool,
    /// Top-layer sweep of the perfect gray: per tolerance (millimetres, comma-separated; `inf` =
    /// no top-layer test) the oracle, gray and degraded cues' plane/coarse/raw means, instead of
    /// the tables.
    #[arg(long, value_delimiter = ',', value_name = "T1,T2,..")]
    gray_sweep: Vec<f32>,
    /// Window radius of --gray-sweep's front-most strand depth, in pixels (default
    /// `GRAY_TOP_WINDOW`, 1).
    #[arg(long, value_name = "R", default_value_t = hair_synth::render::GRAY_TOP_WINDOW)]
    gray_window: usize,
    /// Report the vertices > 25° off by distance to the tie, and the views' disagreement near
    /// it (styles with a tie).
    #[arg(long)]
    tie: bool,
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let data = a.data.name();
    let mut st = OrientationOptions::default();
    if let Some(k) = a.kernel {
        st = st.with_structure_tensor(StructureTensorOptions::default().with_kernel_size(k));
    }
    let mut lift = LiftOptions::default();
    if let Some(p) = a.incidence {
        lift = lift.with_incidence_power(p);
    }
    if let Some(n) = a.robust {
        lift = lift.with_robust_iterations(n);
    }
    if let Some(n0) = a.n0 {
        lift = lift.with_view_saturation(n0);
    }
    if let Some(mm) = a.spatial {
        lift = lift.with_spatial_sigma(mm * 1e-3);
    }
    if let Some(n) = a.rings {
        lift = lift.with_smooth_rings(n);
    }
    if a.no_project {
        lift = lift.with_tangent_projection(false);
    }
    if a.pooled {
        lift = lift.with_balance_views(false);
    }
    if let Some(s) = a.scale {
        lift = lift.with_robust_scale(s);
    }
    let gray_sweep: Vec<f32> = a.gray_sweep.iter().map(|t| t * 1e-3).collect();
    let styles = if a.styles.is_empty() {
        Style::ALL.to_vec()
    } else {
        a.styles.clone()
    };
    let dir = a
        .dir
        .clone()
        .unwrap_or_else(|| crate::workspace_root().join("target/synth"));
    let mut rows: Vec<(String, Vec<(&'static str, Score)>)> = Vec::new();
    for style in styles {
        let t0 = Instant::now();
        let mut c: CaseInputs = match a.data {
            Data::Small | Data::Medium => {
                let o = if a.data == Data::Small {
                    SynthOptions::small()
                } else {
                    SynthOptions::medium()
                };
                let case = hair_synth::generate(style, &o)
                    .map_err(|e| format!("generate {}: {e}", style.name()))?;
                common::generated_inputs(&case)
            }
            Data::Full => {
                let d = dir.join(style.name());
                if !d.join("full.glb").is_file() {
                    return Err(format!(
                        "--data full: no case folder {} (--dir; write it with `cargo xtask fixtures`)",
                        d.display()
                    ));
                }
                common::folder_inputs(&d)
            }
        };
        if a.regen_gray {
            let (g, d) = common::regenerated_gray(
                &c,
                hair_synth::render::GRAY_TOP_TOLERANCE,
                hair_synth::render::GRAY_TOP_WINDOW,
            );
            c.gray = g;
            c.degraded = d;
        }
        let t_in = t0.elapsed().as_secs_f64();
        if !gray_sweep.is_empty() {
            let sweep = GraySweep {
                tops: &gray_sweep,
                window: a.gray_window,
                tie: a.tie,
            };
            sweep_gray(style.name(), data, &c, &st, &lift, &sweep);
            continue;
        }
        if !a.sweep.is_empty() {
            sweep_kernels(style.name(), data, &c, &st, &lift, &a.sweep);
            continue;
        }
        let fields = cue_fields(&c, &st, &lift);
        if a.tie {
            for (k, f) in fields.iter().take(2) {
                tie_report(style.name(), k, &c, f);
            }
            tie_views(style.name(), "gray", &c, &c.gray, &st, &lift);
        }
        let mut cells: Vec<(&'static str, Score)> =
            fields.iter().map(|(k, f)| (*k, c.score(f))).collect();
        if a.gabor {
            let g = OrientationOptions::default()
                .with_method(OrientationMethod::Gabor)
                .with_gabor(GaborOptions::default());
            let f = field_from_images(&c.scene, &c.rendered, &c.gray, Prep::Direct, &g);
            cells.push(("gray-gabor", c.score(&f)));
        }
        let g = cells[1].1;
        eprintln!(
            "{} ({data}): {} vertices, {} observed, {} in the outer layer; inputs {t_in:.1} s, total {:.1} s",
            style.name(),
            g.vertices,
            g.observed,
            g.outer,
            t0.elapsed().as_secs_f64()
        );
        for (k, s) in &cells {
            eprintln!(
                "  {k:>17}: plane(outer) {:.2}°  coarse {:.2}°  coarse-dir {:.2}°  raw(outer) {:.2}°  plane(all) {:.2}°  raw(all) {:.2}° (median {:.2}°)",
                s.outer_plane_deg,
                s.coarse_deg,
                s.coarse_dir_deg,
                s.outer_raw_deg,
                s.plane_mean_deg,
                s.mean_deg,
                s.median_deg
            );
        }
        rows.push((style.name().to_string(), cells));
    }
    print_tables(data, &rows);
    Ok(())
}

/// The four Markdown tables (plane, coarse, coarse-dir, raw) of the measured rows.
fn print_tables(data: &str, rows: &[(String, Vec<(&'static str, Score)>)]) {
    let Some((_, first)) = rows.first() else {
        return;
    };
    let header: Vec<&str> = first.iter().map(|(k, _)| *k).collect();
    for (title, pick) in [
        (
            "plane (outer layer, GT ≤ 5 mm)",
            (|s: &Score| s.outer_plane_deg) as fn(&Score) -> f64,
        ),
        (
            "coarse (GT averaged over 5 mm, oriented mean; outer layer)",
            |s: &Score| s.coarse_deg,
        ),
        (
            "coarse-dir (GT averaged over 5 mm, principal direction; outer layer)",
            |s: &Score| s.coarse_dir_deg,
        ),
        ("raw (all observed)", |s: &Score| s.mean_deg),
    ] {
        println!("\n{data}: {title}, degrees\n");
        println!("| style | {} | observed | outer |", header.join(" | "));
        println!("|---|{}---|---|", "---|".repeat(header.len()));
        for (name, cells) in rows {
            let v: Vec<String> = cells
                .iter()
                .map(|(_, s)| format!("{:.1}", pick(s)))
                .collect();
            let g = cells[1].1;
            println!(
                "| {name} | {} | {}/{} | {} |",
                v.join(" | "),
                g.observed,
                g.vertices,
                g.outer
            );
        }
    }
}

/// `--sweep`: per kernel size, the gray and degraded cues' scores (both metrics), one line per
/// (style, kernel): `sweep <style> <data> k <K>: <cue> plane/raw ...`.
fn sweep_kernels(
    name: &str,
    data: &str,
    c: &CaseInputs,
    base: &OrientationOptions,
    lift: &LiftOptions,
    kernels: &[usize],
) {
    for &k in kernels {
        let st = base
            .clone()
            .with_structure_tensor(StructureTensorOptions::default().with_kernel_size(k));
        let sets = guidance_sets(&c.gray, &c.degraded);
        let cells: Vec<String> = sets
            .iter()
            .map(|(kind, imgs)| {
                let f = common::field_from_images_with(
                    &c.scene,
                    &c.rendered,
                    imgs,
                    Prep::Direct,
                    &st,
                    lift,
                );
                let s = c.score(&f);
                format!(
                    "{kind} {:.2}/{:.2}/{:.2}",
                    s.outer_plane_deg, s.coarse_deg, s.mean_deg
                )
            })
            .collect();
        println!(
            "sweep {name} {data} k {k} (plane/coarse/raw): {}",
            cells.join("  ")
        );
    }
}

/// What `--gray-sweep` sweeps.
struct GraySweep<'a> {
    /// Top-layer tolerances (metres).
    tops: &'a [f32],
    /// Window radius (pixels).
    window: usize,
    /// Also the `--tie` reports.
    tie: bool,
}

/// `--gray-sweep`: per top-layer tolerance, the oracle, gray and degraded cues' scores.
fn sweep_gray(
    name: &str,
    data: &str,
    c: &CaseInputs,
    st: &OrientationOptions,
    lift: &LiftOptions,
    sweep: &GraySweep,
) {
    let window = sweep.window;
    let oracle: Vec<_> = c
        .rendered
        .iter()
        .map(|r| common::oracle_orientation(&c.scene, r, &c.reference))
        .collect();
    let fo = common::field_from_orientations_with(&c.scene, &c.rendered, &oracle, lift);
    let o = c.score(&fo);
    println!(
        "gray-sweep {name} {data} oracle (plane/coarse/raw): {:.2}/{:.2}/{:.2}",
        o.outer_plane_deg, o.coarse_deg, o.mean_deg
    );
    if sweep.tie {
        tie_report(name, "oracle", c, &fo);
    }
    for &top in sweep.tops {
        let t = Instant::now();
        let (gray, degraded) = common::regenerated_gray(c, top, window);
        let lit = lit_fraction(c, &gray);
        let sets = guidance_sets(&gray, &degraded);
        let mut gray_field = None;
        let cells: Vec<String> = sets
            .iter()
            .map(|(kind, imgs)| {
                let f = common::field_from_images_with(
                    &c.scene,
                    &c.rendered,
                    imgs,
                    Prep::Direct,
                    st,
                    lift,
                );
                let s = c.score(&f);
                if *kind == "gray" {
                    gray_field = Some(f);
                }
                format!(
                    "{kind} {:.2}/{:.2}/{:.2}",
                    s.outer_plane_deg, s.coarse_deg, s.mean_deg
                )
            })
            .collect();
        println!(
            "gray-sweep {name} {data} top {:.1} mm window {window} lit {lit:.3} ({:.1} s): {}",
            top * 1e3,
            t.elapsed().as_secs_f64(),
            cells.join("  ")
        );
        if sweep.tie
            && let Some(f) = gray_field
        {
            tie_report(name, &format!("gray top {:.1} mm", top * 1e3), c, &f);
        }
    }
}

/// Lit fraction (> 0.5) of the hair pixels over all views.
fn lit_fraction(c: &CaseInputs, gray: &Images) -> f64 {
    let (mut lit, mut hair) = (0usize, 0usize);
    for (r, g) in c.rendered.iter().zip(gray) {
        let Some(g) = g else { continue };
        for (i, m) in r.mask.iter().enumerate() {
            if *m {
                hair += 1;
                if g.data[i] > 0.5 {
                    lit += 1;
                }
            }
        }
    }
    lit as f64 / hair.max(1) as f64
}

/// The tie of a case: the mean of the first constrained GT point of each tied strand; `None`
/// for a style without a tie.
fn tie_point(c: &CaseInputs) -> Option<Vec3> {
    let g = c.reference.groom();
    let (mut tie, mut nt) = (Vec3::ZERO, 0usize);
    for (s, t) in c.reference.tie_index().iter().enumerate() {
        if let Some(t) = t {
            let k = g.offsets()[s] + t;
            if k < g.offsets()[s + 1] {
                tie += g.points()[k];
                nt += 1;
            }
        }
    }
    (nt > 0).then(|| tie / nt as f32)
}

/// `--tie`: observed vertices > 25° off (nearest GT tangent projected on the tangent plane;
/// the coarse GT) by distance to the tie ([`tie_point`]), bins < 2, < 4, < 8, < 16, ≥ 16 cm.
fn tie_report(name: &str, cue: &str, c: &CaseInputs, f: &VertexField) {
    let Some(tie) = tie_point(c) else {
        return;
    };
    let bins = [0.02f32, 0.04, 0.08, 0.16, f32::INFINITY];
    let (mut far, mut far_c, mut obs) = ([0usize; 5], [0usize; 5], [0usize; 5]);
    let (mut conf_far, mut conf_ok) = ((0.0f64, 0usize), (0.0f64, 0usize));
    let cos25 = 25f32.to_radians().cos();
    for (v, p) in c.scene.omega.positions().iter().enumerate() {
        if !f.observed[v] {
            continue;
        }
        let Some((t, _)) = c.gt.nearest[v] else {
            continue;
        };
        let n = c.gt.normals[v];
        let d = f.directions[v].normalize_or_zero();
        let tp = (t - t.dot(n) * n).normalize_or_zero();
        let b = bins.iter().position(|&e| p.distance(tie) < e).unwrap_or(4);
        obs[b] += 1;
        let off = d.dot(tp).abs() < cos25;
        if off {
            far[b] += 1;
        }
        if b == 0 {
            let cf = f64::from(f.confidence[v]);
            if off {
                conf_far.0 += cf;
                conf_far.1 += 1;
            } else {
                conf_ok.0 += cf;
                conf_ok.1 += 1;
            }
        }
        if let Some((o, _)) = c.gt.coarse[v] {
            let op = (o - o.dot(n) * n).normalize_or_zero();
            if d.dot(op).abs() < cos25 {
                far_c[b] += 1;
            }
        }
    }
    println!(
        "tie {name} {cue}: > 25° off by distance to the tie (<2, <4, <8, <16, ≥16 cm): plane {far:?}, coarse {far_c:?} of {obs:?}; <2 cm: {:.1} % plane; confidence there off {:.3} / ok {:.3}",
        100.0 * far[0] as f64 / obs[0].max(1) as f64,
        conf_far.0 / conf_far.1.max(1) as f64,
        conf_ok.0 / conf_ok.1.max(1) as f64,
    );
}

/// `--tie` (gray field): near the tie (< 2 cm), per observed vertex the fields of each view
/// alone; how the error of the combined field relates to the views' disagreement (the largest
/// angle between two views' directions at the vertex) and to the number of views.
fn tie_views(
    name: &str,
    cue: &str,
    c: &CaseInputs,
    imgs: &Images,
    st: &OrientationOptions,
    lift: &LiftOptions,
) {
    let Some(tie) = tie_point(c) else {
        return;
    };
    let all = common::field_from_images_with(&c.scene, &c.rendered, imgs, Prep::Direct, st, lift);
    let single: Vec<VertexField> = (0..imgs.len())
        .map(|j| {
            let one: Images = imgs
                .iter()
                .enumerate()
                .map(|(i, im)| if i == j { im.clone() } else { None })
                .collect();
            common::field_from_images_with(&c.scene, &c.rendered, &one, Prep::Direct, st, lift)
        })
        .collect();
    let ang = |a: Vec3, b: Vec3| {
        a.normalize_or_zero()
            .dot(b.normalize_or_zero())
            .abs()
            .min(1.0)
            .acos()
            .to_degrees()
    };
    // Rows: (error, disagreement, views, best single-view error, anisotropy).
    let mut rows = Vec::new();
    for (v, p) in c.scene.omega.positions().iter().enumerate() {
        if !all.observed[v] || p.distance(tie) >= 0.02 {
            continue;
        }
        let Some((t, _)) = c.gt.nearest[v] else {
            continue;
        };
        let n = c.gt.normals[v];
        let tp = t - t.dot(n) * n;
        let err = ang(all.directions[v], tp);
        let ds: Vec<(usize, Vec3)> = single
            .iter()
            .enumerate()
            .filter(|(_, f)| f.observed[v])
            .map(|(j, f)| (j, f.directions[v]))
            .collect();
        let mut dis = 0.0f32;
        for a in &ds {
            for b in &ds {
                dis = dis.max(ang(a.1, b.1));
            }
        }
        let best = ds
            .iter()
            .map(|d| ang(d.1, tp))
            .fold(f32::INFINITY, f32::min);
        rows.push((err, dis, ds.len(), best, all.confidence[v]));
    }
    let off: Vec<_> = rows.iter().filter(|r| r.0 > 25.0).collect();
    let ok: Vec<_> = rows.iter().filter(|r| r.0 <= 25.0).collect();
    let m = |v: &[&(f32, f32, usize, f32, f32)], f: fn(&(f32, f32, usize, f32, f32)) -> f32| {
        v.iter().map(|r| f(r)).sum::<f32>() / v.len().max(1) as f32
    };
    println!(
        "tie-views {name} {cue}: <2 cm {} observed, {} > 25° off; off: disagreement {:.1}°, views {:.2}, best single view {:.1}°, anisotropy {:.3}; ok: disagreement {:.1}°, views {:.2}, best single {:.1}°, anisotropy {:.3}",
        rows.len(),
        off.len(),
        m(&off, |r| r.1),
        m(&off, |r| r.2 as f32),
        m(&off, |r| r.3),
        m(&off, |r| r.4),
        m(&ok, |r| r.1),
        m(&ok, |r| r.2 as f32),
        m(&ok, |r| r.3),
        m(&ok, |r| r.4),
    );
    for lim in [20.0f32, 40.0, 60.0] {
        let hi: Vec<_> = rows.iter().filter(|r| r.1 > lim).collect();
        println!(
            "tie-views {name} {cue}: disagreement > {lim}°: {} vertices, {} of them > 25° off",
            hi.len(),
            hi.iter().filter(|r| r.0 > 25.0).count()
        );
    }
}

/// The gray set and each degraded set, named.
fn guidance_sets<'a>(
    gray: &'a Images,
    degraded: &'a [(&'static str, Images)],
) -> Vec<(&'a str, &'a Images)> {
    std::iter::once(("gray", gray))
        .chain(degraded.iter().map(|(kind, imgs)| (*kind, imgs)))
        .collect()
}
