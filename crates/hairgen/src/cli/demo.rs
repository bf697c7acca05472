//! `hairgen demo`.

use super::*;

pub(crate) fn demo(out: &Path, common: &Common) -> Result<(), CliError> {
    refuse_existing(out, common.force)?;
    let mut base = Config::default();
    // The demo favours speed: 512² views, 20k strands (flags override).
    base.view_size = 512;
    base.trace.strands = 20_000;
    let cfg = config_from(common, base)?;
    let fixtures = hairgen::bust::bundled_fixtures_dir();
    let bust = BustTemplate::bundled()?;
    let t = Instant::now();

    // 1. Ground-truth ponytail: its LRM-like mesh + perfect LMM guidance (hair-synth fixture).
    let case = fixtures.join("synth").join("ponytail");
    let full = read_mesh(&case.join("full.glb"))?;
    let views = hairgen::render::ViewsDir::open(&case.join("views"))?;
    let spin = Spinner::new("ponytail (GT fixture, LMM guidance)");
    let t_gt = Instant::now();
    let gt_rec = hairgen::reconstruct(Input::mesh(&full, Some(&views)), &bust, &cfg, &spin);
    spin.done();
    let gt_rec = gt_rec?;
    let gt = read_any_groom(&case.join("gt.hair"))?;
    let scalp_q = &bust.scalp_patch;
    let ctx = hairgen::eval::EvalContext::new()
        .with_bust(&bust.mesh)
        .with_scalp(scalp_q);
    let eval = hairgen::eval::evaluate(
        &gt_rec.groom,
        &gt,
        &ctx,
        &hairgen::eval::EvalOptions::default(),
    )
    .map_err(|e| PipelineError::Internal(format!("scoring the demo against its GT: {e}")))?;

    // 2. MakeHuman ponytail proxy (hair cards), classical guidance from its strand texture.
    let cards = read_mesh(&fixtures.join("hair").join("ponytail01").join("hair.obj"))?;
    let s_gt = t_gt.elapsed().as_secs_f64();
    let spin = Spinner::new("ponytail01 (MakeHuman cards, classical)");
    let t_mh = Instant::now();
    let mh_rec = hairgen::reconstruct(Input::Cards(&cards), &bust, &cfg, &spin);
    spin.done();
    let s_mh = t_mh.elapsed().as_secs_f64();
    let mh_rec = mh_rec?;

    let dir = write_dir_atomically(out, existing(common.force), |tmp| {
        let a = tmp.join("ponytail_gt");
        let b = tmp.join("ponytail01_cards");
        for d in [&a, &b] {
            std::fs::create_dir_all(d).map_err(|e| PipelineError::write(d, e))?;
        }
        write_reconstruction(&a, &gt_rec)?;
        let eval_path = a.join("eval.json");
        std::fs::write(&eval_path, eval.to_json())
            .map_err(|e| PipelineError::write(&eval_path, e))?;
        write_reconstruction(&b, &mh_rec)
    })?;
    let secs = t.elapsed().as_secs_f64();
    summary(
        "ponytail (GT fixture)",
        &gt_rec,
        &dir.join("ponytail_gt"),
        s_gt,
    );
    for f in &eval.f1 {
        println!(
            "  vs ground truth: F1@{:.0}mm/{:.0}° = {:.3} (precision {:.3}, recall {:.3})",
            f.radius_mm, f.angle_deg, f.f1, f.precision, f.recall
        );
    }
    summary(
        "ponytail01 (MakeHuman cards)",
        &mh_rec,
        &dir.join("ponytail01_cards"),
        s_mh,
    );
    println!(
        "hairgen: demo finished in {secs:.1} s; open {}",
        dir.display()
    );
    Ok(())
}
