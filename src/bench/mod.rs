//! The evaluator: the episode list of a batch run and its shards, the concurrent pool that runs
//! it into the store, and the report (the paper's Table 1, success curves, terminal and SVG).

pub mod chart;
pub mod exec;
pub mod plan;
pub mod pool;
pub mod record;
pub mod report;
pub mod svg;
pub mod wilson;

pub use plan::{EpisodeKey, Matrix, Shard};
pub use pool::{BenchOptions, BenchOutcome, Executor, run_bench};
