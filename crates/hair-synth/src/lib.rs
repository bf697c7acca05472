//! Procedural ground-truth grooms and the LRM/LMM-like inputs built from them.
//!
//! [`generate`] grows a seeded ground-truth groom of one [`Style`] on the bundled bust
//! ([`bust::Bust`]), with per-point [`Region`] labels, the GT parting curve and per-point
//! tangents ([`grow::polyline_tangents`]), then builds the inputs the pipeline would receive:
//! the LRM-like `full.glb` surface ([`envelope`]) and the six standard views with "perfect LMM"
//! guidance ([`render`]). [`write_case`] writes them to a directory.
//!
//! [`lrm`] builds realistic image-to-3D ("LRM") outputs of a whole person with known ground
//! truth (frame, parts, hair volume): any frame, units, extent, fused soups or node
//! hierarchies, textures or vertex colours.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.

pub mod bust;
pub mod envelope;
pub mod grow;
pub mod lrm;
pub mod reference;
pub mod render;

use std::path::{Path, PathBuf};

use glam::Vec3;
use hair_groom::{Groom, GroomBuilder, StrandAttributes, StrandOrigin};
use hair_mesh::TriMesh;
use serde::{Deserialize, Serialize};

pub use bust::Bust;
pub use envelope::Envelope;
pub use grow::{StyleParams, polyline_tangents};
pub use reference::{CoarseGt, GT_FIELD_RADIUS, GtSample, Reference};
pub use render::ViewImages;

/// Errors of the generator.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SynthError {
    /// The bust template could not be read.
    #[error(
        "cannot read the bust template {path}: {message} (run `cargo xtask assets` or pass SynthOptions::with_bust_dir)"
    )]
    Bust {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A volume operation failed (grid too large: raise the voxel size).
    #[error("volume operation failed: {0} (raise SynthOptions::envelope_voxel)")]
    Volume(String),
    /// The groom could not be assembled.
    #[error("groom assembly failed: {0}")]
    Groom(String),
    /// Rendering failed.
    #[error("rendering failed: {0}")]
    Render(String),
    /// An option is out of range.
    #[error("option {name} = {value} is out of range: {hint}")]
    InvalidOption {
        /// Option name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        hint: &'static str,
    },
    /// Reading a case folder failed (missing file, bad JSON, gt.json not matching gt.hair).
    #[error("cannot read {path}: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Writing an output failed.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// An LRM spec names a hair proxy that the fixtures do not have.
    #[error("unknown hair proxy {name:?}; the fixtures have {available:?} (see fixtures/hair/)")]
    UnknownProxy {
        /// The name asked for.
        name: String,
        /// The proxies found.
        available: Vec<String>,
    },
    /// An LRM spec's frame has parallel up and facing axes.
    #[error(
        "frame convention with up {up:?} and facing {facing:?}: the two axes must be perpendicular"
    )]
    InvalidFrame {
        /// The up axis.
        up: lrm::Axis,
        /// The facing axis.
        facing: lrm::Axis,
    },
    /// A bug in this crate; please report it.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

/// The hairstyles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Style {
    /// Short crop: 3–5.5 cm, swept back, close to the scalp.
    ShortCrop,
    /// Chin-length bob with a centre parting.
    Bob,
    /// Long straight hair with a side parting (subject's left).
    LongStraight,
    /// Long wavy hair, centre parting, planar waves.
    Wavy,
    /// Shoulder-length tight helical curls.
    Curly,
    /// High ponytail: all hair gathered to a tie at the upper back of the head, then a tail.
    Ponytail,
    /// Bun: all hair gathered to the back of the head and coiled around a torus.
    Bun,
    /// Half-up: the upper hair gathered to a tie with a short tail, the rest falls loose.
    HalfUp,
    /// Short gelled spikes (3–8 cm) standing up and out from the crown in tapering clumps,
    /// longest along a mohawk-like crest: a tall, jagged top outline.
    Spiky,
    /// Voluminous afro-textured hair: tight coils (period ≈ 8 mm, amplitude ≈ 4 mm) around
    /// paths that fill a large rounded volume 8–14 cm deep around the head.
    Coily,
    /// Long hair, centre parting, whose front locks frame the face (beside the cheeks and jaw,
    /// in front of the ears and shoulders); the rest falls down the back.
    FaceLocks,
}

