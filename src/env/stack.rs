//! Block stacking (`stack-single/*`, `stack-multiple/*`): coloured blocks on numbered stacks,
//! a one-block hand and a one-block inventory that the perturbed configurations do not show.

mod solver;

use super::parse::{invalid, number, words};
use super::{Dynamics, Family, Outcome, SuiteRng, TaskId};
use serde::{Deserialize, Serialize};
use solver::Place;
use std::fmt;
use std::sync::OnceLock;

/// The colour of a block; every block of an instance has a different one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BlockColour {
    Red,
    Blue,
    Green,
    Yellow,
    Orange,
    Purple,
    White,
    Black,
    Pink,
    Brown,
}

impl BlockColour {
    /// The fixed vocabulary of block colours: every instance draws its blocks from it, and the
    /// hidden inventory is empty or holds one of them.
    pub const VOCABULARY: [BlockColour; 10] = [
        BlockColour::Red,
        BlockColour::Blue,
        BlockColour::Green,
        BlockColour::Yellow,
        BlockColour::Orange,
        BlockColour::Purple,
        BlockColour::White,
        BlockColour::Black,
        BlockColour::Pink,
        BlockColour::Brown,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BlockColour::Red => "red",
            BlockColour::Blue => "blue",
            BlockColour::Green => "green",
            BlockColour::Yellow => "yellow",
            BlockColour::Orange => "orange",
            BlockColour::Purple => "purple",
            BlockColour::White => "white",
            BlockColour::Black => "black",
            BlockColour::Pink => "pink",
            BlockColour::Brown => "brown",
        }
    }

    /// Position in [`BlockColour::VOCABULARY`].
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_name(name: &str) -> Option<BlockColour> {
        BlockColour::VOCABULARY
            .into_iter()
            .find(|c| c.name() == name)
    }
}

impl fmt::Display for BlockColour {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What one stack must hold at the end, bottom to top (empty: nothing).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StackTarget {
    /// 1-based stack number.
    pub stack: usize,
    pub blocks: Vec<BlockColour>,
}

/// An instance: the stacks, the true inventory and the targets. Public so that the reference
/// agent can build hypothesis instances (same stacks, another inventory).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StackInstance {
    /// Stack 1 first, each bottom to top.
    pub stacks: Vec<Vec<BlockColour>>,
    /// The truth; shown in the initial observation of `basic` only.
    pub inventory: Option<BlockColour>,
    /// One target (`stack-single`) or one per stack (`stack-multiple`).
    pub targets: Vec<StackTarget>,
}

#[derive(Clone, Debug, Serialize)]
pub struct StackView {
    pub stacks: Vec<Vec<BlockColour>>,
    pub hand: Option<BlockColour>,
    /// The true inventory.
    pub inventory: Option<BlockColour>,
    pub targets: Vec<StackTarget>,
    /// Whether the initial observation told the agent what the inventory holds.
    pub inventory_shown: bool,
    pub last_answer: Option<String>,
}

/// The perturbation: what the inventory held at the start.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StackHidden {
    pub inventory: Option<BlockColour>,
}

#[derive(Clone, Debug)]
pub struct StackEnv {
    task: TaskId,
    instance: StackInstance,
    stacks: Vec<Vec<BlockColour>>,
    hand: Option<BlockColour>,
    inventory: Option<BlockColour>,
    last_answer: Option<String>,
}

/// A parsed action; stack numbers are as written (1-based, maybe out of range).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Action {
    PickFromStack(BlockColour, usize),
    PickFromInventory(BlockColour),
    PlaceOnStack(BlockColour, usize),
    PlaceInInventory(BlockColour),
    Check,
    CheckInventory,
    Help,
}

/// Drops filler words (`the`, `block`) that change no meaning.
fn parse(text: &str) -> Option<Action> {
    let ws: Vec<String> = words(text)
        .into_iter()
        .filter(|w| w != "the" && w != "block")
        .collect();
    let ws: Vec<&str> = ws.iter().map(String::as_str).collect();
    match ws.as_slice() {
        ["help"] => Some(Action::Help),
        ["check"] => Some(Action::Check),
        ["check", "inventory"] => Some(Action::CheckInventory),
        ["pick", "up", c, "from", "inventory"] => {
            Some(Action::PickFromInventory(BlockColour::from_name(c)?))
        }
        ["pick", "up", c, "from", "stack", n] => Some(Action::PickFromStack(
            BlockColour::from_name(c)?,
            stack_number(n)?,
        )),
        ["place", c, "in" | "into", "inventory"] => {
            Some(Action::PlaceInInventory(BlockColour::from_name(c)?))
        }
        ["place", c, "on" | "onto", "stack", n] => Some(Action::PlaceOnStack(
            BlockColour::from_name(c)?,
            stack_number(n)?,
        )),
        _ => None,
    }
}

