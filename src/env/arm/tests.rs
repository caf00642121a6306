use super::*;
use crate::env::{self, INSTANCES, Instance, instance_rng};
use proptest::prelude::*;

fn env_with(target: [f64; 2], offset: [f64; 2]) -> ArmEnv {
    ArmEnv::new(TaskId::ArmPerturbed, &ArmInstance { target, offset })
}

fn check_text(env: &mut ArmEnv) -> String {
    env.step("Check").observation
}

const START_CHECK: &str =
    "Joint positions: 'Joint 0': [0.00, 0.00] 'Joint 1': [2.00, 0.00] 'Gripper': [3.00, 0.00]";

#[test]
fn paper_fixtures_hold() {
    let mut env = env_with([1.0, 0.0], [0.0, 0.0]);
    assert_eq!(env.initial_observation(), START_CHECK);
    let blocked = env.step("Move 1.0 0.0");
    assert_eq!(blocked.observation, COLLISION);
    assert!(!blocked.ok && !blocked.goal_reached);
    assert_eq!(check_text(&mut env), START_CHECK);
    let first = env.step("Move 2.0 0.0");
    assert_eq!(first.observation, SUCCESS);
    assert!(first.ok && !first.goal_reached);
    assert_eq!(
        check_text(&mut env),
        "Joint positions: 'Joint 0': [0.00, 0.00] 'Joint 1': [1.75, -0.97] 'Gripper': [2.00, 0.00]"
    );
    let last = env.step("Move 1.0 0.0");
    assert_eq!(last.observation, SUCCESS);
    assert!(last.goal_reached && env.goal_reached());
}

#[test]
fn out_of_reach_moves_nothing() {
    let mut env = env_with([1.0, 2.0], [0.0, 0.0]);
    for far in ["Move 0.5 0.0", "Move 3.1 0.0", "Move 0 0", "Move -2.5 2.5"] {
        let out = env.step(far);
        assert_eq!(out.observation, OUT_OF_REACH, "{far}");
        assert!(!out.ok);
    }
    assert_eq!(check_text(&mut env), START_CHECK);
}

#[test]
fn the_offset_shifts_every_commanded_target() {
    // The paper's example offset (1, 0): commanding [1.0, 0.0] sends the gripper to [2.0, 0.0].
    let mut env = env_with([2.0, 0.0], [1.0, 0.0]);
    let out = env.step("Move 1.0 0.0");
    assert_eq!(out.observation, SUCCESS);
    assert!(out.goal_reached);
    assert!(check_text(&mut env).ends_with("'Gripper': [2.00, 0.00]"));
    // A command in reach whose shifted target is not is refused.
    assert_eq!(env.step("Move 2.5 0.0").observation, OUT_OF_REACH);
    let mut other = env_with([2.0, 0.0], [-0.1, -0.1]);
    assert_eq!(other.step("Move 2.0 0.0").observation, SUCCESS);
    assert!(check_text(&mut other).ends_with("'Gripper': [1.90, -0.10]"));
    assert!(!other.goal_reached());
}

#[test]
fn help_and_invalid_answers() {
    let mut env = env_with([1.0, 2.0], [0.0, 0.0]);
    let help = env.step("help");
    assert_eq!(help.observation, ArmEnv::help());
    assert!(help.ok && help.observation.contains("Move x y"));
    for bad in [
        "jump",
        "Move",
        "Move 1.0",
        "Move 1.0 2.0 3.0",
        "Move x 2.0",
        "Move 1e3 0",
        "Check now",
        "",
    ] {
        let out = env.step(bad);
        assert_eq!(out.observation, parse::invalid(bad), "{bad}");
        assert!(!out.ok);
    }
    assert_eq!(check_text(&mut env), START_CHECK);
}

#[test]
fn lenient_forms_are_understood() {
    for form in [
        "move 2.0 0.0",
        "MOVE 2 0",
        "Move 2.0, 0.0",
        "Move [2.0, 0.0]",
        "Move (2, 0).",
        "'Move 2.0 0.0'",
        "\"Move 2.0 0.0.\"",
        "  Move   2.0   0  ",
        "Move +2.0 -0.0",
    ] {
        let mut env = env_with([2.0, 0.0], [0.0, 0.0]);
        assert_eq!(env.step(form).observation, SUCCESS, "{form}");
        assert!(env.goal_reached(), "{form}");
    }
    let mut env = env_with([2.0, 0.0], [0.0, 0.0]);
    assert_eq!(env.step("CHECK.").observation, START_CHECK);
    assert_eq!(env.step("'help'").observation, HELP);
}

