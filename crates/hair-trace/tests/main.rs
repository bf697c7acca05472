//! Integration tests of `hair-trace`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod blend;
mod common;
mod domain_scalp;
mod field;
mod identity;
mod props;
mod slide_end;
mod trace;
