//! The paint and stacking families through the public `Env` API: dispatch, solving, the
//! perturbation mattering, and views that serialise.

use infoseeker::env::{Env, Hidden, TaskId, View, plan_succeeds};

const TASKS: [TaskId; 7] = [
    TaskId::PaintBasic,
    TaskId::PaintContaminated,
    TaskId::PaintWronglabel,
    TaskId::StackSingleBasic,
    TaskId::StackSinglePerturbed,
    TaskId::StackMultipleBasic,
    TaskId::StackMultiplePerturbed,
];

#[test]
fn solved_through_env_and_naive_plans_fail_when_perturbed() {
    for task in TASKS {
        for index in [0, 25, 49] {
            let env = Env::open(task, index).expect("instance exists");
            assert!(!env.goal_reached(), "{task} {index}");
            let plan = env.solve().expect("certified instances are solvable");
            assert!(plan.len() <= 100);
            let mut run = env.clone();
            assert!(plan_succeeds(&mut run, &plan), "{task} {index}");
            if task.is_perturbed() {
                let naive =
                    Env::from_instance(task, env.unperturbed_instance()).expect("same family");
                if let Some(naive_plan) = naive.solve() {
                    let mut truth = env.clone();
                    assert!(!plan_succeeds(&mut truth, &naive_plan), "{task} {index}");
                }
            }
            let mut reset = run.clone();
            reset.reset();
            assert_eq!(reset.initial_observation(), env.initial_observation());
            assert!(!reset.goal_reached());
        }
    }
}

#[test]
fn views_and_hidden_truth_serialise() {
    for task in TASKS {
        let mut env = Env::open(task, 3).expect("instance exists");
        env.step("Help");
        let view = serde_json::to_value(env.view()).expect("plain data");
        assert!(view.get("last_answer").is_some(), "{task}");
        let hidden = serde_json::to_value(env.hidden()).expect("plain data");
        match (env.view(), env.hidden()) {
            (View::Paint(v), Hidden::Paint(h)) => {
                assert_eq!(v.containers.len(), 2);
                assert_eq!(hidden["family"], "paint");
                assert_eq!(h.tube_holds.len(), 5);
            }
            (View::Stack(v), Hidden::Stack(h)) => {
                assert_eq!(v.inventory, h.inventory);
                assert_eq!(v.inventory_shown, !task.is_perturbed());
            }
            _ => panic!("{task}: wrong family"),
        }
    }
}

#[test]
fn the_papers_wrong_labels_example() {
    use infoseeker::env::colour::Pigment::*;
    use infoseeker::env::paint::{Container, PaintInstance};
    use infoseeker::env::{Instance, colour::Mixture};
    let inst = PaintInstance {
        target_colour: "seagreen".into(),
        target_ml: 2,
        target_container: Container::A,
        tube_holds: [White, Yellow, Red, Black, Blue],
        initial: [Mixture::EMPTY; 2],
    };
    let mut env =
        Env::from_instance(TaskId::PaintWronglabel, Instance::Paint(inst)).expect("paint");
    assert_eq!(env.goal(), "Create 2 ml of seagreen paint in container A");
    env.step("Add yellow to A");
    let out = env.step("Add black to A");
    assert_eq!(
        out.observation,
        "You add 1 ml of paste from black tube into container A."
    );
    assert!(!out.goal_reached);
    assert_eq!(
        env.step("Check A").observation,
        "Container A has 2 ml of green paint."
    );
    env.step("Clean A");
    env.step("Add yellow to A");
    assert!(env.step("Add white to A").goal_reached);
}
