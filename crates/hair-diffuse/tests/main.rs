//! Integration tests of `hair-diffuse`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod diffuse;
mod nodes;
