//! Integration tests of `hair-render`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod face_id_agreement;
mod golden;
