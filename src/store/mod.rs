//! The project's SQLite files: the response cache, and the results store (schema migrations,
//! episode rows and their single writer). Both can share one file.

pub mod cache;
pub mod migrate;
pub mod results;
pub mod writer;
