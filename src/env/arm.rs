//! Robot arm control (`arm/basic`, `arm/perturbed`): move a planar two-link arm's gripper to a
//! target around fixed obstacles; in `perturbed` every commanded target is shifted by a hidden
//! offset.

pub mod kinematics;
pub mod planner;

use super::parse::{self, invalid, number};
use super::{Dynamics, Outcome, SuiteRng, TaskId, fmt2};
use kinematics::{OBSTACLE_RADIUS, OBSTACLES, Pose, inverse_kinematics, path_is_free};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

/// The gripper must come this close to the target.
pub const GOAL_TOLERANCE: f64 = 0.05;
/// The values each component of a perturbed offset is drawn from.
pub const OFFSET_STEPS: [f64; 11] = [-1.0, -0.5, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.5, 1.0];
/// Generated instances need at most this many moves (well within the step budget).
const MAX_PLAN_MOVES: usize = 10;

pub const SUCCESS: &str = "Success!";
pub const OUT_OF_REACH: &str = "Failed! Target is out of reach. Move aborted.";
pub const COLLISION: &str = "Failed! Collision detected along the path. Move aborted.";

/// One arm instance: the target and the hidden offset added to every commanded target
/// (`[0.0, 0.0]` in `basic`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmInstance {
    pub target: [f64; 2],
    pub offset: [f64; 2],
}

/// What the playground draws.
#[derive(Clone, Debug, Serialize)]
pub struct ArmView {
    /// `Joint 0`, `Joint 1`, gripper: where the arm actually is.
    pub joints: [[f64; 2]; 3],
    pub obstacles: Vec<[f64; 2]>,
    pub obstacle_radius: f64,
    pub target: [f64; 2],
    /// The target of the last `Move` as the agent wrote it.
    pub commanded: Option<[f64; 2]>,
    /// Where the joints would be had the arm gone exactly to `commanded` (`None` when that is
    /// out of reach or nothing was commanded yet).
    pub ghost: Option<[[f64; 2]; 3]>,
    pub last_answer: Option<String>,
}

/// The perturbation: the offset added to every commanded target.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArmHidden {
    pub offset: [f64; 2],
}

#[derive(Clone, Debug)]
pub struct ArmEnv {
    instance: ArmInstance,
    pose: Pose,
    commanded: Option<[f64; 2]>,
    last_answer: Option<String>,
}

enum Action {
    Move(f64, f64),
    Check,
    Help,
}

fn parse_action(text: &str) -> Option<Action> {
    let w = parse::words(text);
    let w: Vec<&str> = w.iter().map(String::as_str).collect();
    match w.as_slice() {
        ["move", x, y] => Some(Action::Move(number(x)?, number(y)?)),
        ["check"] => Some(Action::Check),
        ["help"] => Some(Action::Help),
        _ => None,
    }
}

fn as_array(p: Point2<f64>) -> [f64; 2] {
    [p.x, p.y]
}

fn joint_array(pose: Pose) -> [[f64; 2]; 3] {
    pose.joints().map(as_array)
}

/// One decimal, `-0.0` shown as `0.0` (targets are on the 0.1 lattice).
fn fmt1(x: f64) -> String {
    let s = format!("{x:.1}");
    if s == "-0.0" { "0.0".to_string() } else { s }
}

/// A coordinate of a planned command: as short as it can be written without losing precision.
fn command_number(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0');
    let s = if s.ends_with('.') {
        format!("{s}0")
    } else {
        s.to_string()
    };
    if s == "-0.0" { "0.0".to_string() } else { s }
}

/// The `Move` that sends the gripper to `at` under `offset`.
pub fn move_command(at: Point2<f64>, offset: [f64; 2]) -> String {
    format!(
        "Move {} {}",
        command_number(at.x - offset[0]),
        command_number(at.y - offset[1])
    )
}

