//! The `hairgen` command-line tool.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand};
use hairgen::output::{
    Existing, strand_contact_sheet, write_dir_atomically, write_output, write_reconstruction,
    write_views_folder,
};
use hairgen::pipeline::{Progress, Reconstruction};
use hairgen::{BustTemplate, Config, Guidance, PipelineError};
use indicatif::{ProgressBar, ProgressStyle};

mod cli_error;
use cli_error::CliError;

#[derive(Parser)]
#[command(
    name = "hairgen",
    version,
    about = "Strand-based 3D hairstyles from one portrait (or a head+hair mesh)",
    after_help = "Start with `hairgen demo`. Outputs: strands.abc (--formats hair,abc,usda,…), preview/*.png, report.json."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options shared by every reconstructing command.
#[derive(Args, Clone, Default)]
struct Common {
    /// Number of strands to trace (paper: 50000).
    #[arg(long)]
    strands: Option<usize>,
    /// Number of graph samples, volume + surface (paper: ~10000).
    #[arg(long)]
    samples: Option<usize>,
    /// Master seed (same inputs + seed ⇒ identical output).
    #[arg(long)]
    seed: Option<u64>,
    /// Size of the rendered views in pixels (paper: 1024).
    #[arg(long)]
    view_size: Option<u32>,
    /// Direction evidence: auto (gray.png where present, else classical), lmm, classical, texture (the input's painted texture), curvature.
    #[arg(long, value_parser = hairgen::config::parse_guidance)]
    guidance: Option<Guidance>,
    /// Parting without an LMM: none, centre, left, right, or a JSON file with a polyline
    /// `[[x,y,z],…]` in metres.
    #[arg(long)]
    parting: Option<String>,
    /// The input mesh is already in the bust frame: skip the hair-region + alignment stage.
    #[arg(long)]
    no_align: bool,
    /// Landmarks of the input mesh, in its own frame (JSON like the bust's: left_eye, right_eye,
    /// nose_tip, chin): refine the alignment.
    #[arg(long)]
    mesh_landmarks: Option<PathBuf>,
    /// Groom files to write, comma-separated: hair, abc, usda, ply, obj, data, bin, glb (default
    /// abc; `[output] formats`).
    #[arg(long, value_delimiter = ',')]
    formats: Option<Vec<String>>,
    /// Largest distance between a written and a traced strand, in millimetres (default 0.15;
    /// `[output] tolerance_m` in metres).
    #[arg(long, allow_negative_numbers = true)]
    tolerance: Option<f32>,
    /// Exactly N points per written strand, uniform in arc length (e.g. 4, 8, 16, 32, 64),
    /// instead of the tolerance.
    #[arg(long)]
    points_per_strand: Option<usize>,
    /// Also write preview/turntable.png: an animated PNG of N frames orbiting the head (2..=360;
    /// default 0 = none; `[output] turntable`).
    #[arg(long, value_name = "N")]
    turntable: Option<usize>,
    /// A TOML configuration file, `-` for standard input (flags override it; `hairgen config
    /// --defaults` prints every key).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Replace the output folder if it exists.
    #[arg(long)]
    force: bool,
}

