//! Integration tests of `foundation-clients`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod backends;
mod common;
mod landmarks;
mod local;
mod secrets;
