//! `cargo xtask assets` (owned by the assets work; see issue 2).

/// Runs the command.
pub fn run(_args: &[String]) -> Result<(), String> {
    Err("assets: not implemented yet".into())
}