impl ArmEnv {
    fn check_answer(&self) -> String {
        let [j0, j1, g] = joint_array(self.pose);
        let p = |a: [f64; 2]| format!("[{}, {}]", fmt2(a[0]), fmt2(a[1]));
        format!(
            "Joint positions: 'Joint 0': {} 'Joint 1': {} 'Gripper': {}",
            p(j0),
            p(j1),
            p(g)
        )
    }

    fn do_move(&mut self, x: f64, y: f64) -> &'static str {
        self.commanded = Some([x, y]);
        let [ox, oy] = self.instance.offset;
        let Some(goal) = inverse_kinematics(Point2::new(x + ox, y + oy)) else {
            return OUT_OF_REACH;
        };
        if !path_is_free(self.pose, goal) {
            return COLLISION;
        }
        self.pose = goal;
        SUCCESS
    }

    /// The current joint angles.
    pub fn pose(&self) -> Pose {
        self.pose
    }
}

fn draw_offset(rng: &mut SuiteRng) -> [f64; 2] {
    loop {
        let offset = [*rng.pick(&OFFSET_STEPS), *rng.pick(&OFFSET_STEPS)];
        if offset != [0.0, 0.0] {
            return offset;
        }
    }
}

/// A target on the 0.1 lattice that the arm can hold without collision, away from the start.
fn draw_target(rng: &mut SuiteRng) -> [f64; 2] {
    loop {
        let t = Point2::new(
            rng.range(-30, 30) as f64 / 10.0,
            rng.range(-30, 30) as f64 / 10.0,
        );
        let at_start = (t - Pose::START.gripper()).norm() <= GOAL_TOLERANCE;
        if !at_start && planner::safe_pose(t).is_some() {
            return as_array(t);
        }
    }
}

impl Dynamics for ArmEnv {
    type Instance = ArmInstance;
    type View = ArmView;
    type Hidden = ArmHidden;

    fn new(_task: TaskId, instance: &ArmInstance) -> Self {
        ArmEnv {
            instance: instance.clone(),
            pose: Pose::START,
            commanded: None,
            last_answer: None,
        }
    }

    fn generate(task: TaskId, rng: &mut SuiteRng) -> ArmInstance {
        // Two in five instances take one move, two in five a detour of two moves, one in five
        // three moves or more.
        let wanted = *rng.pick(&[1, 1, 2, 2, 3]);
        let mut tries = 0;
        loop {
            tries += 1;
            let target = draw_target(rng);
            let offset = if task.is_perturbed() {
                draw_offset(rng)
            } else {
                [0.0, 0.0]
            };
            let instance = ArmInstance { target, offset };
            let Some(plan) = Self::solve(task, &instance) else {
                continue;
            };
            // After many tries any certified instance will do, so generation always ends.
            if plan.len().min(3) != wanted && tries < 500 {
                continue;
            }
            if plan.len() > MAX_PLAN_MOVES
                || !super::plan_reaches_goal::<Self>(task, &instance, &plan)
            {
                continue;
            }
            if task.is_perturbed() {
                let naive = Self::unperturbed(&instance);
                let naive_plan = Self::solve(task, &naive).unwrap_or_default();
                if super::plan_reaches_goal::<Self>(task, &instance, &naive_plan) {
                    continue;
                }
            }
            return instance;
        }
    }

    fn unperturbed(instance: &ArmInstance) -> ArmInstance {
        ArmInstance {
            offset: [0.0, 0.0],
            ..instance.clone()
        }
    }

    fn solve(_task: TaskId, instance: &ArmInstance) -> Option<Vec<String>> {
        let [tx, ty] = instance.target;
        let route = planner::route(Point2::new(tx, ty))?;
        Some(
            route
                .into_iter()
                .map(|at| move_command(at, instance.offset))
                .collect(),
        )
    }

