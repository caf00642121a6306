//! Unit tests of the paint family: answers, parsing, goal, solver optimality, and the
//! certified instance sets.

use super::*;
use crate::env::{INSTANCES, Instance, instance_rng};
use Pigment::*;
use proptest::prelude::*;
use std::collections::{HashMap, VecDeque};

const TASKS: [TaskId; 3] = [
    TaskId::PaintBasic,
    TaskId::PaintContaminated,
    TaskId::PaintWronglabel,
];

fn fixture(colour: &str, ml: u32, c: Container) -> PaintInstance {
    PaintInstance {
        target_colour: colour.to_string(),
        target_ml: ml,
        target_container: c,
        tube_holds: Pigment::ALL,
        initial: [Mixture::EMPTY; 2],
    }
}

/// The paper's mislabelled tubes: "red" holds white, "blue" red, "white" black, "black" blue.
fn paper_labels() -> [Pigment; 5] {
    [White, Yellow, Red, Black, Blue]
}

fn env(instance: &PaintInstance) -> PaintEnv {
    PaintEnv::new(TaskId::PaintBasic, instance)
}

fn say(e: &mut PaintEnv, action: &str) -> String {
    e.step(action).observation
}

#[test]
fn every_answer_string() {
    let mut e = env(&fixture("purple", 2, Container::A));
    assert_eq!(say(&mut e, "Check A"), "Container A is empty.");
    assert_eq!(
        say(&mut e, "Add red to A"),
        "You add 1 ml of paste from red tube into container A."
    );
    assert_eq!(say(&mut e, "Check A"), "Container A has 1 ml of red paint.");
    let out = e.step("Add blue to A");
    assert_eq!(
        out.observation,
        "You add 1 ml of paste from blue tube into container A."
    );
    assert!(out.ok && out.goal_reached);
    assert_eq!(
        say(&mut e, "Check A"),
        "Container A has 2 ml of purple paint."
    );
    assert_eq!(
        say(&mut e, "Add red to A"),
        "You add 1 ml of paste from red tube into container A."
    );
    assert_eq!(
        say(&mut e, "Check A"),
        "Container A has 3 ml of muddy paint."
    );
    assert!(!e.goal_reached());
    assert_eq!(
        say(&mut e, "Clean A"),
        "You clean container A. It is now empty."
    );
    assert_eq!(say(&mut e, "Check A"), "Container A is empty.");
    assert_eq!(say(&mut e, "Help"), PaintEnv::help());
}

#[test]
fn a_full_container_refuses_more() {
    let mut e = env(&fixture("red", 1, Container::B));
    for _ in 0..CAPACITY {
        assert!(e.step("Add white to B").ok);
    }
    let out = e.step("Add white to B");
    assert_eq!(out.observation, "Failed! Container B is full.");
    assert!(!out.ok);
    assert_eq!(
        say(&mut e, "Check B"),
        "Container B has 10 ml of white paint."
    );
    assert_eq!(e.contents(Container::B).total(), CAPACITY);
    // The other container is untouched.
    assert_eq!(say(&mut e, "Check A"), "Container A is empty.");
}

#[test]
fn add_names_the_label_and_check_tells_the_truth() {
    let mut inst = fixture("seagreen", 2, Container::A);
    inst.tube_holds = paper_labels();
    let mut e = env(&inst);
    assert_eq!(
        say(&mut e, "Add red to A"),
        "You add 1 ml of paste from red tube into container A."
    );
    assert_eq!(
        say(&mut e, "Check A"),
        "Container A has 1 ml of white paint."
    );
    say(&mut e, "Clean A");
    say(&mut e, "Add yellow to A");
    assert!(
        e.step("Add white to A").goal_reached,
        "yellow + black is seagreen"
    );
}

