//! [`Config`]: every stage's options in one serde document (TOML file + CLI overrides).

use hair_align::{
    AlignOptions, CanonicalOptions, FrameSearch, HairRegionOptions, Landmarks, ScalpPriorOptions,
    SubtractOptions,
};
use hair_diffuse::{DiffusionOptions, GraphOptions, NodeOptions};
use hair_field::{GuidanceOptions, LiftOptions, OrientationOptions};
use hair_groom::budget::{
    DEFAULT_MAX_POINTS, DEFAULT_MIN_POINTS, DEFAULT_TOLERANCE, MAX_POINTS_PER_STRAND, PointBudget,
};
use hair_render::AnswerOptions;
use hair_semantics::{PartingHint, SemanticsOptions};
use hair_trace::TraceOptions;

/// A configuration that cannot be used: its text, a file, or a value (the key, or the flag that
/// set it, and why).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// TOML that does not parse, or an unknown key or variant (the message names it and the
    /// closest valid one); `origin`: the file, `standard input`, or the keys set.
    #[error("{origin}: {message}")]
    Toml {
        /// Where the text came from.
        origin: String,
        /// The parser's message, with the suggestion.
        message: String,
    },
    /// A file the configuration needs could not be read.
    #[error("{}: {message}", path.display())]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        message: String,
    },
    /// A value out of range or of the wrong kind.
    #[error("{key}: {message}")]
    Value {
        /// The key (`view_size`, `output.tolerance_m`, …) or the flag with its value.
        key: String,
        /// What it must be.
        message: String,
    },
}

impl ConfigError {
    /// [`ConfigError::Value`] of `key`.
    pub fn value(key: impl std::fmt::Display, message: impl std::fmt::Display) -> Self {
        ConfigError::Value {
            key: key.to_string(),
            message: message.to_string(),
        }
    }
}

/// Default size of the rendered views (pixels; paper: 1024).
pub const DEFAULT_VIEW_SIZE: u32 = 1024;
/// Default thickness of the envelope around hair cards (metres).
pub const DEFAULT_CARD_THICKNESS: f32 = 0.010;

/// Default erosion of the bust for the tracer's "entered the bust" stop (grid voxels; √3 keeps
/// roots on the scalp surface from stopping at once).
pub const DEFAULT_BUST_EROSION_VOXELS: f32 = 1.75;

/// Whether the input mesh is aligned to the bust before the subtraction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AlignMode {
    /// Hair region from colours, similarity alignment to the bust (landmarks if given, else the
    /// geometric starts + ICP), then `full \ bust` (default; LRM meshes come in their own frame).
    #[default]
    Auto,
    /// The mesh is already in the bust frame: subtract directly (no colours needed).
    Off,
}

/// Where the surface direction evidence comes from (hair-field's; see
/// [`hair_field::view_orientation`]).
pub use hair_field::Guidance;

/// A groom file the output folder can hold (`strands.<name>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GroomFile {
    /// Cem Yuksel `.hair` (points, widths, colours): hair renderers and research tools.
    Hair,
    /// Alembic `.abc` with Unreal's groom attributes (centimetres): Unreal, Houdini, Maya,
    /// Blender.
    Abc,
    /// USD `.usda` `BasisCurves` (metres): Blender, Houdini Solaris, Omniverse, usdview.
    Usda,
    /// Binary PLY line set (points, widths, colours, strand attributes): MeshLab, Python.
    Ply,
    /// Wavefront OBJ `l` lines (points only).
    Obj,
    /// USC-HairSalon `.data` (points only): research datasets.
    Data,
    /// CT2Hair `.bin` (points only): research datasets.
    Bin,
    /// glTF 2.0 binary `.glb`, one `LINES` primitive (points, colours, guides, origins,
    /// root-to-tip parameter): web viewers and glTF tools. Written only.
    Glb,
}

impl GroomFile {
    /// Every file, in the order of the names in [`GroomFile::NAMES`].
    pub const ALL: [GroomFile; 8] = [
        GroomFile::Hair,
        GroomFile::Abc,
        GroomFile::Usda,
        GroomFile::Ply,
        GroomFile::Obj,
        GroomFile::Data,
        GroomFile::Bin,
        GroomFile::Glb,
    ];
    /// The names `--formats` and `[output] formats` take (the file extensions).
    pub const NAMES: &str = "hair, abc, usda, ply, obj, data, bin, glb";

