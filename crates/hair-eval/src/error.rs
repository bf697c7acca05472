//! The error type of every metric.

use hair_groom::GroomError;
use hair_render::RenderError;

/// Why a metric could not be computed. Bad input and bad options are told apart; each variant
/// says what to fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// A groom operation (resampling) failed.
    #[error("groom: {0}")]
    Groom(#[from] GroomError),
    /// Rendering a silhouette or orientation map failed.
    #[error("render: {0}")]
    Render(#[from] RenderError),
    /// An option is out of range.
    #[error("option `{name}` = {value} is invalid: expected {expected}")]
    BadOption {
        /// Option name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A groom or point set that must not be empty is empty.
    #[error("the {which} has no points; give at least one strand")]
    Empty {
        /// Which input (e.g. "reference groom").
        which: &'static str,
    },
    /// Two arrays that must have the same length do not.
    #[error("{what}: {left} vs {right} entries; pass one orientation per position")]
    LengthMismatch {
        /// What was compared.
        what: &'static str,
        /// Length of the first array.
        left: usize,
        /// Length of the second array.
        right: usize,
    },
    /// An input value is NaN/infinite or a direction has zero length.
    #[error("{what} {index} is not finite or has zero length; remove or fix it")]
    BadValue {
        /// What kind of value.
        what: &'static str,
        /// Its index.
        index: usize,
    },
}
