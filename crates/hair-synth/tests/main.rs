//! Integration tests of `hair-synth`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod lrm;
mod outline;
mod reference;
mod synth;
