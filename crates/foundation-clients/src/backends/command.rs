//! A local program as a backend (an open model run locally, a script around another API, ...).
//!
//! The command is an argv template — a list of strings, **never** a shell line — whose elements may
//! contain the placeholders
//!
//! | placeholder | replaced by |
//! | --- | --- |
//! | `{input}` | path of the input image (written to a fresh temporary folder) |
//! | `{output}` | path the program must write its answer to |
//! | `{prompt}` | the prompt text, as part of that single argument (no shell: no injection) |
//! | `{prompt_file}` | path of a UTF-8 file holding the prompt |
//! | `{view}`, `{kind}` | the view name and `gray`/`parting`/`constrained` (edits with a target) |
//!
//! Placeholders are replaced in one left-to-right pass over the *template*, so text inside a
//! prompt that looks like a placeholder is passed through literally. The program runs with stdin
//! closed; its stdout/stderr are captured (last 4 KiB kept for errors). It is killed after
//! [`CommandOptions::timeout_ms`].

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::backends::{finish_edit, params_json};
use crate::error::ClientError;
use crate::types::{
    BackendId, CallInfo, EditOutcome, EditRequest, ImageEditor, ImageInput, ImageTo3d,
    LandmarkDetector, Landmarks, MeshFormat, MeshOutput,
};
use crate::validate::{ImageChecks, validate_mesh};

/// Default run time limit (10 min).
///
/// # Units
/// milliseconds.
pub const DEFAULT_COMMAND_TIMEOUT_MS: u64 = 600_000;
/// Bytes of stderr kept for error messages.
const STDERR_TAIL: usize = 4096;
/// Placeholders recognised in templates.
pub const PLACEHOLDERS: [&str; 6] = ["input", "output", "prompt", "prompt_file", "view", "kind"];

/// Options of the command backends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct CommandOptions {
    /// Program and arguments, with placeholders (see the module docs). Required.
    pub argv: Vec<String>,
    /// Time limit (default [`DEFAULT_COMMAND_TIMEOUT_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub timeout_ms: u64,
    /// Extension of the `{output}` file (default `png`; `glb`/`obj`/... for meshes, `json` for
    /// landmarks).
    pub output_extension: String,
    /// Working directory (default: the current one).
    pub working_dir: Option<PathBuf>,
    /// Checks applied to edited images.
    pub image_checks: ImageChecks,
}

impl Default for CommandOptions {
    fn default() -> Self {
        CommandOptions {
            argv: Vec::new(),
            timeout_ms: DEFAULT_COMMAND_TIMEOUT_MS,
            output_extension: "png".to_owned(),
            working_dir: None,
            image_checks: ImageChecks::default(),
        }
    }
}

impl CommandOptions {
    /// Options running `argv`.
    pub fn for_argv<S: Into<String>>(argv: impl IntoIterator<Item = S>) -> Self {
        CommandOptions {
            argv: argv.into_iter().map(Into::into).collect(),
            ..Self::default()
        }
    }
    /// Sets [`Self::timeout_ms`].
    pub fn with_timeout_ms(mut self, v: u64) -> Self {
        self.timeout_ms = v;
        self
    }
    /// Sets [`Self::output_extension`].
    pub fn with_output_extension(mut self, v: impl Into<String>) -> Self {
        self.output_extension = v.into();
        self
    }

    fn validate(&self) -> Result<(), ClientError> {
        let bad = |reason: String| ClientError::InvalidConfig {
            backend: "command".to_owned(),
            reason,
        };
        let Some(program) = self.argv.first() else {
            return Err(bad(
                "argv is empty: give the program and its arguments".to_owned()
            ));
        };
        if program.trim().is_empty() || program.contains('{') {
            return Err(bad(format!(
                "program {program:?} must be a plain name or path"
            )));
        }
        for arg in &self.argv {
            for name in placeholders_in(arg) {
                if !PLACEHOLDERS.contains(&name.as_str()) {
                    return Err(bad(format!(
                        "unknown placeholder {{{name}}} in {arg:?}; known: {}",
                        PLACEHOLDERS.map(|p| format!("{{{p}}}")).join(", ")
                    )));
                }
            }
        }
        if !self.argv.iter().any(|a| a.contains("{output}")) {
            return Err(bad(
                "the template never mentions {output}: the program must write its answer there"
                    .to_owned(),
            ));
        }
        if self.timeout_ms == 0 {
            return Err(bad("timeout_ms must be positive".to_owned()));
        }
        if self.output_extension.is_empty()
            || !self
                .output_extension
                .chars()
                .all(|c| c.is_ascii_alphanumeric())
        {
            return Err(bad(format!(
                "output_extension {:?} must be alphanumeric",
                self.output_extension
            )));
        }
        Ok(())
    }

    fn id(&self, what: &str) -> BackendId {
        BackendId {
            backend: "command".to_owned(),
            model: self.argv.first().cloned().unwrap_or_default(),
            params: params_json(
                json!({ "what": what, "argv": self.argv, "output_extension": self.output_extension }),
            ),
        }
    }
}