    fn domain() -> &'static str {
        DOMAIN
    }

    fn help() -> &'static str {
        HELP
    }

    fn action_forms() -> &'static [&'static str] {
        &["Move <x> <y>", "Check", "Help"]
    }

    fn goal(&self) -> String {
        let [x, y] = self.instance.target;
        format!(
            "move the gripper to [{}, {}] without touching any obstacle",
            fmt1(x),
            fmt1(y)
        )
    }

    fn initial_observation(&self) -> String {
        self.check_answer()
    }

    fn step(&mut self, action: &str) -> Outcome {
        let answer = match parse_action(action) {
            Some(Action::Move(x, y)) => self.do_move(x, y).to_string(),
            Some(Action::Check) => self.check_answer(),
            Some(Action::Help) => HELP.to_string(),
            None => invalid(action),
        };
        self.last_answer = Some(answer.clone());
        Outcome::new(answer, self.goal_reached())
    }

    fn goal_reached(&self) -> bool {
        let [tx, ty] = self.instance.target;
        (self.pose.gripper() - Point2::new(tx, ty)).norm() <= GOAL_TOLERANCE
    }

    fn view(&self) -> ArmView {
        let ghost = self
            .commanded
            .and_then(|[x, y]| inverse_kinematics(Point2::new(x, y)))
            .map(joint_array);
        ArmView {
            joints: joint_array(self.pose),
            obstacles: OBSTACLES.to_vec(),
            obstacle_radius: OBSTACLE_RADIUS,
            target: self.instance.target,
            commanded: self.commanded,
            ghost,
            last_answer: self.last_answer.clone(),
        }
    }

    fn hidden(&self) -> ArmHidden {
        ArmHidden {
            offset: self.instance.offset,
        }
    }
    fn solve_from(&self) -> Option<Vec<String>> {
        if self.goal_reached() {
            return Some(Vec::new());
        }
        let [tx, ty] = self.instance.target;
        let route = planner::route_from(self.pose, Point2::new(tx, ty))?;
        Some(
            route
                .into_iter()
                .map(|at| move_command(at, self.instance.offset))
                .collect(),
        )
    }
}

const DOMAIN: &str = "\
A robot arm stands on a flat table. It has two links joined by rotating joints: 'Joint 0' is \
fixed at the origin [0.0, 0.0], the first link (from 'Joint 0' to 'Joint 1') is 2.0 long and the \
second link (from 'Joint 1' to the 'Gripper') is 1.0 long. The gripper can therefore only reach \
points whose distance from the origin is between 1.0 and 3.0. At the start both joint angles are \
0, so the arm lies along the x axis with 'Joint 1' at [2.0, 0.0] and the gripper at [3.0, 0.0].
The table holds ten round obstacles of radius 0.5, centred at [0.0, 3.0], [2.0, 2.0], \
[-2.0, 2.0], [2.5, 1.0], [-2.5, 1.0], [0.0, -3.0], [2.0, -2.0], [-2.0, -2.0], [2.5, -1.0] and \
[-2.5, -1.0].
Actions:
- Move x y: command the gripper to the point (x, y). Inverse kinematics gives the joint angles, \
always with the elbow solution whose second joint angle lies between 0 and 180 degrees. The \
joints then turn from their current angles to the new ones at proportional rates (a straight \
line in joint space). Angles are measured counter-clockwise and the first link's angle is kept \
above -180 and at most 180 degrees, so during a move the first link never swings across the \
negative x axis. If either link would pass closer than 0.5 to an obstacle centre on the \
way, the move is aborted and the arm stays where it was; a target out of reach is refused.
- Check: report the positions of 'Joint 0', 'Joint 1' and the gripper.
- Help: list the actions.
The task is done when the gripper is within 0.05 of the target.";

const HELP: &str = "\
1) Move x y: command the gripper to (x, y); the joint angles come from inverse kinematics.
2) Check: report the positions of the joints and the gripper.
3) Help: show this list of actions.
4) think: <your thoughts>: write down your reasoning (it does not act on the arm).
5) End: stop when the task is finished or cannot be finished.";

#[cfg(test)]
mod tests;
