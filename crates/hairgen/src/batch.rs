//! Batch runs: one manifest of many inputs, each a resumable pure function of (manifest, item),
//! sharded onto a farm's array tasks (docs/batch.md).
//!
//! - [`read_manifest`] reads a JSON Lines (`.jsonl`, `.ndjson`) or CSV (`.csv`) manifest, one
//!   item per line, and validates all of it before anything runs: every problem is listed with
//!   its line ([`ManifestError`]).
//! - [`Shard`] says which items a task owns: item `k` (its position among the manifest's items)
//!   belongs to shard `k mod N`. [`Shard::from_env`] reads the index and count that Slurm array
//!   jobs, Kubernetes Indexed Jobs and OpenCue set, from a map of variables the caller passes.
//! - [`run_batch`] runs a shard's items, `jobs` at a time, each on its own rayon pool; [`run_item`]
//!   runs one. An item's output goes to `ROOT/<id>/` atomically (written into
//!   `ROOT/.tmp-<id>-<pid>/`, then renamed); an item whose `ROOT/<id>/report.json` records the
//!   same input hashes and configuration is skipped; a failed item writes `ROOT/<id>.error.json`
//!   and the others go on.
//! - [`batch_report`] tabulates a root: status, seconds per stage, strands, warnings, errors,
//!   totals and throughput.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Instant, SystemTime};

use serde::{Deserialize, Serialize};

use crate::bust::BustTemplate;
use crate::config::{Config, Overrides, parse_guidance};
use crate::pipeline::{PipelineError, Progress, Reconstruction};

/// The file in `ROOT` listing the manifest's items in order (written by every [`run_batch`];
/// [`batch_report`] reads it to know which items are missing).
pub const ITEMS_FILE: &str = "batch-items.json";
/// The batch report's JSON file in `ROOT`.
pub const REPORT_JSON: &str = "batch-report.json";
/// The batch report's markdown file in `ROOT`.
pub const REPORT_MD: &str = "batch-report.md";
/// Default cache folder of the foundation models' answers, inside `ROOT` (shared by every shard
/// that writes to the same root).
pub const DEFAULT_CACHE_DIR: &str = ".hairgen-cache";
/// Longest item id.
pub const MAX_ID_LEN: usize = 128;

/// The keys an item may have (JSON object keys, CSV columns).
pub const FIELDS: [&str; 18] = [
    "id",
    "mesh",
    "image",
    "lrm",
    "views",
    "bust",
    "scalp",
    "landmarks",
    "config",
    "strands",
    "samples",
    "seed",
    "view_size",
    "guidance",
    "parting",
    "no_align",
    "mesh_landmarks",
    "set",
];

/// One manifest line as written (every key optional so that a missing one is reported by
/// [`read_manifest`] with the others, not as a parse error).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Row {
    id: Option<String>,
    mesh: Option<String>,
    image: Option<String>,
    lrm: Option<String>,
    views: Option<String>,
    bust: Option<String>,
    scalp: Option<String>,
    landmarks: Option<String>,
    config: Option<String>,
    strands: Option<usize>,
    samples: Option<usize>,
    seed: Option<u64>,
    view_size: Option<u32>,
    guidance: Option<String>,
    parting: Option<String>,
    no_align: Option<bool>,
    mesh_landmarks: Option<String>,
    set: Option<String>,
}

/// What an item starts from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Input {
    /// A head+hair mesh (as `hairgen run --mesh` / `reconstruct`).
    Mesh(PathBuf),
    /// A portrait sent to an LRM (as `hairgen run --image --lrm SPEC`).
    Image {
        /// The portrait.
        path: PathBuf,
        /// The LRM spec (`tripo`, `http:URL`, `command:CMD`, `replay:PATH`).
        lrm: String,
    },
}

/// A user's own bust template: the three files of `--bust --scalp --landmarks`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BustFiles {
    /// Bust mesh.
    pub mesh: PathBuf,
    /// Scalp vertex list JSON.
    pub scalp: PathBuf,
    /// Landmarks JSON.
    pub landmarks: PathBuf,
}

/// One validated manifest item; paths are resolved against the manifest's folder.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Item {
    /// 1-based line of the manifest.
    pub line: usize,
    /// Position among the manifest's items (0-based; decides the shard).
    pub index: usize,
    /// The item's id: its output is `ROOT/<id>/`.
    pub id: String,
    /// The input.
    pub input: Input,
    /// A views folder of answers (as `hairgen reconstruct --views`).
    pub views: Option<PathBuf>,
    /// A bust template other than the bundled one.
    pub bust: Option<BustFiles>,
    /// The configuration the item runs with (base + the item's overrides, validated).
    pub config: Config,
}

/// A validated manifest.
#[derive(Clone, Debug)]
pub struct Manifest {
    /// The manifest file.
    pub path: PathBuf,
    /// Its items, in order.
    pub items: Vec<Item>,
}

/// One problem of a manifest line.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Problem {
    /// 1-based line (0: the file itself).
    pub line: usize,
    /// What is wrong and how to fix it.
    pub message: String,
}

/// A manifest that cannot run: every problem found, each with its line.
#[derive(Clone, Debug)]
pub struct ManifestError {
    /// The manifest file.
    pub path: PathBuf,
    /// The problems, in line order.
    pub problems: Vec<Problem>,
}

impl std::error::Error for ManifestError {}

impl std::fmt::Display for ManifestError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} problem(s), nothing was run:",
            self.path.display(),
            self.problems.len()
        )?;
        for p in &self.problems {
            if p.line == 0 {
                write!(f, "\n  {}: {}", self.path.display(), p.message)?;
            } else {
                write!(f, "\n  {}:{}: {}", self.path.display(), p.line, p.message)?;
            }
        }
        Ok(())
    }
}

/// How [`read_manifest`] completes items.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct ManifestOptions {
    /// The configuration an item starts from (its own `config` file replaces it; its other keys
    /// override either).
    pub base: Config,
    /// The LRM spec of image items without an `lrm` key (default `tripo`).
    pub lrm: String,
}

impl Default for ManifestOptions {
    fn default() -> Self {
        ManifestOptions {
            base: Config::default(),
            lrm: "tripo".into(),
        }
    }
}

