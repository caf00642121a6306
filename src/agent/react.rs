//! ReAct: one action per model call, `think:` lines answered `OK.`, few-shot with two worked
//! examples of the task's family (plain solutions of basic instances outside the suite). One
//! attempt; at most 2·K_max model calls (set by the runner). Each answer is cut at its first
//! line break, as ReAct's own code asks the model to stop.

use super::ctx::{Ctx, Stop};
use super::history::{family_suffix, shown_examples};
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

pub async fn run(ctx: &mut Ctx) -> Result<(), Stop> {
    ctx.begin_attempt()?;
    let bridged = ctx.task().bridged().is_some();
    let (template, examples) = if bridged {
        ("react/prompt_bridge", shown_examples(ctx, Phase::React)?)
    } else {
        let name = format!("react/example_{}", family_suffix(ctx.task()));
        ("react/prompt", ctx.prompt_text(&name)?)
    };
    let mut transcript = String::new();
    loop {
        let prompt = ctx.prompt(
            template,
            &[("examples", &examples), ("transcript", &transcript)],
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

    use crate::agent::examples_check::{assert_outside_suite, open, react_instances};
    use crate::env::parse::{self as p, Meta as M};
    use crate::prompt::PromptSet;

    /// Replays one example's lines on its instance and rebuilds the text it must have: the
    /// task, the initial state, then every `> line` with the real answer.
    fn replayed(
        example: &str,
        task: crate::env::TaskId,
        instance: &crate::env::Instance,
    ) -> String {
        let mut env = open(task, instance);
        let mut out = format!(
            "Your task is to: {}\nInitial state:\n{}\n",
            env.goal(),
            env.initial_observation()
        );
        let mut reached = false;
        for line in example.lines().filter_map(|l| l.strip_prefix("> ")) {
            assert!(!reached, "an action after the goal was reached: {line}");
            let answer = match p::meta(line) {
                Some(M::Think) => p::THINK_ANSWER.to_string(),
                Some(M::End) => panic!("examples end where the goal is reached, not with End"),
                None => {
                    let o = env.step(line);
                    reached = o.goal_reached;
                    o.observation
                }
            };
            out.push_str(&format!("> {line}\n{answer}\n"));
        }
        assert!(reached, "the example does not reach its goal");
        out
    }

    #[test]
    fn every_example_is_a_real_episode_of_a_basic_instance_outside_the_suite() {
        let prompts = PromptSet::builtin();
        for family in ["arm", "nav", "paint", "stack"] {
            let text = prompts.text(&format!("react/example_{family}")).unwrap();
            let examples: Vec<&str> = text.split("# Example ").skip(1).collect();
            let instances = react_instances(family);
            assert_eq!(examples.len(), 2, "{family}: ReAct shows two examples");
            for (n, (example, (task, instance))) in examples.iter().zip(&instances).enumerate() {
                assert!(!task.is_perturbed());
                assert_outside_suite(*task, instance);
                let body = example
                    .split_once('\n')
                    .map(|(head, body)| {
                        assert_eq!(head.trim(), (n + 1).to_string());
                        body
                    })
                    .unwrap();
                let want = replayed(body, *task, instance);
                assert_eq!(body, want, "{family} example {}:\n{want}", n + 1);
            }
        }
    }

    #[test]
    fn first_line_without_marker() {
        assert_eq!(action_of("\n> Move 1.0 0.0\nSuccess!"), "Move 1.0 0.0");
        assert_eq!(action_of("think: hmm\n> Check"), "think: hmm");
        assert_eq!(action_of("   \n"), "");
    }
}
