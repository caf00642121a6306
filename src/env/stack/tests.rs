//! Unit tests of the stacking family: answers, parsing, goal, solver optimality against a
//! plain breadth-first search, and the certified instance sets.

use super::*;
use crate::env::{INSTANCES, Instance, instance_rng};
use BlockColour::*;
use proptest::prelude::*;
use std::collections::{HashMap, HashSet, VecDeque};

const TASKS: [TaskId; 4] = [
    TaskId::StackSingleBasic,
    TaskId::StackSinglePerturbed,
    TaskId::StackMultipleBasic,
    TaskId::StackMultiplePerturbed,
];

/// Stack 1: red, blue; stack 2: empty; stack 3: green; target on stack 2: blue, red.
fn fixture(inventory: Option<BlockColour>) -> StackInstance {
    StackInstance {
        stacks: vec![vec![Red, Blue], vec![], vec![Green]],
        inventory,
        targets: vec![StackTarget {
            stack: 2,
            blocks: vec![Blue, Red],
        }],
    }
}

fn env(task: TaskId, instance: &StackInstance) -> StackEnv {
    StackEnv::new(task, instance)
}

fn say(e: &mut StackEnv, action: &str) -> String {
    e.step(action).observation
}

#[test]
fn every_answer_string() {
    let mut e = env(TaskId::StackSingleBasic, &fixture(Some(Yellow)));
    assert_eq!(
        say(&mut e, "check"),
        "Stack 1: red, blue; Stack 2: empty; Stack 3: green (bottom to top). You are holding nothing."
    );
    assert_eq!(
        say(&mut e, "check inventory"),
        "The inventory holds the yellow block."
    );
    assert_eq!(
        say(&mut e, "pick up red from stack 1"),
        "Failed! The red block is not on top of stack 1."
    );
    assert_eq!(
        say(&mut e, "pick up blue from stack 1"),
        "You pick up the blue block from stack 1."
    );
    assert_eq!(
        say(&mut e, "check"),
        "Stack 1: red; Stack 2: empty; Stack 3: green (bottom to top). You are holding the blue block."
    );
    assert_eq!(
        say(&mut e, "pick up red from stack 1"),
        "Failed! You are already holding the blue block."
    );
    assert_eq!(
        say(&mut e, "pick up yellow from inventory"),
        "Failed! You are already holding the blue block."
    );
    assert_eq!(
        say(&mut e, "place blue in inventory"),
        "Failed! The inventory is full."
    );
    assert_eq!(
        say(&mut e, "place red on stack 2"),
        "Failed! You are not holding the red block."
    );
    assert_eq!(
        say(&mut e, "place red in inventory"),
        "Failed! You are not holding the red block."
    );
    assert_eq!(
        say(&mut e, "place blue on stack 4"),
        "Failed! There is no stack 4. The stacks are numbered 1 to 3."
    );
    assert_eq!(
        say(&mut e, "place blue on stack 0"),
        "Failed! There is no stack 0. The stacks are numbered 1 to 3."
    );
    assert_eq!(
        say(&mut e, "place blue on stack 2"),
        "You place the blue block on stack 2."
    );
    assert_eq!(
        say(&mut e, "pick up green from stack 2"),
        "Failed! The green block is not on top of stack 2."
    );
    assert_eq!(
        say(&mut e, "pick up red from inventory"),
        "Failed! The red block is not in the inventory."
    );
    assert_eq!(
        say(&mut e, "pick up yellow from inventory"),
        "You pick up the yellow block from the inventory."
    );
    assert_eq!(say(&mut e, "check inventory"), "The inventory is empty.");
    assert_eq!(
        say(&mut e, "pick up yellow from inventory"),
        "Failed! You are already holding the yellow block."
    );
    assert_eq!(
        say(&mut e, "place yellow in inventory"),
        "You place the yellow block in the inventory."
    );
    e.step("pick up green from stack 3");
    e.step("place green on stack 1");
    assert_eq!(
        say(&mut e, "pick up green from stack 3"),
        "Failed! Stack 3 is empty."
    );
    assert_eq!(
        say(&mut e, "pick up green from stack 9"),
        "Failed! There is no stack 9. The stacks are numbered 1 to 3."
    );
    assert_eq!(
        say(&mut e, "pick up yellow from inventory"),
        "You pick up the yellow block from the inventory."
    );
    assert_eq!(
        say(&mut e, "check"),
        "Stack 1: red, green; Stack 2: blue; Stack 3: empty (bottom to top). You are holding the yellow block."
    );
    assert_eq!(say(&mut e, "help"), StackEnv::help());
}

