//! [`Config`]: every stage's options in one serde document (TOML file + CLI overrides).

use hair_align::{
    AlignOptions, CanonicalOptions, FrameSearch, HairRegionOptions, Landmarks, ScalpPriorOptions,
    SubtractOptions,
};
use hair_diffuse::{DiffusionOptions, GraphOptions, NodeOptions};
use hair_field::{GuidanceOptions, LiftOptions, OrientationOptions};
use hair_render::AnswerOptions;
use hair_semantics::{PartingHint, SemanticsOptions};
use hair_trace::TraceOptions;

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

/// Where the surface direction evidence comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Guidance {
    /// The LMM's `gray.png` where a view has one, the classical cue elsewhere (default).
    #[default]
    Auto,
    /// Only the LMM's `gray.png`; views without one give no evidence.
    Lmm,
    /// The classical cue only: difference of Gaussians + local contrast of the grey render.
    Classical,
    /// The structure tensor of the aligned input's colours (its base-colour texture or vertex
    /// colours) rendered in each view: the strand-like streaks image-to-3D models paint on
    /// hair. Views without a textured render (hair cards, inputs without colours) give no
    /// evidence.
    Texture,
    /// The surface's minimum principal curvature direction (no images).
    Curvature,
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
        }
    }
}

impl Config {
    /// Parses a TOML configuration; unknown keys are errors naming the key.
    pub fn from_toml(text: &str) -> Result<Config, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }
    /// Checks ranges the stages would otherwise report late.
    pub fn validate(&self) -> Result<(), String> {
        if !(64..=8192).contains(&self.view_size) {
            return Err(format!(
                "view_size must be in 64..=8192 pixels, got {}",
                self.view_size
            ));
        }
        if !(100..=2_000_000).contains(&self.nodes.target_samples) {
            return Err(format!(
                "samples must be in 100..=2000000, got {}",
                self.nodes.target_samples
            ));
        }
        if !(1..=2_000_000).contains(&self.trace.strands) {
            return Err(format!(
                "strands must be in 1..=2000000, got {}",
                self.trace.strands
            ));
        }
        self.answers
            .validate()
            .map_err(|e| format!("answers: {e}"))?;
        if !(0.0..=10.0).contains(&self.bust_erosion_voxels) {
            return Err(format!(
                "bust_erosion_voxels must be in 0..=10, got {}",
                self.bust_erosion_voxels
            ));
        }
        Ok(())
    }
}

/// Parses a [`Guidance`] name: `auto`, `lmm`, `classical`, `texture` or `curvature`.
pub fn parse_guidance(s: &str) -> Result<Guidance, String> {
    match s {
        "auto" => Ok(Guidance::Auto),
        "lmm" => Ok(Guidance::Lmm),
        "classical" => Ok(Guidance::Classical),
        "curvature" => Ok(Guidance::Curvature),
        "texture" => Ok(Guidance::Texture),
        _ => Err(format!(
            "{s:?}: expected auto, lmm, classical, texture or curvature"
        )),
    }
}

/// Parses a parting hint: `none`, `centre` (`center`), `left`, `right`, or the path of a JSON
/// file holding a polyline `[[x,y,z],…]` in metres (at least 2 finite points).
pub fn parse_parting(s: &str) -> Result<PartingHint, String> {
    Ok(match s {
        "none" => PartingHint::None,
        "centre" | "center" => PartingHint::Centre,
        "left" => PartingHint::Left,
        "right" => PartingHint::Right,
        path => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                format!(
                    "--parting {path:?}: not none/centre/left/right and not a readable file: {e}"
                )
            })?;
            let pts: Vec<[f32; 3]> = serde_json::from_str(&text).map_err(|e| {
                format!("--parting {path}: expected a JSON list of [x,y,z] points in metres: {e}")
            })?;
            if pts.len() < 2 || pts.iter().flatten().any(|v| !v.is_finite()) {
                return Err(format!(
                    "--parting {path}: a polyline needs at least 2 finite points"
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
    /// `key=value` pairs on dotted keys of the configuration (`trace.strands=1500`); the value
    /// is a TOML value, or a bare string when it does not parse as one.
    pub set: Vec<(String, String)>,
}

impl Overrides {
    /// Applies the overrides to `base` and validates the result. Errors name the file or key.
    pub fn apply(&self, base: Config) -> Result<Config, String> {
        let mut cfg = match &self.config {
            Some(p) => {
                let text =
                    std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
                Config::from_toml(&text).map_err(|e| format!("{}: {e}", p.display()))?
            }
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
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            cfg.mesh_landmarks =
                Some(Landmarks::from_json(&text).map_err(|e| format!("{}: {e}", p.display()))?);
        }
        if let Some(p) = &self.parting {
            cfg.parting_hint = Some(parse_parting(p)?);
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
    pub fn with_set(&self, set: &[(String, String)]) -> Result<Config, String> {
        let mut doc = match toml::Value::try_from(self).map_err(|e| format!("config: {e}"))? {
            toml::Value::Table(t) => t,
            _ => return Err("config: does not serialise to a TOML table".into()),
        };
        for (key, value) in set {
            let parts: Vec<&str> = key.split('.').collect();
            if parts.iter().any(|p| p.is_empty()) {
                return Err(format!("{key:?}: not a dotted configuration key"));
            }
            let parsed = format!("v = {value}")
                .parse::<toml::Table>()
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(value.clone()));
            set_path(&mut doc, &parts, 0, parsed, key)?;
        }
        let text = toml::to_string(&doc).map_err(|e| format!("config: {e}"))?;
        Config::from_toml(&text).map_err(|e| {
            let keys: Vec<&str> = set.iter().map(|(k, _)| k.as_str()).collect();
            format!("{}: {e}", keys.join(", "))
        })
    }
}

/// Sets `parts[depth..]` below `table` to `value`; every part must exist.
fn set_path(
    table: &mut toml::Table,
    parts: &[&str],
    depth: usize,
    value: toml::Value,
    key: &str,
) -> Result<(), String> {
    let Some(slot) = table.get_mut(parts[depth]) else {
        return Err(format!(
            "{key:?}: unknown configuration key (no `{}`)",
            parts[..=depth].join(".")
        ));
    };
    if depth + 1 == parts.len() {
        *slot = value;
        return Ok(());
    }
    match slot {
        toml::Value::Table(t) => set_path(t, parts, depth + 1, value, key),
        _ => Err(format!(
            "{key:?}: `{}` is a value, not a table",
            parts[..=depth].join(".")
        )),
    }
}
