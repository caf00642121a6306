//! `infoseeker bench`: a batch run of tasks × instances × agents × models × repeats into the
//! store, resumable, sharded, concurrent, with a progress bar and graceful Ctrl-C.

use super::run_cmd::{AgentSwitches, BudgetArgs, load_prompts};
use crate::agent::{AgentConfig, AgentKind};
use crate::bench::exec::{EpisodeSetup, standard};
use crate::bench::matrix::{
    GenerationKey, Matrix, Shard, parse_instances, parse_tasks, prompts_hash,
};
use crate::bench::{BenchOptions, run_bench};
use crate::env::SUITE;
use crate::llm::options::ModelOptions;
use crate::store::results::RunInfo;
use anyhow::Context;
use clap::Args;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// `all`, families (`arm,nav`) or configurations (`arm/perturbed,paint/basic`).
    #[arg(long, default_value = "all")]
    pub tasks: String,
    /// Agents, comma-separated; `+switch` adds a switch to one agent only, e.g.
    /// `infoseeker,infoseeker+no-seek,react+uncertain-prompt`.
    #[arg(long, value_delimiter = ',', required = true)]
    pub agents: Vec<String>,
    #[command(flatten)]
    pub model: ModelOptions,
    /// Instance indices: `0-49`, `0-9,20`.
    #[arg(long, default_value = "0-49")]
    pub instances: String,
    /// Runs per episode, each with its own seed (`--seed` + repeat, or the repeat number).
    #[arg(long, default_value_t = 1)]
    pub repeats: u32,
    /// Episodes running at once.
    #[arg(long, default_value_t = 8)]
    pub concurrency: usize,
    /// The store file (SQLite). Rerunning the same command with it skips finished episodes.
    #[arg(long, default_value = "infoseeker.db")]
    pub db: PathBuf,
    /// Run only shard i of n (0-based), e.g. `--shard $SLURM_ARRAY_TASK_ID/8`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Directory of the episodes' traces (default: beside the store, `<db name>-traces`).
    #[arg(long)]
    pub traces: Option<PathBuf>,
    /// Write no traces.
    #[arg(long, conflicts_with = "traces")]
    pub no_traces: bool,
    /// Skip the ideal observer (no bits per step, no failure categories; much less CPU).
    #[arg(long)]
    pub no_observer: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub budget: BudgetArgs,
    #[command(flatten)]
    pub switches: AgentSwitches,
    /// A directory of prompt overrides (`<agent>/<name>.txt`).
    #[arg(long)]
    pub prompts: Option<PathBuf>,
}

/// Parses `agent[+switch...]`; the command-line switches apply where they mean something.
fn agent_spec(text: &str, shared: &AgentConfig) -> anyhow::Result<(AgentKind, AgentConfig)> {
    let mut parts = text.split('+').map(str::trim);
    let kind: AgentKind = parts.next().unwrap_or_default().parse()?;
    let mut cfg = AgentConfig::default();
    if kind == AgentKind::Infoseeker {
        cfg.no_seek = shared.no_seek;
        cfg.no_extract = shared.no_extract;
        cfg.keep_insights = shared.keep_insights;
    }
    if kind.is_baseline() {
        cfg.uncertain_prompt = shared.uncertain_prompt;
    }
    if kind == AgentKind::Scripted {
        cfg.script = shared.script.clone();
        anyhow::ensure!(
            !cfg.script.is_empty(),
            "the scripted agent needs --script 'action; action; ...' or --script @FILE"
        );
    }
    for switch in parts {
        match (switch.replace('_', "-").as_str(), kind) {
            ("no-seek", AgentKind::Infoseeker) => cfg.no_seek = true,
            ("no-extract", AgentKind::Infoseeker) => cfg.no_extract = true,
            ("keep-insights", AgentKind::Infoseeker) => cfg.keep_insights = true,
            ("uncertain-prompt", k) if k.is_baseline() => cfg.uncertain_prompt = true,
            (s, k) => anyhow::bail!("the switch '{s}' does not apply to the agent {k}"),
        }
    }
    anyhow::ensure!(
        kind != AgentKind::Human,
        "the human agent cannot run in a batch; use `infoseeker play` or `infoseeker run`"
    );
    Ok((kind, cfg))
}

/// The traces directory beside the store: `results.db` → `results-traces`.
fn default_traces(db: &Path) -> PathBuf {
    let stem = db
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "infoseeker".to_string());
    db.with_file_name(format!("{stem}-traces"))
}