impl Style {
    /// The benchmark styles, in a fixed order: what `cargo xtask fixtures` and `cargo xtask eval`
    /// run by default and what the stage crates' accuracy tests and tables iterate.
    pub const ALL: [Style; 8] = [
        Style::ShortCrop,
        Style::Bob,
        Style::LongStraight,
        Style::Wavy,
        Style::Curly,
        Style::Ponytail,
        Style::Bun,
        Style::HalfUp,
    ];

    /// Styles whose hair changes the head's outline (a tall jagged top, a large rounded volume,
    /// locks beside the face), stress cases of the first stage (head alignment, hair region from
    /// colours). Not in [`Style::ALL`], so that the benchmark table and the per-style tables of
    /// the stage crates keep their styles: `cargo xtask fixtures --extra` and
    /// `cargo xtask eval --extra` add them, `--styles` names them.
    pub const EXTRA: [Style; 3] = [Style::Spiky, Style::Coily, Style::FaceLocks];

    /// [`Style::ALL`] followed by [`Style::EXTRA`].
    pub const EVERY: [Style; 11] = {
        let mut out = [Style::ShortCrop; 11];
        let mut i = 0;
        while i < Style::ALL.len() {
            out[i] = Style::ALL[i];
            i += 1;
        }
        while i < out.len() {
            out[i] = Style::EXTRA[i - Style::ALL.len()];
            i += 1;
        }
        out
    };

    /// The snake_case name (directory name of the case).
    pub fn name(self) -> &'static str {
        match self {
            Style::ShortCrop => "short_crop",
            Style::Bob => "bob",
            Style::LongStraight => "long_straight",
            Style::Wavy => "wavy",
            Style::Curly => "curly",
            Style::Ponytail => "ponytail",
            Style::Bun => "bun",
            Style::HalfUp => "half_up",
            Style::Spiky => "spiky",
            Style::Coily => "coily",
            Style::FaceLocks => "face_locks",
        }
    }

    /// The style of a name produced by [`Style::name`] (any of [`Style::EVERY`]).
    pub fn from_name(name: &str) -> Option<Style> {
        Style::EVERY.into_iter().find(|s| s.name() == name)
    }
}

/// Region label of a strand point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Region {
    /// Free hair under gravity.
    Loose = 0,
    /// Between the root and a tie, combed toward it.
    Gathering = 1,
    /// Beyond the tie (tail, bun).
    Constrained = 2,
}

/// Default seed.
pub const DEFAULT_SEED: u64 = 7;
/// Default strand count.
pub const DEFAULT_STRANDS: usize = 20_000;
/// Default step between strand points.
///
/// # Units
/// Metres.
pub const DEFAULT_STEP: f32 = 0.004;
/// Default envelope voxel.
///
/// # Units
/// Metres.
pub const DEFAULT_ENVELOPE_VOXEL: f32 = 0.0025;
/// Default envelope dilation around the strands.
///
/// # Units
/// Metres.
pub const DEFAULT_DILATION: f32 = 0.004;
/// Default groove depth.
///
/// # Units
/// Metres.
pub const DEFAULT_GROOVE_DEPTH: f32 = 0.0012;
/// Default groove period across the flow.
///
/// # Units
/// Metres.
pub const DEFAULT_GROOVE_PERIOD: f32 = 0.007;
/// Default view size.
///
/// # Units
/// Pixels.
pub const DEFAULT_VIEW_SIZE: u32 = 512;