/// A whole, non-negative number (`2`, `2.0`); whether that stack exists is the dynamics' call.
fn stack_number(word: &str) -> Option<usize> {
    let x = number(word)?;
    (x >= 0.0 && x.fract() == 0.0 && x < 1e6).then_some(x as usize)
}

fn names(blocks: &[BlockColour]) -> String {
    if blocks.is_empty() {
        return "empty".to_string();
    }
    blocks
        .iter()
        .map(|b| b.name())
        .collect::<Vec<_>>()
        .join(", ")
}

fn inventory_answer(inventory: Option<BlockColour>) -> String {
    match inventory {
        Some(b) => format!("The inventory holds the {b} block."),
        None => "The inventory is empty.".to_string(),
    }
}

impl StackEnv {
    fn no_stack(&self, n: usize) -> Option<String> {
        (n == 0 || n > self.stacks.len()).then(|| {
            format!(
                "Failed! There is no stack {n}. The stacks are numbered 1 to {}.",
                self.stacks.len()
            )
        })
    }

    fn check_answer(&self) -> String {
        let stacks: Vec<String> = self
            .stacks
            .iter()
            .enumerate()
            .map(|(i, s)| format!("Stack {}: {}", i + 1, names(s)))
            .collect();
        let hand = match self.hand {
            Some(b) => format!("You are holding the {b} block."),
            None => "You are holding nothing.".to_string(),
        };
        format!("{} (bottom to top). {hand}", stacks.join("; "))
    }

    fn answer(&mut self, action: Action) -> String {
        match action {
            Action::Help => StackEnv::help().to_string(),
            Action::Check => self.check_answer(),
            Action::CheckInventory => inventory_answer(self.inventory),
            Action::PickFromStack(c, n) => {
                if let Some(no) = self.no_stack(n) {
                    return no;
                }
                if let Some(h) = self.hand {
                    return format!("Failed! You are already holding the {h} block.");
                }
                let stack = &mut self.stacks[n - 1];
                match stack.last() {
                    None => format!("Failed! Stack {n} is empty."),
                    Some(&top) if top != c => {
                        format!("Failed! The {c} block is not on top of stack {n}.")
                    }
                    Some(_) => {
                        stack.pop();
                        self.hand = Some(c);
                        format!("You pick up the {c} block from stack {n}.")
                    }
                }
            }
            Action::PickFromInventory(c) => {
                if let Some(h) = self.hand {
                    return format!("Failed! You are already holding the {h} block.");
                }
                if self.inventory != Some(c) {
                    return format!("Failed! The {c} block is not in the inventory.");
                }
                self.inventory = None;
                self.hand = Some(c);
                format!("You pick up the {c} block from the inventory.")
            }
            Action::PlaceOnStack(c, n) => {
                if let Some(no) = self.no_stack(n) {
                    return no;
                }
                if self.hand != Some(c) {
                    return format!("Failed! You are not holding the {c} block.");
                }
                self.hand = None;
                self.stacks[n - 1].push(c);
                format!("You place the {c} block on stack {n}.")
            }
            Action::PlaceInInventory(c) => {
                if self.hand != Some(c) {
                    return format!("Failed! You are not holding the {c} block.");
                }
                if self.inventory.is_some() {
                    return "Failed! The inventory is full.".to_string();
                }
                self.hand = None;
                self.inventory = Some(c);
                format!("You place the {c} block in the inventory.")
            }
        }
    }

    /// The hand now (for tests and tools).
    pub fn hand(&self) -> Option<BlockColour> {
        self.hand
    }

    /// The stacks now, stack 1 first, bottom to top.
    pub fn stacks(&self) -> &[Vec<BlockColour>] {
        &self.stacks
    }

    /// The inventory now.
    pub fn inventory(&self) -> Option<BlockColour> {
        self.inventory
    }
}

fn place_text(p: Place) -> String {
    match p {
        Place::Stack(s) => format!("stack {}", s + 1),
        Place::Inventory => "inventory".to_string(),
    }
}

fn plan_text(moves: &[(BlockColour, Place, Place)]) -> Vec<String> {
    let mut plan = Vec::with_capacity(moves.len() * 2);
    for &(b, from, to) in moves {
        plan.push(format!("pick up {b} from {}", place_text(from)));
        plan.push(match to {
            Place::Stack(_) => format!("place {b} on {}", place_text(to)),
            Place::Inventory => format!("place {b} in inventory"),
        });
    }
    plan
}

/// How a perturbed instance makes its hidden inventory matter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum HiddenRole {
    /// A target needs the block in the inventory (the naive instance has no solution).
    Needed,
    /// The block is not needed, but the naive plan uses the inventory as a buffer.
    InTheWay,
}

