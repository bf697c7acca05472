//! The command line: every command and its flags (clap).

use super::*;

#[derive(Parser)]
#[command(
    name = "hairgen",
    version,
    about = "Strand-based 3D hairstyles from one portrait (or a head+hair mesh)",
    after_help = "Start with `hairgen demo`. Outputs: strands.abc (--formats hair,abc,usda,…), preview/*.png, report.json."
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

/// Options shared by every reconstructing command.
#[derive(Args, Clone, Default)]
pub(crate) struct Common {
    /// Number of strands to trace (paper: 50000).
    #[arg(long)]
    pub(crate) strands: Option<usize>,
    /// Number of graph samples, volume + surface (paper: ~10000).
    #[arg(long)]
    pub(crate) samples: Option<usize>,
    /// Master seed (same inputs + seed ⇒ identical output).
    #[arg(long)]
    pub(crate) seed: Option<u64>,
    /// Size of the rendered views in pixels (paper: 1024).
    #[arg(long)]
    pub(crate) view_size: Option<u32>,
    /// Direction evidence: auto (gray.png where present, else classical), lmm, classical, texture (the input's painted texture), curvature.
    #[arg(long, value_parser = hairgen::config::parse_guidance)]
    pub(crate) guidance: Option<Guidance>,
    /// Parting without an LMM: none, centre, left, right, or a JSON file with a polyline
    /// `[[x,y,z],…]` in metres.
    #[arg(long)]
    pub(crate) parting: Option<String>,
    /// The input mesh is already in the bust frame: skip the hair-region + alignment stage.
    #[arg(long)]
    pub(crate) no_align: bool,
    /// Landmarks of the input mesh, in its own frame (JSON like the bust's: left_eye, right_eye,
    /// nose_tip, chin): refine the alignment.
    #[arg(long)]
    pub(crate) mesh_landmarks: Option<PathBuf>,
    /// Groom files to write, comma-separated: hair, abc, usda, ply, obj, data, bin, glb (default
    /// abc; `[output] formats`).
    #[arg(long, value_delimiter = ',')]
    pub(crate) formats: Option<Vec<String>>,
    /// Largest distance between a written and a traced strand, in millimetres (default 0.15;
    /// `[output] tolerance_m` in metres).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) tolerance: Option<f32>,
    /// Exactly N points per written strand, uniform in arc length (e.g. 4, 8, 16, 32, 64),
    /// instead of the tolerance.
    #[arg(long)]
    pub(crate) points_per_strand: Option<usize>,
    /// Also write preview/turntable.png: an animated PNG of N frames orbiting the head (2..=360;
    /// default 0 = none; `[output] turntable`).
    #[arg(long, value_name = "N")]
    pub(crate) turntable: Option<usize>,
    /// A TOML configuration file, `-` for standard input (flags override it; `hairgen config
    /// --defaults` prints every key).
    #[arg(long)]
    pub(crate) config: Option<PathBuf>,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub(crate) force: bool,
}

/// A user's own bust template (docs/design.md §2); all three or none.
#[derive(Args, Clone, Default)]
pub(crate) struct BustArgs {
    /// Bust mesh (closed; OBJ/PLY/glTF in our frame). Default: the bundled MakeHuman bust.
    #[arg(long, requires_all = ["scalp", "landmarks"])]
    pub(crate) bust: Option<PathBuf>,
    /// Scalp vertex list JSON `{"vertices":[...]}` of the bust.
    #[arg(long, requires = "bust")]
    pub(crate) scalp: Option<PathBuf>,
    /// Landmarks JSON `{"left_eye":[x,y,z],"right_eye":[x,y,z],...}`.
    #[arg(long, requires = "bust")]
    pub(crate) landmarks: Option<PathBuf>,
}

#[derive(Subcommand)]
pub(crate) enum Command {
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

pub(crate) fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let err = || format!("{s:?}: expected SAMPLESxSTRANDS, e.g. 10000x50000");
    let (a, b) = s.split_once('x').ok_or_else(err)?;
    Ok((a.parse().map_err(|_| err())?, b.parse().map_err(|_| err())?))
}

impl Common {
    /// The flags as library [`Overrides`](hairgen::config::Overrides).
    pub(crate) fn overrides(&self) -> hairgen::config::Overrides {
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