    /// The extension, which is also its name in the configuration.
    pub fn extension(self) -> &'static str {
        match self {
            GroomFile::Hair => "hair",
            GroomFile::Abc => "abc",
            GroomFile::Usda => "usda",
            GroomFile::Ply => "ply",
            GroomFile::Obj => "obj",
            GroomFile::Data => "data",
            GroomFile::Bin => "bin",
            GroomFile::Glb => "glb",
        }
    }

    /// The file's name in the output folder.
    pub fn file_name(self) -> String {
        format!("strands.{}", self.extension())
    }

    /// Parses one name (case-insensitive); the error lists the valid names.
    pub fn parse(name: &str) -> Result<GroomFile, ConfigError> {
        let lower = name.trim().to_ascii_lowercase();
        GroomFile::ALL
            .into_iter()
            .find(|f| f.extension() == lower)
            .ok_or_else(|| {
                ConfigError::value(
                    "output.formats",
                    format!(
                        "unknown groom format {name:?}; valid formats: {}",
                        GroomFile::NAMES
                    ),
                )
            })
    }
}

/// The groom file written by default: `.abc`, the one format every DCC the output is meant for
/// reads (Unreal's Groom importer, Houdini, Maya, Blender), with widths, root UVs, guides and
/// colours. The others are a `--formats` away: a 50k-strand long groom is ~70 MB as `.abc`,
/// ~67 MB as `.hair` and ~150 MB as `.usda` (which Blender needs ~10 s and ~4 GB to import).
pub const DEFAULT_FORMATS: [GroomFile; 1] = [GroomFile::Abc];
/// Default root width (diameter) of the written strands: 80 µm, a typical human hair.
pub const DEFAULT_ROOT_WIDTH: f32 = 80e-6;
/// Default tip width (diameter) of the written strands: 40 µm (a hair thins toward its tip;
/// half the root keeps the tip visible in a renderer's preview).
pub const DEFAULT_TIP_WIDTH: f32 = 40e-6;
/// Default number of arc-length stations per strand at which colours are sampled from the input
/// (root, tip and three between; the points between them get the gradient).
pub const DEFAULT_COLOR_STATIONS: usize = 5;

/// Where the written strands' root UVs come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RootUv {
    /// Spherical (equirectangular) about the centre of the bust's scalp patch's bounding box
    /// ([`hair_groom::Groom::with_spherical_root_uvs`]): `u` = azimuth (the face at ½, the seam
    /// at the back), `v` = elevation (the crown at 1) (default).
    #[default]
    Spherical,
    /// No root UVs.
    None,
}

/// Where the written strands' colours come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StrandColor {
    /// The input's colours (vertex colours, else its base-colour texture) at the input hair
    /// surface nearest to each colour station of a strand, interpolated in arc length between
    /// stations (a root-to-tip gradient); no colours when the input has none (default).
    #[default]
    Input,
    /// No colours.
    None,
}

/// What goes into the output folder's groom files (`[output]` in the configuration file).
///
/// The tracing keeps its own step; only the written groom is simplified and given widths,
/// root UVs and colours, and the evaluation scores that written groom.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct OutputOptions {
    /// Groom files to write (default [`DEFAULT_FORMATS`]).
    pub formats: Vec<GroomFile>,
    /// Largest distance between a written and a traced strand (default
    /// [`DEFAULT_TOLERANCE`], 0.15 mm; see [`hair_groom::budget`]).
    ///
    /// # Units
    /// Metres.
    pub tolerance_m: f32,
    /// Fewest points per written strand in the tolerance mode (default
    /// [`DEFAULT_MIN_POINTS`]).
    pub min_points: usize,
    /// Most points per written strand in the tolerance mode (default [`DEFAULT_MAX_POINTS`]).
    pub max_points: usize,
    /// A fixed number of points per strand, uniform in arc length, instead of the tolerance
    /// (e.g. an engine's guide count: 4, 8, 16, 32, 64).
    pub points_per_strand: Option<usize>,
    /// Width (diameter) at the root (default [`DEFAULT_ROOT_WIDTH`]).
    ///
    /// # Units
    /// Metres.
    pub root_width_m: f32,
    /// Width (diameter) at the tip, linear in arc length from the root (default
    /// [`DEFAULT_TIP_WIDTH`]).
    ///
    /// # Units
    /// Metres.
    pub tip_width_m: f32,
    /// Root UVs (default [`RootUv::Spherical`]).
    pub root_uv: RootUv,
    /// Colours (default [`StrandColor::Input`]).
    pub color: StrandColor,
    /// Colour stations per strand (≥ 2; default [`DEFAULT_COLOR_STATIONS`]).
    pub color_stations: usize,
    /// Frames of `preview/turntable.png`, an animated PNG orbiting the head (0, the default:
    /// none; else [`MIN_TURNTABLE_FRAMES`]..=[`MAX_TURNTABLE_FRAMES`]).
    pub turntable: usize,
}

