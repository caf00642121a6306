//! `infoseeker play` (and `infoseeker` alone): the playground, with its starting choices.

use crate::agent::{AgentConfig, AgentKind};
use crate::env::TaskId;
use crate::tui::app::Setup;
use crate::tui::{PlayOptions, run as run_tui};
use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Args)]
pub struct PlayArgs {
    /// Task id (see `infoseeker list tasks`).
    #[arg(long, default_value = "arm/perturbed")]
    pub task: String,
    /// Instance index, 0 to 49.
    #[arg(long, default_value_t = 0)]
    pub instance: usize,
    /// The agent that plays (see `infoseeker list agents`).
    #[arg(long, default_value = "infoseeker")]
    pub agent: String,
    /// The model for agents that need one (`none`, `human` for you answering, a model spec).
    #[arg(long)]
    pub model: Option<String>,
    /// A built-in theme (dark, light, high-contrast, mono) or a theme file.
    #[arg(long)]
    pub theme: Option<String>,
    /// Draw with ASCII only (automatic when the locale is not UTF-8).
    #[arg(long)]
    pub ascii: bool,
    /// Step through a recorded episode instead of running one.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Actions for the `scripted` agent, separated by `;`.
    #[arg(long)]
    pub script: Option<String>,
}

impl Default for PlayArgs {
    fn default() -> Self {
        PlayArgs {
            task: "arm/perturbed".to_string(),
            instance: 0,
            agent: "infoseeker".to_string(),
            model: None,
            theme: None,
            ascii: false,
            trace: None,
            script: None,
        }
    }
}

/// The model when none is given: the embedded one for agents that need a model.
fn default_model(agent: AgentKind) -> String {
    if agent.needs_model() {
        "local".to_string()
    } else {
        "none".to_string()
    }
}

/// The episode the arguments describe (checked: task, instance range, agent).
pub fn setup_of(args: &PlayArgs) -> anyhow::Result<Setup> {
    let task: TaskId = args.task.parse()?;
    if args.instance >= task.instances() {
        anyhow::bail!(
            "instance {} is out of range: instances are 0 to {}",
            args.instance,
            task.instances().saturating_sub(1)
        );
    }
    let agent: AgentKind = args.agent.parse()?;
    let config = AgentConfig {
        script: args
            .script
            .as_deref()
            .map(|s| {
                s.split(';')
                    .map(str::trim)
                    .filter(|a| !a.is_empty())
                    .map(str::to_string)
                    .collect()
            })
            .unwrap_or_default(),
        ..AgentConfig::default()
    };
    Ok(Setup {
        task,
        instance: args.instance,
        agent,
        model: args.model.clone().unwrap_or_else(|| default_model(agent)),
        config,
    })
}

pub fn run(args: PlayArgs) -> anyhow::Result<ExitCode> {
    let setup = setup_of(&args)?;
    run_tui(PlayOptions {
        setup,
        theme: args.theme,
        ascii: args.ascii,
        trace: args.trace,
    })
    .context("the playground stopped")?;
    Ok(ExitCode::SUCCESS)
}