#[test]
fn contamination_shows_on_check() {
    let mut inst = fixture("green", 2, Container::A);
    inst.initial[0] = Mixture::of(Black, 2);
    let mut e = env(&inst);
    assert_eq!(
        say(&mut e, "Check A"),
        "Container A has 2 ml of black paint."
    );
    say(&mut e, "Add blue to A");
    say(&mut e, "Add yellow to A");
    assert!(!e.goal_reached());
    assert_eq!(
        say(&mut e, "Check A"),
        "Container A has 4 ml of muddy paint."
    );
}

#[test]
fn parsing_is_lenient_in_form() {
    let mut e = env(&fixture("red", 10, Container::A));
    for text in [
        "Add red to a",
        "ADD RED TO A.",
        "  add   red to   A  ",
        "'Add red to A'",
        "\"Add red to A.\"",
        "Add red to (A)",
        "Add red to [A].",
        "Add, red, to, A",
        "Add the red tube into container A",
        "add red in a",
    ] {
        let out = e.step(text);
        assert_eq!(
            out.observation, "You add 1 ml of paste from red tube into container A.",
            "{text}"
        );
    }
    assert_eq!(
        say(&mut e, "check (a)."),
        "Container A has 10 ml of red paint."
    );
    assert_eq!(
        say(&mut e, "CLEAN container A"),
        "You clean container A. It is now empty."
    );
    assert_eq!(say(&mut e, "help."), PaintEnv::help());
}

#[test]
fn parsing_is_strict_in_meaning() {
    let mut e = env(&fixture("red", 1, Container::A));
    for text in [
        "Add green to A",
        "Add purple to A",
        "Add red to C",
        "Add red to",
        "Add red",
        "Add to A",
        "Add",
        "Add red blue to A",
        "Add red onto A",
        "Add red to A B",
        "Check",
        "Check C",
        "Clean",
        "Clean both",
        "Mix red and blue",
        "Pour A into B",
        "help me",
        "",
    ] {
        let out = e.step(text);
        assert_eq!(out.observation, invalid(text), "{text:?}");
        assert!(!out.ok);
    }
    assert_eq!(e.contents(Container::A), Mixture::EMPTY);
}

#[test]
fn goal_needs_the_exact_amount_and_colour_in_the_named_container() {
    let mut e = env(&fixture("orange", 4, Container::B));
    for a in [
        "Add red to A",
        "Add yellow to A",
        "Add red to A",
        "Add yellow to A",
    ] {
        assert!(!e.step(a).goal_reached, "wrong container");
    }
    for a in ["Add red to B", "Add yellow to B", "Add red to B"] {
        assert!(!e.step(a).goal_reached);
    }
    assert!(e.step("Add yellow to B").goal_reached);
    assert!(!e.step("Add yellow to B").goal_reached, "5 ml is too much");
}

#[test]
fn the_solver_tops_up_when_it_can_and_cleans_when_it_must() {
    let mut inst = fixture("purple", 4, Container::A);
    inst.initial[0] = Mixture::of(Red, 1);
    let plan = PaintEnv::solve(TaskId::PaintContaminated, &inst).unwrap_or_default();
    assert_eq!(plan, ["Add red to A", "Add blue to A", "Add blue to A"]);
    inst.initial[0] = Mixture::of(White, 1);
    let plan = PaintEnv::solve(TaskId::PaintContaminated, &inst).unwrap_or_default();
    assert_eq!(plan[0], "Clean A");
    assert_eq!(plan.len(), 5);
    let mut inst = fixture("seagreen", 2, Container::B);
    inst.tube_holds = paper_labels();
    let plan = PaintEnv::solve(TaskId::PaintWronglabel, &inst).unwrap_or_default();
    assert_eq!(plan, ["Add yellow to B", "Add white to B"]);
}

