//! Strand grooms: the Groom type, strand file formats (.hair, .data, .bin, PLY, OBJ, USD, Alembic) and groom modifiers.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
