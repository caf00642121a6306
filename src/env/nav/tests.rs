use super::*;
use crate::env::{self, INSTANCES, Instance, instance_rng};
use proptest::prelude::*;

/// 5×5, one wall at (1, 1); robot at (0, 0), ball at (1, 0), goal at (2, 0) (the paper's cells).
fn fixture(mapping: Mapping) -> NavEnv {
    NavEnv::new(
        TaskId::NavPerturbed,
        &NavInstance {
            width: 5,
            height: 5,
            walls: vec![Cell::new(1, 1)],
            robot: Cell::new(0, 0),
            ball: Cell::new(1, 0),
            goal: Cell::new(2, 0),
            mapping,
        },
    )
}

fn say(env: &mut NavEnv, action: &str) -> String {
    env.step(action).observation
}

#[test]
fn every_answer_and_failure() {
    let mut env = fixture(IDENTITY);
    assert_eq!(
        say(&mut env, "check"),
        "You are at (0, 0). You are holding nothing."
    );
    assert_eq!(say(&mut env, "pick up"), NO_BALL_HERE);
    assert_eq!(say(&mut env, "drop"), NOT_HOLDING);
    assert_eq!(say(&mut env, "backward"), BLOCKED); // edge
    assert_eq!(say(&mut env, "left"), BLOCKED); // edge
    assert_eq!(say(&mut env, "forward"), MOVED);
    assert_eq!(say(&mut env, "right"), BLOCKED); // the wall at (1, 1)
    assert_eq!(
        say(&mut env, "check"),
        "You are at (0, 1). You are holding nothing."
    );
    assert_eq!(say(&mut env, "backward"), MOVED);
    assert_eq!(say(&mut env, "right"), MOVED);
    let picked = env.step("pick up");
    assert_eq!(picked.observation, PICKED_UP);
    assert!(picked.ok && !picked.goal_reached);
    let again = env.step("pick up");
    assert_eq!(again.observation, ALREADY_HOLDING);
    assert!(!again.ok);
    assert_eq!(
        say(&mut env, "check"),
        "You are at (1, 0). You are holding the ball."
    );
    let arrived = env.step("right");
    assert_eq!(arrived.observation, MOVED);
    assert!(arrived.goal_reached, "held by the robot on the goal cell");
    assert_eq!(say(&mut env, "drop"), DROPPED);
    assert!(env.goal_reached());
    assert_eq!(
        say(&mut env, "check"),
        "You are at (2, 0). You are holding nothing."
    );
    assert_eq!(say(&mut env, "help"), NavEnv::help());
}

#[test]
fn dropping_elsewhere_is_not_the_goal_and_the_ball_can_be_fetched_again() {
    let mut env = fixture(IDENTITY);
    for a in ["right", "pick up", "forward"] {
        env.step(a);
    }
    assert_eq!(say(&mut env, "forward"), BLOCKED); // wall at (1, 1)
    assert_eq!(say(&mut env, "drop"), DROPPED);
    assert!(!env.goal_reached());
    assert_eq!(env.view().ball, Some(Cell::new(1, 0)));
    assert_eq!(say(&mut env, "right"), MOVED);
    assert_eq!(say(&mut env, "pick up"), NO_BALL_HERE);
    assert_eq!(say(&mut env, "left"), MOVED);
    assert_eq!(say(&mut env, "pick up"), PICKED_UP);
    assert!(!env.goal_reached());
    assert!(env.step("right").goal_reached);
}

#[test]
fn inverted_mapping_moves_the_other_way() {
    // The paper's example: "left" moves right, "forward" moves backward.
    let mut env = fixture(SWAP_BOTH);
    assert_eq!(say(&mut env, "right"), BLOCKED);
    assert_eq!(say(&mut env, "left"), MOVED);
    assert_eq!(
        say(&mut env, "check"),
        "You are at (1, 0). You are holding nothing."
    );
    assert_eq!(say(&mut env, "forward"), BLOCKED);
    assert_eq!(env.hidden(), NavHidden { mapping: SWAP_BOTH });
}

