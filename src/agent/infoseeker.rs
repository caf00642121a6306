//! InfoSeeker, the paper's Algorithm 1, line by line: per attempt seek, execute, extract,
//! plan, reset the history, execute. `vanilla` and `icl` are the same loop without seeking and
//! extraction, with their own planning prompt.

use super::AgentConfig;
use super::ctx::{Ctx, Exchange, OnFailure, Stop};
use super::history::{family_suffix, render, shown_examples};
use super::plan::{parse_seek, parse_task, seek_schema, task_schema};
use crate::trace::{NoteKind, Phase};

/// Which planning prompt the loop uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanPrompt {
    InfoSeeker,
    Vanilla,
    Icl,
}

impl PlanPrompt {
    fn key(self) -> &'static str {
        match self {
            PlanPrompt::InfoSeeker | PlanPrompt::Vanilla => "Solution Plan",
            PlanPrompt::Icl => "Full Plan",
        }
    }
}

pub async fn run(ctx: &mut Ctx, cfg: &AgentConfig) -> Result<(), Stop> {
    run_planner(ctx, cfg, PlanPrompt::InfoSeeker).await
}

/// Algorithm 1. `H` is `history`; the step count K and the budgets live in the Ctx.
pub async fn run_planner(ctx: &mut Ctx, cfg: &AgentConfig, which: PlanPrompt) -> Result<(), Stop> {
    let mut history: Vec<Exchange> = Vec::new();
    let mut kept_insights: Vec<String> = Vec::new();
    loop {
        let attempt = ctx.begin_attempt()?;

        // A_s = f(p_s, l, H); execute; H ← H ∪ {(a, e(a))}; K ← K + |A_s|
        if !cfg.no_seek {
            let first = attempt == 1 && history.is_empty();
            history.extend(seek(ctx, first, &history).await?);
        }

        // I = f(p_e, l, H)
        let mut insights = String::new();
        if !cfg.no_extract && !history.is_empty() {
            insights = extract(ctx, &history).await?;
        }
        if cfg.keep_insights && !insights.is_empty() {
            kept_insights.push(insights.clone());
            insights = kept_insights.join("\n\n");
        }

        // A_t = f(p_t, l, H, I)
        let text = plan(ctx, which, &history, &insights).await?;

        // H ← {}
        history.clear();

        // Execute A_t; H ← H ∪ {(a, e(a))}; K ← K + |A_t|. Success ends the episode via `?`.
        match parse_task(&text, which.key()) {
            Ok(plan) => {
                ctx.note(Phase::Plan, NoteKind::Reasoning, plan.reasoning.clone())?;
                ctx.note(Phase::Plan, NoteKind::Plan, plan.actions.join("\n"))?;
                let done = ctx
                    .execute(Phase::Plan, &plan.actions, OnFailure::Stop)
                    .await?;
                history.extend(done.exchanges);
            }
            Err(e) => ctx.note(Phase::Plan, NoteKind::ParseError, format!("{e}\n{text}"))?,
        }

        // K ≥ K_max
        if ctx.steps_left() == 0 {
            return Err(Stop::StepBudget);
        }
    }
}

/// The information-seeking plan, asked for and executed through failures (they are
/// informative); returns what its actions got.
async fn seek(ctx: &mut Ctx, first: bool, history: &[Exchange]) -> Result<Vec<Exchange>, Stop> {
    let prompt = if first {
        ctx.prompt("infoseeker/seek_first", &[])?
    } else {
        ctx.prompt("infoseeker/seek_again", &[("history", &render(history))])?
    };
    let schema = seek_schema(&ctx.brief().action_pattern);
    let text = ctx.llm(Phase::Seek, prompt, Some(schema)).await?;
    let mut seen = Vec::new();
    match parse_seek(&text) {
        Ok(plan) => {
            ctx.note(Phase::Seek, NoteKind::Reasoning, plan.reasoning.clone())?;
            for step in &plan.steps {
                ctx.note(Phase::Seek, NoteKind::StepGoal, step.goal.clone())?;
                let done = ctx
                    .execute(Phase::Seek, &step.actions, OnFailure::Continue)
                    .await?;
                seen.extend(done.exchanges);
                if done.ended {
                    break;
                }
            }
        }
        Err(e) => ctx.note(Phase::Seek, NoteKind::ParseError, format!("{e}\n{text}"))?,
    }
    Ok(seen)
}

/// The insights the model draws from the history (plain text).
async fn extract(ctx: &mut Ctx, history: &[Exchange]) -> Result<String, Stop> {
    let prompt = ctx.prompt("infoseeker/extract", &[("history", &render(history))])?;
    let insights = ctx
        .llm(Phase::Extract, prompt, None)
        .await?
        .trim()
        .to_string();
    ctx.note(Phase::Extract, NoteKind::Insights, insights.clone())?;
    Ok(insights)
}

/// The task plan's model answer, from the planning prompt `which` uses.
async fn plan(
    ctx: &mut Ctx,
    which: PlanPrompt,
    history: &[Exchange],
    insights: &str,
) -> Result<String, Stop> {
    let h = render(history);
    let prompt = match which {
        PlanPrompt::InfoSeeker => {
            let info = if insights.is_empty() {
                "No information has been extracted yet."
            } else {
                insights
            };
            ctx.prompt("infoseeker/plan", &[("history", &h), ("insights", info)])?
        }
        PlanPrompt::Vanilla => ctx.prompt("vanilla/plan", &[("history", &h)])?,
        PlanPrompt::Icl => {
            let demos = if ctx.task().bridged().is_some() {
                shown_examples(ctx, Phase::Plan)?
            } else {
                ctx.prompt_text(&format!("icl/demos_{}", family_suffix(ctx.task())))?
            };
            ctx.prompt("icl/plan", &[("history", &h), ("demonstrations", &demos)])?
        }
    };
    let schema = task_schema(which.key(), &ctx.brief().action_pattern);
    ctx.llm(Phase::Plan, prompt, Some(schema)).await
}