/// Fewest frames of a turntable ([`OutputOptions::turntable`]).
pub const MIN_TURNTABLE_FRAMES: usize = 2;
/// Most frames of a turntable: one per degree.
pub const MAX_TURNTABLE_FRAMES: usize = 360;

/// Checks a turntable frame count: 0 (off) or
/// [`MIN_TURNTABLE_FRAMES`]..=[`MAX_TURNTABLE_FRAMES`]; the error names `key`.
pub fn check_turntable(key: &str, frames: usize) -> Result<(), ConfigError> {
    if frames == 0 || (MIN_TURNTABLE_FRAMES..=MAX_TURNTABLE_FRAMES).contains(&frames) {
        Ok(())
    } else {
        Err(ConfigError::value(
            key,
            format!(
                "must be 0 (no turntable) or {MIN_TURNTABLE_FRAMES}..={MAX_TURNTABLE_FRAMES} frames, got {frames}"
            ),
        ))
    }
}

impl Default for OutputOptions {
    fn default() -> Self {
        OutputOptions {
            formats: DEFAULT_FORMATS.to_vec(),
            tolerance_m: DEFAULT_TOLERANCE,
            min_points: DEFAULT_MIN_POINTS,
            max_points: DEFAULT_MAX_POINTS,
            points_per_strand: None,
            root_width_m: DEFAULT_ROOT_WIDTH,
            tip_width_m: DEFAULT_TIP_WIDTH,
            root_uv: RootUv::Spherical,
            color: StrandColor::Input,
            color_stations: DEFAULT_COLOR_STATIONS,
            turntable: 0,
        }
    }
}

impl OutputOptions {
    /// The point budget these options ask for.
    pub fn budget(&self) -> PointBudget {
        match self.points_per_strand {
            Some(points) => PointBudget::Count { points },
            None => PointBudget::Tolerance {
                tolerance_m: self.tolerance_m,
                min_points: self.min_points,
                max_points: self.max_points,
            },
        }
    }

    /// Checks every field; the error names the key (`output.…`) and the allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.formats.is_empty() {
            return Err(ConfigError::value(
                "output.formats",
                format!("is empty; name at least one of {}", GroomFile::NAMES),
            ));
        }
        if let Some(dup) = self
            .formats
            .iter()
            .enumerate()
            .find(|(i, f)| self.formats[..*i].contains(f))
        {
            return Err(ConfigError::value(
                "output.formats",
                format!("names {} twice", dup.1.extension()),
            ));
        }
        if !(self.tolerance_m.is_finite() && (0.0..=0.01).contains(&self.tolerance_m)) {
            return Err(ConfigError::value(
                "output.tolerance_m",
                format!("must be in 0..=0.01 metres, got {}", self.tolerance_m),
            ));
        }
        if !(2..=MAX_POINTS_PER_STRAND).contains(&self.min_points) {
            return Err(ConfigError::value(
                "output.min_points",
                format!(
                    "must be in 2..={MAX_POINTS_PER_STRAND}, got {}",
                    self.min_points
                ),
            ));
        }
        if !(self.min_points..=MAX_POINTS_PER_STRAND).contains(&self.max_points) {
            return Err(ConfigError::value(
                "output.max_points",
                format!(
                    "must be in min_points ({})..={MAX_POINTS_PER_STRAND}, got {}",
                    self.min_points, self.max_points
                ),
            ));
        }
        if let Some(n) = self.points_per_strand
            && !(2..=MAX_POINTS_PER_STRAND).contains(&n)
        {
            return Err(ConfigError::value(
                "output.points_per_strand",
                format!(
                    "must be in 2..={MAX_POINTS_PER_STRAND} (engines use 4, 8, 16, 32, 64), got {n}"
                ),
            ));
        }
        for (key, w) in [
            ("root_width_m", self.root_width_m),
            ("tip_width_m", self.tip_width_m),
        ] {
            if !(w.is_finite() && (0.0..=0.01).contains(&w)) {
                return Err(ConfigError::value(
                    format!("output.{key}"),
                    format!("must be in 0..=0.01 metres, got {w}"),
                ));
            }
        }
        if !(2..=64).contains(&self.color_stations) {
            return Err(ConfigError::value(
                "output.color_stations",
                format!("must be in 2..=64, got {}", self.color_stations),
            ));
        }
        check_turntable("output.turntable", self.turntable)?;
        Ok(())
    }
}

