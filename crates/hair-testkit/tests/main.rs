//! The workspace's ground-truth accuracy tests, one module per stage, in one test binary: each
//! builds its inputs from hair-synth cases through the kit's harness (`hair_testkit`) and
//! asserts the stage's accuracy against the ground truth with the limits named there.

mod diffuse;
mod field;
mod gray;
mod semantics;
mod semantics_medium;
mod trace;
