//! `cargo xtask eval [--cases DIR] [--styles a,b] [--extra] [--strands N] [--samples N]
//! [--modes lmm,classical] [--config FILE.toml] [--out FILE] [--no-write]`: runs the whole pipeline (`hairgen::reconstruct`)
//! on every ground-truth case in DIR (hair-synth; generated with `cargo xtask fixtures` into
//! `target/synth` when DIR has none; the `Style::EXTRA` cases only with `--extra`, which first
//! generates those DIR lacks, or when `--styles` names them) in
//! two modes — the case's perfect LMM guidance (`views/`), and the classical cues only (no
//! overlays, DoG of the renders) — scores each result against `gt.hair` with hair-eval (the
//! oriented strand error per GT region from `gt.json`'s labels), prints one table and writes it
//! to `docs/benchmark.md` with the machine it ran on.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use hairgen::eval::{EvalContext, EvalOptions, HairRegion, Threshold, evaluate};
use hairgen::render::ViewsDir;
use hairgen::{BustTemplate, Config, Guidance};

struct Row {
    case: String,
    mode: &'static str,
    f1_2: f64,
    f1_3: f64,
    f1_4: f64,
    reversed: f64,
    oriented_mean: f64,
    reversed_last: f64,
    ori_mean: f64,
    ori_p90: f64,
    iou: f64,
    ori2d: f64,
    rooted: f64,
    penetration: f64,
    deep: f64,
    depth_p90: f64,
    seconds: f64,
    stages: Vec<(String, f64)>,
    strands: usize,
    faces: usize,
    /// Field vs the GT coarse-grained over 20 mm (degrees).
    macro_flow: f64,
    /// The curl report: curled share, period (mm), radius (mm), right-handed share, length ×.
    curl: Option<[f64; 5]>,
}

/// Runs the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let root = crate::workspace_root();
    let mut cases = root.join("target/synth");
    let mut out = Some(root.join("docs/benchmark.md"));
    let mut styles: Option<Vec<String>> = None;
    let mut extra = false;
    let mut modes: Vec<&'static str> = vec!["lmm", "classical"];
    let mut cfg = Config::default();
    cfg.trace.strands = 50_000;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = |name: &str| it.next().cloned().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--cases" => cases = val("--cases")?.into(),
            "--out" => out = Some(val("--out")?.into()),
            "--no-write" => out = None,
            "--extra" => extra = true,
            "--modes" => {
                let list = val("--modes")?;
                modes = list
                    .split(',')
                    .map(|m| match m {
                        "lmm" => Ok("lmm"),
                        "classical" => Ok("classical"),
                        other => Err(format!("--modes: unknown mode {other} (lmm, classical)")),
                    })
                    .collect::<Result<_, _>>()?;
            }
            "--styles" => {
                styles = Some(val("--styles")?.split(',').map(str::to_string).collect());
            }
            "--strands" => {
                let v = val("--strands")?;
                cfg.trace.strands = v.parse().map_err(|e| format!("--strands {v}: {e}"))?;
            }
            "--config" => {
                let path = val("--config")?;
                let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
                let strands = cfg.trace.strands;
                cfg = Config::from_toml(&text).map_err(|e| format!("{path}: {e}"))?;
                cfg.trace.strands = strands;
            }
            "--samples" => {
                let v = val("--samples")?;
                cfg.nodes.target_samples = v.parse().map_err(|e| format!("--samples {v}: {e}"))?;
            }
            other => return Err(format!("unknown option {other}; see xtask/src/eval.rs")),
        }
    }
    cfg.validate().map_err(|e| e.to_string())?;
    if !cases.is_dir() {
        println!(
            "xtask eval: no cases in {}; generating them (cargo xtask fixtures)…",
            cases.display()
        );
        crate::fixtures::run(&["--out".into(), cases.display().to_string()])?;
    }
    if extra {
        let missing: Vec<&str> = hair_synth::Style::EXTRA
            .iter()
            .map(|s| s.name())
            .filter(|n| !cases.join(n).join("full.glb").is_file())
            .collect();
        if !missing.is_empty() {
            println!(
                "xtask eval: generating {} (cargo xtask fixtures)…",
                missing.join(", ")
            );
            crate::fixtures::run(&[
                "--out".into(),
                cases.display().to_string(),
                "--no-sheets".into(),
                "--styles".into(),
                missing.join(","),
            ])?;
        }
    }
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&cases)
        .map_err(|e| format!("{}: {e}", cases.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("full.glb").is_file() && p.join("gt.hair").is_file())
        .filter(|p| {
            let name = p
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default();
            match &styles {
                Some(s) => s.contains(&name),
                // The outline styles only on request (they are not in the benchmark table).
                None => extra || !hair_synth::Style::EXTRA.iter().any(|s| s.name() == name),
            }
        })
        .collect();
    dirs.sort();
    if dirs.is_empty() {
        return Err(format!(
            "no cases (full.glb + gt.hair) in {}",
            cases.display()
        ));
    }
    let bust = BustTemplate::bundled().map_err(|e| e.to_string())?;
    let mut rows = Vec::new();
    for dir in &dirs {
        for &mode in &modes {
            let row = run_case(dir, mode, &bust, &cfg)?;
            println!(
                "{:<14} {:<9} F1@2/20 {:.3}  F1@3/30 {:.3}  F1@4/40 {:.3}  reversed {:.1}% (last third {:.1}%) oriented {:.1}°  ori {:.1}°/{:.1}°  IoU {:.3}  2D {:.1}°  rooted {:.1}%  pen {:.2}% (deep {:.2}%, p90 {:.1} mm)  {:.1} s",
                row.case,
                row.mode,
                row.f1_2,
                row.f1_3,
                row.f1_4,
                row.reversed,
                row.reversed_last,
                row.oriented_mean,
                row.ori_mean,
                row.ori_p90,
                row.iou,
                row.ori2d,
                row.rooted,
                row.penetration,
                row.deep,
                row.depth_p90,
                row.seconds
            );
            rows.push(row);
        }
    }
    let md = markdown(&rows, &cfg, &cases);
    if let Some(out) = out {
        std::fs::write(&out, &md).map_err(|e| format!("{}: {e}", out.display()))?;
        println!("xtask eval: wrote {}", out.display());
    }
    Ok(())
}

