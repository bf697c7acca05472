//! Integration tests of `hair-eval`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod common;
mod evaluate;
mod f1;
mod metrics;
mod oriented;
