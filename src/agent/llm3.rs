//! LLM3: full JSON plans (`Reasoning`, `Full Plan`) refined from the last five traces of plans
//! with their motion feedback. The environment is reset before every attempt after the first
//! (LLM3 resets its simulator every round); a rollout stops at its first failure.

use super::ctx::{Ctx, OnFailure, Stop};
use super::plan::{parse_task, task_schema};
use crate::trace::{NoteKind, Phase};
use std::collections::VecDeque;

/// How a new plan relates to the last one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// Correct the last plan incrementally, keeping its successful prefix.
    Backtrack,
    /// Discard earlier plans and plan from scratch.
    Scratch,
}

/// Traces kept for the prompt, as in the original code.
pub const KEPT_TRACES: usize = 5;

fn render_traces(traces: &VecDeque<String>) -> String {
    if traces.is_empty() {
        return "No previous plan.".to_string();
    }
    traces
        .iter()
        .enumerate()
        .map(|(i, t)| format!("Trace {}:\n{t}", i + 1))
        .collect::<Vec<_>>()
        .join("\n")
}

pub async fn run(ctx: &mut Ctx, variant: Variant) -> Result<(), Stop> {
    let template = match variant {
        Variant::Backtrack => "llm3/backtrack",
        Variant::Scratch => "llm3/scratch",
    };
    let mut traces: VecDeque<String> = VecDeque::new();
    loop {
        let attempt = ctx.begin_attempt()?;
        if attempt > 1 {
            ctx.reset_env()?;
        }
        let t = render_traces(&traces);
        let prompt = ctx.prompt(template, &[("traces", &t)])?;
        let schema = task_schema("Full Plan", &ctx.brief().action_pattern);
        let text = ctx.llm(Phase::Plan, prompt, Some(schema)).await?;
        let trace = match parse_task(&text, "Full Plan") {
            Ok(plan) => {
                ctx.note(Phase::Plan, NoteKind::Reasoning, plan.reasoning.clone())?;
                ctx.note(Phase::Plan, NoteKind::Plan, plan.actions.join("\n"))?;
                let done = ctx
                    .execute(Phase::Plan, &plan.actions, OnFailure::Stop)
                    .await?;
                let mut lines = Vec::new();
                for (i, a) in plan.actions.iter().enumerate() {
                    match done.exchanges.get(i) {
                        Some(ex) => lines.push(format!("  {a} -> {}", ex.observation)),
                        None => lines.push(format!("  {a} -> not executed")),
                    }
                }
                if !done.stopped_early {
                    lines.push("  (the plan ended without reaching the goal)".to_string());
                }
                lines.join("\n")
            }
            Err(e) => {
                ctx.note(Phase::Plan, NoteKind::ParseError, format!("{e}\n{text}"))?;
                format!("  (the plan could not be read: {e})")
            }
        };
        traces.push_back(trace);
        while traces.len() > KEPT_TRACES {
            traces.pop_front();
        }
        if ctx.steps_left() == 0 {
            return Err(Stop::StepBudget);
        }
    }
}