/// The whole pipeline's configuration. Every field has a documented default; units are in each
/// stage's option docs (metres; angles in degrees in this file).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct Config {
    /// Master seed: every stage's seed derives from it.
    pub seed: u64,
    /// Side of the square views in pixels (default [`DEFAULT_VIEW_SIZE`]).
    pub view_size: u32,
    /// Envelope thickness around hair cards (metres; default [`DEFAULT_CARD_THICKNESS`]).
    pub card_thickness: f32,
    /// Direction evidence source (default [`Guidance::Auto`]).
    pub guidance: Guidance,
    /// Classical guidance (DoG) options.
    pub classical: GuidanceOptions,
    /// How answers of a views folder are brought onto the cameras' pixels (resampling,
    /// registration to the render).
    pub answers: AnswerOptions,
    /// Semantic partition options.
    pub semantics: SemanticsOptions,
    /// A parting given without an LMM (`none`, `centre`, `left`, `right` or a polyline);
    /// overrides red overlays when set.
    pub parting_hint: Option<PartingHint>,
    /// Run the geometric ponytail/bun detector when no view has a constrained overlay
    /// (default true).
    pub detect_constrained: bool,
    /// Bust erosion for the tracer, in subtraction-grid voxels
    /// (default [`DEFAULT_BUST_EROSION_VOXELS`]).
    pub bust_erosion_voxels: f32,
    /// Alignment of the input mesh to the bust (default [`AlignMode::Auto`]).
    pub align_mode: AlignMode,
    /// How the input's frame is found (default [`FrameSearch::Canonical`]: any up axis,
    /// facing, scale and extent; `upright`: a head already roughly upright in its own frame).
    pub frame: FrameSearch,
    /// Canonical-frame options (symmetry, width profile, ICP-verified hypotheses).
    pub canonical: CanonicalOptions,
    /// Hair-region (colour) options.
    pub region: HairRegionOptions,
    /// The scalp prior (hair connected to the scalp; beards, brows, shirts excluded).
    pub scalp_prior: ScalpPriorOptions,
    /// Alignment options.
    pub align: AlignOptions,
    /// Landmarks on the input mesh (its own frame), if known: refine the alignment.
    pub mesh_landmarks: Option<Landmarks>,
    /// `full \ bust` options.
    pub subtract: SubtractOptions,
    /// 2D orientation estimator: structure tensor (default; kernel 19) or Gabor bank.
    pub orientation: OrientationOptions,
    /// Lifting/aggregation options.
    pub lift: LiftOptions,
    /// Node sampling (target sample count).
    pub nodes: NodeOptions,
    /// kNN graph options.
    pub graph: GraphOptions,
    /// Stage I–III options.
    pub diffusion: DiffusionOptions,
    /// Tracing options (strand count).
    pub trace: TraceOptions,
    /// The written groom: files, point budget, widths, root UVs, colours (`[output]`).
    pub output: OutputOptions,
    /// The curl layer: curl estimated from the guidance and added to the traced strands
    /// (`[curl]`).
    pub curl: CurlConfig,
}

/// The curl layer (beyond the paper): the period, amplitude and handedness of curls finer than
/// the direction field, estimated from the same guidance images (`hair_field::curl`), added to
/// the traced strands as a helix around each (`hair_groom::curl_layer`). Straight hair is
/// estimated as amplitude 0 and left as traced.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct CurlConfig {
    /// Estimate and add curls (default true).
    pub enabled: bool,
    /// Also estimate from the classical cues (DoG of the grey render, the cards' texture) where
    /// a view has no LMM line art. Default false: the render's relief reads as curls on
    /// straight hair, so without an LMM only the artist's `period_m` / `amplitude_m` curl
    /// (docs/decisions/009-curl-layer.md).
    pub classical_cues: bool,
    /// The estimate.
    pub estimate: hair_field::CurlOptions,
    /// The layer (its seed derives from the master seed).
    pub layer: hair_groom::modifiers::CurlLayerOptions,
    /// A period the artist knows (metres): used everywhere instead of the estimate's.
    pub period_m: Option<f32>,
    /// A radius the artist knows (metres): used everywhere instead of the estimate's (0 turns
    /// the layer off).
    pub amplitude_m: Option<f32>,
}

