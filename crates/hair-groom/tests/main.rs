//! Integration tests of `hair-groom`, one module per file, in one test binary (one link;
//! the harness runs the files' tests side by side).

mod alembic_hashes;
mod alembic_roundtrip;
mod alembic_unreal_spec;
mod budget;
mod formats;
mod glb;
mod groom;
mod modifiers;
