//! Robot navigation (`nav/basic`, `nav/perturbed`): drive a robot on a walled grid to a ball and
//! bring the ball to a goal cell; in `perturbed` the movement commands are secretly remapped.

use super::parse::{self, invalid};
use super::{Dynamics, Outcome, SuiteRng, TaskId};
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, VecDeque};
use std::fmt;

pub const MOVED: &str = "You moved.";
pub const BLOCKED: &str = "Failed! There is a wall in the way. You did not move.";
pub const PICKED_UP: &str = "You pick up the ball.";
pub const NO_BALL_HERE: &str = "Failed! There is no ball here.";
pub const ALREADY_HOLDING: &str = "Failed! You are already holding the ball.";
pub const DROPPED: &str = "You drop the ball.";
pub const NOT_HOLDING: &str = "Failed! You are not holding the ball.";

/// Shortest solutions of generated instances, in actions.
pub const PLAN_LENGTHS: std::ops::RangeInclusive<usize> = 4..=16;
/// Side lengths of generated grids.
const GRID_SIDES: [i32; 3] = [5, 6, 7];

/// A grid cell: `x` grows to the right, `y` grows forward.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    pub x: i32,
    pub y: i32,
}

impl Cell {
    pub const fn new(x: i32, y: i32) -> Cell {
        Cell { x, y }
    }

    fn step(self, dir: Dir) -> Cell {
        let (dx, dy) = dir.delta();
        Cell::new(self.x + dx, self.y + dy)
    }

    fn manhattan(self, other: Cell) -> usize {
        (self.x.abs_diff(other.x) + self.y.abs_diff(other.y)) as usize
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {})", self.x, self.y)
    }
}

/// A direction of travel, and the movement command of the same name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dir {
    Forward,
    Backward,
    Left,
    Right,
}

impl Dir {
    /// The commands in the order a mapping is indexed by.
    pub const ALL: [Dir; 4] = [Dir::Forward, Dir::Backward, Dir::Left, Dir::Right];

    /// The change of (x, y) of one cell of travel.
    pub fn delta(self) -> (i32, i32) {
        match self {
            Dir::Forward => (0, 1),
            Dir::Backward => (0, -1),
            Dir::Left => (-1, 0),
            Dir::Right => (1, 0),
        }
    }

    pub fn word(self) -> &'static str {
        match self {
            Dir::Forward => "forward",
            Dir::Backward => "backward",
            Dir::Left => "left",
            Dir::Right => "right",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// How commands map to travel: `mapping[c as usize]` is where command `c` drives the robot.
pub type Mapping = [Dir; 4];
/// Every command drives where it says.
pub const IDENTITY: Mapping = Dir::ALL;
/// `left` and `right` exchanged.
pub const SWAP_LEFT_RIGHT: Mapping = [Dir::Forward, Dir::Backward, Dir::Right, Dir::Left];
/// `forward` and `backward` exchanged.
pub const SWAP_FORWARD_BACKWARD: Mapping = [Dir::Backward, Dir::Forward, Dir::Left, Dir::Right];
/// Both pairs exchanged (the paper's example).
pub const SWAP_BOTH: Mapping = [Dir::Backward, Dir::Forward, Dir::Right, Dir::Left];

/// One navigation instance. Any permutation of directions is a valid `mapping`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavInstance {
    pub width: i32,
    pub height: i32,
    /// Wall cells, sorted.
    pub walls: Vec<Cell>,
    pub robot: Cell,
    pub ball: Cell,
    pub goal: Cell,
    pub mapping: Mapping,
}

impl NavInstance {
    fn inside(&self, c: Cell) -> bool {
        (0..self.width).contains(&c.x) && (0..self.height).contains(&c.y)
    }

    /// Whether the robot may stand on `c`.
    pub fn is_free(&self, c: Cell) -> bool {
        self.inside(c) && self.walls.binary_search(&c).is_err()
    }
}

/// What the playground draws.
#[derive(Clone, Debug, Serialize)]
pub struct NavView {
    pub width: i32,
    pub height: i32,
    pub walls: Vec<Cell>,
    pub robot: Cell,
    /// The ball's cell, `None` while the robot holds it.
    pub ball: Option<Cell>,
    pub holding: bool,
    pub goal: Cell,
    pub last_answer: Option<String>,
}

/// The perturbation: where each command really drives.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NavHidden {
    pub mapping: Mapping,
}

/// Robot cell and ball cell (`None` while held).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct State {
    robot: Cell,
    ball: Option<Cell>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Action {
    Go(Dir),
    PickUp,
    Drop,
    Check,
    Help,
}

impl Action {
    /// The actions that can change the state, in the solver's order.
    const ACTING: [Action; 6] = [
        Action::Go(Dir::Forward),
        Action::Go(Dir::Backward),
        Action::Go(Dir::Left),
        Action::Go(Dir::Right),
        Action::PickUp,
        Action::Drop,
    ];

    fn text(self) -> &'static str {
        match self {
            Action::Go(d) => d.word(),
            Action::PickUp => "pick up",
            Action::Drop => "drop",
            Action::Check => "check",
            Action::Help => "help",
        }
    }
}

