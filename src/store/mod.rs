//! The project's one SQLite file: schema migrations, episode results and their single writer
//! (the models' response cache lives in the same file).

pub mod migrate;
pub mod results;
pub mod writer;