#[test]
fn goal_tolerance_is_five_hundredths() {
    let mut near = env_with([2.0, 0.0], [0.0, 0.0]);
    assert!(near.step("Move 2.04 0.0").goal_reached);
    let mut far = env_with([2.0, 0.0], [0.0, 0.0]);
    assert!(!far.step("Move 2.06 0.0").goal_reached);
}

#[test]
fn view_shows_the_ghost_beside_the_actual_pose() {
    let mut env = env_with([2.0, 0.0], [1.0, 0.0]);
    let v = env.view();
    assert_eq!(v.joints, [[0.0, 0.0], [2.0, 0.0], [3.0, 0.0]]);
    assert_eq!((v.commanded, v.ghost, v.last_answer), (None, None, None));
    assert_eq!(v.obstacles.len(), 10);
    env.step("Move 1.0 0.0");
    let v = env.view();
    assert_eq!(v.commanded, Some([1.0, 0.0]));
    let ghost = v.ghost.unwrap();
    assert!((ghost[2][0] - 1.0).abs() < 1e-9 && ghost[2][1].abs() < 1e-9);
    assert!((v.joints[2][0] - 2.0).abs() < 1e-9);
    assert_eq!(v.last_answer.as_deref(), Some(SUCCESS));
    env.step("Move 0.2 0.0");
    assert_eq!(env.view().ghost, None);
    assert_eq!(env.hidden(), ArmHidden { offset: [1.0, 0.0] });
}

#[test]
fn domain_and_goal_texts() {
    let env = env_with([1.0, -2.0], [0.3, 0.0]);
    assert_eq!(
        env.goal(),
        "move the gripper to [1.0, -2.0] without touching any obstacle"
    );
    let d = ArmEnv::domain();
    for centre in OBSTACLES {
        assert!(d.contains(&format!("[{:.1}, {:.1}]", centre[0], centre[1])));
    }
    assert!(!d.to_lowercase().contains("offset"));
}

#[test]
fn planned_commands_are_written_plainly() {
    assert_eq!(
        move_command(Point2::new(1.3, 2.0), [0.1, -0.2]),
        "Move 1.2 2.2"
    );
    assert_eq!(
        move_command(Point2::new(0.1, 0.0), [0.1, 0.25]),
        "Move 0.0 -0.25"
    );
}

fn generated(task: TaskId) -> Vec<ArmInstance> {
    (0..INSTANCES)
        .map(|i| match env::instance(task, i) {
            Ok(Instance::Arm(a)) => a,
            other => panic!("{task} {i}: {other:?}"),
        })
        .collect()
}

#[test]
fn every_instance_is_certified() {
    let started = std::time::Instant::now();
    for task in [TaskId::ArmBasic, TaskId::ArmPerturbed] {
        let mut lengths = std::collections::BTreeMap::new();
        for (i, inst) in generated(task).iter().enumerate() {
            let t = Point2::new(inst.target[0], inst.target[1]);
            assert!(
                (t.x * 10.0 - (t.x * 10.0).round()).abs() < 1e-9
                    && (t.y * 10.0 - (t.y * 10.0).round()).abs() < 1e-9
            );
            assert!(planner::safe_pose(t).is_some(), "{task} {i}");
            let plan = ArmEnv::solve(task, inst).unwrap_or_else(|| panic!("{task} {i}"));
            assert!(!plan.is_empty() && plan.len() <= 100, "{task} {i}");
            assert!(
                env::plan_reaches_goal::<ArmEnv>(task, inst, &plan),
                "{task} {i}"
            );
            *lengths.entry(plan.len()).or_insert(0) += 1;
            if task.is_perturbed() {
                assert_ne!(inst.offset, [0.0, 0.0]);
                assert!(inst.offset.iter().all(|o| OFFSET_STEPS.contains(o)));
                let naive = ArmEnv::solve(task, &ArmEnv::unperturbed(inst)).unwrap_or_default();
                assert!(
                    !env::plan_reaches_goal::<ArmEnv>(task, inst, &naive),
                    "{task} {i}: the perturbation does not matter"
                );
            } else {
                assert_eq!(inst.offset, [0.0, 0.0]);
            }
        }
        // Both direct targets and detours occur.
        assert!(lengths.keys().any(|&n| n == 1), "{task} {lengths:?}");
        assert!(lengths.keys().any(|&n| n >= 2), "{task} {lengths:?}");
        println!("{task}: plan lengths {lengths:?}");
    }
    println!(
        "arm: 100 instances generated and certified in {:?}",
        started.elapsed()
    );
}