/// Names of the `{name}` placeholders in `arg` (`{{` is not special).
fn placeholders_in(arg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = arg;
    while let Some(open) = rest.find('{') {
        let after = &rest[open + 1..];
        match after.find('}') {
            Some(close)
                if after[..close]
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c == '_')
                    && close > 0 =>
            {
                out.push(after[..close].to_owned());
                rest = &after[close + 1..];
            }
            _ => rest = after,
        }
    }
    out
}

/// Values for the placeholders of one run.
#[derive(Debug, Default)]
pub(crate) struct Substitutions {
    pub input: String,
    pub output: String,
    pub prompt: String,
    pub prompt_file: String,
    pub view: String,
    pub kind: String,
}

impl Substitutions {
    fn get(&self, name: &str) -> Option<&str> {
        Some(match name {
            "input" => &self.input,
            "output" => &self.output,
            "prompt" => &self.prompt,
            "prompt_file" => &self.prompt_file,
            "view" => &self.view,
            "kind" => &self.kind,
            _ => return None,
        })
    }
}

/// Replaces placeholders in one pass over `template` (values are never rescanned).
pub(crate) fn substitute(template: &str, subs: &Substitutions) -> String {
    let mut out = String::with_capacity(template.len());
    let mut rest = template;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        if let Some(close) = after.find('}')
            && let Some(value) = subs.get(&after[..close])
        {
            out.push_str(value);
            rest = &after[close + 1..];
            continue;
        }
        out.push('{');
        rest = after;
    }
    out.push_str(rest);
    out
}

fn spawn_reader(mut r: impl Read + Send + 'static) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut tail = Vec::new();
        let mut buf = [0u8; 8192];
        loop {
            match r.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => {
                    tail.extend_from_slice(&buf[..n]);
                    if tail.len() > 2 * STDERR_TAIL {
                        tail.drain(..tail.len() - STDERR_TAIL);
                    }
                }
            }
        }
        if tail.len() > STDERR_TAIL {
            tail.drain(..tail.len() - STDERR_TAIL);
        }
        tail
    })
}

