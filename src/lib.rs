//! infoseeker: LLM agents that seek information before they plan, the benchmark they are
//! measured on, the models they call, the playground that shows them and the evaluator.
pub mod agent;
pub mod bayes;
pub mod bench;
pub mod cli;
pub mod env;
pub mod llm;
pub mod paths;
pub mod prompt;
pub mod serve;
pub mod store;
pub mod text;
pub mod trace;
pub mod tui;
