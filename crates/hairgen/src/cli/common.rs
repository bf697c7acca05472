//! What the commands share: reading inputs, the configuration from flags, refusing an existing output, the spinner and the run summary.

use super::*;

pub(crate) fn config_from(common: &Common, base: Config) -> Result<Config, CliError> {
    common
        .overrides()
        .apply(base)
        .map_err(|e| CliError::Pipeline(PipelineError::Config(e)))
}

pub(crate) fn load_bust(b: &BustArgs) -> Result<BustTemplate, CliError> {
    match (&b.bust, &b.scalp, &b.landmarks) {
        (Some(m), Some(s), Some(l)) => BustTemplate::load(m, s, l),
        _ => BustTemplate::bundled(),
    }
    .map_err(CliError::from)
}

pub(crate) fn read_mesh(path: &Path) -> Result<hair_mesh::TriMesh, CliError> {
    if !path.is_file() {
        return Err(CliError::input(path.display(), "no such file"));
    }
    hair_mesh::io::read_mesh(path, hair_mesh::Validation::Clean)
        .map(|(m, _)| m)
        .map_err(|e| CliError::input(path.display(), e))
}

pub(crate) fn sha256_file(path: &Path) -> Result<String, CliError> {
    use sha2::Digest;
    let bytes = std::fs::read(path).map_err(|e| CliError::input(path.display(), e))?;
    Ok(format!("{:x}", sha2::Sha256::digest(&bytes)))
}

pub(crate) fn existing(force: bool) -> Existing {
    if force {
        Existing::Replace
    } else {
        Existing::Refuse
    }
}

pub(crate) fn refuse_existing(out: &Path, force: bool) -> Result<(), CliError> {
    if out.exists() && !force {
        return Err(CliError::input(
            out.display(),
            "already exists; choose another --out or pass --force to replace it",
        ));
    }
    Ok(())
}

/// Spinners per stage on stderr (hidden when stderr is not a terminal).
pub(crate) struct Spinner {
    pub(crate) bar: ProgressBar,
}

impl Spinner {
    pub(crate) fn new(title: &str) -> Spinner {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} {prefix} {wide_msg} {elapsed}")
                .expect("static template"),
        );
        bar.set_prefix(title.to_string());
        bar.enable_steady_tick(Duration::from_millis(120));
        Spinner { bar }
    }
    pub(crate) fn done(&self) {
        self.bar.finish_and_clear();
    }
}

impl Progress for Spinner {
    fn begin(&self, stage: &str) {
        self.bar.set_message(stage.to_string());
    }
    fn end(&self, stage: &str, seconds: f64) {
        self.bar.println(format!("  {stage:<12} {seconds:>7.2} s"));
    }
}

pub(crate) fn summary(title: &str, rec: &Reconstruction, dir: &Path, seconds: f64) {
    let r = &rec.report;
    println!("hairgen: {title} done in {seconds:.1} s");
    println!(
        "  hair volume {:.2} L, {} faces, {} scalp vertices; {} of {} vertices observed",
        r.hair_volume_m3 * 1000.0,
        r.hair_faces,
        r.scalp_vertices,
        r.observed_vertices,
        rec.hair_mesh.vertex_count()
    );
    if let Some(a) = &r.alignment
        && a.mode == "auto"
    {
        let detector = r
            .landmark_detector
            .as_ref()
            .map(|d| format!(" ({} of 4 found by the detector)", d.found.len()))
            .unwrap_or_default();
        println!(
            "  alignment: scale {:.3}, face RMS {:.2} mm, landmarks: {}{detector}; hair {:.0}% of the input",
            a.scale,
            a.rms_m * 1e3,
            a.landmark_source,
            100.0 * a.hair_share
        );
    }
    let cues: Vec<String> = r.guidance.iter().map(|(v, c)| format!("{v}={c}")).collect();
    println!("  guidance: {}", cues.join(" "));
    let s = &r.semantics;
    println!(
        "  regions: {} scalp / {} loose / {} gathering / {} constrained vertices; {} tied structure(s), {} parting(s)",
        s.vertices[0], s.vertices[1], s.vertices[2], s.vertices[3], s.groups, s.partings
    );
    println!(
        "  {} surface + {} volume samples (r = {:.1} mm), {} edges ({} cut by barriers, {} outside Ω)",
        r.surface_nodes,
        r.volume_nodes,
        r.sample_radius * 1000.0,
        r.graph.edges,
        r.graph.cut_by_barrier,
        r.graph.cut_outside
    );
    if let Some(t) = &r.trace {
        println!(
            "  strands: {} traced + {} gap-filled = {} ({} dropped), coverage {:.1}%",
            t.traced,
            t.gap_filled,
            rec.groom.strand_count(),
            t.gap_dropped,
            100.0 * t.coverage
        );
    }
    if let Some(g) = &r.groom {
        println!(
            "  written: {} points ({:.1} per strand; traced {}, max deviation {:.3} mm), colours: {}",
            g.written_points,
            g.written_points as f64 / g.strands.max(1) as f64,
            g.traced_points,
            g.max_deviation_m * 1e3,
            g.color
        );
    }
    for w in &r.warnings {
        println!("  warning: {w}");
    }
    println!("  output:  {}", dir.display());
    println!("  preview: {}", dir.join("preview/strands.png").display());
}

pub(crate) fn run_reconstruct(
    title: &str,
    out: &Path,
    force: bool,
    inputs: &[&Path],
    f: impl FnOnce(&dyn Progress) -> Result<Reconstruction, PipelineError>,
) -> Result<(), CliError> {
    refuse_existing(out, force)?;
    let t = Instant::now();
    let spin = Spinner::new(title);
    let rec = f(&spin);
    spin.done();
    let mut rec = rec?;
    for p in inputs {
        rec.report
            .inputs
            .push((p.display().to_string(), sha256_file(p)?));
    }
    let dir = write_output(out, &rec, existing(force))?;
    summary(title, &rec, &dir, t.elapsed().as_secs_f64());
    Ok(())
}

pub(crate) fn read_any_groom(p: &Path) -> Result<hair_groom::Groom, CliError> {
    if !p.is_file() {
        return Err(CliError::input(p.display(), "no such file"));
    }
    hair_groom::read_groom(p).map_err(|e| CliError::input(p.display(), e))
}

/// What the mesh commands start with: `out` refused if it exists (without `--force`), the
/// configuration from the flags, the bust and the input mesh.
pub(crate) fn prepare(
    out: &Path,
    mesh: &Path,
    bust: &BustArgs,
    common: &Common,
) -> Result<(Config, BustTemplate, hair_mesh::TriMesh), CliError> {
    refuse_existing(out, common.force)?;
    let cfg = config_from(common, Config::default())?;
    Ok((cfg, load_bust(bust)?, read_mesh(mesh)?))
}
