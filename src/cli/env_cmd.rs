//! `infoseeker env T --instance N [--json]`: line mode. Actions are read from stdin, one per
//! line; answers go to stdout, for a person (a prompt, step counts) or as JSON lines.

use crate::env::parse::{self, Meta};
use crate::env::{TaskId, World};
use anyhow::Context;
use clap::Args;
use serde_json::json;
use std::io::{BufRead, IsTerminal, Write};
use std::process::ExitCode;

#[derive(Debug, Args)]
pub struct EnvArgs {
    /// Task id (see `infoseeker list tasks`).
    pub task: String,
    /// Instance index, 0 to 49 (a bridged task: below its instance count).
    #[arg(long, short, default_value_t = 0)]
    pub instance: usize,
    /// One JSON object per line instead of text for a person.
    #[arg(long)]
    pub json: bool,
    /// Interaction steps allowed before the episode ends.
    #[arg(long, default_value_t = 100)]
    pub max_steps: u32,
}

impl EnvArgs {
    /// What `infoseeker` with no subcommand plays while the playground is not there.
    pub fn default_task() -> Self {
        EnvArgs {
            task: "arm/perturbed".to_string(),
            instance: 0,
            json: false,
            max_steps: 100,
        }
    }
}

pub fn run(args: EnvArgs) -> anyhow::Result<ExitCode> {
    let task: TaskId = args.task.parse()?;
    let mut env = World::open(task, args.instance, 0)?;
    let stdin = std::io::stdin();
    let interactive = !args.json && stdin.is_terminal();
    let mut out = std::io::stdout().lock();

    if args.json {
        let head = json!({
            "task": task.as_str(), "instance": args.instance, "suite": crate::env::SUITE,
            "goal": env.goal(), "domain": env.domain(), "observation": env.initial_observation(),
        });
        writeln!(out, "{head}")?;
    } else {
        writeln!(
            out,
            "{task}, instance {} (suite {})\n",
            args.instance,
            crate::env::SUITE
        )?;
        // A bridge's words are outside text: made inert before the terminal sees them.
        let clean = crate::text::sanitize;
        writeln!(out, "{}\n", clean(env.domain().trim_end()))?;
        writeln!(out, "Goal: {}\n", clean(&env.goal()))?;
        writeln!(out, "{}\n", clean(&env.initial_observation()))?;
        if interactive {
            writeln!(
                out,
                "Type an action and press Enter ('Help' lists them; Ctrl-D stops)."
            )?;
        }
    }

    let mut steps = 0u32;
    let mut reached = false;
    let mut lines = stdin.lock().lines();
    loop {
        if interactive {
            write!(out, "[{steps}/{}] > ", args.max_steps)?;
            out.flush()?;
        }
        let Some(line) = lines.next() else { break };
        let line = line.context("cannot read an action from standard input")?;
        let action = line.trim();
        if action.is_empty() {
            continue;
        }
        match parse::meta(action) {
            Some(Meta::End) => break,
            Some(Meta::Think) => {
                if args.json {
                    let line = json!({"step": steps, "action": action, "observation": parse::THINK_ANSWER,
                        "ok": true, "goal_reached": false, "done": false});
                    writeln!(out, "{line}")?;
                } else {
                    writeln!(out, "{}", parse::THINK_ANSWER)?;
                }
                continue;
            }
            None => {}
        }
        let stepped = match env.step(action) {
            Ok(s) => s,
            Err(e) => {
                if args.json {
                    writeln!(
                        out,
                        "{}",
                        json!({"step": steps, "action": action, "error": e.to_string()})
                    )?;
                }
                return Err(e.into());
            }
        };
        let outcome = stepped.outcome;
        steps += 1;
        reached = outcome.goal_reached;
        let done = reached || stepped.done || steps >= args.max_steps;
        if args.json {
            let line = json!({
                "step": steps, "action": action, "observation": outcome.observation,
                "ok": outcome.ok, "goal_reached": outcome.goal_reached, "done": done,
            });
            writeln!(out, "{line}")?;
        } else {
            // The answer may quote the typed action: made inert before the terminal sees it.
            writeln!(out, "{}", crate::text::sanitize(&outcome.observation))?;
        }
        if done {
            break;
        }
    }
    if !args.json {
        if reached {
            writeln!(out, "Goal reached in {steps} steps.")?;
        } else if steps >= args.max_steps {
            writeln!(
                out,
                "The step budget of {} is used up; goal not reached.",
                args.max_steps
            )?;
        } else {
            writeln!(out, "Stopped after {steps} steps; goal not reached.")?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
