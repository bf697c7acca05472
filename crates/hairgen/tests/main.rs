//! Integration tests of `hairgen`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod answers;
mod batch;
mod cli;
mod config;
mod errors;
mod landmarks;
mod preview;
mod view;
mod written_groom;
