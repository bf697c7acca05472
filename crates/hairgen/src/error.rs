//! The facade's error: each stage's own typed error, kept (not flattened to text), plus the
//! input, output and service failures the facade finds itself.
//!
//! A library user matches on the stage and its error (`PipelineError::Align(AlignError::NotAHead
//! { .. })`), or asks [`PipelineError::kind`] whether the input, a model service, the disk or
//! hairgen is at fault; the CLI maps that kind to its exit code (README, "Exit codes").

use std::path::PathBuf;

/// A boxed cause whose concrete type is one of the stage crates' or `std::io::Error`
/// (`downcast_ref` to get it back).
pub type Cause = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Errors of the pipeline; each names the stage, file or key it is about.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// Bad user input that the facade finds itself: a missing or unreadable file, a refused
    /// output folder, a flag or key with a bad value.
    #[error("{what}: {message}")]
    Input {
        /// The file, folder, flag or key.
        what: String,
        /// What is wrong with it.
        message: String,
    },
    /// A configuration value or file is invalid (the message names the key, and the file when
    /// there is one).
    #[error("{0}")]
    Config(#[from] crate::config::ConfigError),
    /// An output file or folder could not be written (disk full, permissions).
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The writer's error.
        #[source]
        source: Cause,
    },
    /// Stage 1 (canonical frame, alignment, subtraction) refused the input mesh.
    #[error("stage `align`: {0}")]
    Align(#[from] hair_align::AlignError),
    /// Rendering the views, reading a views folder or an answer image failed.
    #[error("stage `render`: {0}")]
    Render(#[from] hair_render::RenderError),
    /// The direction field (per-view orientation, lifting) failed.
    #[error("stage `field`: {0}")]
    Field(#[from] hair_field::FieldError),
    /// The curl estimate failed.
    #[error("stage `curl`: {0}")]
    Curl(hair_field::FieldError),
    /// The semantic partition failed.
    #[error("stage `semantics`: {0}")]
    Semantics(#[from] hair_semantics::SemanticsError),
    /// Sampling, the graph or the diffusion failed.
    #[error("stage `diffuse`: {0}")]
    Diffuse(#[from] hair_diffuse::DiffuseError),
    /// The scalp, the orientation samples or the tracing failed.
    #[error("stage `trace`: {0}")]
    Trace(#[from] hair_trace::TraceError),
    /// The bust's scalp patch cannot root strands.
    #[error("stage `trace`: {0}")]
    Scalp(#[from] hair_trace::ScalpError),
    /// The orientation samples handed to tracing are inconsistent.
    #[error("stage `trace`: {0}")]
    Samples(#[from] hair_trace::FieldError),
    /// Building the written groom (budget, attributes) failed.
    #[error("stage `groom`: {0}")]
    Groom(#[from] hair_groom::GroomError),
    /// A groom modifier (the curl layer, an artist's modifier) failed.
    #[error("stage `groom`: {0}")]
    Modifier(#[from] hair_groom::modifiers::ModifierError),
    /// A model service (LRM, LMM, landmark detector) failed or answered what hairgen cannot
    /// use. The cause is a `foundation_clients::ClientError` where the client failed.
    #[error("{service}: {source}")]
    Service {
        /// `lrm`, `lmm` or `landmarks`.
        service: &'static str,
        /// What went wrong.
        #[source]
        source: Cause,
    },
    /// A bug of ours.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

/// Who is at fault for a [`PipelineError`] (the CLI's exit code follows it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The input (a file, a mesh without a head, a guidance image of another size, an option).
    Input,
    /// A model service (network, key, an answer that cannot be used).
    Service,
    /// Writing the output.
    Output,
    /// hairgen itself.
    Internal,
}

impl PipelineError {
    /// [`PipelineError::Input`] from anything printable.
    pub fn input(what: impl std::fmt::Display, message: impl std::fmt::Display) -> Self {
        PipelineError::Input {
            what: what.to_string(),
            message: message.to_string(),
        }
    }

    /// [`PipelineError::Write`] of `path`.
    pub fn write(path: impl Into<PathBuf>, source: impl Into<Cause>) -> Self {
        PipelineError::Write {
            path: path.into(),
            source: source.into(),
        }
    }

    /// [`PipelineError::Service`] of `service`.
    pub fn service(service: &'static str, source: impl Into<Cause>) -> Self {
        PipelineError::Service {
            service,
            source: source.into(),
        }
    }

    /// The stage the error comes from (`None` for input, output and internal errors).
    pub fn stage(&self) -> Option<&'static str> {
        use PipelineError as E;
        match self {
            E::Align(_) => Some("align"),
            E::Render(_) => Some("render"),
            E::Field(_) => Some("field"),
            E::Curl(_) => Some("curl"),
            E::Semantics(_) => Some("semantics"),
            E::Diffuse(_) => Some("diffuse"),
            E::Trace(_) | E::Scalp(_) | E::Samples(_) => Some("trace"),
            E::Groom(_) | E::Modifier(_) => Some("groom"),
            E::Service { service, .. } => Some(service),
            E::Input { .. } | E::Config(_) | E::Write { .. } | E::Internal(_) => None,
        }
    }

    /// Who is at fault. A groom that breaks its invariants after the stages built it is
    /// internal. A service asked for wrongly (no API key, a bad command template, a
    /// missing replay file) is the input's fault, a service that fails or answers badly the
    /// service's. A stage that refuses what it was given is the input's fault (a mesh
    /// without a head, a guidance image of the wrong size, an option out of range); the
    /// stages' own "internal" variants, inconsistent buffers between stages and a scalp that
    /// cannot root strands (the bundled bust) are hairgen's.
    pub fn kind(&self) -> ErrorKind {
        use PipelineError as E;
        match self {
            E::Input { .. } | E::Config(_) => ErrorKind::Input,
            E::Write { .. } => ErrorKind::Output,
            E::Service { source, .. } => {
                use foundation_clients::ClientError as C;
                match source.downcast_ref::<C>() {
                    // How the service was asked for, not the service: the user's to fix.
                    Some(
                        C::MissingApiKey { .. }
                        | C::EmptyApiKey { .. }
                        | C::InvalidConfig { .. }
                        | C::UnsupportedMime { .. }
                        | C::ReplayMissing { .. }
                        | C::ReplayNeedsTarget
                        | C::Prompts { .. },
                    ) => ErrorKind::Input,
                    Some(C::Internal(_)) => ErrorKind::Internal,
                    _ => ErrorKind::Service,
                }
            }
            E::Internal(_) | E::Scalp(_) | E::Samples(_) => ErrorKind::Internal,
            // A groom the stages built that breaks the groom's invariants is hairgen's bug; a
            // parameter or a modifier's request out of range is the caller's.
            E::Groom(g) => match g {
                hair_groom::GroomError::BadParameter { .. } => ErrorKind::Input,
                _ => ErrorKind::Internal,
            },
            E::Modifier(hair_groom::modifiers::ModifierError::Groom(_)) => ErrorKind::Internal,
            E::Align(hair_align::AlignError::Internal(_)) => ErrorKind::Internal,
            E::Diffuse(hair_diffuse::DiffuseError::Internal(_)) => ErrorKind::Internal,
            E::Trace(hair_trace::TraceError::Internal(_)) => ErrorKind::Internal,
            E::Render(
                hair_render::RenderError::BufferSize { .. }
                | hair_render::RenderError::InvalidStrands { .. },
            ) => ErrorKind::Internal,
            E::Semantics(
                hair_semantics::SemanticsError::GBufferSize { .. }
                | hair_semantics::SemanticsError::FaceOutOfRange { .. }
                | hair_semantics::SemanticsError::VertexCount { .. },
            ) => ErrorKind::Internal,
            _ => ErrorKind::Input,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_broken_groom_is_internal_and_a_bad_parameter_is_input() {
        let broken = PipelineError::from(hair_groom::GroomError::NonFiniteAttribute {
            attribute: "point color",
            index: 3,
        });
        assert_eq!(broken.kind(), ErrorKind::Internal);
        assert_eq!(broken.stage(), Some("groom"));
        let bad = PipelineError::from(hair_groom::GroomError::BadParameter {
            name: "tolerance_m",
            value: -1.0,
            expected: "≥ 0",
        });
        assert_eq!(bad.kind(), ErrorKind::Input);
        let wrapped = PipelineError::from(hair_groom::modifiers::ModifierError::Groom(
            hair_groom::GroomError::NonFiniteAttribute {
                attribute: "root uv",
                index: 0,
            },
        ));
        assert_eq!(wrapped.kind(), ErrorKind::Internal);
    }
}