/// A user's own bust template (docs/design.md §2); all three or none.
#[derive(Args, Clone, Default)]
struct BustArgs {
    /// Bust mesh (closed; OBJ/PLY/glTF in our frame). Default: the bundled MakeHuman bust.
    #[arg(long, requires_all = ["scalp", "landmarks"])]
    bust: Option<PathBuf>,
    /// Scalp vertex list JSON `{"vertices":[...]}` of the bust.
    #[arg(long, requires = "bust")]
    scalp: Option<PathBuf>,
    /// Landmarks JSON `{"left_eye":[x,y,z],"right_eye":[x,y,z],...}`.
    #[arg(long, requires = "bust")]
    landmarks: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the whole pipeline offline on the bundled defaults: a ground-truth ponytail with its
    /// perfect LMM guidance, and a MakeHuman ponytail proxy with classical guidance.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Portrait (via an LRM) or head+hair mesh → strands, with an LMM or the classical cues.
    Run {
        /// Portrait image (PNG/JPEG); needs --lrm.
        #[arg(long, conflicts_with = "mesh", required_unless_present = "mesh")]
        image: Option<PathBuf>,
        /// Head+hair mesh in the bust frame (GLB/glTF/OBJ/PLY); skips the LRM.
        #[arg(long)]
        mesh: Option<PathBuf>,
        /// LRM backend: tripo, http:URL, command:PROGRAM, replay:PATH.
        #[arg(long, default_value = "tripo")]
        lrm: String,
        /// LMM backend: classical (no model), gemini, openai, command:PROGRAM, replay:DIR.
        #[arg(long, default_value = "classical")]
        lmm: String,
        /// Facial-landmark detector refining the alignment: gemini, command:PROGRAM (writes
        /// {"left_eye":[x,y],…} for the front view), replay:PATH (such a JSON). Default: none
        /// (bounding box + ICP).
        #[arg(long, conflicts_with_all = ["mesh_landmarks", "no_align"])]
        detect_landmarks: Option<String>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        bust: BustArgs,
        #[command(flatten)]
        common: Common,
    },
    /// Renders the views an LMM (or a person) should annotate: cameras.json, <view>.render.png,
    /// PROMPTS.md. Fill in <view>.gray/.parting/.constrained.png, then run `reconstruct`.
    Views {
        /// Head+hair mesh in the bust frame.
        #[arg(long)]
        mesh: PathBuf,
        /// Views folder to create.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        bust: BustArgs,
        #[command(flatten)]
        common: Common,
    },
    /// Reconstructs strands from a mesh and a views folder (cameras + any guidance images).
    Reconstruct {
        /// Head+hair mesh in the bust frame.
        #[arg(long)]
        mesh: PathBuf,
        /// Views folder (cameras.json, optional <view>.gray/.parting/.constrained.png).
        #[arg(long)]
        views: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        bust: BustArgs,
        #[command(flatten)]
        common: Common,
    },
    /// Reconstructs strands from hair cards (OBJ/GLB/PLY with UVs and a strand texture) on a bust.
    Cards {
        /// The hair cards mesh, in the bust's frame.
        #[arg(long)]
        cards: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        bust: BustArgs,
        #[command(flatten)]
        common: Common,
    },
    /// Converts a groom file; the format follows the extension (.hair .data .bin .ply .obj .usda
    /// .abc; .glb is written only).
    Export {
        /// Input groom.
        input: PathBuf,
        /// Output groom.
        #[arg(long)]
        to: PathBuf,
    },
    /// Applies artist modifiers (in this order: scale, curl, clump, fuzz, densify, guides).
    Groom {
        /// Input groom.
        input: PathBuf,
        /// Output groom (format by extension).
        #[arg(long)]
        out: PathBuf,
        /// Length factor (0.5 halves every strand, roots fixed).
        #[arg(long)]
        scale: Option<f32>,
        /// Fuzz amplitude in metres, growing toward the tips.
        #[arg(long)]
        fuzz: Option<f32>,
        /// Curl radius in metres.
        #[arg(long)]
        curl: Option<f32>,
        /// Clump amount in [0, 1] toward guide strands.
        #[arg(long)]
        clump: Option<f32>,
        /// Children interpolated per strand.
        #[arg(long)]
        densify: Option<usize>,
        /// Mark this many strands as guides (farthest-point sampling of the roots).
        #[arg(long)]
        guides: Option<usize>,
        /// Seed of the random modifiers.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Replace the output file if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Renders a six-view contact sheet PNG of any groom file.
    Preview {
        /// Input groom.
        input: PathBuf,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
        /// View size in pixels.
        #[arg(long, default_value_t = 512)]
        size: u32,
        /// Draw the bundled bust's head under the strands (for grooms in the bust frame, as
        /// hairgen writes them).
        #[arg(long)]
        head: bool,
    },
    /// Scores a groom against a reference groom (F1 at several radii/angles, lengths, roots on
    /// the bundled scalp, bust penetration); prints JSON.
    Eval {
        /// Predicted groom.
        #[arg(long)]
        pred: PathBuf,
        /// Reference groom.
        #[arg(long)]
        gt: PathBuf,
        /// Also write the JSON here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Prints the complete default configuration as commented TOML (`--defaults`), or checks a
    /// configuration file (`--check FILE`, `-` for standard input).
    Config {
        /// Print every key with its default value.
        #[arg(long, conflicts_with = "check", required_unless_present = "check")]
        defaults: bool,
        /// Parse and validate this file; print nothing when it is valid.
        #[arg(long)]
        check: Option<PathBuf>,
    },
    /// Runs every item of a manifest (JSON Lines or CSV) into ROOT/<id>/, resumable: finished
    /// items are skipped, failed ones leave ROOT/<id>.error.json (docs/batch.md).
    Batch {
        /// The manifest: .jsonl or .csv, one item per line (id, mesh or image, views, bust,
        /// config overrides; paths relative to the manifest's folder).
        #[arg(long)]
        manifest: PathBuf,
        /// Output root: ROOT/<id>/ per item.
        #[arg(long)]
        out: PathBuf,
        /// Run only the items of shard I of N (item k belongs to shard k mod N).
        #[arg(long, value_name = "I/N", conflicts_with = "shard_from_env")]
        shard: Option<hairgen::batch::Shard>,
        /// Read the shard from the farm's variables (Slurm array, Kubernetes Indexed Job with
        /// HAIRGEN_SHARD_COUNT, OpenCue CUE_IFRAME with HAIRGEN_SHARD_COUNT).
        #[arg(long)]
        shard_from_env: bool,
        /// Items run at once in this process (each needs one item's memory: docs/batch.md).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// LRM backend of image items without their own `lrm`: tripo, http:URL,
        /// command:PROGRAM, replay:PATH.
        #[arg(long, default_value = "tripo")]
        lrm: String,
        /// Cache of the LRM's answers, shared by every process writing to ROOT (default
        /// ROOT/.hairgen-cache).
        #[arg(long)]
        cache: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
    },
    /// Shows an output folder's groom in the browser: serves a three.js page on 127.0.0.1 that
    /// orbits the strands over the head (toggles: guides, colour by groom / root-to-tip /
    /// origin / flat). The viewer's GLB is built from the folder's groom file.
    View {
        /// A `reconstruct` / `run` output folder (strands.ply/.abc/.hair/.usda/… inside).
        dir: PathBuf,
        /// Port on 127.0.0.1 (0: a free port).
        #[arg(long, default_value_t = 0)]
        port: u16,
        /// Do not open a browser; only print the URL.
        #[arg(long)]
        no_open: bool,
        /// The head mesh under the strands (default: the bundled bust, the frame every output
        /// is in); pass the `--bust` a reconstruction used.
        #[arg(long, conflicts_with = "no_head")]
        head: Option<PathBuf>,
        /// Show the strands alone.
        #[arg(long)]
        no_head: bool,
        /// Write the page, three.js and groom.glb into this folder instead of serving (any static
        /// server can host it; `hairgen view DIR` reuses DIR/viewer/groom.glb).
        #[arg(long)]
        export: Option<PathBuf>,
    },
    /// Tabulates a batch root: status, seconds per stage, strands, warnings, errors, totals and
    /// throughput; writes ROOT/batch-report.json and .md and prints the table.
    BatchReport {
        /// The batch's output root.
        root: PathBuf,
    },
    /// Times every stage on the bundled ground-truth fixture at 10k/100k samples and 10k/50k
    /// strands; prints a table (medians of --runs).
    Bench {
        /// Repetitions per configuration.
        #[arg(long, default_value_t = 1)]
        runs: usize,
        /// Only the 10k-sample / 10k-strand configuration.
        #[arg(long)]
        quick: bool,
        /// Custom configurations `SAMPLESxSTRANDS` (repeatable), e.g. `--size 10000x50000`.
        #[arg(long, value_parser = parse_size)]
        size: Vec<(usize, usize)>,
    },
}

fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let err = || format!("{s:?}: expected SAMPLESxSTRANDS, e.g. 10000x50000");
    let (a, b) = s.split_once('x').ok_or_else(err)?;
    Ok((a.parse().map_err(|_| err())?, b.parse().map_err(|_| err())?))
}

impl Common {
    /// The flags as library [`Overrides`](hairgen::config::Overrides).
    fn overrides(&self) -> hairgen::config::Overrides {
        let mut o = hairgen::config::Overrides::default();
        o.config.clone_from(&self.config);
        o.strands = self.strands;
        o.samples = self.samples;
        o.seed = self.seed;
        o.view_size = self.view_size;
        o.guidance = self.guidance;
        o.parting.clone_from(&self.parting);
        o.no_align = self.no_align;
        o.mesh_landmarks.clone_from(&self.mesh_landmarks);
        o.formats.clone_from(&self.formats);
        o.tolerance_mm = self.tolerance;
        o.points_per_strand = self.points_per_strand;
        o.turntable = self.turntable;
        o
    }
}

fn config_from(common: &Common, base: Config) -> Result<Config, CliError> {
    common
        .overrides()
        .apply(base)
        .map_err(|e| CliError::Pipeline(PipelineError::Config(e)))
}

fn load_bust(b: &BustArgs) -> Result<BustTemplate, CliError> {
    match (&b.bust, &b.scalp, &b.landmarks) {
        (Some(m), Some(s), Some(l)) => BustTemplate::load(m, s, l),
        _ => BustTemplate::bundled(),
    }
    .map_err(CliError::from)
}

fn read_mesh(path: &Path) -> Result<hair_mesh::TriMesh, CliError> {
    if !path.is_file() {
        return Err(CliError::input(path.display(), "no such file"));
    }
    hair_mesh::io::read_mesh(path, hair_mesh::Validation::Clean)
        .map(|(m, _)| m)
        .map_err(|e| CliError::input(path.display(), e))
}

fn sha256_file(path: &Path) -> Result<String, CliError> {
    use sha2::Digest;
    let bytes = std::fs::read(path).map_err(|e| CliError::input(path.display(), e))?;
    Ok(format!("{:x}", sha2::Sha256::digest(&bytes)))
}

fn existing(force: bool) -> Existing {
    if force {
        Existing::Replace
    } else {
        Existing::Refuse
    }
}

fn refuse_existing(out: &Path, force: bool) -> Result<(), CliError> {
    if out.exists() && !force {
        return Err(CliError::input(
            out.display(),
            "already exists; choose another --out or pass --force to replace it",
        ));
    }
    Ok(())
}

/// Spinners per stage on stderr (hidden when stderr is not a terminal).
struct Spinner {
    bar: ProgressBar,
}

impl Spinner {
    fn new(title: &str) -> Spinner {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} {prefix} {wide_msg} {elapsed}")
                .expect("static template"),
        );
        bar.set_prefix(title.to_string());
        bar.enable_steady_tick(Duration::from_millis(120));
        Spinner { bar }
    }
    fn done(&self) {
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

fn summary(title: &str, rec: &Reconstruction, dir: &Path, seconds: f64) {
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

fn run_reconstruct(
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

fn read_any_groom(p: &Path) -> Result<hair_groom::Groom, CliError> {
    if !p.is_file() {
        return Err(CliError::input(p.display(), "no such file"));
    }
    hair_groom::read_groom(p).map_err(|e| CliError::input(p.display(), e))
}

fn demo(out: &Path, common: &Common) -> Result<(), CliError> {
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
    let gt_rec = hairgen::reconstruct_with(&full, Some(&views), &bust, &cfg, &spin);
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
    let mh_rec = hairgen::reconstruct_cards_with(&cards, &bust, &cfg, &spin);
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

#[allow(clippy::too_many_arguments)]
fn run_cmd(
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
            let mut rec =
                hairgen::reconstruct_with_landmarks(&full, None, &bust_t, &cfg, landmarks, p)?;
            rec.report.landmark_detector = landmark_report;
            Ok(rec)
        });
    };
    // LMM: render the views, ask the model, then reconstruct from the filled views folder.
    let editor = hairgen::models::build_lmm(&lmm_cfg)?;
    // Ω once: its renders go to the LMM, then the reconstruction continues from it.
    let stage1 = hairgen::pipeline::hair_volume_with_landmarks(&full, &bust_t, &cfg, landmarks)?;
    let vol = &stage1.volume;
    let views = hairgen::pipeline::standard_views_for(&vol.mesh, &cfg)?;
    let scene = hairgen::pipeline::render_views(
        &vol.mesh,
        &bust_t.mesh,
        hairgen::pipeline::Shown::Mesh(&stage1.input),
        &views,
    )?;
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
    let rec = hairgen::pipeline::reconstruct_from_volume(
        stage1,
        Some(&vd),
        Some(scene),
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

fn views_cmd(mesh: &Path, out: &Path, bust: &BustArgs, common: &Common) -> Result<(), CliError> {
    refuse_existing(out, common.force)?;
    let cfg = config_from(common, Config::default())?;
    let bust_t = load_bust(bust)?;
    let full = read_mesh(mesh)?;
    let stage1 = hairgen::pipeline::hair_volume(&full, &bust_t, &cfg)?;
    let vol = &stage1.volume;
    let views = hairgen::pipeline::standard_views_for(&vol.mesh, &cfg)?;
    let scene = hairgen::pipeline::render_views(
        &vol.mesh,
        &bust_t.mesh,
        hairgen::pipeline::Shown::Mesh(&stage1.input),
        &views,
    )?;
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

#[allow(clippy::too_many_arguments)]
fn groom_cmd(
    input: &Path,
    out: &Path,
    scale: Option<f32>,
    fuzz: Option<f32>,
    curl: Option<f32>,
    clump: Option<f32>,
    densify: Option<usize>,
    guides: Option<usize>,
    seed: u64,
    force: bool,
) -> Result<(), CliError> {
    use hair_groom::modifiers as m;
    if out.exists() && !force {
        return Err(CliError::input(
            out.display(),
            "already exists; choose another --out or pass --force to replace it",
        ));
    }
    let mut g = read_any_groom(input)?;
    let e = CliError::from;
    if let Some(f) = scale {
        g = m::scale_length(
            &g,
            &m::LengthScaleOptions::default()
                .with_factor(f)
                .with_seed(seed),
        )
        .map_err(e)?;
    }
    if let Some(r) = curl {
        g = m::curl(
            &g,
            &m::CurlOptions::default().with_radius(r).with_seed(seed),
        )
        .map_err(e)?;
    }
    if let Some(a) = clump {
        g = m::clump(&g, &m::ClumpOptions::default().with_amount(a)).map_err(e)?;
    }
    if let Some(a) = fuzz {
        g = m::fuzz(
            &g,
            &m::FuzzOptions::default().with_amplitude(a).with_seed(seed),
        )
        .map_err(e)?;
    }
    if let Some(n) = densify {
        g = m::densify(
            &g,
            &m::DensifyOptions::default()
                .with_children_per_source(n)
                .with_seed(seed),
        )
        .map_err(e)?;
    }
    if let Some(n) = guides {
        g = m::select_guides(
            &g,
            &m::GuideSelectionOptions::default()
                .with_count(m::GuideCount::Count(n))
                .with_seed(seed),
        )
        .map_err(e)?;
    }
    hair_groom::write_groom(out, &g).map_err(|e| PipelineError::write(out, e))?;
    println!(
        "hairgen: wrote {} strands ({} points) to {}",
        g.strand_count(),
        g.point_count(),
        out.display()
    );
    Ok(())
}

fn eval_cmd(pred: &Path, gt: &Path, out: Option<&Path>) -> Result<(), CliError> {
    let p = read_any_groom(pred)?;
    let g = read_any_groom(gt)?;
    let bust = BustTemplate::bundled()?;
    let ctx = hairgen::eval::EvalContext::new()
        .with_bust(&bust.mesh)
        .with_scalp(&bust.scalp_patch);
    let r = hairgen::eval::evaluate(&p, &g, &ctx, &hairgen::eval::EvalOptions::default())
        .map_err(|e| CliError::input(format!("{} vs {}", pred.display(), gt.display()), e))?;
    let json = r.to_json();
    println!("{json}");
    if let Some(o) = out {
        std::fs::write(o, &json).map_err(|e| PipelineError::write(o, e))?;
    }
    Ok(())
}

fn bench_cmd(runs: usize, quick: bool, sizes: &[(usize, usize)]) -> Result<(), CliError> {
    if runs == 0 {
        return Err(CliError::usage("--runs", "must be at least 1"));
    }
    let fixtures = hairgen::bust::bundled_fixtures_dir();
    let case = fixtures.join("synth").join("ponytail");
    let full = read_mesh(&case.join("full.glb"))?;
    let views = hairgen::render::ViewsDir::open(&case.join("views"))?;
    let bust = BustTemplate::bundled()?;
    let configs: &[(usize, usize)] = if !sizes.is_empty() {
        sizes
    } else if quick {
        &[(10_000, 10_000)]
    } else {
        &[
            (10_000, 10_000),
            (10_000, 50_000),
            (100_000, 10_000),
            (100_000, 50_000),
        ]
    };
    println!(
        "hairgen bench: fixture synth/ponytail ({} faces), {} view(s) of {}², {} core(s), median of {runs} run(s)",
        full.face_count(),
        views.views().len(),
        views.views()[0].camera.width,
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
    let mut header = false;
    for &(samples, strands) in configs {
        let mut cfg = Config::default();
        cfg.nodes.target_samples = samples;
        cfg.trace.strands = strands;
        cfg.validate().map_err(PipelineError::Config)?;
        let mut all: Vec<Vec<(String, f64)>> = Vec::new();
        for _ in 0..runs {
            let rec = hairgen::reconstruct(&full, Some(&views), &bust, &cfg)?;
            all.push(rec.report.stage_seconds.clone());
        }
        let names: Vec<String> = all[0].iter().map(|(n, _)| n.clone()).collect();
        if !header {
            print!("{:>8} {:>8}", "samples", "strands");
            for n in &names {
                print!(" {n:>10}");
            }
            println!(" {:>10}", "total");
            header = true;
        }
        print!("{samples:>8} {strands:>8}");
        let mut total = 0.0;
        for (i, _) in names.iter().enumerate() {
            let mut v: Vec<f64> = all.iter().map(|r| r[i].1).collect();
            v.sort_by(f64::total_cmp);
            let med = v[v.len() / 2];
            total += med;
            print!(" {med:>10.3}");
        }
        println!(" {total:>10.3}");
    }
    Ok(())
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Demo { out, common } => demo(&out, &common),
        Command::Run {
            image,
            mesh,
            lrm,
            lmm,
            detect_landmarks,
            out,
            bust,
            common,
        } => run_cmd(
            image,
            mesh,
            &lrm,
            &lmm,
            detect_landmarks.as_deref(),
            &out,
            &bust,
            &common,
        ),
        Command::Views {
            mesh,
            out,
            bust,
            common,
        } => views_cmd(&mesh, &out, &bust, &common),
        Command::Reconstruct {
            mesh,
            views,
            out,
            bust,
            common,
        } => {
            refuse_existing(&out, common.force)?;
            let cfg = config_from(&common, Config::default())?;
            let bust_t = load_bust(&bust)?;
            let full = read_mesh(&mesh)?;
            let vd = hairgen::render::ViewsDir::open(&views)?;
            run_reconstruct("reconstruct", &out, common.force, &[&mesh], |p| {
                hairgen::reconstruct_with(&full, Some(&vd), &bust_t, &cfg, p)
            })
        }
        Command::Cards {
            cards,
            out,
            bust,
            common,
        } => {
            refuse_existing(&out, common.force)?;
            let cfg = config_from(&common, Config::default())?;
            let bust_t = load_bust(&bust)?;
            let m = read_mesh(&cards)?;
            run_reconstruct("cards", &out, common.force, &[&cards], |p| {
                hairgen::reconstruct_cards_with(&m, &bust_t, &cfg, p)
            })
        }
        Command::Export { input, to } => {
            let g = read_any_groom(&input)?;
            hair_groom::write_groom(&to, &g).map_err(|e| PipelineError::write(&to, e))?;
            println!(
                "hairgen: wrote {} strands to {}",
                g.strand_count(),
                to.display()
            );
            Ok(())
        }
        Command::Groom {
            input,
            out,
            scale,
            fuzz,
            curl,
            clump,
            densify,
            guides,
            seed,
            force,
        } => groom_cmd(
            &input, &out, scale, fuzz, curl, clump, densify, guides, seed, force,
        ),
        Command::Preview {
            input,
            out,
            size,
            head,
        } => {
            let g = read_any_groom(&input)?;
            if g.strand_count() == 0 {
                return Err(CliError::input(input.display(), "the groom has no strands"));
            }
            if !(16..=4096).contains(&size) {
                return Err(CliError::usage(
                    "--size",
                    format!("must be in 16..=4096 pixels, got {size}"),
                ));
            }
            let bust = head.then(BustTemplate::bundled).transpose()?;
            let mut framed = g.points().to_vec();
            if let Some(b) = &bust {
                framed.extend_from_slice(b.mesh.positions());
            }
            let vopts = hair_render::ViewOptions::default().with_size(size);
            let views = hair_render::standard_views_for_points(&framed, &vopts)?;
            let sheet = strand_contact_sheet(&g, &views, bust.as_ref().map(|b| &b.mesh))?;
            hair_render::io::write_png_rgb8(&out, &sheet)?;
            println!("hairgen: wrote {}", out.display());
            Ok(())
        }
        Command::Eval { pred, gt, out } => eval_cmd(&pred, &gt, out.as_deref()),
        Command::Bench { runs, quick, size } => bench_cmd(runs, quick, &size),
        Command::Config { defaults, check } => {
            if defaults {
                print!("{}", Config::defaults_toml());
            }
            if let Some(p) = check {
                Config::read(&p)
                    .and_then(|c| c.validate())
                    .map_err(PipelineError::Config)?;
            }
            Ok(())
        }
        Command::Batch {
            manifest,
            out,
            shard,
            shard_from_env,
            jobs,
            lrm,
            cache,
            common,
        } => batch_cmd(
            &manifest,
            &out,
            shard,
            shard_from_env,
            jobs,
            &lrm,
            cache,
            &common,
        ),
        Command::View {
            dir,
            port,
            no_open,
            head,
            no_head,
            export,
        } => view_cmd(
            &dir,
            port,
            no_open,
            head.as_deref(),
            no_head,
            export.as_deref(),
        ),
        Command::BatchReport { root } => {
            let report = hairgen::batch::batch_report(&root)
                .map_err(|e| CliError::input(root.display(), e))?;
            report
                .write(&root)
                .map_err(|e| PipelineError::write(&root, e))?;
            print!("{}", report.to_markdown());
            Ok(())
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn batch_cmd(
    manifest: &Path,
    out: &Path,
    shard: Option<hairgen::batch::Shard>,
    shard_from_env: bool,
    jobs: usize,
    lrm: &str,
    cache: Option<PathBuf>,
    common: &Common,
) -> Result<(), CliError> {
    use hairgen::batch::{BatchOptions, Finished, ItemStatus, ManifestOptions, Shard};
    if jobs == 0 {
        return Err(CliError::usage("--jobs", "must be at least 1"));
    }
    let shard = match (shard, shard_from_env) {
        (Some(s), _) => s,
        (None, true) => {
            let vars: std::collections::BTreeMap<String, String> = std::env::vars().collect();
            Shard::from_env(&vars).map_err(|e| CliError::usage("--shard-from-env", e))?
        }
        (None, false) => Shard::ALL,
    };
    let mut batch_common = common.clone();
    batch_common.force = false;
    let base = config_from(&batch_common, Config::default())?;
    let m = hairgen::batch::read_manifest(
        manifest,
        &ManifestOptions::default().with_base(base).with_lrm(lrm),
    )?;
    let mut opts = BatchOptions::new(out).with_shard(shard).with_jobs(jobs);
    if common.force {
        opts = opts.with_finished(Finished::Redo);
    }
    if let Some(c) = cache {
        opts = opts.with_cache(hairgen::clients::CacheOptions::default().with_dir(c));
    }
    let mine = m.items.iter().filter(|i| shard.owns(i.index)).count();
    println!(
        "hairgen batch: {} item(s) in {}, shard {shard} runs {mine}, {jobs} at a time",
        m.items.len(),
        manifest.display()
    );
    let t = Instant::now();
    let outcomes = hairgen::batch::run_batch(&m, &opts, &|o: &hairgen::batch::ItemOutcome| match o
        .status
    {
        ItemStatus::Done => println!("  done    {} ({:.1} s)", o.id, o.seconds),
        ItemStatus::Skipped => {
            println!("  skipped {} (finished, same inputs and config)", o.id)
        }
        ItemStatus::Failed => println!(
            "  FAILED  {} (line {}): {}",
            o.id,
            o.line,
            o.error.as_deref().unwrap_or_default()
        ),
    })
    .map_err(|e| PipelineError::write(out, e))?;
    let count = |s: ItemStatus| outcomes.iter().filter(|o| o.status == s).count();
    let failed = count(ItemStatus::Failed);
    println!(
        "hairgen batch: shard {shard}: {} done, {} skipped, {failed} failed in {:.1} s; \
         `hairgen batch-report {}` tabulates the root",
        count(ItemStatus::Done),
        count(ItemStatus::Skipped),
        t.elapsed().as_secs_f64(),
        out.display()
    );
    if failed > 0 {
        return Err(CliError::BatchFailed {
            failed,
            total: mine,
            root: out.display().to_string(),
        });
    }
    Ok(())
}

fn view_cmd(
    dir: &Path,
    port: u16,
    no_open: bool,
    head: Option<&Path>,
    no_head: bool,
    export: Option<&Path>,
) -> Result<(), CliError> {
    use hairgen::viewer;
    // Checked first: a wrong folder should not wait for the head to load.
    if export.is_none() || !dir.join(viewer::CACHED_GLB).is_file() {
        viewer::find_groom_file(dir)?;
    }
    let head_mesh = match (head, no_head) {
        (_, true) => None,
        (Some(p), false) => Some(hair_mesh_read(p)?),
        (None, false) => Some(viewer::bundled_head()?),
    };
    let t = Instant::now();
    let (site, info) = viewer::Site::from_dir(dir, head_mesh.as_ref())?;
    let counts = info
        .counts
        .map(|(s, p)| format!(", {s} strands, {p} points"))
        .unwrap_or_default();
    println!(
        "hairgen view: {}{counts} -> groom.glb {:.1} MB in {:.2} s",
        info.source.display(),
        info.glb_bytes as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );
    if let Some(out) = export {
        site.export(out)?;
        println!(
            "hairgen view: wrote {} (serve it with any static HTTP server; file:// pages cannot load groom.glb)",
            out.display()
        );
        return Ok(());
    }
    let server = viewer::bind(port)?;
    let url = server.url();
    println!(
        "hairgen view: serving {} at {url} (Ctrl-C to stop)",
        dir.display()
    );
    if !no_open {
        open_browser(&url);
    }
    server.serve(&site);
    Ok(())
}

fn hair_mesh_read(p: &Path) -> Result<hairgen::mesh::TriMesh, CliError> {
    hairgen::mesh::io::read_mesh(p, hairgen::mesh::Validation::Clean)
        .map(|(m, _)| m)
        .map_err(|e| CliError::input(format!("--head {}", p.display()), e))
}

/// Asks the desktop to open `url`; prints a hint when that is not possible.
fn open_browser(url: &str) {
    let opener = if cfg!(target_os = "macos") {
        "open"
    } else if cfg!(target_os = "windows") {
        "explorer"
    } else {
        "xdg-open"
    };
    let started = std::process::Command::new(opener)
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    if started.is_err() {
        println!("hairgen view: could not start {opener}; open {url} in a browser");
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hairgen: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