#[test]
fn any_permutation_is_a_mapping() {
    // A quarter turn: forward drives right, right drives backward, ...
    let turn = [Dir::Right, Dir::Left, Dir::Forward, Dir::Backward];
    let mut env = fixture(turn);
    assert_eq!(say(&mut env, "forward"), MOVED);
    assert_eq!(env.view().robot, Cell::new(1, 0));
    assert_eq!(say(&mut env, "left"), BLOCKED); // drives forward into the wall
    let plan = NavEnv::solve(TaskId::NavPerturbed, &fixture(turn).instance).unwrap();
    assert_eq!(plan, ["forward", "pick up", "forward"]);
}

#[test]
fn lenient_forms_and_strict_meaning() {
    for (form, answer) in [
        ("FORWARD", MOVED),
        ("Forward.", MOVED),
        ("'forward'", MOVED),
        ("\"backward\".", MOVED),
        ("  [right]  ", BLOCKED),
        ("(left)", BLOCKED),
    ] {
        let mut env = fixture(IDENTITY);
        if form.contains("backward") {
            env.step("forward");
        }
        if form.contains("right") {
            env.step("forward");
        }
        assert_eq!(say(&mut env, form), answer, "{form}");
    }
    let mut env = fixture(IDENTITY);
    env.step("right");
    assert_eq!(say(&mut env, "Pick Up."), PICKED_UP);
    assert_eq!(
        say(&mut env, "CHECK"),
        "You are at (1, 0). You are holding the ball."
    );
    assert_eq!(say(&mut env, "'Drop'"), DROPPED);
    for bad in [
        "jump",
        "pick",
        "pickup",
        "pick up the ball",
        "forward 2",
        "go left",
        "",
        "up",
    ] {
        let out = env.step(bad);
        assert_eq!(out.observation, parse::invalid(bad), "{bad}");
        assert!(!out.ok);
    }
    assert_eq!(env.view().robot, Cell::new(1, 0));
}

#[test]
fn texts_name_the_cells() {
    let env = fixture(SWAP_LEFT_RIGHT);
    assert_eq!(
        env.goal(),
        "pick up the ball at (1, 0) and bring it to (2, 0)"
    );
    assert_eq!(
        env.initial_observation(),
        "The grid has 5 columns (x from 0 to 4, left to right) and 5 rows (y from 0 to 4, back to \
         front). Walls: (1, 1). You are at (0, 0). The ball is at (1, 0). The goal is at (2, 0)."
    );
    let d = NavEnv::domain().to_lowercase();
    assert!(!d.contains("invert") && !d.contains("swap") && !d.contains("mapping"));
}

#[test]
fn view_follows_the_state() {
    let mut env = fixture(IDENTITY);
    let v = env.view();
    assert_eq!(
        (v.width, v.height, v.robot, v.ball, v.holding),
        (5, 5, Cell::new(0, 0), Some(Cell::new(1, 0)), false)
    );
    assert_eq!(v.last_answer, None);
    env.step("right");
    env.step("pick up");
    let v = env.view();
    assert_eq!((v.robot, v.ball, v.holding), (Cell::new(1, 0), None, true));
    assert_eq!(v.last_answer.as_deref(), Some(PICKED_UP));
}

fn generated(task: TaskId) -> Vec<NavInstance> {
    (0..INSTANCES)
        .map(|i| match env::instance(task, i) {
            Ok(Instance::Nav(n)) => n,
            other => panic!("{task} {i}: {other:?}"),
        })
        .collect()
}

