//! Plan JSON in model text (`first_json`, `parse_seek`, `parse_task`) and AdaPlanner's code
//! extraction: random text, rendered plans in prose and fences (round trip), the same
//! truncated anywhere, and mutated.

use crate::harness::{apply, edits, fuzz, noisy, random_text};
use infoseeker::agent::plan::{first_json, parse_seek, parse_task};
use infoseeker::agent::sandbox::extract_code;
use infoseeker::env::TaskId;
use infoseeker::env::grammar::action_pattern;
use proptest::prelude::*;
use serde_json::json;

fn actions() -> impl Strategy<Value = Vec<String>> {
    let task = TaskId::ALL[0..TaskId::ALL.len()].to_vec();
    proptest::sample::select(task).prop_flat_map(|t| {
        let p = action_pattern(t);
        let inner = p.trim_start_matches('^').trim_end_matches('$').to_string();
        proptest::collection::vec(proptest::string::string_regex(&inner).unwrap(), 0..6)
    })
}

/// Prose a model may write around JSON (no braces of its own).
fn prose() -> impl Strategy<Value = String> {
    proptest::string::string_regex("[^{}]{0,40}").unwrap()
}

#[derive(Clone, Debug)]
struct SeekCase {
    reasoning: String,
    steps: Vec<(String, Vec<String>)>,
    before: String,
    after: String,
    fenced: bool,
    trailing_commas: bool,
}

fn seek_case() -> impl Strategy<Value = SeekCase> {
    (
        random_text(),
        proptest::collection::vec((random_text(), actions()), 0..4),
        prose(),
        prose(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(
            |(reasoning, steps, before, after, fenced, trailing_commas)| SeekCase {
                reasoning,
                steps,
                before,
                after,
                fenced,
                trailing_commas,
            },
        )
}

/// A list of JSON strings, with a stray comma at its end if asked.
fn list(items: &[String], trailing: bool) -> String {
    let mut s: Vec<String> = items.iter().map(|a| json!(a).to_string()).collect();
    if trailing && !s.is_empty() {
        s.last_mut().unwrap().push(',');
    }
    format!("[{}]", s.join(", "))
}

fn render(c: &SeekCase) -> String {
    let steps: Vec<String> = c
        .steps
        .iter()
        .map(|(goal, acts)| {
            format!(
                "{{\"Goal\": {}, \"Action Plan\": {}}}",
                json!(goal),
                list(acts, c.trailing_commas)
            )
        })
        .collect();
    let obj = format!(
        "{{\"Reasoning\": {}, \"Steps\": [{}]}}",
        json!(c.reasoning),
        steps.join(", ")
    );
    if c.fenced {
        format!("{}\n```json\n{obj}\n```\n{}", c.before, c.after)
    } else {
        format!("{}{obj}{}", c.before, c.after)
    }
}

#[test]
fn rendered_seek_plans_parse_back() {
    fuzz("plans/seek-roundtrip", 1.0, seek_case(), |c| {
        let text = render(c);
        let plan = parse_seek(&text).map_err(|e| TestCaseError::fail(format!("{e}: {text}")))?;
        prop_assert_eq!(&plan.reasoning, &c.reasoning);
        prop_assert_eq!(plan.steps.len(), c.steps.len());
        for (got, (goal, acts)) in plan.steps.iter().zip(&c.steps) {
            prop_assert_eq!(&got.goal, goal);
            prop_assert_eq!(&got.actions, acts);
        }
        Ok(())
    });
}

#[test]
fn rendered_task_plans_parse_back_and_truncations_fail_cleanly() {
    let case = (
        random_text(),
        actions(),
        prose(),
        any::<bool>(),
        any::<usize>(),
    );
    fuzz(
        "plans/task-truncated",
        1.0,
        case,
        |(reasoning, acts, before, trailing, cut)| {
            let obj = format!(
                "{{\"Reasoning\": {}, \"Solution Plan\": {}}}",
                json!(reasoning),
                list(acts, *trailing)
            );
            let text = format!("{before}{obj}");
            let plan = parse_task(&text, "Solution Plan")
                .map_err(|e| TestCaseError::fail(format!("{e}: {text}")))?;
            prop_assert_eq!(&plan.actions, acts);
            prop_assert_eq!(&plan.reasoning, reasoning);
            // Cut anywhere before the closing brace, the plan is gone: an error, not a panic
            // and not a shorter plan.
            let mut at = before.len() + cut % obj.len();
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            prop_assert!(parse_task(&text[..at], "Solution Plan").is_err());
            let _ = parse_seek(&text[..at]);
            Ok(())
        },
    );
}

#[test]
fn random_and_mutated_plan_text() {
    let mutated = (seek_case(), edits()).prop_map(|(c, e)| apply(&render(&c), &e));
    fuzz(
        "plans/mutated",
        1.0,
        proptest::prop_oneof![random_text(), mutated],
        |text| {
            let _ = first_json(text);
            let _ = parse_seek(text);
            for key in ["Solution Plan", "Full Plan"] {
                if let Ok(p) = parse_task(text, key) {
                    prop_assert!(p.actions.iter().all(|a| !a.is_empty()));
                }
            }
            Ok(())
        },
    );
}

/// Python-like lines of a solution body.
fn body() -> impl Strategy<Value = Vec<String>> {
    let line = proptest::prop_oneof![
        "agent\\.[a-z_]{1,10}\\([0-9, .\"a-z]{0,12}\\)",
        "assert agent\\.[a-z]{1,8}\\(\\)",
        "for i in range\\(start_from, [0-9]\\):",
        "if [a-z]{1,6} [<>=]{1,2} [0-9]{1,3}:",
        "[a-z]{1,6} = [0-9]{1,4}",
    ];
    proptest::collection::vec((line, 1usize..3), 1..8).prop_map(|lines| {
        let mut out = vec!["    agent.check()".to_string()];
        out.extend(
            lines
                .into_iter()
                .map(|(l, depth)| format!("{}{l}", "    ".repeat(depth))),
        );
        out
    })
}

#[test]
fn solutions_in_fences_and_prose_are_extracted_whole() {
    let case = (body(), prose(), prose(), 0..3u8);
    fuzz(
        "extract/roundtrip",
        1.0,
        case,
        |(lines, before, after, form)| {
            let def = "def solution(agent, start_from=1):";
            let code = format!("{def}\n{}", lines.join("\n"));
            let text = match form {
                0 => format!("{before}\n```python\n{code}\n```\n{after}"),
                1 => format!("{before}\n```\n{code}\nsolution(agent)\n```"),
                _ => format!("{}\n{code}\n", before.replace('`', "'")),
            };
            let got = extract_code(&text)
                .ok_or_else(|| TestCaseError::fail(format!("nothing extracted from {text:?}")))?;
            prop_assert!(got.starts_with(def), "{:?}", got);
            for l in lines {
                prop_assert!(got.contains(l.trim()), "{:?} lost from {:?}", l, got);
            }
            Ok(())
        },
    );
}

#[test]
fn random_and_mutated_model_code() {
    let valid = (body(), prose()).prop_map(|(lines, before)| {
        format!(
            "{before}\n```python\ndef solution(agent, start_from=1):\n{}\n```\n",
            lines.join("\n")
        )
    });
    fuzz(
        "extract/mutated",
        1.0,
        proptest::prop_oneof![random_text(), noisy(valid)],
        |text| {
            if let Some(code) = extract_code(text) {
                prop_assert!(code.len() <= text.len() + 64);
            }
            Ok(())
        },
    );
}
