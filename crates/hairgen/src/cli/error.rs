//! The CLI's error: one line per failure, and an exit code that says whose fault it is.
//!
//! The codes are the `EXIT_*` constants; README.md's "Exit codes" says what each means to a
//! user.

use hairgen::{ErrorKind, PipelineError};

/// Exit code of an internal error (a bug of hairgen's).
pub const EXIT_INTERNAL: u8 = 1;
/// Exit code of a bad command line (clap's own code for its usage errors, kept).
pub const EXIT_USAGE: u8 = 2;
/// Exit code of bad input: a file, a flag or config value, a mesh without a head, a service
/// asked for wrongly.
pub const EXIT_INPUT: u8 = 3;
/// Exit code of a failed model service (network, rejected request, unusable answer).
pub const EXIT_SERVICE: u8 = 4;
/// Exit code of an output that could not be written (disk, permissions).
pub const EXIT_OUTPUT: u8 = 5;
/// Exit code of a batch with failed items.
pub const EXIT_BATCH_FAILED: u8 = 6;

/// What a command failed with.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A flag's value, or a combination of flags, that the command cannot use.
    #[error("{flag}: {message}")]
    Usage {
        /// The flag(s).
        flag: String,
        /// What is wrong.
        message: String,
    },
    /// A file the command reads is missing, unreadable or not what it should be.
    #[error("{file}: {message}")]
    Input {
        /// The file (as given).
        file: String,
        /// What is wrong with it.
        message: String,
    },
    /// A batch manifest with bad lines (every one listed).
    #[error(transparent)]
    Manifest(#[from] hairgen::batch::ManifestError),
    /// A batch ran and some of its items failed.
    #[error("{failed} of {total} item(s) failed; see {root}/<id>.error.json")]
    BatchFailed {
        /// Failed items.
        failed: usize,
        /// Items of this shard.
        total: usize,
        /// The batch root.
        root: String,
    },
    /// The library failed (its kind picks the exit code).
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
}

impl CliError {
    /// [`CliError::Usage`] of `flag`.
    pub fn usage(flag: impl std::fmt::Display, message: impl std::fmt::Display) -> Self {
        CliError::Usage {
            flag: flag.to_string(),
            message: message.to_string(),
        }
    }

    /// [`CliError::Input`] of `file`.
    pub fn input(file: impl std::fmt::Display, message: impl std::fmt::Display) -> Self {
        CliError::Input {
            file: file.to_string(),
            message: message.to_string(),
        }
    }

    /// The process exit code (module docs).
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage { .. } => EXIT_USAGE,
            CliError::Input { .. } | CliError::Manifest(_) => EXIT_INPUT,
            CliError::BatchFailed { .. } => EXIT_BATCH_FAILED,
            CliError::Pipeline(e) => match e.kind() {
                ErrorKind::Input => EXIT_INPUT,
                ErrorKind::Service => EXIT_SERVICE,
                ErrorKind::Output => EXIT_OUTPUT,
                _ => EXIT_INTERNAL,
            },
        }
    }
}

impl From<hairgen::render::RenderError> for CliError {
    fn from(e: hairgen::render::RenderError) -> Self {
        CliError::Pipeline(e.into())
    }
}

impl From<hairgen::groom::modifiers::ModifierError> for CliError {
    fn from(e: hairgen::groom::modifiers::ModifierError) -> Self {
        CliError::Pipeline(e.into())
    }
}
