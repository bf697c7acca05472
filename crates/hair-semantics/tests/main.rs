//! Integration tests of `hair-semantics`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod common;
mod detector_fixtures;
mod gt_accuracy;
mod medium;
mod partition;
mod synth_fixtures;
