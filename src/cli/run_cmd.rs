//! `infoseeker run`: one episode of one agent, with a readable transcript (or JSON lines) on
//! stdout and, optionally, its trace file.

use crate::agent::control::Update;
use crate::agent::ctx::Generation;
use crate::agent::{AgentConfig, AgentKind, EpisodeSpec, Limits, run_episode};
use crate::env::TaskId;
use crate::prompt::PromptSet;
use crate::trace::{Event, Marks, NoteKind, headline};
use anyhow::Context;
use clap::Args;
use serde_json::json;
use std::io::BufRead;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Task id (see `infoseeker list tasks`).
    #[arg(long)]
    pub task: String,
    /// Instance index, 0 to 49.
    #[arg(long, default_value_t = 0)]
    pub instance: usize,
    /// Agent (see `infoseeker list agents`).
    #[arg(long, default_value = "infoseeker")]
    pub agent: String,
    #[command(flatten)]
    pub model: crate::llm::options::ModelOptions,
    /// Write the episode's trace (JSONL) here.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Print every event as a JSON line, ending with the summary line.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub budget: BudgetArgs,
    #[command(flatten)]
    pub switches: AgentSwitches,
    /// A directory of prompt overrides (`<agent>/<name>.txt`).
    #[arg(long)]
    pub prompts: Option<PathBuf>,
}

/// Budgets of an episode (SPEC §4 defaults).
#[derive(Debug, Clone, Args)]
pub struct BudgetArgs {
    /// K_max: interaction steps over the episode.
    #[arg(long, default_value_t = 100)]
    pub max_steps: u32,
    /// N_max: planning attempts.
    #[arg(long, default_value_t = 20)]
    pub max_attempts: u32,
    /// A wall-clock budget per episode, in seconds.
    #[arg(long)]
    pub wall_clock: Option<f64>,
}

impl BudgetArgs {
    pub fn limits(&self) -> anyhow::Result<Limits> {
        let wall_clock = match self.wall_clock {
            Some(s) if s.is_finite() && s > 0.0 => {
                Some(Duration::try_from_secs_f64(s).map_err(|_| {
                    anyhow::anyhow!("--wall-clock {s} is longer than a clock holds")
                })?)
            }
            Some(s) => anyhow::bail!("--wall-clock must be a positive number of seconds, not {s}"),
            None => None,
        };
        Ok(Limits {
            max_steps: self.max_steps,
            max_attempts: self.max_attempts,
            max_llm_calls: None,
            wall_clock,
        })
    }
}

/// The agents' switches.
#[derive(Debug, Clone, Default, Args)]
pub struct AgentSwitches {
    /// InfoSeeker without information seeking (ablation).
    #[arg(long)]
    pub no_seek: bool,
    /// InfoSeeker without insight extraction (ablation).
    #[arg(long)]
    pub no_extract: bool,
    /// InfoSeeker keeps insights across attempts (an extension).
    #[arg(long)]
    pub keep_insights: bool,
    /// Baselines: add the sentence about possible misunderstandings to the prompt.
    #[arg(long)]
    pub uncertain_prompt: bool,
    /// The scripted agent's actions, separated by `;` (or a file with one per line: @FILE).
    #[arg(long)]
    pub script: Option<String>,
}

impl AgentSwitches {
    pub fn config(&self) -> anyhow::Result<AgentConfig> {
        let script = match &self.script {
            None => Vec::new(),
            Some(s) if s.starts_with('@') => std::fs::read_to_string(&s[1..])
                .with_context(|| format!("cannot read the script file {}", &s[1..]))?
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .map(str::to_string)
                .collect(),
            Some(s) => s
                .split(';')
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .map(str::to_string)
                .collect(),
        };
        Ok(AgentConfig {
            no_seek: self.no_seek,
            no_extract: self.no_extract,
            keep_insights: self.keep_insights,
            uncertain_prompt: self.uncertain_prompt,
            script,
        })
    }
}

/// Built-in prompts with the user's overrides from `dir`.
pub fn load_prompts(dir: Option<&PathBuf>) -> anyhow::Result<PromptSet> {
    let mut set = PromptSet::builtin();
    if let Some(d) = dir {
        set.overlay_dir(d)?;
    }
    Ok(set)
}