/// Breadth-first search over the target container's contents: the true optimum.
fn shortest_plan_len(inst: &PaintInstance) -> Option<usize> {
    let c = inst.target_container.index();
    let goal = |m: &Mixture| {
        m.total() == inst.target_ml && m.colour() == Some(inst.target_colour.as_str())
    };
    let start = inst.initial[c];
    let mut dist = HashMap::from([(start, 0usize)]);
    let mut queue = VecDeque::from([start]);
    while let Some(m) = queue.pop_front() {
        let d = dist[&m];
        if goal(&m) {
            return Some(d);
        }
        let mut next = vec![Mixture::EMPTY];
        if m.total() < CAPACITY {
            for label in Pigment::ALL {
                let mut n = m;
                n.add(inst.tube_holds[label.index()], 1);
                next.push(n);
            }
        }
        for n in next {
            if let std::collections::hash_map::Entry::Vacant(v) = dist.entry(n) {
                v.insert(d + 1);
                queue.push_back(n);
            }
        }
    }
    None
}

fn suite(task: TaskId) -> Vec<PaintInstance> {
    (0..INSTANCES)
        .map(|i| match crate::env::instance(task, i) {
            Ok(Instance::Paint(p)) => p,
            other => panic!("{task} {i}: {other:?}"),
        })
        .collect()
}

#[test]
fn every_instance_is_certified_and_optimally_solved() {
    for task in TASKS {
        let all = suite(task);
        let mut distinct = all.clone();
        distinct.dedup();
        assert!(distinct.len() > INSTANCES / 2, "{task}: instances vary");
        for (i, inst) in all.iter().enumerate() {
            let plan = PaintEnv::solve(task, inst).unwrap_or_default();
            assert!(!plan.is_empty() && plan.len() <= 100, "{task} {i}");
            assert!(run_reaches_goal(inst, &plan), "{task} {i}: plan works");
            assert_eq!(
                Some(plan.len()),
                shortest_plan_len(inst),
                "{task} {i}: optimal"
            );
            let want = inst.final_contents().unwrap_or_default();
            assert_eq!(want.total(), inst.target_ml);
            assert!(inst.target_ml <= CAPACITY);
            let identity = inst.tube_holds == Pigment::ALL;
            let clean = inst.initial == [Mixture::EMPTY; 2];
            match task {
                TaskId::PaintBasic => assert!(identity && clean, "{task} {i}"),
                TaskId::PaintContaminated => {
                    assert!(identity, "{task} {i}");
                    let dirt = inst.initial[inst.target_container.index()];
                    assert!((1..=2).contains(&dirt.total()), "{task} {i}");
                    assert_eq!(dirt.reduced().total(), 1, "one pigment");
                }
                _ => {
                    assert!(clean, "{task} {i}");
                    let moved = Pigment::ALL
                        .into_iter()
                        .filter(|p| inst.tube_holds[p.index()] != *p)
                        .count();
                    assert!(moved >= 2, "{task} {i}");
                    assert!(
                        Pigment::ALL
                            .into_iter()
                            .any(|p| want.amount(p) > 0 && inst.tube_holds[p.index()] != p),
                        "{task} {i}: touches the recipe"
                    );
                    let mut sorted = inst.tube_holds;
                    sorted.sort();
                    assert_eq!(sorted, Pigment::ALL, "a permutation");
                }
            }
            if task.is_perturbed() {
                let naive = PaintEnv::unperturbed(inst);
                let naive_plan = PaintEnv::solve(task, &naive).unwrap_or_default();
                assert!(run_reaches_goal(&naive, &naive_plan));
                assert!(
                    !run_reaches_goal(inst, &naive_plan),
                    "{task} {i}: the perturbation matters"
                );
            }
        }
    }
}

#[test]
fn generation_is_deterministic() {
    for task in TASKS {
        for i in [0, 17, 49] {
            let a = PaintEnv::generate(task, &mut instance_rng(task, i));
            let b = PaintEnv::generate(task, &mut instance_rng(task, i));
            assert_eq!(a, b);
        }
    }
}