impl ManifestOptions {
    /// Sets [`Self::base`].
    pub fn with_base(mut self, base: Config) -> Self {
        self.base = base;
        self
    }
    /// Sets [`Self::lrm`].
    pub fn with_lrm(mut self, lrm: impl Into<String>) -> Self {
        self.lrm = lrm.into();
        self
    }
}

/// Whether `id` can name a folder on every file system and stays clear of the files hairgen
/// writes next to the items: 1 to [`MAX_ID_LEN`] ASCII letters, digits, `.`, `_`, `-`; not
/// starting with `.` (hidden and temporary folders) and not ending in `.json` or `.md`.
pub fn check_id(id: &str) -> Result<(), String> {
    let ok_chars = id
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if id.is_empty()
        || id.len() > MAX_ID_LEN
        || !ok_chars
        || id.starts_with('.')
        || id.ends_with(".json")
        || id.ends_with(".md")
    {
        return Err(format!(
            "bad id {id:?}: use 1 to {MAX_ID_LEN} ASCII letters, digits, '.', '_' and '-', not \
             starting with '.' nor ending in .json or .md"
        ));
    }
    Ok(())
}

/// Reads and validates a whole manifest: JSON Lines (`.jsonl`, `.ndjson`; blank lines are
/// skipped) or CSV with a header line (`.csv`; empty cells are unset). Nothing runs.
///
/// # Errors
/// [`ManifestError`] with every problem found: unreadable file or line, unknown key, missing or
/// bad or duplicate id, both or neither of `mesh` / `image`, a missing file or folder, a bad
/// override (its key or value), a bad LRM spec.
pub fn read_manifest(path: &Path, opts: &ManifestOptions) -> Result<Manifest, ManifestError> {
    let fail = |line: usize, message: String| ManifestError {
        path: path.to_path_buf(),
        problems: vec![Problem { line, message }],
    };
    let text = std::fs::read_to_string(path).map_err(|e| fail(0, e.to_string()))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let rows = match ext.as_deref() {
        Some("jsonl" | "ndjson") => jsonl_rows(&text),
        Some("csv") => csv_rows(&text),
        _ => {
            return Err(fail(
                0,
                "the manifest must be JSON Lines (.jsonl) or CSV (.csv)".into(),
            ));
        }
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut problems = Vec::new();
    let mut items = Vec::new();
    let mut seen: HashMap<String, usize> = HashMap::new();
    for (line, row) in rows {
        let row = match row {
            Ok(r) => r,
            Err(message) => {
                problems.push(Problem { line, message });
                continue;
            }
        };
        let mut errs = Vec::new();
        if let Some(id) = &row.id {
            match seen.get(id) {
                Some(first) => errs.push(format!("duplicate id {id:?} (first on line {first})")),
                None => {
                    seen.insert(id.clone(), line);
                }
            }
        }
        match item_from_row(row, line, items.len(), dir, opts) {
            Ok(item) if errs.is_empty() => items.push(item),
            Ok(_) => {}
            Err(mut e) => errs.append(&mut e),
        }
        problems.extend(errs.into_iter().map(|message| Problem { line, message }));
    }
    if items.is_empty() && problems.is_empty() {
        problems.push(Problem {
            line: 0,
            message: "the manifest has no items".into(),
        });
    }
    if !problems.is_empty() {
        problems.sort_by_key(|p| p.line);
        return Err(ManifestError {
            path: path.to_path_buf(),
            problems,
        });
    }
    Ok(Manifest {
        path: path.to_path_buf(),
        items,
    })
}

type RowResult = (usize, Result<Row, String>);

fn jsonl_rows(text: &str) -> Vec<RowResult> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            (
                i + 1,
                serde_json::from_str::<Row>(l).map_err(|e| e.to_string()),
            )
        })
        .collect()
}

fn csv_rows(text: &str) -> Vec<RowResult> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = match rdr.headers() {
        Ok(h) => h.clone(),
        Err(e) => return vec![(1, Err(format!("unreadable header: {e}")))],
    };
    let unknown: Vec<&str> = headers.iter().filter(|h| !FIELDS.contains(h)).collect();
    if !unknown.is_empty() {
        // Every row would fail on the same columns: say it once, on the header line.
        return vec![(
            1,
            Err(format!(
                "unknown column(s) {unknown:?}; known: {}",
                FIELDS.join(", ")
            )),
        )];
    }
    let mut rows = Vec::new();
    for rec in rdr.records() {
        match rec {
            Ok(r) => {
                let line = r.position().map_or(0, |p| p.line() as usize);
                if r.iter().all(str::is_empty) {
                    continue;
                }
                let row = r
                    .deserialize::<Row>(Some(&headers))
                    .map_err(|e| match e.kind() {
                        csv::ErrorKind::Deserialize { err, .. } => match err.field() {
                            Some(i) => format!(
                                "column {:?}: {}",
                                headers.get(i as usize).unwrap_or("?"),
                                err.kind()
                            ),
                            None => err.kind().to_string(),
                        },
                        _ => e.to_string(),
                    });
                rows.push((line, row));
            }
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line() as usize);
                rows.push((line, Err(e.to_string())));
            }
        }
    }
    rows
}