/// Runs the template once in a fresh temporary folder; returns the `{output}` file's bytes.
pub(crate) fn run_template(
    opts: &CommandOptions,
    input: ImageInput<'_>,
    prompt: &str,
    view: &str,
    kind: &str,
) -> Result<Vec<u8>, ClientError> {
    opts.validate()?;
    let program = opts.argv[0].clone();
    let tmp = tempfile::Builder::new()
        .prefix("hairgen-cmd-")
        .tempdir()
        .map_err(|e| ClientError::io("creating temporary folder", std::env::temp_dir(), e))?;
    let ext = input.extension()?;
    let input_path = tmp.path().join(format!("input.{ext}"));
    let output_path = tmp.path().join(format!("output.{}", opts.output_extension));
    let prompt_path = tmp.path().join("prompt.txt");
    std::fs::write(&input_path, input.bytes)
        .map_err(|e| ClientError::io("writing", &input_path, e))?;
    std::fs::write(&prompt_path, prompt)
        .map_err(|e| ClientError::io("writing", &prompt_path, e))?;
    let subs = Substitutions {
        input: path_str(&input_path),
        output: path_str(&output_path),
        prompt: prompt.to_owned(),
        prompt_file: path_str(&prompt_path),
        view: view.to_owned(),
        kind: kind.to_owned(),
    };
    let args: Vec<String> = opts.argv[1..]
        .iter()
        .map(|a| substitute(a, &subs))
        .collect();
    let mut cmd = Command::new(&program);
    cmd.args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(dir) = &opts.working_dir {
        cmd.current_dir(dir);
    }
    tracing::info!(program = %program, "running command backend");
    let mut child = cmd.spawn().map_err(|source| ClientError::CommandSpawn {
        program: program.clone(),
        source,
    })?;
    let out_reader = child.stdout.take().map(spawn_reader);
    let err_reader = child.stderr.take().map(spawn_reader);
    let deadline = Instant::now() + Duration::from_millis(opts.timeout_ms);
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if Instant::now() >= deadline => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(ClientError::CommandTimeout {
                    program,
                    timeout_ms: opts.timeout_ms,
                });
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => return Err(ClientError::io("waiting for", PathBuf::from(&program), e)),
        }
    };
    let _ = out_reader.map(|h| h.join());
    let stderr = err_reader.and_then(|h| h.join().ok()).unwrap_or_default();
    if !status.success() {
        return Err(ClientError::CommandFailed {
            program,
            status: status.to_string(),
            stderr_tail: String::from_utf8_lossy(&stderr).trim().to_owned(),
        });
    }
    match std::fs::read(&output_path) {
        Ok(b) if !b.is_empty() => Ok(b),
        Ok(_) => Err(ClientError::CommandNoOutput {
            program,
            path: output_path,
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(ClientError::CommandNoOutput {
            program,
            path: output_path,
        }),
        Err(e) => Err(ClientError::io("reading", output_path, e)),
    }
}

fn path_str(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// A local program as an [`ImageEditor`].
#[derive(Debug, Clone)]
pub struct CommandEditor {
    opts: CommandOptions,
}

impl CommandEditor {
    /// Checks the template.
    ///
    /// # Errors
    /// [`ClientError::InvalidConfig`] for an empty argv, unknown placeholders or no `{output}`.
    pub fn new(opts: CommandOptions) -> Result<Self, ClientError> {
        opts.validate()?;
        Ok(CommandEditor { opts })
    }
}

impl ImageEditor for CommandEditor {
    fn id(&self) -> BackendId {
        self.opts.id("edit")
    }

    fn edit_image(&self, request: &EditRequest<'_>) -> Result<EditOutcome, ClientError> {
        let (view, kind) = request
            .target
            .map(|t| (t.view.to_owned(), t.kind.file_suffix().to_owned()))
            .unwrap_or_default();
        let bytes = run_template(&self.opts, request.image, request.prompt, &view, &kind)?;
        finish_edit(
            bytes,
            request,
            &self.opts.image_checks,
            "command answer",
            CallInfo::new(self.id()),
        )
    }
}

/// A local program as an [`ImageTo3d`]; the output format comes from the bytes, else from
/// [`CommandOptions::output_extension`].
#[derive(Debug, Clone)]
pub struct CommandImageTo3d {
    opts: CommandOptions,
}

impl CommandImageTo3d {
    /// Checks the template.
    ///
    /// # Errors
    /// As [`CommandEditor::new`], and when `output_extension` is not a mesh format.
    pub fn new(opts: CommandOptions) -> Result<Self, ClientError> {
        opts.validate()?;
        if MeshFormat::from_extension(&opts.output_extension).is_none() {
            return Err(ClientError::InvalidConfig {
                backend: "command".to_owned(),
                reason: format!(
                    "output_extension {:?} is not a mesh format (glb, obj, ply, ...)",
                    opts.output_extension
                ),
            });
        }
        Ok(CommandImageTo3d { opts })
    }
}

impl ImageTo3d for CommandImageTo3d {
    fn id(&self) -> BackendId {
        self.opts.id("mesh")
    }

    fn image_to_3d(&self, image: ImageInput<'_>) -> Result<MeshOutput, ClientError> {
        let bytes = run_template(&self.opts, image, "", "", "")?;
        let format = MeshFormat::sniff(&bytes)
            .or_else(|| MeshFormat::from_extension(&self.opts.output_extension))
            .unwrap_or(MeshFormat::Glb);
        validate_mesh(&bytes, format, "command mesh")?;
        Ok(MeshOutput {
            bytes,
            format,
            info: CallInfo::new(self.id()),
        })
    }
}

/// A local program as a [`LandmarkDetector`]: it writes `{"name":[x,y],...}` (pixels) to
/// `{output}` (extension `json`).
#[derive(Debug, Clone)]
pub struct CommandLandmarks {
    opts: CommandOptions,
}

impl CommandLandmarks {
    /// Checks the template (the output extension is forced to `json`).
    ///
    /// # Errors
    /// As [`CommandEditor::new`].
    pub fn new(opts: CommandOptions) -> Result<Self, ClientError> {
        let opts = opts.with_output_extension("json");
        opts.validate()?;
        Ok(CommandLandmarks { opts })
    }
}

impl LandmarkDetector for CommandLandmarks {
    fn id(&self) -> BackendId {
        self.opts.id("landmarks")
    }

    fn detect_landmarks(&self, image: ImageInput<'_>) -> Result<Landmarks, ClientError> {
        let bytes = run_template(&self.opts, image, "", "", "")?;
        crate::backends::replay::parse_landmarks(&bytes, "command output")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substitution_is_single_pass() {
        let subs = Substitutions {
            input: "/t/in.png".into(),
            output: "/t/out.png".into(),
            prompt: "say {output} and $(rm -rf ~) `x`".into(),
            ..Default::default()
        };
        assert_eq!(
            substitute("--prompt={prompt}", &subs),
            "--prompt=say {output} and $(rm -rf ~) `x`"
        );
        assert_eq!(
            substitute("{input}:{output}", &subs),
            "/t/in.png:/t/out.png"
        );
        assert_eq!(substitute("{unknown} {", &subs), "{unknown} {");
    }

    #[test]
    fn templates_are_checked() {
        assert!(CommandEditor::new(CommandOptions::for_argv(Vec::<String>::new())).is_err());
        assert!(
            CommandEditor::new(CommandOptions::for_argv(["cp", "{input}"])).is_err(),
            "no {{output}}"
        );
        let e = CommandEditor::new(CommandOptions::for_argv(["cp", "{inptu}", "{output}"]))
            .unwrap_err();
        assert!(e.to_string().contains("{inptu}"), "{e}");
        assert!(
            CommandEditor::new(CommandOptions::for_argv(["cp", "{input}", "{output}"])).is_ok()
        );
        assert!(
            CommandImageTo3d::new(CommandOptions::for_argv(["cp", "{input}", "{output}"])).is_err(),
            "png is not a mesh"
        );
        assert_eq!(placeholders_in("a{b}c{d_e}{ {x"), vec!["b", "d_e"]);
    }
}
