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

use clap::parser::ValueSource;
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use std::ffi::OsString;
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
    /// A bridge file to register environments from (default: bridges.toml in the user's
    /// configuration directory, when it exists).
    #[arg(long, global = true, value_name = "FILE")]
    pub bridges: Option<std::path::PathBuf>,
    /// With no subcommand, the playground's options (`infoseeker --task nav/basic`).
    #[command(flatten)]
    pub play: play::PlayArgs,
}

impl Cli {
    /// Parses a command line: `--bridges FILE` before or after the subcommand, the
    /// playground's options at the top level only without a subcommand. (clap's
    /// `args_conflicts_with_subcommands` would refuse the subcommand after any option, the
    /// global `--bridges` among them.)
    pub fn parse_args<I, T>(args: I) -> Result<Cli, clap::Error>
    where
        I: IntoIterator<Item = T>,
        T: Into<OsString> + Clone,
    {
        let mut cmd = Cli::command();
        let m = cmd.try_get_matches_from_mut(args)?;
        if let Some((name, _)) = m.subcommand() {
            let given = m.ids().map(|id| id.as_str()).find(|id| {
                *id != "bridges" && m.value_source(id) == Some(ValueSource::CommandLine)
            });
            if let Some(id) = given {
                let flag = cmd
                    .get_arguments()
                    .find(|a| a.get_id() == id)
                    .and_then(|a| a.get_long())
                    .unwrap_or(id)
                    .to_string();
                return Err(cmd.error(
                    clap::error::ErrorKind::ArgumentConflict,
                    format!(
                        "--{flag} is the playground's option: give it after `play` \
                         (`infoseeker play --{flag} ...`) or with no subcommand, not before `{name}`"
                    ),
                ));
            }
        }
        Cli::from_arg_matches(&m)
    }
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