fn item_from_row(
    row: Row,
    line: usize,
    index: usize,
    dir: &Path,
    opts: &ManifestOptions,
) -> Result<Item, Vec<String>> {
    let mut errs = Vec::new();
    let id = match row.id {
        Some(id) => {
            if let Err(e) = check_id(&id) {
                errs.push(e);
            }
            id
        }
        None => {
            errs.push("missing `id`".into());
            String::new()
        }
    };
    let resolve = |p: &str| -> PathBuf {
        let p = Path::new(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            dir.join(p)
        }
    };
    let file = |key: &str, value: &Option<String>, errs: &mut Vec<String>| {
        value.as_deref().map(|v| {
            let p = resolve(v);
            if !p.is_file() {
                errs.push(format!("`{key}`: {}: no such file", p.display()));
            }
            p
        })
    };
    let input = match (&row.mesh, &row.image) {
        (Some(_), None) => {
            if row.lrm.is_some() {
                errs.push("`lrm` is for `image` items; this one has a `mesh`".into());
            }
            file("mesh", &row.mesh, &mut errs).map(Input::Mesh)
        }
        (None, Some(_)) => {
            let path = file("image", &row.image, &mut errs);
            let spec = row.lrm.clone().unwrap_or_else(|| opts.lrm.clone());
            // A replay path is relative to the manifest like every other path.
            let spec = match spec.strip_prefix("replay:") {
                Some(rest) if !rest.is_empty() => {
                    let p = resolve(rest);
                    if !p.exists() {
                        errs.push(format!("`lrm` replay:{}: no such file", p.display()));
                    }
                    format!("replay:{}", p.display())
                }
                _ => spec,
            };
            if let Err(e) = crate::models::parse_lrm(&spec) {
                errs.push(format!("`lrm`: {e}"));
            }
            path.map(|path| Input::Image { path, lrm: spec })
        }
        (Some(_), Some(_)) => {
            errs.push("give `mesh` or `image`, not both".into());
            None
        }
        (None, None) => {
            errs.push("give `mesh` (a head+hair mesh) or `image` (a portrait)".into());
            None
        }
    };
    let views = row.views.as_deref().map(|v| {
        let p = resolve(v);
        if !p.join("cameras.json").is_file() {
            errs.push(format!(
                "`views`: {}: not a views folder (no cameras.json)",
                p.display()
            ));
        }
        p
    });
    let bust = match (&row.bust, &row.scalp, &row.landmarks) {
        (None, None, None) => None,
        (Some(_), Some(_), Some(_)) => Some(BustFiles {
            mesh: file("bust", &row.bust, &mut errs).unwrap_or_default(),
            scalp: file("scalp", &row.scalp, &mut errs).unwrap_or_default(),
            landmarks: file("landmarks", &row.landmarks, &mut errs).unwrap_or_default(),
        }),
        _ => {
            errs.push("`bust`, `scalp` and `landmarks` go together: give all three or none".into());
            None
        }
    };
    let mut ov = Overrides::default();
    let n_errs = errs.len();
    ov.config = file("config", &row.config, &mut errs);
    ov.mesh_landmarks = file("mesh_landmarks", &row.mesh_landmarks, &mut errs);
    ov.strands = row.strands;
    ov.samples = row.samples;
    ov.seed = row.seed;
    ov.view_size = row.view_size;
    ov.no_align = row.no_align.unwrap_or(false);
    if let Some(g) = &row.guidance {
        match parse_guidance(g) {
            Ok(g) => ov.guidance = Some(g),
            Err(e) => errs.push(format!("`guidance`: {e}")),
        }
    }
    ov.parting = row.parting.as_deref().map(|p| match p {
        "none" | "centre" | "center" | "left" | "right" => p.to_string(),
        path => resolve(path).display().to_string(),
    });
    if let Some(set) = &row.set {
        for pair in set.split(';').map(str::trim).filter(|s| !s.is_empty()) {
            match pair.split_once('=') {
                Some((k, v)) => ov.set.push((k.trim().to_string(), v.trim().to_string())),
                None => errs.push(format!(
                    "`set`: {pair:?} is not key=value (pairs are separated by ';')"
                )),
            }
        }
    }
    // The overrides read their files: only when those exist (their problems are listed above).
    let config = if errs.len() == n_errs {
        match ov.apply(opts.base.clone()) {
            Ok(c) => Some(c),
            Err(e) => {
                errs.push(format!("config: {e}"));
                None
            }
        }
    } else {
        None
    };
    match (input, config) {
        (Some(input), Some(config)) if errs.is_empty() => Ok(Item {
            line,
            index,
            id,
            input,
            views,
            bust,
            config,
        }),
        _ => Err(errs),
    }
}

/// Which items a task runs: item `k` (0-based position among the manifest's items) belongs to
/// shard `k mod count`. Round robin keeps the shards within one item of each other, and an
/// item's shard depends only on the items before it, so reruns and appended lines keep every
/// assignment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This task's index, `0..count`.
    pub index: usize,
    /// Number of tasks.
    pub count: usize,
}

impl Shard {
    /// One task owning every item.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// A shard; `index < count` and `count ≥ 1`.
    pub fn new(index: usize, count: usize) -> Result<Shard, String> {
        if count == 0 {
            return Err("the shard count must be at least 1".into());
        }
        if index >= count {
            return Err(format!(
                "shard index {index} is not below the count {count} (indices are 0..={})",
                count - 1
            ));
        }
        Ok(Shard { index, count })
    }

    /// Whether this shard runs the item at `item_index`.
    pub fn owns(&self, item_index: usize) -> bool {
        item_index % self.count == self.index
    }