impl Default for CurlConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            classical_cues: false,
            estimate: hair_field::CurlOptions::default(),
            layer: hair_groom::modifiers::CurlLayerOptions::default(),
            period_m: None,
            amplitude_m: None,
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Config {
            seed: 0,
            view_size: DEFAULT_VIEW_SIZE,
            card_thickness: DEFAULT_CARD_THICKNESS,
            guidance: Guidance::Auto,
            classical: GuidanceOptions::default(),
            answers: AnswerOptions::default(),
            semantics: SemanticsOptions::default(),
            parting_hint: None,
            detect_constrained: true,
            bust_erosion_voxels: DEFAULT_BUST_EROSION_VOXELS,
            align_mode: AlignMode::Auto,
            frame: FrameSearch::default(),
            canonical: CanonicalOptions::default(),
            region: HairRegionOptions::default(),
            scalp_prior: ScalpPriorOptions::default(),
            align: AlignOptions::default(),
            mesh_landmarks: None,
            subtract: SubtractOptions::default(),
            orientation: OrientationOptions::default(),
            lift: LiftOptions::default(),
            nodes: NodeOptions::default(),
            graph: GraphOptions::default(),
            diffusion: DiffusionOptions::default(),
            trace: TraceOptions::default(),
            output: OutputOptions::default(),
            curl: CurlConfig::default(),
        }
    }
}

impl Config {
    /// Parses a TOML configuration. Every table is strict: an unknown key is an error naming
    /// the key, its table and the closest valid key.
    pub fn from_toml(text: &str) -> Result<Config, ConfigError> {
        Config::from_toml_named(text, "configuration")
    }

    /// [`Config::from_toml`] with the text's origin (a file name) in the error.
    fn from_toml_named(text: &str, origin: &str) -> Result<Config, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::Toml {
            origin: origin.to_string(),
            message: with_suggestion(&e.to_string()),
        })
    }

    /// Reads a TOML configuration file, or standard input for `-`; errors name the file.
    pub fn read(path: &std::path::Path) -> Result<Config, ConfigError> {
        let stdin = path == std::path::Path::new("-");
        let text = if stdin {
            std::io::read_to_string(std::io::stdin())
        } else {
            std::fs::read_to_string(path)
        };
        let name = if stdin {
            "standard input".to_string()
        } else {
            path.display().to_string()
        };
        let text = text.map_err(|e| ConfigError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Config::from_toml_named(&text, &name)
    }

    /// The complete default configuration as commented TOML (`hairgen config --defaults`):
    /// every key with its default value; [`Config::from_toml`] reads it back as
    /// [`Config::default`].
    pub fn defaults_toml() -> String {
        let body = toml::to_string(&Config::default())
            .expect("the default configuration serialises to TOML");
        let mut out = String::from(DEFAULTS_HEADER);
        for line in body.lines() {
            let key = line
                .strip_prefix('[')
                .and_then(|l| l.strip_suffix(']'))
                .or_else(|| line.split_once(" = ").map(|(k, _)| k));
            if let Some(doc) = key.and_then(|k| KEY_DOCS.iter().find(|(name, _)| *name == k)) {
                out.push_str(&format!("# {}\n", doc.1));
            }
            out.push_str(line);
            out.push('\n');
        }
        out
    }
    /// Checks ranges the stages would otherwise report late.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(64..=8192).contains(&self.view_size) {
            return Err(ConfigError::value(
                "view_size",
                format!("must be in 64..=8192 pixels, got {}", self.view_size),
            ));
        }
        if !(100..=2_000_000).contains(&self.nodes.target_samples) {
            return Err(ConfigError::value(
                "nodes.target_samples",
                format!(
                    "must be in 100..=2000000, got {}",
                    self.nodes.target_samples
                ),
            ));
        }
        if !(1..=2_000_000).contains(&self.trace.strands) {
            return Err(ConfigError::value(
                "trace.strands",
                format!("must be in 1..=2000000, got {}", self.trace.strands),
            ));
        }
        self.answers
            .validate()
            .map_err(|e| ConfigError::value("answers", e))?;
        if !(0.0..=10.0).contains(&self.bust_erosion_voxels) {
            return Err(ConfigError::value(
                "bust_erosion_voxels",
                format!("must be in 0..=10, got {}", self.bust_erosion_voxels),
            ));
        }
        self.output.validate()?;
        self.curl
            .estimate
            .validate()
            .map_err(|e| ConfigError::value("curl.estimate", e))?;
        self.curl
            .layer
            .validate()
            .map_err(|e| ConfigError::value("curl.layer", e))?;
        if let Some(p) = self.curl.period_m
            && !(p.is_finite() && (0.001..=1.0).contains(&p))
        {
            return Err(ConfigError::value(
                "curl.period_m",
                format!("must be in 0.001..=1 metres, got {p}"),
            ));
        }
        if let Some(a) = self.curl.amplitude_m
            && !(a.is_finite() && (0.0..=0.05).contains(&a))
        {
            return Err(ConfigError::value(
                "curl.amplitude_m",
                format!("must be in 0..=0.05 metres, got {a}"),
            ));
        }
        Ok(())
    }
}