#[test]
fn failures_are_marked_and_change_nothing() {
    let mut e = env(TaskId::StackSingleBasic, &fixture(Some(Yellow)));
    for a in [
        "pick up red from stack 1",
        "pick up green from stack 2",
        "pick up green from stack 7",
        "place red on stack 1",
        "pick up pink from inventory",
        "fly away",
    ] {
        let before = (e.stacks().to_vec(), e.hand(), e.inventory());
        let out = e.step(a);
        assert!(!out.ok, "{a}");
        assert_eq!(
            before,
            (e.stacks().to_vec(), e.hand(), e.inventory()),
            "{a}"
        );
    }
}

#[test]
fn parsing_is_lenient_in_form() {
    let mut e = env(TaskId::StackSingleBasic, &fixture(None));
    assert_eq!(
        say(&mut e, "pick up Blue from stack (1)."),
        "You pick up the blue block from stack 1."
    );
    assert_eq!(
        say(&mut e, "place blue on stack 2"),
        "You place the blue block on stack 2."
    );
    for (a, want) in [
        (
            "'Pick up the red block from stack 1'",
            "You pick up the red block from stack 1.",
        ),
        (
            "PLACE RED ONTO STACK [3]",
            "You place the red block on stack 3.",
        ),
        (
            "  pick   up red, from stack 3.0 ",
            "You pick up the red block from stack 3.",
        ),
        (
            "Place the red block into the inventory.",
            "You place the red block in the inventory.",
        ),
        (
            "\"pick up red from the inventory\"",
            "You pick up the red block from the inventory.",
        ),
        (
            "place red in inventory",
            "You place the red block in the inventory.",
        ),
        ("Check the inventory", "The inventory holds the red block."),
        (
            "CHECK.",
            "Stack 1: empty; Stack 2: blue; Stack 3: green (bottom to top). You are holding nothing.",
        ),
        ("Help", StackEnv::help()),
    ] {
        assert_eq!(say(&mut e, a), want, "{a}");
    }
}

#[test]
fn parsing_is_strict_in_meaning() {
    let mut e = env(TaskId::StackSingleBasic, &fixture(None));
    for a in [
        "pick up magenta from stack 1",
        "pick up blue from stack",
        "pick up blue from stack one",
        "pick up blue from stack -1",
        "pick up blue from stack 1.5",
        "pick up blue",
        "pick blue from stack 1",
        "pick up blue red from stack 1",
        "take blue from stack 1",
        "place blue",
        "place blue on 2",
        "place blue on stack",
        "place teal in inventory",
        "check stacks",
        "check inventory now",
        "inventory",
        "help me",
        "",
    ] {
        let out = e.step(a);
        assert_eq!(out.observation, invalid(a), "{a:?}");
        assert!(!out.ok);
    }
}

#[test]
fn goal_needs_exact_stacks_and_an_empty_hand() {
    let mut e = env(TaskId::StackSingleBasic, &fixture(None));
    for a in [
        "pick up blue from stack 1",
        "place blue on stack 2",
        "pick up red from stack 1",
    ] {
        assert!(!e.step(a).goal_reached, "{a}");
    }
    let out = e.step("place red on stack 2");
    assert!(out.goal_reached);
    assert!(
        !e.step("pick up red from stack 2").goal_reached,
        "holding breaks it"
    );
    e.step("place red on stack 2");
    e.step("pick up green from stack 3");
    assert!(
        !e.step("place green on stack 2").goal_reached,
        "an extra block on top"
    );
}

#[test]
fn multiple_targets_must_all_hold() {
    let inst = StackInstance {
        stacks: vec![vec![Red], vec![Blue], vec![]],
        inventory: None,
        targets: vec![
            StackTarget {
                stack: 1,
                blocks: vec![],
            },
            StackTarget {
                stack: 2,
                blocks: vec![Blue],
            },
            StackTarget {
                stack: 3,
                blocks: vec![Red],
            },
        ],
    };
    let mut e = env(TaskId::StackMultipleBasic, &inst);
    assert_eq!(
        e.goal(),
        "Build, from bottom to top, stack 1: empty; stack 2: blue; stack 3: red. End with your hand empty."
    );
    assert!(!e.goal_reached());
    e.step("pick up red from stack 1");
    assert!(e.step("place red on stack 3").goal_reached);
}

