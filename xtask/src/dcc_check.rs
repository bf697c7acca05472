//! `cargo xtask dcc-check` (owned by the DCC export work; see issue 13).

/// Runs the command.
pub fn run(_args: &[String]) -> Result<(), String> {
    Err("dcc-check: not implemented yet".into())
}