/// The opening comment of [`Config::defaults_toml`].
const DEFAULTS_HEADER: &str = "\
# hairgen configuration: every key with its default value. Lengths in metres, angles in degrees.
# Pass it with `--config FILE` (or `--config -` for standard input); command-line flags override it.
# Unknown keys are errors. Optional keys, unset by default:
#   parting_hint = \"centre\"   # none, centre, left, right, or { polyline = [[x, y, z], ...] }
#   mesh_landmarks = { left_eye = [x, y, z], right_eye = [x, y, z], nose_tip = [x, y, z], chin = [x, y, z] }
#   [curl] period_m = 0.018 and amplitude_m = 0.006   # an artist's curl (metres) instead of the estimate

";

/// One-line documentation of the top-level keys and tables, written above them.
const KEY_DOCS: &[(&str, &str)] = &[
    (
        "seed",
        "Master seed: same inputs + seed give identical output.",
    ),
    (
        "view_size",
        "Side of the six rendered views in pixels (paper: 1024).",
    ),
    (
        "card_thickness",
        "Envelope thickness around hair cards (metres).",
    ),
    (
        "guidance",
        "Direction evidence: auto, lmm, classical, texture or curvature.",
    ),
    (
        "detect_constrained",
        "Run the geometric ponytail/bun detector when no view marks tied hair.",
    ),
    (
        "bust_erosion_voxels",
        "Bust erosion for the tracer's stop, in subtraction-grid voxels.",
    ),
    (
        "align_mode",
        "auto: find the hair and align the mesh to the bust; off: already in the bust frame.",
    ),
    (
        "frame",
        "How the input's frame is found: canonical (any up axis, facing, units) or upright.",
    ),
    (
        "classical",
        "Classical direction cue (difference of Gaussians) on the grey renders.",
    ),
    (
        "answers",
        "How answer images of a views folder are brought onto the cameras' pixels.",
    ),
    (
        "semantics",
        "Semantic partition: parting line, tied hair, regions.",
    ),
    (
        "canonical",
        "Canonical frame search: symmetry, width profile, ICP-verified hypotheses.",
    ),
    ("region", "Hair region from the input's colours."),
    (
        "scalp_prior",
        "The scalp prior: hair is connected to the scalp; beards, brows and shirts are not.",
    ),
    ("align", "Similarity alignment of the input to the bust."),
    (
        "subtract",
        "The hair volume: the input minus the bust, on a grid.",
    ),
    (
        "orientation",
        "2D orientation estimator of the guidance images.",
    ),
    ("lift", "Lifting the 2D directions onto the 3D surface."),
    (
        "nodes",
        "Graph samples in the hair volume and on its surface.",
    ),
    ("graph", "The k-nearest-neighbour graph over the samples."),
    ("diffusion", "Stages I-III of the orientation diffusion."),
    ("trace", "Strand tracing from the scalp."),
    (
        "output",
        "The written groom: formats, point budget (tolerance or fixed count), widths, root UVs, colours; turntable = N frames of preview/turntable.png (0 = none).",
    ),
    (
        "curl",
        "The curl layer: curls finer than the field, estimated from the guidance and added to the strands.",
    ),
];

/// Appends "did you mean `key`?" to an unknown-key message of serde ("unknown field (or
/// variant) `x`, expected one of `a`, `b`") or of the TOML parser ("unexpected keys in table:
/// x, available keys: a, b") when one valid name is within a third of the typo's length (at
/// least 2) in edit distance.
fn with_suggestion(msg: &str) -> String {
    let serde = msg
        .split("unknown field `")
        .nth(1)
        .or_else(|| msg.split("unknown variant `").nth(1))
        .and_then(|rest| rest.split_once('`'))
        .map(|(typo, rest)| {
            let valid: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
            (typo, valid)
        });
    let parser = || {
        let rest = msg.split("unexpected keys in table: ").nth(1)?;
        let (typos, valid) = rest.split_once(", available keys: ")?;
        let typo = typos.split(", ").next()?;
        let valid = valid.lines().next()?.split(", ").map(str::trim).collect();
        Some((typo, valid))
    };
    let Some((typo, valid)) = serde.or_else(parser) else {
        return msg.to_string();
    };
    let best = valid
        .into_iter()
        .map(|k| (strsim::levenshtein(typo, k), k))
        .min();
    match best {
        Some((d, key)) if d <= (typo.len() / 3).max(2) => {
            format!("{}; did you mean `{key}`?", msg.trim_end())
        }
        _ => msg.to_string(),
    }
}

