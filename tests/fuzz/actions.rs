//! The action parsers of every family, through `Env::step` (parsing and dynamics together),
//! and the shared word splitter: random text, grammar-generated actions with noise, and the
//! round trip from each family's structured-output grammar to its parser.

use crate::harness::{fuzz, noisy, random_text};
use infoseeker::env::grammar::action_pattern;
use infoseeker::env::parse::{meta, number, words};
use infoseeker::env::{Env, TaskId};
use proptest::prelude::*;
use std::sync::Mutex;

/// One environment per task, stepped by every input in turn (so parsers also meet states far
/// from the start) and reset now and then.
struct Envs(Mutex<Vec<(Env, u32)>>);

impl Envs {
    fn new() -> Self {
        Envs(Mutex::new(
            TaskId::ALL
                .iter()
                .map(|&t| (Env::open(t, 0).unwrap(), 0))
                .collect(),
        ))
    }

    fn step(&self, task: usize, action: &str) -> infoseeker::env::Outcome {
        let mut envs = self.0.lock().unwrap();
        let (env, steps) = &mut envs[task % TaskId::ALL.len()];
        if *steps >= 40 || env.goal_reached() {
            env.reset();
            *steps = 0;
        }
        *steps += 1;
        env.step(action)
    }

    fn clone_of(&self, task: usize) -> Env {
        self.0.lock().unwrap()[task % TaskId::ALL.len()].0.clone()
    }
}

/// A task's grammar as a generator of actions (the anchors dropped: every string it makes
/// is a whole action).
fn grammar(task: TaskId) -> impl Strategy<Value = String> {
    let pattern = action_pattern(task);
    let inner = pattern.trim_start_matches('^').trim_end_matches('$');
    proptest::string::string_regex(inner).unwrap()
}

fn any_task_action() -> impl Strategy<Value = (usize, String)> {
    (0..TaskId::ALL.len()).prop_flat_map(|i| (Just(i), grammar(TaskId::ALL[i])))
}

/// What an answer may be: bounded by the input it echoes plus a screenful.
fn bounded_answer(input: &str, observation: &str) -> Result<(), TestCaseError> {
    prop_assert!(
        observation.len() <= 8192 + 2 * input.len(),
        "an answer of {} bytes to an input of {}",
        observation.len(),
        input.len()
    );
    Ok(())
}

#[test]
fn random_text_as_actions() {
    let envs = Envs::new();
    fuzz(
        "actions/random",
        1.0,
        (0..TaskId::ALL.len(), random_text()),
        |(task, text)| {
            let out = envs.step(*task, text);
            bounded_answer(text, &out.observation)
        },
    );
}

#[test]
fn grammar_actions_with_noise() {
    let envs = Envs::new();
    let inputs = any_task_action().prop_flat_map(|(i, a)| (Just(i), noisy(Just(a))));
    fuzz("actions/noisy", 1.0, inputs, |(task, text)| {
        let out = envs.step(*task, text);
        bounded_answer(text, &out.observation)
    });
}

#[test]
fn every_grammar_action_parses_in_every_accepted_form() {
    // The grammar a model is constrained by and the parser agree: nothing the grammar allows
    // is an invalid action, and the tolerated forms (case, brackets and commas, quotes, a
    // trailing period, extra spaces) mean the same as the plain form.
    let envs = Envs::new();
    let form = 0..6u8;
    fuzz(
        "actions/grammar-roundtrip",
        1.0,
        (any_task_action(), form),
        |((task, action), form)| {
            let mut plain = envs.clone_of(*task);
            let mut lenient = plain.clone();
            let a = plain.step(action);
            prop_assert!(
                !a.observation.starts_with("Invalid action"),
                "{:?} allows {action:?} but the parser refuses it: {}",
                TaskId::ALL[*task],
                a.observation
            );
            let dressed = match form {
                0 => action.to_uppercase(),
                1 => format!("  '{action}'. "),
                2 => format!("\"{action}.\""),
                3 => action.replace(' ', "   "),
                4 => format!("`{action}`"),
                _ => action.to_lowercase(),
            };
            let b = lenient.step(&dressed);
            prop_assert_eq!(
                &a.observation,
                &b.observation,
                "{:?} vs {:?}",
                action,
                dressed
            );
            envs.step(*task, action);
            Ok(())
        },
    );
}

#[test]
fn word_splitting_and_numbers() {
    fuzz(
        "actions/words",
        1.0,
        proptest::prop_oneof![random_text(), noisy(any_task_action().prop_map(|(_, a)| a))],
        |text| {
            let w = words(text);
            for word in &w {
                prop_assert!(!word.is_empty() && !word.chars().any(char::is_whitespace));
                prop_assert!(!word.chars().any(|c| c.is_ascii_uppercase()));
                if let Some(x) = number(word) {
                    prop_assert!(x.is_finite());
                }
            }
            prop_assert!(w.iter().map(String::len).sum::<usize>() <= text.len());
            let _ = meta(text);
            Ok(())
        },
    );
}