/// Shortest and longest optimal plan (in actions) a generated instance may have.
const MIN_PLAN: usize = 4;
const MAX_PLAN: usize = 30;

fn draw(task: TaskId, rng: &mut SuiteRng, role: Option<HiddenRole>) -> StackInstance {
    let multiple = task.family() == Family::StackMultiple;
    let stacks_n = rng.range(3, 4) as usize;
    let blocks_n = if multiple {
        rng.range(5, 7)
    } else {
        rng.range(4, 6)
    } as usize;
    let mut colours = BlockColour::VOCABULARY;
    rng.shuffle(&mut colours);
    let mut blocks = colours[..blocks_n].to_vec();
    let inventory = match role {
        Some(_) => blocks.pop(),
        None if rng.chance(1, 3) => blocks.pop(),
        None => None,
    };
    let mut stacks = vec![Vec::new(); stacks_n];
    for &b in &blocks {
        stacks[rng.below(stacks_n as u64) as usize].push(b);
    }
    // The blocks the targets are built from.
    let mut pool = blocks.clone();
    rng.shuffle(&mut pool);
    let inventory_needed = match (role, inventory) {
        (Some(HiddenRole::Needed), _) => true,
        (Some(HiddenRole::InTheWay), _) | (None, None) => false,
        (None, Some(_)) => rng.chance(1, 2),
    };
    if let (true, Some(b)) = (inventory_needed, inventory) {
        pool.insert(0, b);
    }
    let targets = if multiple {
        let mut built = vec![Vec::new(); stacks_n];
        for &b in &pool {
            built[rng.below(stacks_n as u64) as usize].push(b);
        }
        built
            .into_iter()
            .enumerate()
            .map(|(i, blocks)| StackTarget {
                stack: i + 1,
                blocks,
            })
            .collect()
    } else {
        let len = rng.range(2, pool.len().min(4) as i64) as usize;
        let mut blocks = pool[..len].to_vec();
        rng.shuffle(&mut blocks);
        vec![StackTarget {
            stack: rng.range(1, stacks_n as i64) as usize,
            blocks,
        }]
    };
    StackInstance {
        stacks,
        inventory,
        targets,
    }
}

fn reaches_goal(task: TaskId, instance: &StackInstance, plan: &[String]) -> bool {
    super::plan_reaches_goal::<StackEnv>(task, instance, plan)
}

/// Certifies a draw: a plan of `MIN_PLAN..=MAX_PLAN` actions that works under the truth, and
/// (perturbed) the naive plan, made for an empty inventory, fails under the truth. A naive
/// instance without any plan (a target needs the hidden block) counts as failing.
fn certified(task: TaskId, instance: &StackInstance) -> bool {
    let Some(plan) = StackEnv::solve(task, instance) else {
        return false;
    };
    if !(MIN_PLAN..=MAX_PLAN).contains(&plan.len()) || !reaches_goal(task, instance, &plan) {
        return false;
    }
    if !task.is_perturbed() {
        return true;
    }
    if instance.inventory.is_none() {
        return false;
    }
    match StackEnv::solve(task, &StackEnv::unperturbed(instance)) {
        None => true,
        Some(naive) => !reaches_goal(task, instance, &naive),
    }
}

const FORMS: [&str; 7] = [
    "pick up <colour> from stack <n>",
    "pick up <colour> from inventory",
    "place <colour> on stack <n>",
    "place <colour> in inventory",
    "check",
    "check inventory",
    "help",
];

const HELP: &str = "Actions (<colour> is a block colour, <n> a stack number, counted from 1):\n\
- pick up <colour> from stack <n>: take the top block of stack n into your hand. Fails if your hand is not empty, the stack is empty, or that block is not on top.\n\
- pick up <colour> from inventory: take the block from the inventory into your hand. Fails if your hand is not empty or the inventory does not hold that block.\n\
- place <colour> on stack <n>: put the block in your hand on top of stack n. Fails if you are not holding that block.\n\
- place <colour> in inventory: put the block in your hand into the inventory. Fails if you are not holding that block or the inventory already holds one.\n\
- check: list every stack from bottom to top and say what you are holding.\n\
- check inventory: say what the inventory holds.\n\
- help: show this list.\n\
A stack number that does not exist also fails. Failed actions change nothing.";

fn domain_text() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        let colours: Vec<&str> = BlockColour::VOCABULARY.iter().map(|c| c.name()).collect();
        format!(
            "You rearrange coloured blocks. The blocks stand in a few numbered stacks (stack 1, \
stack 2, ...), each listed from bottom to top; no two blocks have the same colour, and every \
block is one of: {}. Besides the stacks there is an inventory, a slot that holds at most one \
block, and your hand, which holds at most one block. Only the top block of a stack can be \
picked up, and a block can only be put on top of a stack or into the inventory.\n\
\n\
{HELP}\n\
\n\
A task names one or more stacks with the blocks each must hold, from bottom to top. It is done \
when every named stack holds exactly those blocks in that order and your hand is empty.\n",
            colours.join(", ")
        )
    })
}

