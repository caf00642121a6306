//! InfoSeeker, the paper's Algorithm 1, line by line: per attempt seek, execute, extract,
//! plan, reset the history, execute. `vanilla` and `icl` are the same loop without seeking and
//! extraction, with their own planning prompt.

use super::AgentConfig;
use super::ctx::{Ctx, Exchange, OnFailure, Stop};
use super::history::{family_suffix, render};
use super::plan::{parse_seek, parse_task, seek_schema, task_schema};
use crate::env::grammar::action_pattern;
use crate::prompt::{Prompt, PromptError};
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

/// A prompt that does not render is a configuration error the user must see.
fn prompt_error(e: PromptError) -> Stop {
    Stop::Model(crate::llm::LlmError::Config(e.to_string()))
}

/// The shared uncertainty text when `on` (InfoSeeker always, as its later seeking prompt
/// says it; a baseline under `--uncertain-prompt`), else empty. No agent gets other words
/// about uncertainty.
pub(crate) fn uncertainty(ctx: &Ctx, on: bool) -> Result<String, Stop> {
    if on {
        Ok(ctx
            .prompts()
            .text("common/uncertainty")
            .map_err(prompt_error)?
            .trim()
            .to_string()
            + "\n")
    } else {
        Ok(String::new())
    }
}

pub(crate) fn render_prompt(ctx: &Ctx, name: &str, vars: &[(&str, &str)]) -> Result<Prompt, Stop> {
    ctx.prompts().render(name, vars).map_err(prompt_error)
}

pub async fn run(ctx: &mut Ctx, cfg: &AgentConfig) -> Result<(), Stop> {
    run_planner(ctx, cfg, PlanPrompt::InfoSeeker).await
}

/// Algorithm 1. `H` is `history`; the step count K lives in the Ctx.
pub async fn run_planner(ctx: &mut Ctx, cfg: &AgentConfig, which: PlanPrompt) -> Result<(), Stop> {
    let domain = ctx.domain().to_string();
    let goal = ctx.goal();
    let observation = ctx.initial_observation();
    let pattern = action_pattern(ctx.task());
    // InfoSeeker's later seeking prompt always carries the shared uncertainty text; vanilla and
    // ICL carry it under `--uncertain-prompt`.
    let uncertain = uncertainty(ctx, which == PlanPrompt::InfoSeeker || cfg.uncertain_prompt)?;
    let mut history: Vec<Exchange> = Vec::new();
    let mut kept_insights: Vec<String> = Vec::new();
    loop {
        let attempt = ctx.begin_attempt()?;

        // A_s = f(p_s, l, H); execute; H ← H ∪ {(a, e(a))}; K ← K + |A_s|
        if !cfg.no_seek {
            let prompt = if attempt == 1 && history.is_empty() {
                render_prompt(
                    ctx,
                    "infoseeker/seek_first",
                    &[
                        ("domain", &domain),
                        ("goal", &goal),
                        ("observation", &observation),
                    ],
                )?
            } else {
                let h = render(&history);
                render_prompt(
                    ctx,
                    "infoseeker/seek_again",
                    &[
                        ("domain", &domain),
                        ("goal", &goal),
                        ("history", &h),
                        ("observation", &observation),
                        ("uncertainty", &uncertain),
                    ],
                )?
            };
            let text = ctx
                .llm(Phase::Seek, prompt, Some(seek_schema(&pattern)))
                .await?;
            match parse_seek(&text) {
                Ok(plan) => {
                    ctx.note(Phase::Seek, NoteKind::Reasoning, plan.reasoning.clone())?;
                    for step in &plan.steps {
                        ctx.note(Phase::Seek, NoteKind::StepGoal, step.goal.clone())?;
                        let done = ctx
                            .execute(Phase::Seek, &step.actions, OnFailure::Continue)
                            .await?;
                        history.extend(done.exchanges);
                        if done.ended {
                            break;
                        }
                    }
                }
                Err(e) => ctx.note(Phase::Seek, NoteKind::ParseError, format!("{e}\n{text}"))?,
            }
        }

        // I = f(p_e, l, H)
        let mut insights = String::new();
        if !cfg.no_extract && !history.is_empty() {
            let h = render(&history);
            let prompt = render_prompt(
                ctx,
                "infoseeker/extract",
                &[("domain", &domain), ("goal", &goal), ("history", &h)],
            )?;
            insights = ctx
                .llm(Phase::Extract, prompt, None)
                .await?
                .trim()
                .to_string();
            ctx.note(Phase::Extract, NoteKind::Insights, insights.clone())?;
        }
        if cfg.keep_insights && !insights.is_empty() {
            kept_insights.push(insights.clone());
            insights = kept_insights.join("\n\n");
        }

        // A_t = f(p_t, l, H, I)
        let h = render(&history);
        let prompt = match which {
            PlanPrompt::InfoSeeker => {
                let info = if insights.is_empty() {
                    "No information has been extracted yet."
                } else {
                    &insights
                };
                render_prompt(
                    ctx,
                    "infoseeker/plan",
                    &[
                        ("domain", &domain),
                        ("goal", &goal),
                        ("history", &h),
                        ("insights", info),
                        ("observation", &observation),
                    ],
                )?
            }
            PlanPrompt::Vanilla => render_prompt(
                ctx,
                "vanilla/plan",
                &[
                    ("domain", &domain),
                    ("goal", &goal),
                    ("state", &observation),
                    ("history", &h),
                    ("uncertainty", &uncertain),
                ],
            )?,
            PlanPrompt::Icl => {
                let demos = ctx
                    .prompts()
                    .text(&format!("icl/demos_{}", family_suffix(ctx.task())))
                    .map_err(prompt_error)?
                    .to_string();
                render_prompt(
                    ctx,
                    "icl/plan",
                    &[
                        ("domain", &domain),
                        ("goal", &goal),
                        ("state", &observation),
                        ("history", &h),
                        ("demonstrations", &demos),
                        ("uncertainty", &uncertain),
                    ],
                )?
            }
        };
        let text = ctx
            .llm(
                Phase::Plan,
                prompt,
                Some(task_schema(which.key(), &pattern)),
            )
            .await?;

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
        if ctx.steps_left() == 0 {
            return Err(Stop::StepBudget);
        }
    }
}