    /// Reads a shard from a task's environment variables, given as a map (the caller collects
    /// them, e.g. `std::env::vars().collect()`), tried in this order:
    ///
    /// - Slurm array jobs with the count pinned (to rerun some tasks alone: Slurm describes
    ///   `--array=2` as an array of one): `SLURM_ARRAY_TASK_ID` minus `HAIRGEN_SHARD_FIRST`
    ///   (default 0), of `HAIRGEN_SHARD_COUNT`.
    /// - Slurm array jobs: `SLURM_ARRAY_TASK_ID` minus `SLURM_ARRAY_TASK_MIN` (default 0),
    ///   divided by `SLURM_ARRAY_TASK_STEP` (default 1); the count is `SLURM_ARRAY_TASK_COUNT`,
    ///   else `(MAX - MIN) / STEP + 1`. An array given as a list that is not a range
    ///   (`--array=1,4,9`) is refused: use `--shard`.
    /// - Kubernetes Indexed Jobs: `JOB_COMPLETION_INDEX`, with the count in
    ///   `HAIRGEN_SHARD_COUNT` (set it to the Job's `completions`).
    /// - OpenCue: the frame number `CUE_IFRAME` minus `HAIRGEN_SHARD_FIRST` (default 0), with
    ///   the count in `HAIRGEN_SHARD_COUNT` (a layer with frame range `0-(N-1)`).
    /// - Any other engine: `HAIRGEN_SHARD_INDEX` with `HAIRGEN_SHARD_COUNT`.
    pub fn from_env(vars: &BTreeMap<String, String>) -> Result<Shard, String> {
        let num = |name: &str| -> Result<Option<i64>, String> {
            match vars.get(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse::<i64>()
                    .map(Some)
                    .map_err(|_| format!("{name}={v:?} is not an integer")),
            }
        };
        let need = |name: &str, what: &str| -> Result<i64, String> {
            num(name)?.ok_or_else(|| format!("{what} is set but {name} is not"))
        };
        let make = |index: i64, count: i64, what: &str| -> Result<Shard, String> {
            if count < 1 {
                return Err(format!("{what}: the count {count} must be at least 1"));
            }
            if !(0..count).contains(&index) {
                return Err(format!(
                    "{what}: the index {index} is outside 0..={}",
                    count - 1
                ));
            }
            Shard::new(index as usize, count as usize)
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            if let Some(count) = num("HAIRGEN_SHARD_COUNT")? {
                let first = num("HAIRGEN_SHARD_FIRST")?.unwrap_or(0);
                return make(id - first, count, "Slurm array (HAIRGEN_SHARD_COUNT)");
            }
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            let count = match (num("SLURM_ARRAY_TASK_COUNT")?, num("SLURM_ARRAY_TASK_MAX")?) {
                (Some(c), _) => c,
                (None, Some(max)) => (max - min) / step + 1,
                (None, None) => {
                    return Err(
                        "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor \
                         SLURM_ARRAY_TASK_MAX is"
                            .into(),
                    );
                }
            };
            if (id - min) % step != 0 {
                return Err(format!(
                    "Slurm array task {id} is not on the range {min}..:{step}; an array given as \
                     a list needs --shard I/N"
                ));
            }
            if let Some(max) = num("SLURM_ARRAY_TASK_MAX")?
                && (max - min) / step + 1 != count
            {
                return Err(format!(
                    "the Slurm array {min}-{max}:{step} has {count} tasks, not a range; give \
                     --shard I/N"
                ));
            }
            return make((id - min) / step, count, "Slurm array");
        }
        if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let count = need("HAIRGEN_SHARD_COUNT", "JOB_COMPLETION_INDEX (Kubernetes)")?;
            return make(i, count, "Kubernetes Indexed Job");
        }
        if let Some(frame) = num("CUE_IFRAME")? {
            let count = need("HAIRGEN_SHARD_COUNT", "CUE_IFRAME (OpenCue)")?;
            let first = num("HAIRGEN_SHARD_FIRST")?.unwrap_or(0);
            return make(frame - first, count, "OpenCue frame");
        }
        if let Some(i) = num("HAIRGEN_SHARD_INDEX")? {
            let count = need("HAIRGEN_SHARD_COUNT", "HAIRGEN_SHARD_INDEX")?;
            return make(i, count, "HAIRGEN_SHARD_INDEX");
        }
        Err(
            "none of SLURM_ARRAY_TASK_ID (Slurm), JOB_COMPLETION_INDEX (Kubernetes), CUE_IFRAME \
             (OpenCue) or HAIRGEN_SHARD_INDEX is set"
                .into(),
        )
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    /// `I/N`, e.g. `0/4` … `3/4`.
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("{s:?}: expected I/N with 0 <= I < N, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let i = i.trim().parse().map_err(|_| bad())?;
        let n = n.trim().parse().map_err(|_| bad())?;
        Shard::new(i, n).map_err(|e| format!("{s:?}: {e}"))
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// How [`run_batch`] runs.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct BatchOptions {
    /// The output root: `ROOT/<id>/` per item.
    pub root: PathBuf,
    /// Which items this task runs (default [`Shard::ALL`]).
    pub shard: Shard,
    /// Items run at once in this process (default 1; each takes a demo-sized item's memory,
    /// docs/batch.md).
    pub jobs: usize,
    /// Threads shared by the items: each item's rayon pool has `max(1, threads / jobs)`
    /// (default: the available parallelism).
    pub threads: usize,
    /// What to do with finished items (default [`Finished::Skip`]).
    pub finished: Finished,
    /// The foundation-model cache (image items' LRM answers); default `ROOT/.hairgen-cache`.
    pub cache: Option<foundation_clients::CacheOptions>,
}

/// What [`run_batch`] does with an item whose output is finished and up to date.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Finished {
    /// Skip it (default: resume).
    #[default]
    Skip,
    /// Run it again and replace its output (`--force`).
    Redo,
}

impl BatchOptions {
    /// Options writing to `root`.
    pub fn new(root: impl Into<PathBuf>) -> BatchOptions {
        BatchOptions {
            root: root.into(),
            shard: Shard::ALL,
            jobs: 1,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            finished: Finished::Skip,
            cache: None,
        }
    }
    /// Sets [`Self::shard`].
    pub fn with_shard(mut self, shard: Shard) -> Self {
        self.shard = shard;
        self
    }
    /// Sets [`Self::jobs`].
    pub fn with_jobs(mut self, jobs: usize) -> Self {
        self.jobs = jobs;
        self
    }
    /// Sets [`Self::threads`].
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads;
        self
    }
    /// Sets [`Self::finished`].
    pub fn with_finished(mut self, finished: Finished) -> Self {
        self.finished = finished;
        self
    }
    /// Sets [`Self::cache`].
    pub fn with_cache(mut self, cache: foundation_clients::CacheOptions) -> Self {
        self.cache = Some(cache);
        self
    }
    fn cache_options(&self) -> foundation_clients::CacheOptions {
        self.cache.clone().unwrap_or_else(|| {
            foundation_clients::CacheOptions::default().with_dir(self.root.join(DEFAULT_CACHE_DIR))
        })
    }
}

/// What happened to one item.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ItemStatus {
    /// Ran and wrote `ROOT/<id>/`.
    Done,
    /// Its output was finished and up to date.
    Skipped,
    /// Failed: `ROOT/<id>.error.json` says why.
    Failed,
}

/// The outcome of one item.
#[derive(Clone, Debug, Serialize)]
#[non_exhaustive]
pub struct ItemOutcome {
    /// The item's id.
    pub id: String,
    /// Its manifest line.
    pub line: usize,
    /// What happened.
    pub status: ItemStatus,
    /// Wall-clock seconds spent on it in this run.
    pub seconds: f64,
    /// The error, when it failed.
    pub error: Option<String>,
}

/// `ROOT/<id>.error.json`: why an item failed.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ItemError {
    /// The item's id.
    pub id: String,
    /// Its manifest line.
    pub line: usize,
    /// The stage that failed (`input`, `lrm`, a pipeline stage, `write`), when known.
    pub stage: Option<String>,
    /// The error.
    pub error: String,
    /// The inputs and their SHA-256, as far as they were read.
    pub inputs: Vec<(String, String)>,
    /// Seconds spent before the failure.
    pub seconds: f64,
    /// hairgen version.
    pub version: String,
}