/// Parses a [`Guidance`] name: `auto`, `lmm`, `classical`, `texture` or `curvature`.
pub fn parse_guidance(s: &str) -> Result<Guidance, ConfigError> {
    match s {
        "auto" => Ok(Guidance::Auto),
        "lmm" => Ok(Guidance::Lmm),
        "classical" => Ok(Guidance::Classical),
        "curvature" => Ok(Guidance::Curvature),
        "texture" => Ok(Guidance::Texture),
        _ => Err(ConfigError::value(
            format!("{s:?}"),
            "expected auto, lmm, classical, texture or curvature",
        )),
    }
}

/// Parses a parting hint: `none`, `centre` (`center`), `left`, `right`, or the path of a JSON
/// file holding a polyline `[[x,y,z],…]` in metres (at least 2 finite points).
pub fn parse_parting(s: &str) -> Result<PartingHint, ConfigError> {
    Ok(match s {
        "none" => PartingHint::None,
        "centre" | "center" => PartingHint::Centre,
        "left" => PartingHint::Left,
        "right" => PartingHint::Right,
        path => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                ConfigError::value(
                    format!("--parting {path:?}"),
                    format!("not none/centre/left/right and not a readable file: {e}"),
                )
            })?;
            let pts: Vec<[f32; 3]> = serde_json::from_str(&text).map_err(|e| {
                ConfigError::value(
                    format!("--parting {path}"),
                    format!("expected a JSON list of [x,y,z] points in metres: {e}"),
                )
            })?;
            if pts.len() < 2 || pts.iter().flatten().any(|v| !v.is_finite()) {
                return Err(ConfigError::value(
                    format!("--parting {path}"),
                    "a polyline needs at least 2 finite points",
                ));
            }
            PartingHint::Polyline(pts)
        }
    })
}

/// The overrides a command line (`--config`, `--strands`, …) or a batch manifest item puts on
/// a base [`Config`], applied by [`Overrides::apply`] in this order: `config` replaces the base,
/// then the single settings, then `set` (dotted TOML keys), then [`Config::validate`].
#[derive(Clone, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct Overrides {
    /// A TOML configuration file that replaces the base.
    pub config: Option<std::path::PathBuf>,
    /// `trace.strands`.
    pub strands: Option<usize>,
    /// `nodes.target_samples`.
    pub samples: Option<usize>,
    /// `seed`.
    pub seed: Option<u64>,
    /// `view_size` (pixels).
    pub view_size: Option<u32>,
    /// `guidance`.
    pub guidance: Option<Guidance>,
    /// `parting_hint`, as [`parse_parting`] reads it.
    pub parting: Option<String>,
    /// `align_mode = off` when true.
    pub no_align: bool,
    /// `mesh_landmarks`, read from this JSON file.
    pub mesh_landmarks: Option<std::path::PathBuf>,
    /// `output.formats`, by name (`hair`, `abc`, `usda`, …).
    pub formats: Option<Vec<String>>,
    /// `output.tolerance_m`, in millimetres (0..=10).
    pub tolerance_mm: Option<f32>,
    /// `output.points_per_strand`.
    pub points_per_strand: Option<usize>,
    /// `output.turntable` (frames; 0 = none).
    pub turntable: Option<usize>,
    /// `key=value` pairs on dotted keys of the configuration (`trace.strands=1500`); the value
    /// is a TOML value, or a bare string when it does not parse as one.
    pub set: Vec<(String, String)>,
}