fn command_line() -> String {
    std::env::args()
        .map(|a| {
            if a.is_empty() || a.contains(|c: char| c.is_whitespace() || "'\"$;&|".contains(c)) {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let shared = args.switches.config()?;
    let mut agents = Vec::new();
    for a in &args.agents {
        let spec = agent_spec(a, &shared)?;
        if !agents.contains(&spec) {
            agents.push(spec);
        }
    }
    let needs_model = agents.iter().any(|(k, _)| k.needs_model());
    let mut models: Vec<String> = args
        .model
        .model
        .as_deref()
        .unwrap_or_default()
        .split(',')
        .map(str::trim)
        .filter(|m| !m.is_empty())
        .map(str::to_string)
        .collect();
    if needs_model && models.is_empty() {
        // No --model: the embedded model, as for `run` and the playground.
        models.push(args.model.spec().to_string());
    }
    let limits = args.budget.limits()?;
    let prompts = load_prompts(args.prompts.as_ref())?;
    let matrix = Matrix {
        suite: SUITE.to_string(),
        tasks: parse_tasks(&args.tasks)?,
        instances: parse_instances(&args.instances)?,
        agents,
        models: if needs_model { models } else { Vec::new() },
        repeats: args.repeats.max(1),
        base_seed: args.model.seed,
        max_steps: limits.max_steps,
        max_attempts: limits.max_attempts,
        wall_clock_ms: limits.wall_clock.map(|d| d.as_millis() as u64),
        generation: GenerationKey {
            temperature: args.model.temperature,
            max_tokens: args.model.max_tokens,
            structured: needs_model && args.model.wants_structured(),
        },
        prompts: prompts_hash(&prompts),
    };
    let mut episodes = matrix.episodes();
    if let Some(shard) = args.shard {
        episodes.retain(|k| shard.contains(k));
    }
    let traces = if args.no_traces {
        None
    } else {
        Some(
            args.traces
                .clone()
                .unwrap_or_else(|| default_traces(&args.db)),
        )
    };
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    runtime.block_on(async move {
        // One backend per model spec, shared by all its episodes (and so its rate limits).
        let mut backends = BTreeMap::new();
        for m in &matrix.models {
            let opts = ModelOptions {
                model: Some(m.clone()),
                // The response cache shares the results file unless told otherwise.
                cache_db: args.model.cache_db.clone().or_else(|| Some(args.db.clone())),
                ..args.model.clone()
            };
            let llm = opts
                .build()
                .with_context(|| format!("cannot set up the model {m}"))?;
            backends.insert(m.clone(), llm);
        }
        let exec = standard(Arc::new(EpisodeSetup {
            models: backends,
            prompts,
            observer: !args.no_observer,
        }));
        let conn = crate::store::migrate::open(&args.db)?;
        let (tx, rx) = tokio::sync::watch::channel(0u32);
        // Watched from here on, before any episode starts: a Ctrl-C is never missed, nor one
        // that comes while the first is being handled.
        #[cfg(unix)]
        let mut interrupt = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::interrupt())
            .context("cannot watch for Ctrl-C")?;
        tokio::spawn(async move {
            let mut n = 0;
            loop {
                #[cfg(unix)]
                let got = interrupt.recv().await.is_some();
                #[cfg(not(unix))]
                let got = tokio::signal::ctrl_c().await.is_ok();
                if !got {
                    break;
                }
                n += 1;
                if tx.send(n).is_err() {
                    break;
                }
            }
        });
        let opts = BenchOptions {
            concurrency: args.concurrency,
            traces,
            progress: !args.quiet,
            run: RunInfo {
                created: crate::agent::runner::now_rfc3339(),
                command_line: command_line(),
                suite: SUITE.to_string(),
                program_version: env!("CARGO_PKG_VERSION").to_string(),
                shard: args.shard.map(|s| s.to_string()),
            },
        };
        let out = run_bench(conn, episodes, exec, opts, rx).await?;
        println!(
            "{} episodes planned{}: {} already finished, {} finished now ({} successes), {} model errors, {} errors, {} abandoned, {} not started; {} tokens in, {} out{}; store {}",
            out.planned,
            args.shard.map(|s| format!(" in shard {s}")).unwrap_or_default(),
            out.skipped,
            out.finished,
            out.successes,
            out.model_errors,
            out.errors,
            out.abandoned,
            out.not_started,
            out.tokens_in,
            out.tokens_out,
            if out.cost_usd > 0.0 { format!(", ${:.4}", out.cost_usd) } else { String::new() },
            args.db.display()
        );
        if out.complete() {
            Ok(ExitCode::SUCCESS)
        } else {
            eprintln!("Not every episode finished; rerun the same command to continue.");
            Ok(ExitCode::FAILURE)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agent_specs_take_their_own_switches_only() {
        let shared = AgentConfig {
            uncertain_prompt: true,
            no_seek: true,
            ..AgentConfig::default()
        };
        let (k, c) = agent_spec("bayes", &shared).unwrap();
        assert_eq!((k, c), (AgentKind::Bayes, AgentConfig::default()));
        let (_, c) = agent_spec("react", &shared).unwrap();
        assert!(c.uncertain_prompt && !c.no_seek);
        let (_, c) = agent_spec("infoseeker+no-extract", &AgentConfig::default()).unwrap();
        assert!(c.no_extract && !c.no_seek);
        assert!(agent_spec("bayes+no-seek", &shared).is_err());
        assert!(agent_spec("scripted", &shared).is_err());
        assert!(agent_spec("human", &shared).is_err());
        assert_eq!(
            default_traces(Path::new("out/results.db")),
            PathBuf::from("out/results-traces")
        );
    }
}