/// The inputs of an item and their SHA-256 (`report.json`'s `inputs`): the mesh or portrait,
/// the LRM spec (as `lrm:<spec>`, hashed as text), every file of the views folder (by name), the
/// bust template's three files.
pub fn input_hashes(item: &Item) -> Result<Vec<(String, String)>, String> {
    use sha2::Digest;
    let file = |p: &Path| -> Result<(String, String), String> {
        let bytes = std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()))?;
        Ok((
            p.display().to_string(),
            format!("{:x}", sha2::Sha256::digest(&bytes)),
        ))
    };
    let mut out = Vec::new();
    match &item.input {
        Input::Mesh(p) => out.push(file(p)?),
        Input::Image { path, lrm } => {
            out.push(file(path)?);
            out.push((
                format!("lrm:{lrm}"),
                format!("{:x}", sha2::Sha256::digest(lrm.as_bytes())),
            ));
        }
    }
    if let Some(v) = &item.views {
        let mut files: Vec<PathBuf> = std::fs::read_dir(v)
            .map_err(|e| format!("{}: {e}", v.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        for f in files {
            out.push(file(&f)?);
        }
    }
    if let Some(b) = &item.bust {
        for p in [&b.mesh, &b.scalp, &b.landmarks] {
            out.push(file(p)?);
        }
    }
    Ok(out)
}

/// Whether `dir/report.json` records these input hashes (in this order; paths may differ) and
/// this configuration.
pub fn is_finished(dir: &Path, hashes: &[(String, String)], config: &Config) -> bool {
    let Ok(bytes) = std::fs::read(dir.join("report.json")) else {
        return false;
    };
    let Ok(report) = serde_json::from_slice::<serde_json::Value>(&bytes) else {
        return false;
    };
    let recorded: Option<Vec<&str>> = report["inputs"].as_array().map(|a| {
        a.iter()
            .map(|pair| pair[1].as_str().unwrap_or_default())
            .collect()
    });
    let wanted: Vec<&str> = hashes.iter().map(|(_, h)| h.as_str()).collect();
    if recorded.as_deref() != Some(wanted.as_slice()) {
        return false;
    }
    serde_json::from_value::<Config>(report["config"].clone()).is_ok_and(|c| c == *config)
}

/// Remembers the stage that began last, to name it when an item fails.
#[derive(Default)]
struct StageTracker(Mutex<Option<String>>);

impl Progress for StageTracker {
    fn begin(&self, stage: &str) {
        if let Ok(mut s) = self.0.lock() {
            *s = Some(stage.to_string());
        }
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> String + '_ {
    move |e| format!("{}: {e}", path.display())
}

/// Writes `bytes` to `path` through a unique temporary file in the same folder + rename.
fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut tmp = tempfile::Builder::new()
        .prefix(".part-")
        .tempfile_in(dir)
        .map_err(io_err(dir))?;
    tmp.write_all(bytes).map_err(io_err(path))?;
    tmp.persist(path)
        .map_err(|e| format!("{}: {}", path.display(), e.error))?;
    Ok(())
}

/// Removes `ROOT/.tmp-<id>-*` folders left by a killed run of this item (an item belongs to one
/// shard, so no other task writes them).
fn remove_stale_tmp(root: &Path, id: &str) {
    let prefix = format!(".tmp-{id}-");
    let Ok(entries) = std::fs::read_dir(root) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(rest) = name.strip_prefix(&prefix)
            && rest.chars().all(|c| c.is_ascii_digit())
        {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

fn reconstruct_item(
    item: &Item,
    cache: &foundation_clients::CacheOptions,
    p: &dyn Progress,
) -> Result<Reconstruction, PipelineError> {
    let bust = match &item.bust {
        Some(b) => BustTemplate::load(&b.mesh, &b.scalp, &b.landmarks)?,
        None => BustTemplate::bundled()?,
    };
    let full = match &item.input {
        Input::Mesh(path) => hair_mesh::io::read_mesh(path, hair_mesh::Validation::Clean)
            .map(|(m, _)| m)
            .map_err(|e| PipelineError::input(path.display(), e))?,
        Input::Image { path, lrm } => {
            p.begin("lrm");
            let backend = crate::models::build_lrm(&crate::models::parse_lrm(lrm)?)?;
            let cached: foundation_clients::DynImageTo3d =
                Box::new(foundation_clients::CachedImageTo3d::new(
                    backend,
                    foundation_clients::Cache::new(cache.clone()),
                ));
            crate::models::mesh_from_portrait(path, &cached)?
        }
    };
    let views = match &item.views {
        Some(v) => {
            // A views folder that cannot be read fails the item at "views".
            p.begin("views");
            Some(hair_render::ViewsDir::open(v).map_err(|e| PipelineError::input(v.display(), e))?)
        }
        None => None,
    };
    crate::pipeline::reconstruct(
        crate::Input::mesh(&full, views.as_ref()),
        &bust,
        &item.config,
        p,
    )
}

/// [`run_item`] up to its outcome: the status, or the failed stage and the error.
fn attempt(
    item: &Item,
    opts: &BatchOptions,
    tracker: &StageTracker,
    inputs: &mut Vec<(String, String)>,
) -> Result<ItemStatus, (Option<String>, String)> {
    let root = &opts.root;
    let out = root.join(&item.id);
    *inputs = input_hashes(item).map_err(|e| (Some("input".to_string()), e))?;
    if opts.finished == Finished::Skip && is_finished(&out, inputs, &item.config) {
        return Ok(ItemStatus::Skipped);
    }
    remove_stale_tmp(root, &item.id);
    let cache = opts.cache_options();
    let rec = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        reconstruct_item(item, &cache, tracker)
    }));
    let last = || tracker.0.lock().ok().and_then(|s| s.clone());
    let mut rec = match rec {
        Ok(Ok(rec)) => rec,
        Ok(Err(e)) => {
            let stage = e.stage().map(str::to_string).or_else(last);
            return Err((stage.or(Some("input".into())), e.to_string()));
        }
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panic".into());
            return Err((last(), format!("internal error (please report): {msg}")));
        }
    };
    rec.report.inputs = inputs.clone();
    let write = |e: String| (Some("write".to_string()), e);
    let tmp = root.join(format!(".tmp-{}-{}", item.id, std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)
            .map_err(io_err(&tmp))
            .map_err(write)?;
    }
    std::fs::create_dir_all(&tmp)
        .map_err(io_err(&tmp))
        .map_err(write)?;
    if let Err(e) = crate::output::write_reconstruction(&tmp, &rec) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(write(e.to_string()));
    }
    if out.exists() {
        std::fs::remove_dir_all(&out)
            .map_err(io_err(&out))
            .map_err(write)?;
    }
    std::fs::rename(&tmp, &out)
        .map_err(io_err(&out))
        .map_err(write)?;
    Ok(ItemStatus::Done)
}

