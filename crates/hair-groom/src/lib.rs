//! Strand grooms: the [`Groom`] type, strand file formats and groom modifiers.
//!
//! Usable on its own by any DCC tool: depends only on `glam` (plus `rand`/`rand_pcg` for seeded
//! modifiers, `serde` for options, `thiserror` for errors and `gltf-json` / `serde_json` for the
//! `.glb` writer).
//!
//! - [`groom`]: [`Groom`] (struct of arrays: points, CSR offsets, per-strand and per-point
//!   attributes), [`GroomBuilder`], [`Strand`] views, transforms, resampling, smoothing.
//! - [`io`]: `.hair` (Cem Yuksel), `.data` (USC-HairSalon), `.bin` (CT2Hair), PLY line sets,
//!   OBJ `l` lines, USD `.usda` `BasisCurves`, glTF `.glb` line sets (written only);
//!   [`read_groom`] / [`write_groom`] by extension.
//! - [`modifiers`]: length scale, fuzz, clump, curl, densify, guide selection.
//! - [`budget`]: point budgets per strand ([`apply_budget`]: simplification within a tolerance,
//!   or a fixed count by arc length).
//!
//! # Units
//! Metres, right-handed, +Y up, the face toward +Z.
#![warn(missing_docs)]

pub mod alembic;
pub mod budget;
pub mod groom;
pub mod io;
pub mod modifiers;
pub mod spatial;

pub use budget::{BudgetReport, PointBudget, apply_budget};
pub use groom::{
    Aabb, DEFAULT_WIDTH, Groom, GroomBuilder, GroomError, GroomParts, MAX_STRANDS, Strand,
    StrandAttributes, StrandOrigin,
};
pub use io::{
    Format, FormatError, ReadOptions, ReadOutcome, ShortStrands, read_groom, read_groom_with,
    write_groom,
};