fn run_case(
    dir: &Path,
    mode: &'static str,
    bust: &BustTemplate,
    base: &Config,
) -> Result<Row, String> {
    let name = dir
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let err = |e: &dyn std::fmt::Display| format!("{name} ({mode}): {e}");
    let (full, _) = hair_mesh::io::read_mesh(&dir.join("full.glb"), hair_mesh::Validation::Clean)
        .map_err(|e| err(&e))?;
    let reference = hair_synth::Reference::load(dir).map_err(|e| err(&e))?;
    let gt = reference.groom();
    let gt_regions: Vec<HairRegion> = reference
        .regions()
        .iter()
        .map(|r| match r {
            hair_synth::Region::Loose => HairRegion::Loose,
            hair_synth::Region::Gathering => HairRegion::Gathering,
            hair_synth::Region::Constrained => HairRegion::Constrained,
        })
        .collect();
    let views = ViewsDir::open(&dir.join("views")).map_err(|e| err(&e))?;
    let mut cfg = base.clone();
    let t = Instant::now();
    let rec = match mode {
        "lmm" => {
            cfg.guidance = Guidance::Auto;
            hairgen::reconstruct(
                hairgen::Input::mesh(&full, Some(&views)),
                bust,
                &cfg,
                &hairgen::Silent,
            )
        }
        _ => {
            // No LMM: the case's cameras, the classical cue, no overlays.
            cfg.guidance = Guidance::Classical;
            cfg.view_size = views.views()[0].camera.width;
            hairgen::reconstruct(
                hairgen::Input::mesh(&full, None),
                bust,
                &cfg,
                &hairgen::Silent,
            )
        }
    }
    .map_err(|e| err(&e))?;
    let seconds = t.elapsed().as_secs_f64();
    let front: Vec<_> = views
        .views()
        .iter()
        .filter(|v| v.name == "front")
        .cloned()
        .collect();
    let ctx = EvalContext::new()
        .with_bust(&bust.mesh)
        .with_scalp(&bust.scalp_patch)
        .with_views(&front)
        .with_field(&rec.samples.positions, &rec.samples.orientations)
        .with_gt_regions(&gt_regions);
    let opts = EvalOptions::default().with_thresholds(vec![
        Threshold::from_mm_deg(2.0, 20.0),
        Threshold::from_mm_deg(3.0, 30.0),
        Threshold::from_mm_deg(4.0, 40.0),
    ]);
    let r = evaluate(&rec.groom, gt, &ctx, &opts).map_err(|e| err(&e))?;
    let f1 = |i: usize| r.f1.get(i).map(|f| f.f1).unwrap_or(f64::NAN);
    let (ori_mean, ori_p90) = r
        .field_orientation
        .as_ref()
        .map(|o| (o.oriented_deg.mean, o.oriented_deg.p90))
        .unwrap_or((f64::NAN, f64::NAN));
    let percent = |f: Option<f64>| f.map_or(f64::NAN, |f| 100.0 * f);
    let oriented = &r.oriented;
    let thirds = &oriented.by_arc_length;
    let mut breakdown = format!(
        "{name} ({mode}) oriented: matched {:.1}%, reversed by third {:.1}/{:.1}/{:.1}%",
        100.0 * oriented.overall.matched_fraction,
        percent(thirds.first.reversed_fraction),
        percent(thirds.middle.reversed_fraction),
        percent(thirds.last.reversed_fraction),
    );
    if let Some(by) = &oriented.by_region {
        for (label, st) in [
            ("loose", &by.loose),
            ("gathering", &by.gathering),
            ("constrained", &by.constrained),
        ] {
            if st.gt_points > 0 {
                let _ = write!(
                    breakdown,
                    ", {label} {:.1}% ({} GT points)",
                    percent(st.reversed_fraction),
                    st.gt_points
                );
            }
        }
    }
    // Macro flow: the field against the GT coarse-grained over 20 mm (about one curl period:
    // the curl axis on curly styles), sign ignored, at up to 4000 field samples.
    let pos = &rec.samples.positions;
    let step = (pos.len() / 4000).max(1);
    let mut macro_err = Vec::new();
    for i in (0..pos.len()).step_by(step) {
        if let Some(c) = reference.coarse(pos[i], 0.02)
            && c.orientation != glam::Vec3::ZERO
        {
            let o = rec.samples.orientations[i].normalize_or_zero();
            if o != glam::Vec3::ZERO {
                macro_err.push(
                    f64::from(o.dot(c.orientation).abs().min(1.0))
                        .acos()
                        .to_degrees(),
                );
            }
        }
    }
    let macro_flow = if macro_err.is_empty() {
        f64::NAN
    } else {
        macro_err.iter().sum::<f64>() / macro_err.len() as f64
    };
    let _ = write!(breakdown, "; macro flow (20 mm GT) {macro_flow:.1}°");
    if let Some(c) = &rec.report.curl {
        let _ = write!(
            breakdown,
            "; curl: {} of {} tiles, {:.0}% of Ω curled, period {:.1} mm, radius {:.2} mm, right-handed {:.0}%",
            c.curled_tiles,
            c.tiles,
            100.0 * c.curled_vertex_share,
            1e3 * c.median_period_m,
            1e3 * c.median_amplitude_m,
            100.0 * c.right_handed_share
        );
        if let Some(l) = &c.layer {
            let _ = write!(
                breakdown,
                "; layer: {} strands, length ×{:.2}, {} shrunk, {} flat",
                l.curled_strands,
                l.length_m[1] / l.length_m[0].max(1e-9),
                l.shrunk_points,
                l.flattened_points
            );
        }
    }
    println!("{breakdown}");
    let oriented_mean = oriented.overall.oriented_deg.map_or(f64::NAN, |o| o.mean);
    let (iou, ori2d) = r
        .views
        .first()
        .map(|v| (v.metrics.iou, v.metrics.orientation_deg.mean))
        .unwrap_or((f64::NAN, f64::NAN));
    Ok(Row {
        case: name,
        mode,
        f1_2: f1(0),
        f1_3: f1(1),
        f1_4: f1(2),
        reversed: percent(oriented.overall.reversed_fraction),
        oriented_mean,
        reversed_last: percent(oriented.by_arc_length.last.reversed_fraction),
        ori_mean,
        ori_p90,
        iou,
        ori2d,
        rooted: r
            .roots
            .as_ref()
            .map(|x| 100.0 * x.rooted_fraction)
            .unwrap_or(f64::NAN),
        penetration: r
            .penetration
            .as_ref()
            .map(|x| 100.0 * x.inside_fraction)
            .unwrap_or(f64::NAN),
        deep: r
            .penetration
            .as_ref()
            .map(|x| 100.0 * x.deep_fraction)
            .unwrap_or(f64::NAN),
        depth_p90: r
            .penetration
            .as_ref()
            .map(|x| x.p90_depth_mm)
            .unwrap_or(f64::NAN),
        seconds,
        stages: rec.report.stage_seconds.clone(),
        strands: rec.groom.strand_count(),
        faces: full.face_count(),
        macro_flow,
        curl: rec.report.curl.as_ref().map(|c| {
            [
                f64::from(c.curled_vertex_share),
                1e3 * f64::from(c.median_period_m),
                1e3 * f64::from(c.median_amplitude_m),
                f64::from(c.right_handed_share),
                c.layer
                    .as_ref()
                    .map_or(1.0, |l| l.length_m[1] / l.length_m[0].max(1e-9)),
            ]
        }),
    })
}