/// Runs one item into `ROOT/<id>/` (see the module docs): skipped when finished (unless
/// `finished` is [`Finished::Redo`]), else reconstructed, written into `ROOT/.tmp-<id>-<pid>/`
/// and renamed into place; a failure (a panic included) writes `ROOT/<id>.error.json` instead
/// and leaves an earlier `ROOT/<id>/` as it was.
pub fn run_item(item: &Item, opts: &BatchOptions) -> ItemOutcome {
    let t = Instant::now();
    let error_file = opts.root.join(format!("{}.error.json", item.id));
    let tracker = StageTracker::default();
    let mut inputs = Vec::new();
    let result = attempt(item, opts, &tracker, &mut inputs);
    let seconds = t.elapsed().as_secs_f64();
    match result {
        Ok(status) => {
            if error_file.exists() {
                let _ = std::fs::remove_file(&error_file);
            }
            ItemOutcome {
                id: item.id.clone(),
                line: item.line,
                status,
                seconds,
                error: None,
            }
        }
        Err((stage, error)) => {
            let record = ItemError {
                id: item.id.clone(),
                line: item.line,
                stage,
                error: error.clone(),
                inputs,
                seconds,
                version: env!("CARGO_PKG_VERSION").to_string(),
            };
            let error = match serde_json::to_vec_pretty(&record)
                .map_err(|e| e.to_string())
                .and_then(|b| write_file_atomically(&error_file, &b))
            {
                Ok(()) => error,
                Err(e) => format!("{error} (and the error record could not be written: {e})"),
            };
            ItemOutcome {
                id: item.id.clone(),
                line: item.line,
                status: ItemStatus::Failed,
                seconds,
                error: Some(error),
            }
        }
    }
}

/// `ROOT/batch-items.json`: the manifest's items in order.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct ItemsFile {
    manifest: String,
    items: Vec<ItemsFileEntry>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct ItemsFileEntry {
    id: String,
    line: usize,
}

/// Runs the items of `manifest` that `opts.shard` owns, `opts.jobs` at a time; `on_item` hears
/// each outcome as it comes. Returns the outcomes in manifest order.
///
/// # Errors
/// Only when the root cannot be created or written; a failing item is an outcome, not an
/// error.
pub fn run_batch(
    manifest: &Manifest,
    opts: &BatchOptions,
    on_item: &(dyn Fn(&ItemOutcome) + Sync),
) -> Result<Vec<ItemOutcome>, String> {
    if opts.jobs == 0 {
        return Err("--jobs must be at least 1".into());
    }
    std::fs::create_dir_all(&opts.root).map_err(io_err(&opts.root))?;
    // Every shard writes the same bytes; the rename keeps a reader from seeing half of it.
    let list = ItemsFile {
        manifest: manifest.path.display().to_string(),
        items: manifest
            .items
            .iter()
            .map(|i| ItemsFileEntry {
                id: i.id.clone(),
                line: i.line,
            })
            .collect(),
    };
    let bytes = serde_json::to_vec_pretty(&list).map_err(|e| e.to_string())?;
    write_file_atomically(&opts.root.join(ITEMS_FILE), &bytes)?;
    let mine: Vec<&Item> = manifest
        .items
        .iter()
        .filter(|i| opts.shard.owns(i.index))
        .collect();
    let workers = opts.jobs.min(mine.len()).max(1);
    let per_item = (opts.threads / workers).max(1);
    let next = AtomicUsize::new(0);
    let outcomes = Mutex::new(Vec::new());
    let pool_error = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                let pool = match rayon::ThreadPoolBuilder::new()
                    .num_threads(per_item)
                    .build()
                {
                    Ok(p) => p,
                    Err(e) => {
                        if let Ok(mut slot) = pool_error.lock() {
                            *slot = Some(format!("thread pool: {e}"));
                        }
                        return;
                    }
                };
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(item) = mine.get(k) else { break };
                    let outcome = pool.install(|| run_item(item, opts));
                    on_item(&outcome);
                    if let Ok(mut o) = outcomes.lock() {
                        o.push((k, outcome));
                    }
                }
            });
        }
    });
    if let Some(e) = pool_error.into_inner().ok().flatten() {
        return Err(e);
    }
    let mut outcomes = outcomes
        .into_inner()
        .map_err(|_| "a worker thread panicked".to_string())?;
    outcomes.sort_by_key(|(k, _)| *k);
    Ok(outcomes.into_iter().map(|(_, o)| o).collect())
}

/// The state of an item's output in a root.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RootStatus {
    /// `ROOT/<id>/report.json` is there and no later failure.
    Done,
    /// `ROOT/<id>.error.json` is there (the last attempt failed).
    Failed,
    /// Neither output nor error.
    Missing,
    /// A `ROOT/<id>/` without `report.json`, or a `ROOT/.tmp-<id>-<pid>/` of a run that was
    /// stopped or is still running.
    Partial,
}

/// One row of the batch report.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ReportRow {
    /// The item's id.
    pub id: String,
    /// Its status.
    pub status: RootStatus,
    /// Seconds per stage, from `report.json` (done) .
    pub stage_seconds: Vec<(String, f64)>,
    /// Total seconds: the stages' sum (done) or the time before the failure (failed).
    pub seconds: f64,
    /// Strands written (traced + gap-filled).
    pub strands: Option<u64>,
    /// Warnings in `report.json`.
    pub warnings: usize,
    /// The error and its stage (failed).
    pub error: Option<String>,
}

