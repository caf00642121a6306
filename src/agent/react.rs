//! ReAct: one action per model call, `think:` lines answered `OK.`, few-shot with one worked
//! example of the task's family. One attempt; at most 2·K_max model calls (set by the runner).
//! Each answer is cut at its first line break, as ReAct's own code asks the model to stop.

use super::AgentConfig;
use super::ctx::{Ctx, Stop};
use super::history::family_suffix;
use super::infoseeker::{render_prompt, uncertainty};
use crate::env::parse::{self, Meta};
use crate::trace::{NoteKind, Phase};

/// The action in a ReAct answer: its first non-empty line, without a `>` prompt marker.
pub fn action_of(text: &str) -> String {
    text.lines()
        .map(|l| l.trim().trim_start_matches('>').trim())
        .find(|l| !l.is_empty())
        .unwrap_or("")
        .to_string()
}

pub async fn run(ctx: &mut Ctx, cfg: &AgentConfig) -> Result<(), Stop> {
    ctx.begin_attempt()?;
    let example_name = format!("react/example_{}", family_suffix(ctx.task()));
    let example = ctx
        .prompts()
        .text(&example_name)
        .map(str::to_string)
        .map_err(|e| Stop::Model(crate::llm::LlmError::Config(e.to_string())))?;
    let domain = ctx.domain().to_string();
    let goal = ctx.goal();
    let observation = ctx.initial_observation();
    let uncertain = uncertainty(ctx, cfg)?;
    let mut transcript = String::new();
    loop {
        let prompt = render_prompt(
            ctx,
            "react/prompt",
            &[
                ("example", &example),
                ("domain", &domain),
                ("goal", &goal),
                ("observation", &observation),
                ("transcript", &transcript),
                ("uncertainty", &uncertain),
            ],
        )?;
        let text = ctx.llm_line(Phase::React, prompt).await?;
        let action = action_of(&text);
        if action.is_empty() {
            ctx.note(
                Phase::React,
                NoteKind::ParseError,
                format!("no action in the answer\n{text}"),
            )?;
            transcript
                .push_str("> \nInvalid action: ''. Type 'Help' to list the available actions.\n");
            continue;
        }
        let ex = ctx.act(Phase::React, &action).await?;
        if ex.meta && parse::meta(&action) == Some(Meta::End) {
            return Ok(());
        }
        transcript.push_str(&format!("> {}\n{}\n", ex.action, ex.observation));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_line_without_marker() {
        assert_eq!(action_of("\n> Move 1.0 0.0\nSuccess!"), "Move 1.0 0.0");
        assert_eq!(action_of("think: hmm\n> Check"), "think: hmm");
        assert_eq!(action_of("   \n"), "");
    }
}