impl Overrides {
    /// Applies the overrides to `base` and validates the result. Errors name the file or key.
    pub fn apply(&self, base: Config) -> Result<Config, ConfigError> {
        let mut cfg = match &self.config {
            Some(p) => Config::read(p)?,
            None => base,
        };
        if let Some(n) = self.strands {
            cfg.trace.strands = n;
        }
        if let Some(n) = self.samples {
            cfg.nodes.target_samples = n;
        }
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
        if let Some(s) = self.view_size {
            cfg.view_size = s;
        }
        if let Some(g) = self.guidance {
            cfg.guidance = g;
        }
        if self.no_align {
            cfg.align_mode = AlignMode::Off;
        }
        if let Some(p) = &self.mesh_landmarks {
            let read = |message: String| ConfigError::Read {
                path: p.clone(),
                message,
            };
            let text = std::fs::read_to_string(p).map_err(|e| read(e.to_string()))?;
            cfg.mesh_landmarks =
                Some(Landmarks::from_json(&text).map_err(|e| read(e.to_string()))?);
        }
        if let Some(p) = &self.parting {
            cfg.parting_hint = Some(parse_parting(p)?);
        }
        if let Some(names) = &self.formats {
            let formats = names
                .iter()
                .map(|n| GroomFile::parse(n))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| match e {
                    ConfigError::Value { message, .. } => ConfigError::value("--formats", message),
                    other => other,
                })?;
            if formats.is_empty() {
                return Err(ConfigError::value(
                    "--formats",
                    format!("name at least one of {}", GroomFile::NAMES),
                ));
            }
            cfg.output.formats = formats;
        }
        if let Some(mm) = self.tolerance_mm {
            if !(mm.is_finite() && (0.0..=10.0).contains(&mm)) {
                return Err(ConfigError::value(
                    format!("--tolerance {mm}"),
                    "expected a tolerance in 0..=10 millimetres",
                ));
            }
            cfg.output.tolerance_m = mm * 1e-3;
        }
        if let Some(n) = self.points_per_strand {
            if !(2..=hair_groom::budget::MAX_POINTS_PER_STRAND).contains(&n) {
                return Err(ConfigError::value(
                    format!("--points-per-strand {n}"),
                    format!(
                        "expected 2..={} points per strand (engines use 4, 8, 16, 32, 64)",
                        hair_groom::budget::MAX_POINTS_PER_STRAND
                    ),
                ));
            }
            cfg.output.points_per_strand = Some(n);
        }
        if let Some(n) = self.turntable {
            check_turntable(&format!("--turntable {n}: the frame count"), n)?;
            cfg.output.turntable = n;
        }
        if !self.set.is_empty() {
            cfg = cfg.with_set(&self.set)?;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

impl Config {
    /// This configuration with `key=value` overrides on dotted keys (`trace.strands`,
    /// `nodes.target_samples`, …). A key must name a setting this configuration already has
    /// (as it serialises to TOML: settings that are unset, e.g. `parting_hint`, have their own
    /// override); the value is parsed as a TOML value (`1500`, `0.5`, `true`, `"x"`, `[1, 2]`),
    /// else taken as a string. The result is deserialised again, so a value of the wrong type
    /// is an error naming the key.
    pub fn with_set(&self, set: &[(String, String)]) -> Result<Config, ConfigError> {
        let internal = |m: String| ConfigError::Toml {
            origin: "configuration".into(),
            message: m,
        };
        let mut doc = match toml::Value::try_from(self).map_err(|e| internal(e.to_string()))? {
            toml::Value::Table(t) => t,
            _ => return Err(internal("does not serialise to a TOML table".into())),
        };
        for (key, value) in set {
            let parts: Vec<&str> = key.split('.').collect();
            if parts.iter().any(|p| p.is_empty()) {
                return Err(ConfigError::value(
                    format!("{key:?}"),
                    "not a dotted configuration key",
                ));
            }
            let parsed = format!("v = {value}")
                .parse::<toml::Table>()
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(value.clone()));
            set_path(&mut doc, &parts, 0, parsed, key)?;
        }
        let text = toml::to_string(&doc).map_err(|e| internal(e.to_string()))?;
        let keys: Vec<&str> = set.iter().map(|(k, _)| k.as_str()).collect();
        Config::from_toml_named(&text, &keys.join(", "))
    }
}

/// Sets `parts[depth..]` below `table` to `value`; every part must exist.
fn set_path(
    table: &mut toml::Table,
    parts: &[&str],
    depth: usize,
    value: toml::Value,
    key: &str,
) -> Result<(), ConfigError> {
    let Some(slot) = table.get_mut(parts[depth]) else {
        return Err(ConfigError::value(
            format!("{key:?}"),
            format!(
                "unknown configuration key (no `{}`)",
                parts[..=depth].join(".")
            ),
        ));
    };
    if depth + 1 == parts.len() {
        *slot = value;
        return Ok(());
    }
    match slot {
        toml::Value::Table(t) => set_path(t, parts, depth + 1, value, key),
        _ => Err(ConfigError::value(
            format!("{key:?}"),
            format!("`{}` is a value, not a table", parts[..=depth].join(".")),
        )),
    }
}