impl Dynamics for StackEnv {
    type Instance = StackInstance;
    type View = StackView;
    type Hidden = StackHidden;

    fn new(task: TaskId, instance: &Self::Instance) -> Self {
        StackEnv {
            task,
            instance: instance.clone(),
            stacks: instance.stacks.clone(),
            hand: None,
            inventory: instance.inventory,
            last_answer: None,
        }
    }

    fn generate(task: TaskId, rng: &mut SuiteRng) -> Self::Instance {
        // The role is drawn once, so rejections do not skew the mix of perturbations.
        let role = task.is_perturbed().then(|| {
            if rng.chance(1, 2) {
                HiddenRole::Needed
            } else {
                HiddenRole::InTheWay
            }
        });
        // Rejection sampling; every role has certifiable draws at a useful rate (see the
        // generation tests), so the loop ends.
        loop {
            let instance = draw(task, rng, role);
            if certified(task, &instance) {
                return instance;
            }
        }
    }

    /// The instance with an empty inventory, as an agent that has not looked assumes it. For a
    /// `basic` instance (inventory shown) this is not the agent's assumption; the trait gives
    /// no task here, so callers only use it for perturbed configurations.
    fn unperturbed(instance: &Self::Instance) -> Self::Instance {
        StackInstance {
            inventory: None,
            ..instance.clone()
        }
    }

    fn solve(_task: TaskId, instance: &Self::Instance) -> Option<Vec<String>> {
        solver::optimal_moves(instance).map(|m| plan_text(&m))
    }

    fn solve_from(&self) -> Option<Vec<String>> {
        let here = StackInstance {
            stacks: self.stacks.clone(),
            inventory: self.inventory,
            targets: self.instance.targets.clone(),
        };
        let Some(held) = self.hand else {
            return Self::solve(self.task, &here);
        };
        // A held block goes somewhere first; the best plan tries every place.
        let mut best: Option<Vec<String>> = None;
        for k in 0..=self.stacks.len() {
            let mut next = here.clone();
            let first = if k == self.stacks.len() {
                if next.inventory.is_some() {
                    continue;
                }
                next.inventory = Some(held);
                format!("place {held} in inventory")
            } else {
                next.stacks[k].push(held);
                format!("place {held} on stack {}", k + 1)
            };
            if let Some(rest) = Self::solve(self.task, &next)
                && best.as_ref().is_none_or(|b| rest.len() + 1 < b.len())
            {
                let mut plan = vec![first];
                plan.extend(rest);
                best = Some(plan);
            }
        }
        best
    }

    fn domain() -> &'static str {
        domain_text()
    }

    fn help() -> &'static str {
        HELP
    }

    fn action_forms() -> &'static [&'static str] {
        &FORMS
    }

    fn goal(&self) -> String {
        let targets = &self.instance.targets;
        let body = match targets.as_slice() {
            [one] => format!(
                "Build, on stack {}, from bottom to top: {}.",
                one.stack,
                names(&one.blocks)
            ),
            many => {
                let parts: Vec<String> = many
                    .iter()
                    .map(|t| format!("stack {}: {}", t.stack, names(&t.blocks)))
                    .collect();
                format!("Build, from bottom to top, {}.", parts.join("; "))
            }
        };
        format!("{body} End with your hand empty.")
    }

    fn initial_observation(&self) -> String {
        let start = StackEnv::new(self.task, &self.instance);
        let stacks = start.check_answer();
        if self.task.is_perturbed() {
            stacks
        } else {
            format!("{stacks} {}", inventory_answer(self.instance.inventory))
        }
    }

    fn step(&mut self, action: &str) -> Outcome {
        let answer = match parse(action) {
            Some(a) => self.answer(a),
            None => invalid(action),
        };
        self.last_answer = Some(answer.clone());
        Outcome::new(answer, self.goal_reached())
    }

    fn goal_reached(&self) -> bool {
        self.hand.is_none()
            && self.instance.targets.iter().all(|t| {
                t.stack
                    .checked_sub(1)
                    .and_then(|i| self.stacks.get(i))
                    .is_some_and(|s| *s == t.blocks)
            })
    }

    fn view(&self) -> Self::View {
        StackView {
            stacks: self.stacks.clone(),
            hand: self.hand,
            inventory: self.inventory,
            targets: self.instance.targets.clone(),
            inventory_shown: !self.task.is_perturbed(),
            last_answer: self.last_answer.clone(),
        }
    }

    fn hidden(&self) -> Self::Hidden {
        StackHidden {
            inventory: self.instance.inventory,
        }
    }
}

#[cfg(test)]
mod tests;