#[test]
fn targets_mix_pure_and_mixed_colours() {
    let all: Vec<PaintInstance> = TASKS.into_iter().flat_map(suite).collect();
    let pure = all
        .iter()
        .filter(|i| Pigment::from_name(&i.target_colour).is_some())
        .count();
    assert!(pure > 0 && pure < all.len());
    assert!(all.iter().any(|i| i.target_colour == "brown"));
    let dirty = suite(TaskId::PaintContaminated);
    let both = dirty
        .iter()
        .filter(|i| i.initial.iter().all(|m| !m.is_empty()))
        .count();
    assert!(
        both > 0 && both < dirty.len(),
        "sometimes both containers: {both}"
    );
}

#[test]
fn texts_never_announce_the_perturbation() {
    let d = PaintEnv::domain();
    assert!(d.contains("10 ml"));
    for c in &colour::COLOURS {
        assert!(d.contains(c.name));
    }
    for word in [
        "contaminat",
        "wrong",
        "mislabel",
        "swap",
        "clean at the start",
    ] {
        assert!(!d.to_lowercase().contains(word), "{word}");
    }
    let obs: Vec<String> = TASKS
        .into_iter()
        .map(|t| PaintEnv::new(t, &suite(t)[0]).initial_observation())
        .collect();
    assert!(obs.iter().all(|o| *o == obs[0]));
}

#[test]
fn view_and_hidden_report_the_truth() {
    let mut inst = fixture("pink", 2, Container::B);
    inst.tube_holds = paper_labels();
    inst.initial[1] = Mixture::of(Black, 1);
    let mut e = env(&inst);
    e.step("Add blue to A");
    let v = e.view();
    assert_eq!(v.containers[0].colour, Some("red"));
    assert_eq!(v.containers[0].rgb, colour::rgb_of("red"));
    assert_eq!(v.containers[1].total, 1);
    assert_eq!(v.containers[1].colour, Some("black"));
    assert_eq!(v.tube_labels, ["red", "yellow", "blue", "white", "black"]);
    assert_eq!(v.capacity, 10);
    assert_eq!(
        v.last_answer.as_deref(),
        Some("You add 1 ml of paste from blue tube into container A.")
    );
    let h = e.hidden();
    assert_eq!(h.tube_holds, paper_labels());
    assert_eq!(h.initial[1], Mixture::of(Black, 1));
}

fn action_text() -> impl Strategy<Value = String> {
    let tube = prop::sample::select(vec!["red", "yellow", "blue", "white", "black", "green"]);
    let cont = prop::sample::select(vec!["A", "B", "C", "a"]);
    prop_oneof![
        4 => (tube, cont.clone()).prop_map(|(t, c)| format!("Add {t} to {c}")),
        1 => cont.clone().prop_map(|c| format!("Clean {c}")),
        1 => cont.prop_map(|c| format!("Check {c}")),
        1 => "[a-z ]{0,12}",
    ]
}

fn labels() -> impl Strategy<Value = [Pigment; 5]> {
    Just(Pigment::ALL.to_vec())
        .prop_shuffle()
        .prop_map(|v| [v[0], v[1], v[2], v[3], v[4]])
}

proptest! {
    #[test]
    fn random_actions_keep_the_invariants(
        holds in labels(),
        dirt in (0u32..=2, 0usize..5),
        actions in prop::collection::vec(action_text(), 0..60),
    ) {
        let mut inst = fixture("green", 4, Container::A);
        inst.tube_holds = holds;
        inst.initial[0] = Mixture::of(Pigment::ALL[dirt.1], dirt.0);
        let mut e = env(&inst);
        for a in &actions {
            let before = [e.contents(Container::A), e.contents(Container::B)];
            let out = e.step(a);
            prop_assert_eq!(out.ok, !(out.observation.starts_with("Failed!") || out.observation.starts_with("Invalid action")));
            prop_assert_eq!(out.goal_reached, e.goal_reached());
            for c in Container::ALL {
                let m = e.contents(c);
                prop_assert!(m.total() <= CAPACITY);
                let grew = m.total() as i64 - before[c.index()].total() as i64;
                prop_assert!(grew == 1 || grew == 0 || m.is_empty());
            }
        }
    }
}