/// Options of [`generate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct SynthOptions {
    /// Seed of every random choice ([`DEFAULT_SEED`]).
    pub seed: u64,
    /// Strand count ([`DEFAULT_STRANDS`]).
    pub strands: usize,
    /// Step between strand points, metres ([`DEFAULT_STEP`]).
    pub step: f32,
    /// Voxel of the bust's collision SDF, metres ([`bust::DEFAULT_COLLISION_VOXEL`]).
    pub collision_voxel: f32,
    /// Voxel of the envelope grid, metres ([`DEFAULT_ENVELOPE_VOXEL`]).
    pub envelope_voxel: f32,
    /// Dilation of the strand occupancy, metres ([`DEFAULT_DILATION`]).
    pub dilation: f32,
    /// Groove depth, metres ([`DEFAULT_GROOVE_DEPTH`]).
    pub groove_depth: f32,
    /// Groove period, metres ([`DEFAULT_GROOVE_PERIOD`]).
    pub groove_period: f32,
    /// Taubin smoothing iterations of the envelope (default 4).
    pub smoothing: usize,
    /// View size in pixels ([`DEFAULT_VIEW_SIZE`]).
    pub view_size: u32,
    /// Build `full.glb` and the views (`false`: groom only; `full` is then empty).
    pub build_inputs: bool,
    /// Directory of the bust template (default [`bust::default_bust_dir`], resolved at run time).
    pub bust_dir: PathBuf,
    /// [`write_case`] also writes the degraded guidance sets (default `true`).
    pub degraded: bool,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            seed: DEFAULT_SEED,
            strands: DEFAULT_STRANDS,
            step: DEFAULT_STEP,
            collision_voxel: bust::DEFAULT_COLLISION_VOXEL,
            envelope_voxel: DEFAULT_ENVELOPE_VOXEL,
            dilation: DEFAULT_DILATION,
            groove_depth: DEFAULT_GROOVE_DEPTH,
            groove_period: DEFAULT_GROOVE_PERIOD,
            smoothing: 4,
            view_size: DEFAULT_VIEW_SIZE,
            build_inputs: true,
            bust_dir: bust::default_bust_dir(),
            degraded: true,
        }
    }
}

impl SynthOptions {
    /// The reduced size of the committed fixtures (`fixtures/synth`, ≤ 3.5 MB for two cases):
    /// 1600 strands, 10 mm steps, 12.5 mm envelope voxels (22 mm grooves, 6 mm dilation),
    /// 256² views, no degraded sets.
    pub fn small() -> Self {
        SynthOptions {
            strands: 1600,
            step: 0.010,
            envelope_voxel: 0.0125,
            degraded: false,
            dilation: 0.006,
            groove_period: 0.022,
            groove_depth: 0.0025,
            view_size: 256,
            ..SynthOptions::default()
        }
    }
    /// A middle size for accuracy tests that the small fixtures are too coarse for: 6000
    /// strands, 6 mm steps, 5 mm envelope voxels (9 mm grooves, 4 mm dilation), 384² views, no
    /// degraded sets. Generates in about 1.5–2.5 s per style in the test profile on 2 cores
    /// (ponytail 160k, bob 183k faces).
    pub fn medium() -> Self {
        SynthOptions {
            strands: 6000,
            step: 0.006,
            envelope_voxel: 0.005,
            degraded: false,
            dilation: 0.004,
            groove_period: 0.009,
            groove_depth: 0.0015,
            view_size: 384,
            ..SynthOptions::default()
        }
    }
    /// Sets [`SynthOptions::seed`].
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// Sets [`SynthOptions::strands`].
    pub fn with_strands(mut self, strands: usize) -> Self {
        self.strands = strands;
        self
    }
    /// Sets [`SynthOptions::step`] (metres).
    pub fn with_step(mut self, step: f32) -> Self {
        self.step = step;
        self
    }
    /// Sets [`SynthOptions::envelope_voxel`] (metres).
    pub fn with_envelope_voxel(mut self, voxel: f32) -> Self {
        self.envelope_voxel = voxel;
        self
    }
    /// Sets [`SynthOptions::view_size`] (pixels).
    pub fn with_view_size(mut self, size: u32) -> Self {
        self.view_size = size;
        self
    }
    /// Sets [`SynthOptions::build_inputs`].
    pub fn with_build_inputs(mut self, build: bool) -> Self {
        self.build_inputs = build;
        self
    }
    /// Sets [`SynthOptions::degraded`].
    pub fn with_degraded(mut self, degraded: bool) -> Self {
        self.degraded = degraded;
        self
    }
    /// Sets [`SynthOptions::bust_dir`].
    pub fn with_bust_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.bust_dir = dir.into();
        self
    }

    fn validate(&self) -> Result<(), SynthError> {
        let bad = |name, value: f64, hint| Err(SynthError::InvalidOption { name, value, hint });
        if self.strands == 0 || self.strands > 2_000_000 {
            return bad("strands", self.strands as f64, "1 ..= 2 000 000");
        }
        if !(self.step.is_finite() && (0.0005..=0.05).contains(&self.step)) {
            return bad("step", self.step as f64, "0.0005 ..= 0.05 m");
        }
        if !(self.envelope_voxel.is_finite() && (0.0005..=0.05).contains(&self.envelope_voxel)) {
            return bad(
                "envelope_voxel",
                self.envelope_voxel as f64,
                "0.0005 ..= 0.05 m",
            );
        }
        if !(self.collision_voxel.is_finite() && (0.0005..=0.05).contains(&self.collision_voxel)) {
            return bad(
                "collision_voxel",
                self.collision_voxel as f64,
                "0.0005 ..= 0.05 m",
            );
        }
        if !(self.dilation.is_finite() && (0.0..=0.05).contains(&self.dilation)) {
            return bad("dilation", self.dilation as f64, "0 ..= 0.05 m");
        }
        if !(self.groove_depth.is_finite()
            && self.groove_period.is_finite()
            && self.groove_period > 0.0)
        {
            return bad(
                "groove_period",
                self.groove_period as f64,
                "> 0 m, finite depth",
            );
        }
        if !(16..=4096).contains(&self.view_size) {
            return bad("view_size", self.view_size as f64, "16 ..= 4096 px");
        }
        Ok(())
    }
}