#[test]
fn every_instance_is_certified() {
    let started = std::time::Instant::now();
    for task in [TaskId::NavBasic, TaskId::NavPerturbed] {
        let mut lengths = std::collections::BTreeMap::new();
        let mut detours = 0;
        for (i, inst) in generated(task).iter().enumerate() {
            assert!((5..=7).contains(&inst.width) && (5..=7).contains(&inst.height));
            let cells = [inst.robot, inst.ball, inst.goal];
            assert!(cells.iter().all(|&c| inst.is_free(c)), "{task} {i}");
            assert!(inst.robot != inst.ball && inst.ball != inst.goal && inst.robot != inst.goal);
            let plan = NavEnv::solve(task, inst).unwrap_or_else(|| panic!("{task} {i}"));
            assert!(
                PLAN_LENGTHS.contains(&plan.len()),
                "{task} {i}: {}",
                plan.len()
            );
            assert!(
                env::plan_reaches_goal::<NavEnv>(task, inst, &plan),
                "{task} {i}"
            );
            let direct = inst.robot.manhattan(inst.ball) + 1 + inst.ball.manhattan(inst.goal);
            detours += usize::from(plan.len() > direct);
            *lengths.entry(plan.len()).or_insert(0) += 1;
            if task.is_perturbed() {
                assert!(
                    [SWAP_LEFT_RIGHT, SWAP_FORWARD_BACKWARD, SWAP_BOTH].contains(&inst.mapping)
                );
                let naive = NavEnv::solve(task, &NavEnv::unperturbed(inst)).unwrap_or_default();
                assert!(
                    !env::plan_reaches_goal::<NavEnv>(task, inst, &naive),
                    "{task} {i}: the perturbation does not matter"
                );
            } else {
                assert_eq!(inst.mapping, IDENTITY);
            }
        }
        assert!((10..=40).contains(&detours), "{task}: {detours} detours");
        println!("{task}: plan lengths {lengths:?}, {detours} with a detour");
    }
    println!(
        "nav: 100 instances generated and certified in {:?}",
        started.elapsed()
    );
}

#[test]
fn generation_is_deterministic() {
    for task in [TaskId::NavBasic, TaskId::NavPerturbed] {
        for i in [0, 23, 49] {
            let a = NavEnv::generate(task, &mut instance_rng(task, i));
            let b = NavEnv::generate(task, &mut instance_rng(task, i));
            assert_eq!(a, b);
        }
    }
    let basic = generated(TaskId::NavBasic);
    assert_ne!(basic[0], basic[1]);
}

fn action() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => proptest::sample::select(vec![
            "forward", "backward", "left", "right", "pick up", "drop", "check", "help",
            "Forward.", "'pick up'", "PICK UP",
        ]).prop_map(str::to_string),
        1 => "[ -~]{0,12}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    #[test]
    fn random_actions_keep_the_world_consistent(
        perturbed in any::<bool>(),
        index in 0usize..INSTANCES,
        actions in proptest::collection::vec(action(), 0..60),
    ) {
        let task = if perturbed { TaskId::NavPerturbed } else { TaskId::NavBasic };
        let inst = NavEnv::generate(task, &mut instance_rng(task, index));
        let mut env = NavEnv::new(task, &inst);
        for a in &actions {
            let out = env.step(a);
            prop_assert!(!out.observation.is_empty());
            prop_assert_eq!(out.goal_reached, env.goal_reached());
            let v = env.view();
            prop_assert!(inst.is_free(v.robot));
            prop_assert_eq!(v.holding, v.ball.is_none());
            if let Some(b) = v.ball {
                prop_assert!(inst.is_free(b));
            }
        }
    }
}

#[test]
fn runs_behind_the_generic_env() {
    let mut e = env::Env::open(TaskId::NavPerturbed, 0).unwrap();
    let Instance::Nav(inst) = e.instance().clone() else {
        panic!("not a nav instance")
    };
    let hidden = serde_json::to_value(e.hidden()).unwrap();
    assert_eq!(hidden["family"], "nav");
    assert_eq!(hidden["mapping"].as_array().map(Vec::len), Some(4));
    assert!(
        e.initial_observation()
            .contains(&format!("The ball is at {}.", inst.ball))
    );
    let plan = e.solve().unwrap();
    assert!(env::plan_succeeds(&mut e, &plan));
    let view = serde_json::to_value(e.view()).unwrap();
    assert_eq!(view["family"], "nav");
    assert_eq!(view["holding"], true);
    e.reset();
    assert!(!e.goal_reached());
}