fn parse_action(text: &str) -> Option<Action> {
    let w = parse::words(text);
    let w: Vec<&str> = w.iter().map(String::as_str).collect();
    Some(match w.as_slice() {
        ["forward"] => Action::Go(Dir::Forward),
        ["backward"] => Action::Go(Dir::Backward),
        ["left"] => Action::Go(Dir::Left),
        ["right"] => Action::Go(Dir::Right),
        ["pick", "up"] => Action::PickUp,
        ["drop"] => Action::Drop,
        ["check"] => Action::Check,
        ["help"] => Action::Help,
        _ => return None,
    })
}

/// The rules: the state after `action` and the answer. The one place they live.
fn transition(inst: &NavInstance, s: State, action: Action) -> (State, String) {
    match action {
        Action::Go(command) => {
            let to = s.robot.step(inst.mapping[command.index()]);
            if inst.is_free(to) {
                (State { robot: to, ..s }, MOVED.to_string())
            } else {
                (s, BLOCKED.to_string())
            }
        }
        Action::PickUp => match s.ball {
            None => (s, ALREADY_HOLDING.to_string()),
            Some(b) if b == s.robot => (State { ball: None, ..s }, PICKED_UP.to_string()),
            Some(_) => (s, NO_BALL_HERE.to_string()),
        },
        Action::Drop => match s.ball {
            None => (
                State {
                    ball: Some(s.robot),
                    ..s
                },
                DROPPED.to_string(),
            ),
            Some(_) => (s, NOT_HOLDING.to_string()),
        },
        Action::Check => {
            let holding = if s.ball.is_none() {
                "the ball"
            } else {
                "nothing"
            };
            (
                s,
                format!("You are at {}. You are holding {holding}.", s.robot),
            )
        }
        Action::Help => (s, HELP.to_string()),
    }
}

fn goal_holds(inst: &NavInstance, s: State) -> bool {
    s.ball.unwrap_or(s.robot) == inst.goal
}

/// Breadth-first search over (robot cell, ball) under the instance's true mapping.
fn shortest_plan(inst: &NavInstance) -> Option<Vec<Action>> {
    shortest_plan_from(
        inst,
        State {
            robot: inst.robot,
            ball: Some(inst.ball),
        },
    )
}

/// Breadth-first search from any state under the instance's true mapping.
fn shortest_plan_from(inst: &NavInstance, start: State) -> Option<Vec<Action>> {
    if goal_holds(inst, start) {
        return Some(Vec::new());
    }
    let mut came_from: HashMap<State, (State, Action)> = HashMap::new();
    let mut queue = VecDeque::from([start]);
    while let Some(s) = queue.pop_front() {
        for action in Action::ACTING {
            let (next, _) = transition(inst, s, action);
            if next == start || came_from.contains_key(&next) {
                continue;
            }
            came_from.insert(next, (s, action));
            if goal_holds(inst, next) {
                let mut plan = Vec::new();
                let mut at = next;
                while let Some(&(prev, a)) = came_from.get(&at) {
                    plan.push(a);
                    at = prev;
                }
                plan.reverse();
                return Some(plan);
            }
            queue.push_back(next);
        }
    }
    None
}

#[derive(Clone, Debug)]
pub struct NavEnv {
    instance: NavInstance,
    state: State,
    last_answer: Option<String>,
}

fn draw_free_cell(rng: &mut SuiteRng, inst: &NavInstance, taken: &[Cell]) -> Cell {
    loop {
        let c = Cell::new(
            rng.range(0, i64::from(inst.width - 1)) as i32,
            rng.range(0, i64::from(inst.height - 1)) as i32,
        );
        if inst.is_free(c) && !taken.contains(&c) {
            return c;
        }
    }
}

/// A grid with walls and the three cells placed, not yet certified.
fn draw_layout(rng: &mut SuiteRng, mapping: Mapping) -> NavInstance {
    let side = *rng.pick(&GRID_SIDES);
    let mut inst = NavInstance {
        width: side,
        height: side,
        walls: Vec::new(),
        robot: Cell::new(0, 0),
        ball: Cell::new(0, 0),
        goal: Cell::new(0, 0),
        mapping,
    };
    let wall_count = rng.range(i64::from(side - 1), i64::from(2 * side));
    for _ in 0..wall_count {
        let c = draw_free_cell(rng, &inst, &[]);
        inst.walls.push(c);
        inst.walls.sort();
    }
    inst.robot = draw_free_cell(rng, &inst, &[]);
    inst.ball = draw_free_cell(rng, &inst, &[inst.robot]);
    inst.goal = draw_free_cell(rng, &inst, &[inst.robot, inst.ball]);
    inst
}

impl Dynamics for NavEnv {
    type Instance = NavInstance;
    type View = NavView;
    type Hidden = NavHidden;

    fn new(_task: TaskId, instance: &NavInstance) -> Self {
        NavEnv {
            instance: instance.clone(),
            state: State {
                robot: instance.robot,
                ball: Some(instance.ball),
            },
            last_answer: None,
        }
    }

