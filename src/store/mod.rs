//! Persistent state in SQLite: the response cache (more tables join it later).

pub mod cache;