#[test]
fn texts_show_the_inventory_only_in_basic() {
    let inst = fixture(Some(Yellow));
    let basic = env(TaskId::StackSingleBasic, &inst);
    let perturbed = env(TaskId::StackSinglePerturbed, &inst);
    assert_eq!(
        basic.initial_observation(),
        "Stack 1: red, blue; Stack 2: empty; Stack 3: green (bottom to top). You are holding nothing. The inventory holds the yellow block."
    );
    assert_eq!(
        perturbed.initial_observation(),
        "Stack 1: red, blue; Stack 2: empty; Stack 3: green (bottom to top). You are holding nothing."
    );
    assert_eq!(
        basic.goal(),
        "Build, on stack 2, from bottom to top: blue, red. End with your hand empty."
    );
    assert!(basic.view().inventory_shown && !perturbed.view().inventory_shown);
    assert_eq!(perturbed.hidden().inventory, Some(Yellow));
    let d = StackEnv::domain().to_lowercase();
    for c in BlockColour::VOCABULARY {
        assert!(d.contains(c.name()));
    }
    for word in [
        "hidden",
        "unknown",
        "perturb",
        "starts empty",
        "is empty at",
    ] {
        assert!(!d.contains(word), "{word}");
    }
}

/// Breadth-first search over single actions of the real dynamics: the true optimum.
fn shortest_plan_len(task: TaskId, inst: &StackInstance) -> Option<usize> {
    let start = env(task, inst);
    let key = |e: &StackEnv| (e.stacks().to_vec(), e.hand(), e.inventory());
    let mut seen = HashSet::from([key(&start)]);
    let mut queue = VecDeque::from([(start, 0usize)]);
    while let Some((e, d)) = queue.pop_front() {
        if e.goal_reached() {
            return Some(d);
        }
        let mut actions = Vec::new();
        match e.hand() {
            None => {
                for (i, s) in e.stacks().iter().enumerate() {
                    if let Some(b) = s.last() {
                        actions.push(format!("pick up {b} from stack {}", i + 1));
                    }
                }
                if let Some(b) = e.inventory() {
                    actions.push(format!("pick up {b} from inventory"));
                }
            }
            Some(b) => {
                for i in 0..e.stacks().len() {
                    actions.push(format!("place {b} on stack {}", i + 1));
                }
                actions.push(format!("place {b} in inventory"));
            }
        }
        for a in actions {
            let mut next = e.clone();
            if next.step(&a).ok && seen.insert(key(&next)) {
                queue.push_back((next, d + 1));
            }
        }
    }
    None
}

#[test]
fn the_solver_is_optimal_on_small_instances() {
    let mut rng = SuiteRng::from_seed(11);
    let mut checked = 0;
    while checked < 12 {
        let task = [
            TaskId::StackSingleBasic,
            TaskId::StackSinglePerturbed,
            TaskId::StackMultipleBasic,
        ][checked % 3];
        let inst = draw(task, &mut rng, None);
        if inst.stacks.iter().map(Vec::len).sum::<usize>() > 4 {
            continue;
        }
        let plan = StackEnv::solve(task, &inst);
        assert_eq!(
            plan.as_ref().map(Vec::len),
            shortest_plan_len(task, &inst),
            "{inst:?}"
        );
        if let Some(plan) = plan {
            assert!(reaches_goal(task, &inst, &plan));
        }
        checked += 1;
    }
}

#[test]
fn the_solver_uses_the_inventory_and_reports_impossible_targets() {
    // Stack 1: red, blue; stack 2: green. Target stack 1: blue, red — needs a buffer.
    let mut inst = StackInstance {
        stacks: vec![vec![Red, Blue], vec![Green]],
        inventory: None,
        targets: vec![
            StackTarget {
                stack: 1,
                blocks: vec![Blue, Red],
            },
            StackTarget {
                stack: 2,
                blocks: vec![Green],
            },
        ],
    };
    let plan = StackEnv::solve(TaskId::StackMultipleBasic, &inst).unwrap_or_default();
    assert_eq!(plan.len(), 8);
    assert!(plan.iter().any(|a| a.contains("inventory")));
    // A block in the inventory must be cleared out of the way first: 6 moves.
    inst.inventory = Some(Pink);
    let plan = StackEnv::solve(TaskId::StackMultipleBasic, &inst).unwrap_or_default();
    assert_eq!(plan.len(), 12);
    assert_eq!(
        Some(12),
        shortest_plan_len(TaskId::StackMultipleBasic, &inst)
    );
    assert!(reaches_goal(TaskId::StackMultipleBasic, &inst, &plan));
    let mut missing = fixture(None);
    missing.targets[0].blocks.push(Pink);
    assert_eq!(StackEnv::solve(TaskId::StackSingleBasic, &missing), None);
    missing.inventory = Some(Pink);
    let plan = StackEnv::solve(TaskId::StackSingleBasic, &missing).unwrap_or_default();
    assert_eq!(plan.len(), 6);
    assert_eq!(plan[4], "pick up pink from inventory");
}

