//! Integration tests of `hair-align`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod align;
mod canonical;
mod common;
mod lrm;
mod region;
mod stage;
mod styles;