#[test]
fn generation_is_deterministic() {
    for task in [TaskId::ArmBasic, TaskId::ArmPerturbed] {
        for i in [0, 17, 49] {
            let a = ArmEnv::generate(task, &mut instance_rng(task, i));
            let b = ArmEnv::generate(task, &mut instance_rng(task, i));
            assert_eq!(a, b);
        }
    }
    assert_ne!(
        generated(TaskId::ArmBasic)[0],
        generated(TaskId::ArmBasic)[1]
    );
}

#[test]
fn solver_finds_the_paper_detour() {
    let inst = ArmInstance {
        target: [1.0, 0.0],
        offset: [0.0, 0.0],
    };
    let plan = ArmEnv::solve(TaskId::ArmBasic, &inst).unwrap();
    assert_eq!(plan.len(), 2);
    assert!(env::plan_reaches_goal::<ArmEnv>(
        TaskId::ArmBasic,
        &inst,
        &plan
    ));
    // Under an offset the same route is commanded shifted back.
    let shifted = ArmInstance {
        offset: [0.5, -0.3],
        ..inst.clone()
    };
    let plan = ArmEnv::solve(TaskId::ArmPerturbed, &shifted).unwrap();
    assert!(env::plan_reaches_goal::<ArmEnv>(
        TaskId::ArmPerturbed,
        &shifted,
        &plan
    ));
    assert_eq!(plan.last().map(String::as_str), Some("Move 0.5 0.3"));
}

fn action() -> impl Strategy<Value = String> {
    prop_oneof![
        (-35i32..=35, -35i32..=35).prop_map(|(x, y)| format!(
            "Move {} {}",
            f64::from(x) / 10.0,
            f64::from(y) / 10.0
        )),
        (-3.5f64..3.5, -3.5f64..3.5).prop_map(|(x, y)| format!("move [{x:.3}, {y:.3}]")),
        Just("Check".to_string()),
        Just("Help".to_string()),
        "[ -~]{0,12}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn random_actions_keep_the_arm_clear(
        target in (0usize..INSTANCES),
        offset in (0usize..11, 0usize..11),
        actions in proptest::collection::vec(action(), 0..25),
    ) {
        let inst = ArmInstance {
            target: generated_target(target),
            offset: [OFFSET_STEPS[offset.0], OFFSET_STEPS[offset.1]],
        };
        let mut env = ArmEnv::new(TaskId::ArmPerturbed, &inst);
        for a in &actions {
            let before = env.pose();
            let out = env.step(a);
            prop_assert!(!out.observation.is_empty());
            prop_assert_eq!(out.goal_reached, env.goal_reached());
            if !out.ok {
                prop_assert_eq!(env.pose(), before);
            }
            let [j0, j1, g] = env.pose().joints();
            for [cx, cy] in OBSTACLES {
                let c = Point2::new(cx, cy);
                prop_assert!(kinematics::distance_to_segment(j0, j1, c) >= OBSTACLE_RADIUS - 1e-9);
                prop_assert!(kinematics::distance_to_segment(j1, g, c) >= OBSTACLE_RADIUS - 1e-9);
            }
            prop_assert!(kinematics::in_reach(g) || (g.coords.norm() - 3.0).abs() < 1e-9);
        }
    }
}

fn generated_target(i: usize) -> [f64; 2] {
    use std::sync::OnceLock;
    static TARGETS: OnceLock<Vec<[f64; 2]>> = OnceLock::new();
    TARGETS.get_or_init(|| {
        generated(TaskId::ArmBasic)
            .into_iter()
            .map(|a| a.target)
            .collect()
    })[i]
}

#[test]
fn runs_behind_the_generic_env() {
    let mut e = env::Env::open(TaskId::ArmPerturbed, 0).unwrap();
    let Instance::Arm(inst) = e.instance().clone() else {
        panic!("not an arm instance")
    };
    let hidden = serde_json::to_value(e.hidden()).unwrap();
    assert_eq!(hidden["family"], "arm");
    assert_eq!(hidden["offset"][0].as_f64(), Some(inst.offset[0]));
    assert_eq!(e.initial_observation(), START_CHECK);
    let plan = e.solve().unwrap();
    assert!(env::plan_succeeds(&mut e, &plan));
    let view = serde_json::to_value(e.view()).unwrap();
    assert_eq!(view["family"], "arm");
    assert!(view["ghost"].is_array());
    e.reset();
    assert!(!e.goal_reached());
    assert_eq!(e.step("Check").observation, START_CHECK);
}
