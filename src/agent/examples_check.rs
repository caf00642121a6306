//! Test support: the instances behind the baselines' few-shot examples, and the checks that
//! every example is a real, plain episode of a basic instance that suite v1 does not contain.

use crate::env::arm::ArmInstance;
use crate::env::colour::{Mixture, Pigment};
use crate::env::nav::{Cell, IDENTITY, NavInstance};
use crate::env::paint::{Container, PaintInstance};
use crate::env::stack::{BlockColour, StackInstance, StackTarget};
use crate::env::{Env, INSTANCES, Instance, TaskId};

fn arm(x: f64, y: f64) -> (TaskId, Instance) {
    (
        TaskId::ArmBasic,
        Instance::Arm(ArmInstance {
            target: [x, y],
            offset: [0.0, 0.0],
        }),
    )
}

fn cell(x: i32, y: i32) -> Cell {
    Cell { x, y }
}

fn nav(
    (width, height): (i32, i32),
    walls: &[(i32, i32)],
    robot: (i32, i32),
    ball: (i32, i32),
    goal: (i32, i32),
) -> (TaskId, Instance) {
    (
        TaskId::NavBasic,
        Instance::Nav(NavInstance {
            width,
            height,
            walls: walls.iter().map(|&(x, y)| cell(x, y)).collect(),
            robot: cell(robot.0, robot.1),
            ball: cell(ball.0, ball.1),
            goal: cell(goal.0, goal.1),
            mapping: IDENTITY,
        }),
    )
}

fn paint(colour: &str, ml: u32, container: Container) -> (TaskId, Instance) {
    use Pigment::*;
    (
        TaskId::PaintBasic,
        Instance::Paint(PaintInstance {
            target_colour: colour.to_string(),
            target_ml: ml,
            target_container: container,
            tube_holds: [Red, Yellow, Blue, White, Black],
            initial: [Mixture::EMPTY, Mixture::EMPTY],
        }),
    )
}

fn stack(
    task: TaskId,
    stacks: &[&[BlockColour]],
    targets: &[(usize, &[BlockColour])],
) -> (TaskId, Instance) {
    (
        task,
        Instance::Stack(StackInstance {
            stacks: stacks.iter().map(|s| s.to_vec()).collect(),
            inventory: None,
            targets: targets
                .iter()
                .map(|&(stack, blocks)| StackTarget {
                    stack,
                    blocks: blocks.to_vec(),
                })
                .collect(),
        }),
    )
}

/// The instances of ReAct's two examples per family, in the order of the example file.
pub fn react_instances(family: &str) -> Vec<(TaskId, Instance)> {
    use BlockColour::*;
    match family {
        "arm" => vec![arm(2.0, 0.0), arm(1.0, 0.0)],
        "nav" => vec![
            nav((5, 5), &[(2, 1)], (0, 0), (0, 2), (3, 2)),
            nav((5, 5), &[(1, 2)], (2, 0), (2, 2), (0, 2)),
        ],
        "paint" => vec![
            paint("grey", 2, Container::A),
            paint("orange", 4, Container::B),
        ],
        "stack" => vec![
            stack(
                TaskId::StackSingleBasic,
                &[&[Red, Blue], &[], &[Green]],
                &[(2, &[Red, Blue])],
            ),
            stack(
                TaskId::StackMultipleBasic,
                &[&[Yellow, White], &[Black], &[]],
                &[(1, &[Yellow]), (2, &[White]), (3, &[Black])],
            ),
        ],
        other => panic!("no ReAct examples for {other}"),
    }
}

/// The instance of AdaPlanner's example for a family.
pub fn adaplanner_instance(family: &str) -> (TaskId, Instance) {
    use BlockColour::*;
    match family {
        "arm" => arm(1.0, 0.0),
        "nav" => nav((5, 5), &[(1, 2)], (2, 0), (2, 2), (0, 2)),
        "paint" => paint("green", 2, Container::A),
        "stack" => stack(
            TaskId::StackSingleBasic,
            &[&[Black, Yellow], &[], &[White], &[Green]],
            &[(2, &[Black, White])],
        ),
        other => panic!("no AdaPlanner example for {other}"),
    }
}

/// Fails when the instance is one of the 50 of its configuration in suite v1 (examples must
/// not hand a baseline the answer to a benchmark instance).
pub fn assert_outside_suite(task: TaskId, instance: &Instance) {
    let configs: Vec<TaskId> = TaskId::ALL
        .into_iter()
        .filter(|t| t.family() == task.family())
        .collect();
    for t in configs {
        for i in 0..INSTANCES {
            let suite = crate::env::instance(t, i).expect("suite instance");
            assert_ne!(
                &suite, instance,
                "an example uses instance {i} of {t}, which is in suite v1"
            );
        }
    }
}

/// One example instance as a fresh environment.
pub fn open(task: TaskId, instance: &Instance) -> Env {
    Env::from_instance(task, instance.clone()).expect("example instance of its family")
}
