//! Integration tests of `hair-semantics`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod detector_fixtures;
mod partition;
mod synth_fixtures;
