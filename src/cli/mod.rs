//! The command line: argument types and dispatch to one file per subcommand.

pub mod ask;
pub mod bench_cmd;
pub mod bridges;
pub mod env_cmd;
pub mod list;
pub mod list_models;
pub mod model_cmd;
pub mod play;
pub mod reference_cmd;
pub mod report_cmd;
pub mod run_cmd;
pub mod serve_cmd;

use clap::{Args, Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "infoseeker",
    version,
    about = "LLM agents that seek information before they plan: benchmark, agents, playground, evaluator",
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// A bridge file to register environments from (default: bridges.toml in the user's
    /// configuration directory, when it exists).
    #[arg(long, global = true, value_name = "FILE")]
    pub bridges: Option<std::path::PathBuf>,
    /// With no subcommand, the playground's options (`infoseeker --task nav/basic`).
    #[command(flatten)]
    pub play: play::PlayArgs,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Play one task in line mode: actions on stdin, answers on stdout.
    Env(env_cmd::EnvArgs),
    /// Run one episode of one agent.
    Run(run_cmd::RunArgs),
    /// The reference agent's steps and bits per configuration (a Markdown table).
    Reference(reference_cmd::ReferenceArgs),
    /// List tasks, agents or models.
    List(ListArgs),
    /// Run many episodes into the results store (resumable, sharded, concurrent).
    Bench(bench_cmd::BenchArgs),
    /// Tables and curves from one or more results stores.
    Report(report_cmd::ReportArgs),
    /// Send one request to a model and print its answer: the quickest test of a backend.
    Ask(ask::AskArgs),
    /// The playground: watch, step, fork and edit an episode, or play it by hand.
    Play(play::PlayArgs),
    /// Manage the embedded model (`model fetch`).
    Model(model_cmd::ModelArgs),
    /// A classroom over SSH: a playground for every student, the presenter's to watch.
    Serve(serve_cmd::ServeArgs),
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
    bridges::register(cli.bridges.as_deref())?;
    match cli.command {
        Some(Command::Env(a)) => env_cmd::run(a),
        Some(Command::Run(a)) => run_cmd::run(a),
        Some(Command::Reference(a)) => reference_cmd::run(a),
        Some(Command::List(a)) => list::run(a),
        Some(Command::Bench(a)) => bench_cmd::run(a),
        Some(Command::Report(a)) => report_cmd::run(a),
        Some(Command::Ask(a)) => ask::run(a),
        Some(Command::Play(a)) => play::run(a),
        Some(Command::Model(a)) => model_cmd::run(a),
        Some(Command::Serve(a)) => serve_cmd::run(a),
        None => play::run(cli.play),
    }
}