/// Totals of the batch report.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ReportTotals {
    /// Items listed.
    pub items: usize,
    /// Done items.
    pub done: usize,
    /// Failed items.
    pub failed: usize,
    /// Missing items.
    pub missing: usize,
    /// Partial items.
    pub partial: usize,
    /// Seconds of all done items' stages, summed.
    pub item_seconds: f64,
    /// Strands of all done items.
    pub strands: u64,
    /// Done items per hour of one worker: `3600 · done / item_seconds`.
    pub items_per_hour_per_worker: Option<f64>,
    /// Done items per hour of wall-clock time, first start to last finish (from the reports'
    /// modification times less their seconds): what all the shards achieved together.
    pub items_per_hour_wall: Option<f64>,
}

/// The batch report of a root ([`batch_report`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[non_exhaustive]
pub struct BatchReport {
    /// The root.
    pub root: String,
    /// One row per item, in manifest order.
    pub items: Vec<ReportRow>,
    /// Totals.
    pub totals: ReportTotals,
}

/// Tabulates the root of a batch: the items listed in `ROOT/batch-items.json` (or, without it,
/// every item folder and error record found), each with its status, seconds per stage, strands,
/// warnings and error, plus totals and throughput.
///
/// # Errors
/// An unreadable root or items file.
pub fn batch_report(root: &Path) -> Result<BatchReport, String> {
    if !root.is_dir() {
        return Err(format!("{}: no such folder", root.display()));
    }
    let list = root.join(ITEMS_FILE);
    let ids: Vec<String> = if list.is_file() {
        let bytes = std::fs::read(&list).map_err(io_err(&list))?;
        let f: ItemsFile =
            serde_json::from_slice(&bytes).map_err(|e| format!("{}: {e}", list.display()))?;
        f.items.into_iter().map(|e| e.id).collect()
    } else {
        let mut ids = std::collections::BTreeSet::new();
        for e in std::fs::read_dir(root).map_err(io_err(root))?.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            if let Some(id) = name.strip_suffix(".error.json") {
                ids.insert(id.to_string());
            } else if e.path().is_dir() {
                ids.insert(name);
            }
        }
        ids.into_iter().collect()
    };
    let tmp_names: Vec<String> = std::fs::read_dir(root)
        .map_err(io_err(root))?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".tmp-"))
        .collect();
    let mut rows = Vec::new();
    let mut totals = ReportTotals {
        items: ids.len(),
        ..ReportTotals::default()
    };
    let (mut first_start, mut last_end): (Option<f64>, Option<f64>) = (None, None);
    for id in ids {
        let dir = root.join(&id);
        let error_file = root.join(format!("{id}.error.json"));
        let report_file = dir.join("report.json");
        let tmp_prefix = format!(".tmp-{id}-");
        let mut row = ReportRow {
            id: id.clone(),
            status: RootStatus::Missing,
            stage_seconds: Vec::new(),
            seconds: 0.0,
            strands: None,
            warnings: 0,
            error: None,
        };
        if error_file.is_file() {
            row.status = RootStatus::Failed;
            let bytes = std::fs::read(&error_file).map_err(io_err(&error_file))?;
            match serde_json::from_slice::<ItemError>(&bytes) {
                Ok(e) => {
                    row.seconds = e.seconds;
                    row.error = Some(match e.stage {
                        Some(s) => format!("{s}: {}", e.error),
                        None => e.error,
                    });
                }
                Err(e) => row.error = Some(format!("{}: {e}", error_file.display())),
            }
            totals.failed += 1;
        } else if report_file.is_file() {
            row.status = RootStatus::Done;
            let bytes = std::fs::read(&report_file).map_err(io_err(&report_file))?;
            let r: serde_json::Value = serde_json::from_slice(&bytes)
                .map_err(|e| format!("{}: {e}", report_file.display()))?;
            row.stage_seconds = r["stage_seconds"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|p| Some((p[0].as_str()?.to_string(), p[1].as_f64()?)))
                        .collect()
                })
                .unwrap_or_default();
            row.seconds = row.stage_seconds.iter().map(|(_, s)| s).sum();
            let t = &r["trace"];
            row.strands = match (t["traced"].as_u64(), t["gap_filled"].as_u64()) {
                (Some(a), Some(b)) => Some(a + b),
                _ => None,
            };
            row.warnings = r["warnings"].as_array().map_or(0, Vec::len);
            totals.done += 1;
            totals.item_seconds += row.seconds;
            totals.strands += row.strands.unwrap_or(0);
            if let Some(end) = std::fs::metadata(&report_file)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|m| m.duration_since(SystemTime::UNIX_EPOCH).ok())
                .map(|d| d.as_secs_f64())
            {
                let start = end - row.seconds;
                first_start = Some(first_start.map_or(start, |s| s.min(start)));
                last_end = Some(last_end.map_or(end, |e| e.max(end)));
            }
        } else if dir.exists() || tmp_names.iter().any(|n| n.starts_with(&tmp_prefix)) {
            row.status = RootStatus::Partial;
            totals.partial += 1;
        } else {
            totals.missing += 1;
        }
        rows.push(row);
    }
    if totals.done > 0 && totals.item_seconds > 0.0 {
        totals.items_per_hour_per_worker = Some(3600.0 * totals.done as f64 / totals.item_seconds);
    }
    if let (Some(s), Some(e)) = (first_start, last_end)
        && e > s
    {
        totals.items_per_hour_wall = Some(3600.0 * totals.done as f64 / (e - s));
    }
    Ok(BatchReport {
        root: root.display().to_string(),
        items: rows,
        totals,
    })
}

