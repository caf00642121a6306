//! Agents as plain async functions over one [`Ctx`], and the runner that builds the Ctx for an
//! episode, runs an agent in it and writes the summary.

pub mod control;
pub mod ctx;
pub mod plan;
pub mod runner;
pub mod sandbox;

mod adaplanner;
mod bayes;
#[cfg(test)]
mod examples_check;
mod history;
mod human;
mod infoseeker;
mod llm3;
mod react;
mod replay;
mod scripted;

pub use control::{Control, Granularity, Update};
pub use ctx::{Brief, Ctx, Exchange, Executed, Limits, OnFailure, Stop};
pub use runner::{EpisodeResult, EpisodeSpec, run_episode};

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

/// The agents of the benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AgentKind {
    Infoseeker,
    React,
    Adaplanner,
    Llm3Backtrack,
    Llm3Scratch,
    Vanilla,
    Icl,
    Bayes,
    Human,
    Scripted,
}

impl AgentKind {
    pub const ALL: [AgentKind; 10] = [
        AgentKind::Infoseeker,
        AgentKind::React,
        AgentKind::Adaplanner,
        AgentKind::Llm3Backtrack,
        AgentKind::Llm3Scratch,
        AgentKind::Vanilla,
        AgentKind::Icl,
        AgentKind::Bayes,
        AgentKind::Human,
        AgentKind::Scripted,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            AgentKind::Infoseeker => "infoseeker",
            AgentKind::React => "react",
            AgentKind::Adaplanner => "adaplanner",
            AgentKind::Llm3Backtrack => "llm3-backtrack",
            AgentKind::Llm3Scratch => "llm3-scratch",
            AgentKind::Vanilla => "vanilla",
            AgentKind::Icl => "icl",
            AgentKind::Bayes => "bayes",
            AgentKind::Human => "human",
            AgentKind::Scripted => "scripted",
        }
    }

    /// One line for `list agents` and the playground's picker.
    pub fn describe(self) -> &'static str {
        match self {
            AgentKind::Infoseeker => {
                "seeks information, extracts insights, then plans (the paper's Algorithm 1)"
            }
            AgentKind::React => "one action per model call, interleaved with thoughts (few-shot)",
            AgentKind::Adaplanner => {
                "writes Python with assertions, refined from the failing step (few-shot)"
            }
            AgentKind::Llm3Backtrack => {
                "full JSON plans refined from the last 5 traces, keeping the good prefix"
            }
            AgentKind::Llm3Scratch => {
                "full JSON plans from the last 5 traces, replanned from scratch"
            }
            AgentKind::Vanilla => "plans, executes, replans from the last attempt's history",
            AgentKind::Icl => "the vanilla planner shown successful seeking demonstrations",
            AgentKind::Bayes => {
                "the reference: explicit Bayesian belief, no model (built-in tasks only: a \
                 bridged task has no hypotheses, nor an ideal observer)"
            }
            AgentKind::Human => "you type the actions",
            AgentKind::Scripted => "plays a fixed list of actions",
        }
    }

    /// Whether the agent calls a model.
    pub fn needs_model(self) -> bool {
        !matches!(
            self,
            AgentKind::Bayes | AgentKind::Human | AgentKind::Scripted
        )
    }

    /// Whether `--uncertain-prompt` applies (the baselines).
    pub fn is_baseline(self) -> bool {
        matches!(
            self,
            AgentKind::React
                | AgentKind::Adaplanner
                | AgentKind::Llm3Backtrack
                | AgentKind::Llm3Scratch
                | AgentKind::Vanilla
                | AgentKind::Icl
        )
    }
}

impl fmt::Display for AgentKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("unknown agent '{0}'; the agents are: {all}", all = AgentKind::ALL.map(AgentKind::as_str).join(", "))]
pub struct UnknownAgent(pub String);

impl FromStr for AgentKind {
    type Err = UnknownAgent;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let w = s.trim().to_ascii_lowercase();
        AgentKind::ALL
            .into_iter()
            .find(|a| a.as_str() == w)
            .ok_or_else(|| UnknownAgent(s.to_string()))
    }
}

/// An agent and its switches.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct AgentConfig {
    /// InfoSeeker without the information-seeking phase.
    #[serde(default)]
    pub no_seek: bool,
    /// InfoSeeker without the extraction phase.
    #[serde(default)]
    pub no_extract: bool,
    /// Carry insights across attempts (an extension; off in the paper).
    #[serde(default)]
    pub keep_insights: bool,
    /// Add the uncertainty sentence to a baseline's prompt.
    #[serde(default)]
    pub uncertain_prompt: bool,
    /// The `scripted` agent's actions.
    #[serde(default)]
    pub script: Vec<String>,
}

impl AgentConfig {
    /// The switches that are on, for trace headers and result rows.
    pub fn as_map(&self) -> BTreeMap<String, serde_json::Value> {
        let mut m = BTreeMap::new();
        for (k, v) in [
            ("no_seek", self.no_seek),
            ("no_extract", self.no_extract),
            ("keep_insights", self.keep_insights),
            ("uncertain_prompt", self.uncertain_prompt),
        ] {
            if v {
                m.insert(k.to_string(), serde_json::Value::Bool(true));
            }
        }
        if !self.script.is_empty() {
            m.insert("script".to_string(), serde_json::json!(self.script));
        }
        m
    }
}

/// Dispatches to the agent's function.
pub(crate) async fn run_agent(
    kind: AgentKind,
    cfg: &AgentConfig,
    ctx: &mut Ctx,
) -> Result<(), Stop> {
    match kind {
        AgentKind::Infoseeker => infoseeker::run(ctx, cfg).await,
        AgentKind::Vanilla => {
            let vanilla = AgentConfig {
                no_seek: true,
                no_extract: true,
                ..cfg.clone()
            };
            infoseeker::run_planner(ctx, &vanilla, infoseeker::PlanPrompt::Vanilla).await
        }
        AgentKind::Icl => {
            let icl = AgentConfig {
                no_seek: true,
                no_extract: true,
                ..cfg.clone()
            };
            infoseeker::run_planner(ctx, &icl, infoseeker::PlanPrompt::Icl).await
        }
        AgentKind::React => react::run(ctx).await,
        AgentKind::Adaplanner => adaplanner::run(ctx).await,
        AgentKind::Llm3Backtrack => llm3::run(ctx, llm3::Variant::Backtrack).await,
        AgentKind::Llm3Scratch => llm3::run(ctx, llm3::Variant::Scratch).await,
        AgentKind::Bayes => bayes::run(ctx).await,
        AgentKind::Human => human::run(ctx).await,
        AgentKind::Scripted => scripted::run(ctx, cfg).await,
    }
}
