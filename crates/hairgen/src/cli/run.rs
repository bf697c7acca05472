//! `hairgen run` (a portrait through an LRM, or a mesh; an LMM fills the views) and `hairgen views`.

use super::*;

#[allow(clippy::too_many_arguments)]
pub(crate) fn run_cmd(
    image: Option<PathBuf>,
    mesh: Option<PathBuf>,
    lrm: &str,
    lmm: &str,
    detect_landmarks: Option<&str>,
    out: &Path,
    bust: &BustArgs,
    common: &Common,
) -> Result<(), CliError> {
    refuse_existing(out, common.force)?;
    let cfg = config_from(common, Config::default())?;
    let lmm_cfg = hairgen::models::parse_lmm(lmm)?;
    let detector = match detect_landmarks {
        Some(spec) => {
            let c = hairgen::models::parse_landmarks(spec)?;
            Some(hairgen::models::build_landmarks(&c)?)
        }
        None => None,
    };
    let lrm_cfg = match &image {
        Some(_) => Some(hairgen::models::parse_lrm(lrm)?),
        None => None,
    };
    let bust_t = load_bust(bust)?;
    let t = Instant::now();
    let (full, input) = match (&image, &mesh) {
        (Some(img), _) => {
            let backend =
                hairgen::models::build_lrm(lrm_cfg.as_ref().expect("parsed with --image"))?;
            eprintln!(
                "hairgen: asking the LRM ({lrm}) for a mesh of {}…",
                img.display()
            );
            let m = hairgen::models::mesh_from_portrait(img, &backend)?;
            (m, img.clone())
        }
        (None, Some(m)) => (read_mesh(m)?, m.clone()),
        (None, None) => {
            return Err(CliError::usage(
                "--image/--mesh",
                "give --image PORTRAIT or --mesh MESH",
            ));
        }
    };
    let (landmarks, landmark_report) = match &detector {
        Some(d) => {
            eprintln!(
                "hairgen: asking the landmark detector ({}) about the input's front view…",
                detect_landmarks.unwrap_or_default()
            );
            let (l, r) = hairgen::models::detect_mesh_landmarks(&full, d, cfg.view_size)?;
            (l, Some(r))
        }
        None => (hairgen::pipeline::config_landmarks(&cfg), None),
    };
    let Some(lmm_cfg) = lmm_cfg else {
        return run_reconstruct("run (classical)", out, common.force, &[&input], |p| {
            let mut rec = hairgen::reconstruct(
                Input::Mesh {
                    full: &full,
                    views: None,
                    landmarks: Some(landmarks),
                },
                &bust_t,
                &cfg,
                p,
            )?;
            rec.report.landmark_detector = landmark_report;
            Ok(rec)
        });
    };
    // LMM: render the views, ask the model, then reconstruct from the filled views folder.
    let editor = hairgen::models::build_lmm(&lmm_cfg)?;
    // Ω once: its renders go to the LMM, then the reconstruction continues from it.
    let stage1 = hairgen::pipeline::hair_volume_with_landmarks(&full, &bust_t, &cfg, landmarks)?;
    let (views, scene) = input_views(&stage1, &bust_t, &cfg)?;
    let renders: Vec<_> = scene.iter().map(|s| s.render.clone()).collect();
    let staging = tempfile::tempdir().map_err(|e| PipelineError::write(std::env::temp_dir(), e))?;
    let vdir = staging.path().join("views");
    write_views_folder(&vdir, &views, &renders)?;
    eprintln!(
        "hairgen: asking the LMM ({lmm}) for guidance on {} views…",
        views.len()
    );
    let lmm_report = hairgen::models::fill_views_with_lmm(
        &vdir,
        &views,
        &renders,
        &editor,
        &hairgen::clients::PromptSet::default(),
        &cfg.answers,
    )?;
    let vd = hairgen::render::ViewsDir::open(&vdir)?;
    let spin = Spinner::new("run (LMM)");
    let rec = hairgen::reconstruct(
        Input::Volume {
            stage1: Box::new(stage1),
            views: Some(&vd),
            scene: Some(scene),
        },
        &bust_t,
        &cfg,
        &spin,
    );
    spin.done();
    let mut rec = rec?;
    rec.report.landmark_detector = landmark_report;
    rec.report
        .inputs
        .push((input.display().to_string(), sha256_file(&input)?));
    for (v, k, o) in &lmm_report.answers {
        if o != "image" {
            rec.report.warnings.push(format!("LMM {v}.{k}: {o}"));
        }
    }
    let dir = write_dir_atomically(out, existing(common.force), |tmp| {
        write_reconstruction(tmp, &rec)?;
        // Keep the LMM's answers next to the renders.
        for entry in std::fs::read_dir(&vdir).map_err(|e| PipelineError::Internal(e.to_string()))? {
            let entry = entry.map_err(|e| PipelineError::Internal(e.to_string()))?;
            let to = tmp.join("views").join(entry.file_name());
            std::fs::copy(entry.path(), &to).map_err(|e| PipelineError::write(&to, e))?;
        }
        Ok(())
    })?;
    summary("run (LMM)", &rec, &dir, t.elapsed().as_secs_f64());
    Ok(())
}

