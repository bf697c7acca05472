//! The `hairgen` command line: [`args`] declares it, one module per command (or pair of
//! commands) runs it, [`common`] holds what they share, [`error`] the error and exit codes.

pub(crate) use std::path::{Path, PathBuf};
pub(crate) use std::time::{Duration, Instant};

pub(crate) use clap::{Args, Parser, Subcommand};
pub(crate) use hairgen::output::{
    Existing, strand_contact_sheet, write_dir_atomically, write_output, write_reconstruction,
    write_views_folder,
};
pub(crate) use hairgen::pipeline::{Input, Progress, Reconstruction, Silent};
pub(crate) use hairgen::{BustTemplate, Config, Guidance, PipelineError};
pub(crate) use indicatif::{ProgressBar, ProgressStyle};

mod args;
mod batch;
mod bench;
mod common;
mod demo;
pub(crate) mod error;
mod groom;
mod run;
mod view;

pub(crate) use args::*;
pub(crate) use batch::*;
pub(crate) use bench::*;
pub(crate) use common::*;
pub(crate) use demo::*;
pub(crate) use error::CliError;
pub(crate) use groom::*;
pub(crate) use run::*;
pub(crate) use view::*;

pub(crate) fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Demo { out, common } => demo(&out, &common),
        Command::Run {
            image,
            mesh,
            lrm,
            lmm,
            detect_landmarks,
            out,
            bust,
            common,
        } => run_cmd(
            image,
            mesh,
            &lrm,
            &lmm,
            detect_landmarks.as_deref(),
            &out,
            &bust,
            &common,
        ),
        Command::Views {
            mesh,
            out,
            bust,
            common,
        } => views_cmd(&mesh, &out, &bust, &common),
        Command::Reconstruct {
            mesh,
            views,
            out,
            bust,
            common,
        } => reconstruct_cmd(&mesh, &views, &out, &bust, &common),
        Command::Cards {
            cards,
            out,
            bust,
            common,
        } => cards_cmd(&cards, &out, &bust, &common),
        Command::Export { input, to } => export_cmd(&input, &to),
        Command::Groom {
            input,
            out,
            scale,
            fuzz,
            curl,
            clump,
            densify,
            guides,
            seed,
            force,
        } => groom_cmd(
            &input, &out, scale, fuzz, curl, clump, densify, guides, seed, force,
        ),
        Command::Preview {
            input,
            out,
            size,
            head,
        } => preview_cmd(&input, &out, size, head),
        Command::Eval { pred, gt, out } => eval_cmd(&pred, &gt, out.as_deref()),
        Command::Bench { runs, quick, size } => bench_cmd(runs, quick, &size),
        Command::Config { defaults, check } => {
            if defaults {
                print!("{}", Config::defaults_toml());
            }
            if let Some(p) = check {
                Config::read(&p)
                    .and_then(|c| c.validate())
                    .map_err(PipelineError::Config)?;
            }
            Ok(())
        }
        Command::Batch {
            manifest,
            out,
            shard,
            shard_from_env,
            jobs,
            lrm,
            cache,
            common,
        } => batch_cmd(
            &manifest,
            &out,
            shard,
            shard_from_env,
            jobs,
            &lrm,
            cache,
            &common,
        ),
        Command::View {
            dir,
            port,
            no_open,
            head,
            no_head,
            export,
        } => view_cmd(
            &dir,
            port,
            no_open,
            head.as_deref(),
            no_head,
            export.as_deref(),
        ),
        Command::BatchReport { root } => batch_report_cmd(&root),
    }
}
