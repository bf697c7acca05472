//! API keys: a [`Secret`] newtype that cannot leak by accident.
//!
//! A key comes only from an environment variable ([`Secret::from_env`]) or from an explicit value the
//! caller read from a config file ([`Secret::new`]). `Secret` has no `Serialize` impl, and its `Debug`
//! and `Display` print `Secret([REDACTED])`, so a key cannot end up in `report.json`, a log line, an
//! error message or a cache file unless code calls [`Secret::expose`] on purpose (only the HTTP layer
//! does, to build the auth header). Provider error messages that echo the key are scrubbed with
//! [`Secret::redact_in`].

use std::fmt;

use crate::error::ClientError;

/// Environment variable holding the Tripo 3D key.
pub const TRIPO_API_KEY_ENV: &str = "TRIPO_API_KEY";
/// Environment variable holding the Google Gemini key.
pub const GEMINI_API_KEY_ENV: &str = "GEMINI_API_KEY";
/// Environment variable holding the OpenAI key.
pub const OPENAI_API_KEY_ENV: &str = "OPENAI_API_KEY";

/// What a redacted key is replaced with, in messages and in `Debug`/`Display`.
pub const REDACTED: &str = "[REDACTED]";

/// `tracing_subscriber::EnvFilter` directives a binary should append to its filter.
///
/// `ureq-proto` dumps the raw request bytes — headers included, so the API key — at TRACE level
/// through the `log` crate, which reaches `tracing` when a `LogTracer` is installed (the default of
/// `tracing_subscriber::fmt().init()`). This crate already depends on `log` with
/// `max_level_debug`, which compiles those records out of any binary that links it; these
/// directives are a second guard should that feature ever be lost. `ureq`'s own DEBUG lines
/// redact sensitive headers.
pub const HTTP_LOG_FILTER: &str = "ureq_proto=debug,rustls=info";

/// Shortest key that [`Secret::redact_in`] searches for; shorter strings would mangle messages.
pub const MIN_REDACT_LEN: usize = 4;

/// An API key. `Debug`/`Display` redact it; it is not serialisable; its bytes are zeroed on drop.
///
/// ```compile_fail,E0277
/// fn needs_serialize<T: serde::Serialize>() {}
/// needs_serialize::<foundation_clients::Secret>(); // Secret has no Serialize impl
/// ```
///
/// ```
/// let s = foundation_clients::Secret::new("sk-abc123", "config").unwrap();
/// assert_eq!(format!("{s:?} {s}"), "Secret([REDACTED]) Secret([REDACTED])");
/// ```
#[derive(Clone, PartialEq, Eq)]
pub struct Secret(String);

impl Secret {
    /// Wraps a key read from a config file (or any explicit source). Surrounding whitespace is
    /// trimmed (a key pasted with a trailing newline is the most common mistake).
    ///
    /// # Errors
    /// [`ClientError::EmptyApiKey`] when nothing is left after trimming.
    pub fn new(value: impl Into<String>, source: &str) -> Result<Self, ClientError> {
        let value = value.into();
        let trimmed = value.trim();
        if trimmed.is_empty() {
            return Err(ClientError::EmptyApiKey {
                source_name: source.to_owned(),
            });
        }
        let secret = Secret(trimmed.to_owned());
        drop(Secret(value));
        Ok(secret)
    }

    /// Reads the key from environment variable `var` (e.g. [`TRIPO_API_KEY_ENV`]).
    ///
    /// # Errors
    /// [`ClientError::MissingApiKey`] when the variable is unset or not UTF-8,
    /// [`ClientError::EmptyApiKey`] when it is blank.
    pub fn from_env(var: &str) -> Result<Self, ClientError> {
        match std::env::var(var) {
            Ok(v) => Secret::new(v, var),
            Err(_) => Err(ClientError::MissingApiKey {
                var: var.to_owned(),
            }),
        }
    }

    /// The key itself. Call this only to put it into a request header.
    pub fn expose(&self) -> &str {
        &self.0
    }

    /// `text` with every occurrence of the key replaced by [`REDACTED`] (keys shorter than
    /// [`MIN_REDACT_LEN`] are not searched for).
    pub fn redact_in(&self, text: &str) -> String {
        if self.0.len() < MIN_REDACT_LEN {
            return text.to_owned();
        }
        text.replace(&self.0, REDACTED)
    }
}

impl fmt::Debug for Secret {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Secret({REDACTED})")
    }
}

impl fmt::Display for Secret {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Secret({REDACTED})")
    }
}

impl Drop for Secret {
    fn drop(&mut self) {
        let mut bytes = std::mem::take(&mut self.0).into_bytes();
        bytes.iter_mut().for_each(|b| *b = 0);
        std::hint::black_box(&bytes);
    }
}

/// Redacts `text` with an optional secret (helper for code paths where the key is optional).
pub(crate) fn redact_opt(secret: Option<&Secret>, text: &str) -> String {
    match secret {
        Some(s) => s.redact_in(text),
        None => text.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_and_display_redact() {
        let s = Secret::new("sk-very-secret-123", "test").unwrap();
        assert_eq!(format!("{s:?}"), "Secret([REDACTED])");
        assert_eq!(format!("{s}"), "Secret([REDACTED])");
        assert_eq!(s.expose(), "sk-very-secret-123");
    }

    #[test]
    fn trims_and_rejects_blank() {
        assert_eq!(Secret::new("  abc123\n", "cfg").unwrap().expose(), "abc123");
        let err = Secret::new(" \n", "cfg").unwrap_err();
        assert!(matches!(err, ClientError::EmptyApiKey { .. }));
    }

    #[test]
    fn redact_in_replaces_every_occurrence() {
        let s = Secret::new("KEY123456", "t").unwrap();
        assert_eq!(
            s.redact_in("bad key KEY123456, really KEY123456"),
            "bad key [REDACTED], really [REDACTED]"
        );
        let short = Secret::new("ab", "t").unwrap();
        assert_eq!(short.redact_in("about"), "about");
    }

    #[test]
    fn missing_env_var_is_a_clear_error() {
        let err = Secret::from_env("HAIRGEN_TEST_SURELY_UNSET_VAR_93").unwrap_err();
        assert!(err.to_string().contains("HAIRGEN_TEST_SURELY_UNSET_VAR_93"));
    }
}
