//! The `hairgen` command-line tool ([`cli`]).

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hairgen: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
