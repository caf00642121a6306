//! The command line of SPEC §7: argument types and dispatch to one file per subcommand.

pub mod env_cmd;
pub mod list;
pub mod model_cmd;

use clap::{Args, Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "infoseeker",
    version,
    about = "LLM agents that seek information before they plan: benchmark, agents, playground, evaluator"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Play one task in line mode: actions on stdin, answers on stdout.
    Env(env_cmd::EnvArgs),
    /// List tasks, agents or models.
    List(ListArgs),
    /// Manage the embedded model (`model fetch`).
    Model(model_cmd::ModelArgs),
}

#[derive(Debug, Args)]
pub struct ListArgs {
    /// What to list: tasks, agents or models.
    pub what: list::Listing,
    /// For models: send a one-token request to each and report latency or the error.
    #[arg(long)]
    pub check: bool,
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Some(Command::Env(a)) => env_cmd::run(a),
        Some(Command::List(a)) => list::run(a),
        Some(Command::Model(a)) => model_cmd::run(a),
        None => {
            // The playground is not built yet: line mode on the default task is the main job.
            env_cmd::run(env_cmd::EnvArgs::default_task())
        }
    }
}
