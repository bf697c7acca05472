//! Strand grooms: the [`Groom`] type, strand file formats and groom modifiers.
//!
//! Usable on its own by any DCC tool: depends only on `glam`.
#![warn(missing_docs)]

pub mod alembic;