/// A generated case: the GT groom with its labels and the pipeline's inputs.
#[derive(Clone, Debug)]
pub struct SynthCase {
    /// The style.
    pub style: Style,
    /// Its parameters.
    pub params: StyleParams,
    /// The seed used.
    pub seed: u64,
    /// The GT groom (roots on the scalp, points root first).
    pub groom: Groom,
    /// Region of every point (`groom.point_count()` entries).
    pub regions: Vec<Region>,
    /// Per strand: the index (within the strand) of its first constrained point, if tied.
    pub tie_index: Vec<Option<usize>>,
    /// Per strand: the groove phase coordinate (metres).
    pub phase: Vec<f32>,
    /// The GT parting curve on the scalp (front to back), if the style has a parting.
    pub parting: Option<Vec<Vec3>>,
    /// The LRM-like surface: envelope ∪ bust, grooved, vertex-coloured (the bare bust when
    /// [`SynthOptions::build_inputs`] is off).
    pub full: TriMesh,
    /// Envelope fields (nearest strand point per node), when inputs were built.
    pub envelope: Option<Envelope>,
    /// The six standard views and their images (empty when inputs were not built).
    pub views: Vec<ViewImages>,
    /// Whether [`write_case`] writes the degraded sets (from [`SynthOptions::degraded`]).
    pub write_degraded: bool,
}

impl SynthCase {
    /// GT per-point tangents (unit, root → tip), the polylines' own central differences.
    pub fn tangents(&self) -> Vec<Vec3> {
        let mut out = Vec::with_capacity(self.groom.point_count());
        let pts = self.groom.points();
        for w in self.groom.offsets().windows(2) {
            out.extend(polyline_tangents(&pts[w[0]..w[1]]));
        }
        out
    }
}

/// Generates a case, loading the bust from [`SynthOptions::bust_dir`].
pub fn generate(style: Style, options: &SynthOptions) -> Result<SynthCase, SynthError> {
    options.validate()?;
    let bust = Bust::load(&options.bust_dir, options.collision_voxel)?;
    generate_with_bust(style, &bust, options)
}