pub(crate) fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .unwrap_or_default();
    format!("{cpu}, {cores} threads, load average {load} when the run ended")
}

fn markdown(rows: &[Row], cfg: &Config, cases: &Path) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Benchmark: the whole pipeline on the ground-truth cases\n"
    );
    let _ = writeln!(
        s,
        "Written by `cargo xtask eval` (xtask/src/eval.rs); do not edit by hand. Cases: hair-synth \
         styles in `{}` (regenerate with `cargo xtask fixtures`). Machine: {}. Pipeline: \
         `hairgen::reconstruct`, {} samples, {} strands, seed {}, release build.\n",
        cases
            .strip_prefix(crate::workspace_root())
            .unwrap_or(cases)
            .display(),
        machine(),
        cfg.nodes.target_samples,
        cfg.trace.strands,
        cfg.seed
    );
    let _ = writeln!(
        s,
        "Modes: **lmm** = the case's perfect LMM guidance (`views/<name>.gray/.parting/.constrained.png`); \
         **classical** = no model (DoG of the grey renders, no overlays, parting none, geometric \
         ponytail/bun detector).\n"
    );
    let _ = writeln!(
        s,
        "Columns: F1 of strand points (1 mm resampling) at radius/angle; strand orientation \
         (hair-eval `oriented`: each GT point matched to the most parallel, sign ignored, of its \
         8 nearest predicted points within 3 mm): reversed % = matches running tip → root, \
         oriented mean° = mean root → tip angle of the matches, reversed % on the last third of \
         the GT strands' arc length; oriented angle error of \
         the diffused volume field vs the GT tangents (mean / p90, degrees); silhouette IoU and \
         2D orientation error (degrees) in the front view; roots on the scalp; bust penetration \
         (points inside; deeper than 2 mm; p90 depth of the inside points, mm); wall seconds of `reconstruct`.\n"
    );
    let _ = writeln!(
        s,
        "| case | mode | faces | strands | F1@2mm/20° | F1@3mm/30° | F1@4mm/40° | reversed % | oriented mean° | reversed % last third | ori mean | ori p90 | IoU | 2D ori-err | rooted % | inside % | deep % | p90 depth mm | seconds |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.3} | {:.1} | {:.1} | {:.2} | {:.2} | {:.1} | {:.1} |",
            r.case,
            r.mode,
            r.faces,
            r.strands,
            r.f1_2,
            r.f1_3,
            r.f1_4,
            r.reversed,
            r.oriented_mean,
            r.reversed_last,
            r.ori_mean,
            r.ori_p90,
            r.iou,
            r.ori2d,
            r.rooted,
            r.penetration,
            r.deep,
            r.depth_p90,
            r.seconds
        );
    }
    let _ = writeln!(
        s,
        "\n## Curl layer and macro flow\n\nPer case: the curl estimate (hair-field `curl`) — share \
         of Ω's vertices curled (radius ≥ 0.5 mm), median period and radius over them, share \
         right-handed — and the layer's length factor (curled / traced strand length); macro flow \
         = the diffused field against the GT coarse-grained over 20 mm (about one curl period, so \
         the curl axis on curly styles), mean degrees, sign ignored. Truth (hair-synth): curly \
         18 mm / 6 mm, coily 8 mm / 4 mm (per strand ±15 % / ±30 %); wavy's 70 mm planar waves \
         are the macro flow's; the other styles are straight.\n"
    );
    let _ = writeln!(
        s,
        "| case | mode | curled % | period mm | radius mm | right-handed % | length × | macro flow° |\n|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let c = r.curl.unwrap_or([f64::NAN; 5]);
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.1} | {:.2} | {:.0} | {:.2} | {:.1} |",
            r.case,
            r.mode,
            100.0 * c[0],
            c[1],
            c[2],
            100.0 * c[3],
            c[4],
            r.macro_flow
        );
    }
    let _ = writeln!(s, "\n## Seconds per stage\n");
    // Columns: every stage name in first-seen order (the classical mode has no "read views").
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        for (n, _) in &r.stages {
            if !names.contains(&n.as_str()) {
                names.push(n);
            }
        }
    }
    let _ = write!(s, "| case | mode |");
    for n in &names {
        let _ = write!(s, " {n} |");
    }
    let _ = writeln!(s);
    let _ = write!(s, "|---|---|");
    for _ in &names {
        let _ = write!(s, "---|");
    }
    let _ = writeln!(s);
    for r in rows {
        let _ = write!(s, "| {} | {} |", r.case, r.mode);
        for n in &names {
            match r.stages.iter().find(|(m, _)| m == n) {
                Some((_, t)) => {
                    let _ = write!(s, " {t:.2} |");
                }
                None => {
                    let _ = write!(s, " – |");
                }
            }
        }
        let _ = writeln!(s);
    }
    s
}