/// The standard views of stage 1's Ω and their renders of the aligned input (what an LMM is
/// shown).
fn input_views(
    stage1: &hairgen::pipeline::VolumeStage,
    bust: &BustTemplate,
    cfg: &Config,
) -> Result<
    (
        Vec<hairgen::render::View>,
        Vec<hairgen::pipeline::SceneView>,
    ),
    CliError,
> {
    let omega = &stage1.volume.mesh;
    let views = hairgen::pipeline::standard_views_for(omega, cfg)?;
    let scene = hairgen::pipeline::render_views(
        omega,
        &bust.mesh,
        hairgen::pipeline::Shown::Mesh(&stage1.input),
        &views,
    )?;
    Ok((views, scene))
}

pub(crate) fn views_cmd(
    mesh: &Path,
    out: &Path,
    bust: &BustArgs,
    common: &Common,
) -> Result<(), CliError> {
    let (cfg, bust_t, full) = prepare(out, mesh, bust, common)?;
    let stage1 = hairgen::pipeline::hair_volume(&full, &bust_t, &cfg)?;
    let (views, scene) = input_views(&stage1, &bust_t, &cfg)?;
    let renders: Vec<_> = scene.into_iter().map(|s| s.render).collect();
    let dir = write_dir_atomically(out, existing(common.force), |tmp| {
        write_views_folder(tmp, &views, &renders)
    })?;
    println!(
        "hairgen: wrote {} views to {}; see {} for what to fill in, then run\n  hairgen reconstruct --mesh {} --views {} --out OUT",
        views.len(),
        dir.display(),
        dir.join("PROMPTS.md").display(),
        mesh.display(),
        dir.display()
    );
    Ok(())
}

pub(crate) fn reconstruct_cmd(
    mesh: &Path,
    views: &Path,
    out: &Path,
    bust: &BustArgs,
    common: &Common,
) -> Result<(), CliError> {
    let (cfg, bust_t, full) = prepare(out, mesh, bust, common)?;
    let vd = hairgen::render::ViewsDir::open(views)?;
    run_reconstruct("reconstruct", out, common.force, &[mesh], |p| {
        hairgen::reconstruct(Input::mesh(&full, Some(&vd)), &bust_t, &cfg, p)
    })
}

pub(crate) fn cards_cmd(
    cards: &Path,
    out: &Path,
    bust: &BustArgs,
    common: &Common,
) -> Result<(), CliError> {
    let (cfg, bust_t, m) = prepare(out, cards, bust, common)?;
    run_reconstruct("cards", out, common.force, &[cards], |p| {
        hairgen::reconstruct(Input::Cards(&m), &bust_t, &cfg, p)
    })
}