fn print_update(u: &Update, json: bool) {
    let Update::Event { event, .. } = u else {
        return;
    };
    if json {
        // JSON escapes every control character: the line stays exact.
        if !matches!(event, Event::Summary(_))
            && let Ok(s) = serde_json::to_string(event)
        {
            println!("{s}");
        }
        return;
    }
    match event {
        // The plan's actions follow, one line each; the summary ends the transcript below.
        // A bridge's state is the playground's drawing (and its hidden truth): not printed.
        Event::Note {
            kind: NoteKind::Plan | NoteKind::EnvState,
            ..
        }
        | Event::Summary(_) => {}
        Event::Attempt { .. } => println!("\n{}", headline(event, Marks::UNICODE)),
        _ => println!("{}", headline(event, Marks::UNICODE)),
    }
}

pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let task: TaskId = args.task.parse()?;
    let agent: AgentKind = args.agent.parse()?;
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    runtime.block_on(async move {
        let mut spec = EpisodeSpec::new(task, args.instance, agent);
        spec.config = args.switches.config()?;
        if agent == AgentKind::Scripted && spec.config.script.is_empty() {
            anyhow::bail!("the scripted agent needs --script 'action; action; ...' or --script @FILE");
        }
        spec.limits = args.budget.limits()?;
        spec.prompts = load_prompts(args.prompts.as_ref())?;
        spec.trace_path = args.trace.clone();
        // Temperature and token limits are filled in by the model wrapper; the seed is also
        // the episode's (its trace header and its identity to the response cache).
        spec.generation = Generation {
            structured: args.model.wants_structured(),
            seed: args.model.seed,
            ..Generation::default()
        };
        if agent.needs_model() {
            spec.llm = Some(args.model.build()?);
        }
        spec.observer = crate::bayes::observer::for_task(task, args.instance);
        if agent == AgentKind::Human {
            let (tx, rx) = tokio::sync::mpsc::channel::<String>(16);
            std::thread::spawn(move || {
                for line in std::io::stdin().lock().lines() {
                    let Ok(line) = line else { break };
                    if tx.blocking_send(line).is_err() {
                        break;
                    }
                }
            });
            spec.human = Some(rx);
        }
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
        spec.updates = Some(tx);
        let json = args.json;
        let printer = tokio::spawn(async move {
            while let Some(u) = rx.recv().await {
                print_update(&u, json);
            }
        });
        let result = run_episode(spec).await;
        let _ = printer.await;
        let result = result?;
        let s = &result.summary;
        if json {
            let line = json!({
                "success": s.success, "steps": s.steps, "attempts": s.attempts,
                "llm_calls": s.llm_calls, "tokens_in": s.tokens_in, "tokens_out": s.tokens_out,
                "tokens_estimated": s.tokens_estimated,
                "wall_ms": s.wall_ms, "stop": s.stop, "cost_usd": s.cost_usd,
                "success_phase": s.success_phase, "bits_per_step": s.bits_per_step,
                "failure": s.failure,
            });
            println!("{line}");
        } else {
            println!(
                "\n{} after {} steps, {} attempts, {} model calls ({}{} tokens in, {} out{}), {:.1} s{}",
                if s.success { "Success" } else { "Failure" },
                s.steps,
                s.attempts,
                s.llm_calls,
                if s.tokens_estimated { "~" } else { "" },
                s.tokens_in,
                s.tokens_out,
                if s.tokens_estimated {
                    ", estimated: the server reported no usage"
                } else {
                    ""
                },
                s.wall_ms as f64 / 1000.0,
                match (&s.failure, s.success_phase) {
                    (Some(f), _) => format!(" — {f} failure"),
                    (None, Some(p)) => format!(" — {}", p.describe()),
                    (None, None) => String::new(),
                }
            );
            if let Some(p) = &result.trace_path {
                println!("Trace: {}", p.display());
            }
        }
        Ok(ExitCode::SUCCESS)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_clock_beyond_a_duration_is_an_error_not_a_panic() {
        // Found by reading what the fuzz harness found in Retry-After: the same conversion.
        let budget = |s: f64| BudgetArgs {
            max_steps: 1,
            max_attempts: 1,
            wall_clock: Some(s),
        };
        assert!(budget(1e300).limits().is_err());
        assert!(budget(-1.0).limits().is_err());
        assert_eq!(
            budget(2.5).limits().unwrap().wall_clock,
            Some(Duration::from_millis(2500))
        );
    }
}
