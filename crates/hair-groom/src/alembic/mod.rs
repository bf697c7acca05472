//! Alembic (Ogawa) curves writer and reader (issue 13).