fn suite(task: TaskId) -> Vec<StackInstance> {
    (0..INSTANCES)
        .map(|i| match crate::env::instance(task, i) {
            Ok(Instance::Stack(s)) => s,
            other => panic!("{task} {i}: {other:?}"),
        })
        .collect()
}

#[test]
fn every_instance_is_certified() {
    for task in TASKS {
        let multiple = task.family() == Family::StackMultiple;
        let mut roles = HashMap::new();
        let all = suite(task);
        for (i, inst) in all.iter().enumerate() {
            let plan = StackEnv::solve(task, inst).unwrap_or_default();
            assert!((MIN_PLAN..=MAX_PLAN).contains(&plan.len()), "{task} {i}");
            assert!(reaches_goal(task, inst, &plan), "{task} {i}");
            assert!((3..=4).contains(&inst.stacks.len()));
            let blocks = inst.stacks.iter().map(Vec::len).sum::<usize>()
                + usize::from(inst.inventory.is_some());
            let sizes = if multiple { 5..=7 } else { 4..=6 };
            assert!(sizes.contains(&blocks), "{task} {i}: {blocks} blocks");
            if multiple {
                let numbers: Vec<usize> = inst.targets.iter().map(|t| t.stack).collect();
                assert_eq!(numbers, (1..=inst.stacks.len()).collect::<Vec<_>>());
            } else {
                assert_eq!(inst.targets.len(), 1);
            }
            if task.is_perturbed() {
                let hidden = inst
                    .inventory
                    .unwrap_or_else(|| panic!("{task} {i}: a hidden block"));
                let needed = inst.targets.iter().any(|t| t.blocks.contains(&hidden));
                let naive = StackEnv::solve(task, &StackEnv::unperturbed(inst));
                match &naive {
                    None => assert!(needed, "{task} {i}"),
                    Some(naive) => {
                        assert!(!needed);
                        assert!(
                            naive.iter().any(|a| a.contains("in inventory")),
                            "{task} {i}"
                        );
                        assert!(
                            !reaches_goal(task, inst, naive),
                            "{task} {i}: perturbation matters"
                        );
                    }
                }
                *roles.entry(needed).or_insert(0) += 1;
            }
        }
        if task.is_perturbed() {
            assert!(roles.len() == 2, "{task}: both roles appear: {roles:?}");
        } else {
            assert!(all.iter().any(|i| i.inventory.is_some()));
            assert!(all.iter().any(|i| i.inventory.is_none()));
        }
    }
}

#[test]
fn generation_is_deterministic() {
    for task in TASKS {
        for i in [0, 31] {
            let a = StackEnv::generate(task, &mut instance_rng(task, i));
            let b = StackEnv::generate(task, &mut instance_rng(task, i));
            assert_eq!(a, b);
        }
    }
}

fn action_text() -> impl Strategy<Value = String> {
    let colour = prop::sample::select(vec!["red", "blue", "green", "yellow", "pink", "teal"]);
    let n = 0usize..6;
    prop_oneof![
        3 => (colour.clone(), n.clone()).prop_map(|(c, n)| format!("pick up {c} from stack {n}")),
        3 => (colour.clone(), n).prop_map(|(c, n)| format!("place {c} on stack {n}")),
        1 => colour.clone().prop_map(|c| format!("pick up {c} from inventory")),
        1 => colour.prop_map(|c| format!("place {c} in inventory")),
        1 => Just("check".to_string()),
        1 => Just("check inventory".to_string()),
        1 => "[a-z ]{0,12}",
    ]
}

fn blocks_of(e: &StackEnv) -> Vec<BlockColour> {
    let mut all: Vec<BlockColour> = e.stacks().iter().flatten().copied().collect();
    all.extend(e.hand());
    all.extend(e.inventory());
    all.sort();
    all
}

proptest! {
    #[test]
    fn random_actions_keep_the_invariants(
        inventory in prop::option::of(Just(Yellow)),
        actions in prop::collection::vec(action_text(), 0..80),
    ) {
        let mut e = env(TaskId::StackSinglePerturbed, &fixture(inventory));
        let start = blocks_of(&e);
        for a in &actions {
            let before = (e.stacks().to_vec(), e.hand(), e.inventory());
            let out = e.step(a);
            prop_assert_eq!(out.goal_reached, e.goal_reached());
            prop_assert_eq!(blocks_of(&e), start.clone(), "blocks are conserved");
            prop_assert_eq!(e.stacks().len(), 3);
            if !out.ok {
                prop_assert_eq!(before, (e.stacks().to_vec(), e.hand(), e.inventory()));
            }
        }
    }
}
