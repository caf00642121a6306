//! The evaluator: the episode list of a batch run and its shards, the concurrent pool that runs
//! it into the store, the report (the paper's Table 1, success curves, terminal and SVG) and
//! the reference agent's figures per configuration.

pub mod chart;
pub mod exec;
pub mod matrix;
pub mod pool;
pub mod record;
pub mod reference;
pub mod report;
pub mod svg;
pub mod wilson;

pub use matrix::{EpisodeKey, Matrix, Shard};
pub use pool::{BenchOptions, BenchOutcome, Executor, run_bench};