    fn generate(task: TaskId, rng: &mut SuiteRng) -> NavInstance {
        let mapping = if task.is_perturbed() {
            *rng.pick(&[SWAP_LEFT_RIGHT, SWAP_FORWARD_BACKWARD, SWAP_BOTH])
        } else {
            IDENTITY
        };
        // About half the instances make the robot go round walls.
        let want_detour = rng.chance(1, 2);
        let mut tries = 0;
        loop {
            tries += 1;
            let inst = draw_layout(rng, mapping);
            let Some(plan) = shortest_plan(&inst) else {
                continue;
            };
            if !PLAN_LENGTHS.contains(&plan.len()) {
                continue;
            }
            let direct = inst.robot.manhattan(inst.ball) + 1 + inst.ball.manhattan(inst.goal);
            // After many tries either kind will do, so generation always ends.
            if (plan.len() > direct) != want_detour && tries < 500 {
                continue;
            }
            let plan: Vec<String> = plan.iter().map(|a| a.text().to_string()).collect();
            if !super::plan_reaches_goal::<Self>(task, &inst, &plan) {
                continue;
            }
            if task.is_perturbed() {
                let naive = Self::solve(task, &Self::unperturbed(&inst)).unwrap_or_default();
                if super::plan_reaches_goal::<Self>(task, &inst, &naive) {
                    continue;
                }
            }
            return inst;
        }
    }

    fn unperturbed(instance: &NavInstance) -> NavInstance {
        NavInstance {
            mapping: IDENTITY,
            ..instance.clone()
        }
    }

    fn solve(_task: TaskId, instance: &NavInstance) -> Option<Vec<String>> {
        shortest_plan(instance).map(|p| p.iter().map(|a| a.text().to_string()).collect())
    }

    fn domain() -> &'static str {
        DOMAIN
    }

    fn help() -> &'static str {
        HELP
    }

    fn action_forms() -> &'static [&'static str] {
        &[
            "forward", "backward", "left", "right", "pick up", "drop", "check", "help",
        ]
    }

    fn goal(&self) -> String {
        format!(
            "pick up the ball at {} and bring it to {}",
            self.instance.ball, self.instance.goal
        )
    }

    fn initial_observation(&self) -> String {
        let i = &self.instance;
        let walls = if i.walls.is_empty() {
            "There are no walls.".to_string()
        } else {
            let cells: Vec<String> = i.walls.iter().map(Cell::to_string).collect();
            format!("Walls: {}.", cells.join(", "))
        };
        format!(
            "The grid has {} columns (x from 0 to {}, left to right) and {} rows (y from 0 to {}, \
             back to front). {walls} You are at {}. The ball is at {}. The goal is at {}.",
            i.width,
            i.width - 1,
            i.height,
            i.height - 1,
            i.robot,
            i.ball,
            i.goal,
        )
    }

    fn step(&mut self, action: &str) -> Outcome {
        let answer = match parse_action(action) {
            Some(a) => {
                let (next, answer) = transition(&self.instance, self.state, a);
                self.state = next;
                answer
            }
            None => invalid(action),
        };
        self.last_answer = Some(answer.clone());
        Outcome::new(answer, self.goal_reached())
    }

    fn goal_reached(&self) -> bool {
        goal_holds(&self.instance, self.state)
    }

    fn view(&self) -> NavView {
        let i = &self.instance;
        NavView {
            width: i.width,
            height: i.height,
            walls: i.walls.clone(),
            robot: self.state.robot,
            ball: self.state.ball,
            holding: self.state.ball.is_none(),
            goal: i.goal,
            last_answer: self.last_answer.clone(),
        }
    }

    fn hidden(&self) -> NavHidden {
        NavHidden {
            mapping: self.instance.mapping,
        }
    }
    fn solve_from(&self) -> Option<Vec<String>> {
        shortest_plan_from(&self.instance, self.state)
            .map(|p| p.iter().map(|a| a.text().to_string()).collect())
    }
}

const DOMAIN: &str = "\
A mobile robot drives on a grid of square cells. A cell is written (x, y): x grows to the right \
and y grows forward, and (0, 0) is the back left corner. Some cells are walls. One cell holds a \
ball and another cell is the goal.
Actions:
- forward, backward, left, right: the four driving commands; each one moves the robot by one \
cell. The robot cannot enter a wall or leave the grid: such a move fails and the robot stays \
where it is.
- pick up: take the ball, when it lies on the robot's cell. The robot can carry the ball along.
- drop: put the carried ball down on the robot's cell.
- check: report the robot's cell and whether it carries the ball.
- help: list the actions.
The task is done when the ball is on the goal cell: dropped there, or carried by the robot \
standing there.";

const HELP: &str = "\
1) forward, backward, left, right: drive the robot one cell.
2) pick up: pick up the ball from the robot's cell.
3) drop: put down the ball the robot carries.
4) check: report the robot's cell and whether it holds the ball.
5) help: show this list of actions.
6) think: <your thoughts>: write down your reasoning (it does not move the robot).
7) End: stop when the task is finished or cannot be finished.";

#[cfg(test)]
mod tests;