impl BatchReport {
    /// The report as a markdown table (one row per item, one column per stage) and totals.
    pub fn to_markdown(&self) -> String {
        let mut stages: Vec<&str> = Vec::new();
        for r in &self.items {
            for (s, _) in &r.stage_seconds {
                if !stages.contains(&s.as_str()) {
                    stages.push(s);
                }
            }
        }
        let mut md = format!("# Batch report: {}\n\n| id | status |", self.root);
        for s in &stages {
            md.push_str(&format!(" {s} s |"));
        }
        md.push_str(" total s | strands | warnings | error |\n| --- | --- |");
        for _ in &stages {
            md.push_str(" ---: |");
        }
        md.push_str(" ---: | ---: | ---: | --- |\n");
        let status = |s: RootStatus| match s {
            RootStatus::Done => "done",
            RootStatus::Failed => "failed",
            RootStatus::Missing => "missing",
            RootStatus::Partial => "partial",
        };
        for r in &self.items {
            md.push_str(&format!("| {} | {} |", r.id, status(r.status)));
            for s in &stages {
                match r.stage_seconds.iter().find(|(n, _)| n == s) {
                    Some((_, v)) => md.push_str(&format!(" {v:.2} |")),
                    None => md.push_str(" |"),
                }
            }
            let strands = r.strands.map(|n| n.to_string()).unwrap_or_default();
            let error = r
                .error
                .as_deref()
                .unwrap_or_default()
                .replace('|', "\\|")
                .replace('\n', " ");
            md.push_str(&format!(
                " {:.2} | {strands} | {} | {error} |\n",
                r.seconds, r.warnings
            ));
        }
        let t = &self.totals;
        let rate = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
        md.push_str(&format!(
            "\n{} items: {} done, {} failed, {} missing, {} partial; {} strands; {:.1} s of \
             item time; {} items/hour per worker, {} items/hour wall-clock\n",
            t.items,
            t.done,
            t.failed,
            t.missing,
            t.partial,
            t.strands,
            t.item_seconds,
            rate(t.items_per_hour_per_worker),
            rate(t.items_per_hour_wall)
        ));
        md
    }

    /// Writes `ROOT/batch-report.json` and `ROOT/batch-report.md` (each atomically).
    pub fn write(&self, root: &Path) -> Result<(), String> {
        let json = serde_json::to_vec_pretty(self).map_err(|e| e.to_string())?;
        write_file_atomically(&root.join(REPORT_JSON), &json)?;
        write_file_atomically(&root.join(REPORT_MD), self.to_markdown().as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vars(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn shard_parse_and_ownership() {
        assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 2, count: 4 }));
        assert!("4/4".parse::<Shard>().unwrap_err().contains("not below"));
        assert!("0/0".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().unwrap_err().contains("I/N"));
        let s = Shard::new(1, 3).unwrap();
        let owned: Vec<usize> = (0..8).filter(|&k| s.owns(k)).collect();
        assert_eq!(owned, [1, 4, 7]);
        // Every item in exactly one shard.
        for k in 0..20 {
            assert_eq!(
                (0..3)
                    .filter(|&i| Shard::new(i, 3).unwrap().owns(k))
                    .count(),
                1
            );
        }
    }

    #[test]
    fn shard_from_slurm_kubernetes_opencue() {
        let s = |p: &[(&str, &str)]| Shard::from_env(&vars(p));
        assert_eq!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ]),
            Ok(Shard { index: 2, count: 4 })
        );
        // --array=1-4: indices start at SLURM_ARRAY_TASK_MIN.
        assert_eq!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ]),
            Ok(Shard { index: 3, count: 4 })
        );
        // --array=0-12:4 (steps), without a count.
        assert_eq!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "8"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "12"),
                ("SLURM_ARRAY_TASK_STEP", "4"),
            ]),
            Ok(Shard { index: 2, count: 4 })
        );
        // --array=1,4,9 is no range.
        assert!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "9"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ])
            .unwrap_err()
            .contains("--shard")
        );
        assert!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ])
            .unwrap_err()
            .contains("outside")
        );
        assert!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "x"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ])
            .unwrap_err()
            .contains("SLURM_ARRAY_TASK_ID")
        );
        // `sbatch --array=2` of a 4-task array, rerun alone with the count pinned.
        assert_eq!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_MIN", "2"),
                ("SLURM_ARRAY_TASK_MAX", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "1"),
                ("HAIRGEN_SHARD_COUNT", "4"),
            ]),
            Ok(Shard { index: 2, count: 4 })
        );
        assert_eq!(
            s(&[("JOB_COMPLETION_INDEX", "0"), ("HAIRGEN_SHARD_COUNT", "3")]),
            Ok(Shard { index: 0, count: 3 })
        );
        assert!(
            s(&[("JOB_COMPLETION_INDEX", "0")])
                .unwrap_err()
                .contains("HAIRGEN_SHARD_COUNT")
        );
        assert_eq!(
            s(&[
                ("CUE_IFRAME", "3"),
                ("HAIRGEN_SHARD_FIRST", "1"),
                ("HAIRGEN_SHARD_COUNT", "3")
            ]),
            Ok(Shard { index: 2, count: 3 })
        );
        assert_eq!(
            s(&[("HAIRGEN_SHARD_INDEX", "1"), ("HAIRGEN_SHARD_COUNT", "2")]),
            Ok(Shard { index: 1, count: 2 })
        );
        assert!(s(&[]).unwrap_err().contains("SLURM_ARRAY_TASK_ID"));
        // Slurm wins over the other engines' variables.
        assert_eq!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
                ("JOB_COMPLETION_INDEX", "0"),
                ("HAIRGEN_SHARD_INDEX", "0"),
            ]),
            Ok(Shard { index: 1, count: 2 })
        );
    }

    #[test]
    fn ids() {
        for ok in ["a", "item_01", "p-3.v2"] {
            assert!(check_id(ok).is_ok(), "{ok}");
        }
        for bad in ["", ".hidden", "a/b", "x.error.json", "r.md", "é", "a b"] {
            assert!(check_id(bad).is_err(), "{bad}");
        }
        assert!(check_id(&"a".repeat(MAX_ID_LEN + 1)).is_err());
    }

    #[test]
    fn set_overrides_dotted_keys_and_refuses_unknown_ones() {
        let cfg = Config::default()
            .with_set(&[
                ("trace.strands".into(), "1234".into()),
                ("seed".into(), "7".into()),
            ])
            .unwrap();
        assert_eq!(cfg.trace.strands, 1234);
        assert_eq!(cfg.seed, 7);
        let e = Config::default()
            .with_set(&[("trace.strandz".into(), "1".into())])
            .unwrap_err()
            .to_string();
        assert!(e.contains("trace.strandz"), "{e}");
        let e = Config::default()
            .with_set(&[("trace.strands".into(), "many".into())])
            .unwrap_err()
            .to_string();
        assert!(e.contains("trace.strands"), "{e}");
    }
}