/// Generates a case on an already loaded bust (to share one load across styles).
pub fn generate_with_bust(
    style: Style,
    bust: &Bust,
    options: &SynthOptions,
) -> Result<SynthCase, SynthError> {
    options.validate()?;
    let params = grow::style_params(style, bust);
    let roots = grow::sample_roots(bust, options.strands, options.seed);
    let strands = grow::grow(style, &params, bust, &roots, options.step, options.seed);
    let mut b =
        GroomBuilder::with_capacity(strands.len(), strands.iter().map(|s| s.points.len()).sum());
    let mut regions = Vec::new();
    let mut tie_index = Vec::with_capacity(strands.len());
    let mut phase = Vec::with_capacity(strands.len());
    for s in &strands {
        b.push_strand(
            &s.points,
            StrandAttributes::default().with_origin(StrandOrigin::Synthetic),
        );
        regions.extend_from_slice(&s.regions);
        tie_index.push(s.tie_index);
        phase.push(s.phase);
    }
    let groom = b.build().map_err(|e| SynthError::Groom(e.to_string()))?;
    let parting = params.parting_x.map(|xp| grow::parting_curve(bust, xp, 48));
    let mut case = SynthCase {
        style,
        params,
        seed: options.seed,
        groom,
        regions,
        tie_index,
        phase,
        parting,
        full: bust.mesh.clone(),
        envelope: None,
        views: Vec::new(),
        write_degraded: options.degraded,
    };
    if options.build_inputs {
        let env = envelope::build(&case, bust, options)?;
        case.full = env.mesh.clone();
        case.views = render::render_views(&case, &env, bust, options)?;
        case.envelope = Some(env);
    }
    Ok(case)
}

/// The `gt.json` document.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GtJson {
    /// Style name.
    pub style: String,
    /// Seed.
    pub seed: u64,
    /// Style parameters.
    pub params: StyleParams,
    /// Strand count.
    pub strands: usize,
    /// Point count.
    pub points: usize,
    /// GT parting curve (metres), if any.
    pub parting: Option<Vec<[f32; 3]>>,
    /// Per strand: first constrained point index within the strand, or −1.
    pub tie_index: Vec<i64>,
    /// Per strand: region of the points before the tie (`loose` or `gathering`).
    pub strand_region: Vec<Region>,
    /// Meaning of the labels.
    pub notes: String,
}

/// Writes a case: `full.glb`, `gt.hair`, `gt.json`, `views/cameras.json`, and per view
/// `<name>.render.png`, `.gray.png`, `.parting.png`, `.constrained.png`, plus the degraded
/// guidance under `degraded/<kind>/` (see [`render::write_views`]).
pub fn write_case(dir: &Path, case: &SynthCase) -> Result<(), SynthError> {
    let werr = |path: &Path, e: &dyn std::fmt::Display| SynthError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| werr(dir, &e))?;
    let hair = dir.join("gt.hair");
    hair_groom::write_groom(&hair, &case.groom).map_err(|e| werr(&hair, &e))?;
    let offs = case.groom.offsets();
    let gt = GtJson {
        style: case.style.name().into(),
        seed: case.seed,
        params: case.params.clone(),
        strands: case.groom.strand_count(),
        points: case.groom.point_count(),
        parting: case
            .parting
            .as_ref()
            .map(|p| p.iter().map(|v| v.to_array()).collect()),
        tie_index: case
            .tie_index
            .iter()
            .map(|t| t.map_or(-1, |i| i as i64))
            .collect(),
        strand_region: offs.windows(2).map(|w| case.regions[w[0]]).collect(),
        notes: "points before tie_index have strand_region; points from tie_index on are \
                constrained; tangents are the polylines' central differences"
            .into(),
    };
    let json = dir.join("gt.json");
    let text = serde_json::to_string(&gt).map_err(|e| werr(&json, &e))?;
    std::fs::write(&json, text).map_err(|e| werr(&json, &e))?;
    if case.envelope.is_some() {
        let glb = dir.join("full.glb");
        hair_mesh::io::write_mesh(&glb, &case.full).map_err(|e| werr(&glb, &e))?;
    }
    if !case.views.is_empty() {
        render::write_views(&dir.join("views"), &dir.join("degraded"), case)?;
    }
    Ok(())
}
