//! Mix colours (`paint/*`): five labelled tubes, two containers, and a target paint; the
//! perturbed configurations pre-contaminate the containers or swap what the tubes hold.

use super::colour::{self, Mixture, Pigment};
use super::parse::{invalid, words};
use super::{Dynamics, Outcome, SuiteRng, TaskId};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::OnceLock;

/// Millilitres a container holds at most.
pub const CAPACITY: u32 = 10;

/// One of the two containers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Container {
    A,
    B,
}

impl Container {
    pub const ALL: [Container; 2] = [Container::A, Container::B];

    pub fn name(self) -> &'static str {
        match self {
            Container::A => "A",
            Container::B => "B",
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }

    fn from_word(w: &str) -> Option<Container> {
        match w {
            "a" => Some(Container::A),
            "b" => Some(Container::B),
            _ => None,
        }
    }
}

impl fmt::Display for Container {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An instance: the target and the hidden truth (what the tubes hold, what the containers
/// start with). Public so that the reference agent can build hypothesis instances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaintInstance {
    /// A name from [`colour::COLOURS`].
    pub target_colour: String,
    pub target_ml: u32,
    pub target_container: Container,
    /// `tube_holds[label.index()]` is the pigment truly in the tube labelled `label`.
    pub tube_holds: [Pigment; 5],
    /// What containers A and B hold at the start.
    pub initial: [Mixture; 2],
}

impl PaintInstance {
    /// The contents the target container must end with.
    pub fn final_contents(&self) -> Option<Mixture> {
        let r = colour::recipe_of(&self.target_colour)?;
        let size = r.total();
        (size > 0 && self.target_ml.is_multiple_of(size)).then(|| r.scaled(self.target_ml / size))
    }

    /// The label of the tube that truly holds `pigment`, if any does.
    pub fn tube_holding(&self, pigment: Pigment) -> Option<Pigment> {
        Pigment::ALL
            .into_iter()
            .find(|label| self.tube_holds[label.index()] == pigment)
    }
}

/// One container as the playground draws it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContainerView {
    pub name: &'static str,
    /// Millilitres per pigment, in the order red, yellow, blue, white, black.
    pub amounts: Mixture,
    pub total: u32,
    /// `None` when empty.
    pub colour: Option<&'static str>,
    pub rgb: Option<[u8; 3]>,
}

#[derive(Clone, Debug, Serialize)]
pub struct PaintView {
    /// A then B, their true contents.
    pub containers: Vec<ContainerView>,
    /// The tube labels, in order.
    pub tube_labels: Vec<&'static str>,
    pub capacity: u32,
    pub target_colour: String,
    pub target_ml: u32,
    pub target_container: Container,
    pub target_rgb: Option<[u8; 3]>,
    pub last_answer: Option<String>,
}

/// The perturbation: what each labelled tube holds and the initial contamination.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PaintHidden {
    /// `tube_holds[i]` is the pigment in the tube labelled `Pigment::ALL[i]`.
    pub tube_holds: [Pigment; 5],
    /// Initial contents of A and B.
    pub initial: [Mixture; 2],
}

#[derive(Clone, Debug)]
pub struct PaintEnv {
    instance: PaintInstance,
    contents: [Mixture; 2],
    last_answer: Option<String>,
}

/// A parsed paint action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Action {
    Add(Pigment, Container),
    Clean(Container),
    Check(Container),
    Help,
}

/// Skips an optional filler word.
fn skip<'a>(ws: &'a [String], filler: &[&str]) -> &'a [String] {
    match ws.first() {
        Some(w) if filler.contains(&w.as_str()) => &ws[1..],
        _ => ws,
    }
}

/// `[container] <a|b>` and nothing after.
fn container_arg(ws: &[String]) -> Option<Container> {
    match skip(ws, &["container"]) {
        [w] => Container::from_word(w),
        _ => None,
    }
}

fn parse(text: &str) -> Option<Action> {
    let ws = words(text);
    let (verb, rest) = ws.split_first()?;
    match verb.as_str() {
        "help" if rest.is_empty() => Some(Action::Help),
        "clean" => container_arg(rest).map(Action::Clean),
        "check" => container_arg(rest).map(Action::Check),
        "add" => {
            let rest = skip(rest, &["the"]);
            let (tube, rest) = rest.split_first()?;
            let tube = Pigment::from_name(tube)?;
            let rest = skip(rest, &["tube"]);
            let (to, rest) = rest.split_first()?;
            if !matches!(to.as_str(), "to" | "into" | "in") {
                return None;
            }
            container_arg(rest).map(|c| Action::Add(tube, c))
        }
        _ => None,
    }
}

fn add_action(label: Pigment, c: Container) -> String {
    format!("Add {label} to {c}")
}

impl PaintEnv {
    fn answer(&mut self, action: Action) -> String {
        match action {
            Action::Help => PaintEnv::help().to_string(),
            Action::Add(label, c) => {
                let m = &mut self.contents[c.index()];
                if m.total() >= CAPACITY {
                    format!("Failed! Container {c} is full.")
                } else {
                    m.add(self.instance.tube_holds[label.index()], 1);
                    format!("You add 1 ml of paste from {label} tube into container {c}.")
                }
            }
            Action::Clean(c) => {
                self.contents[c.index()] = Mixture::EMPTY;
                format!("You clean container {c}. It is now empty.")
            }
            Action::Check(c) => {
                let m = self.contents[c.index()];
                match m.colour() {
                    None => format!("Container {c} is empty."),
                    Some(name) => format!("Container {c} has {} ml of {name} paint.", m.total()),
                }
            }
        }
    }

    /// Contents of container `c` now.
    pub fn contents(&self, c: Container) -> Mixture {
        self.contents[c.index()]
    }
}

/// Cheapest way to turn `now` into `want` with the given tubes: add the difference, or clean
/// and add everything.
fn plan_for(instance: &PaintInstance) -> Option<Vec<String>> {
    let want = instance.final_contents()?;
    let c = instance.target_container;
    let now = instance.initial[c.index()];
    if now == want {
        return Some(Vec::new());
    }
    let adds = |from: &Mixture, plan: &mut Vec<String>| -> Option<()> {
        for p in Pigment::ALL {
            let missing = want.amount(p).saturating_sub(from.amount(p));
            if missing > 0 {
                let label = instance.tube_holding(p)?;
                plan.extend((0..missing).map(|_| add_action(label, c)));
            }
        }
        Some(())
    };
    // Topping up costs `want - now` adds, cleaning first `1 + want`: whenever topping up is
    // possible (nothing to take away) it is the cheaper, and no plan can do better, since adds
    // only increase amounts and the last clean must be followed by every ml of `want`.
    let mut plan = Vec::new();
    if want.covers(&now) {
        adds(&now, &mut plan)?;
    } else {
        plan.push(format!("Clean {c}"));
        adds(&Mixture::EMPTY, &mut plan)?;
    }
    Some(plan)
}

/// Colours a target may take and the amounts allowed for each recipe size.
fn draw_target(rng: &mut SuiteRng) -> (String, u32) {
    let c = rng.pick(&colour::COLOURS);
    let size = c.recipe.total();
    let max_k = (CAPACITY / size).min(4) as i64;
    let k = rng.range(1, max_k) as u32;
    (c.name.to_string(), size * k)
}

fn contamination(rng: &mut SuiteRng) -> Mixture {
    let p = *rng.pick(&Pigment::ALL);
    Mixture::of(p, rng.range(1, 2) as u32)
}

fn run_reaches_goal(instance: &PaintInstance, plan: &[String]) -> bool {
    super::plan_reaches_goal::<PaintEnv>(TaskId::PaintBasic, instance, plan)
}

/// Whether `instance` is certified for `task`: solvable under its true dynamics, not already
/// solved, and (perturbed) the plan for the unperturbed instance fails under the truth.
fn certified(task: TaskId, instance: &PaintInstance) -> bool {
    if PaintEnv::new(task, instance).goal_reached() {
        return false;
    }
    let Some(plan) = PaintEnv::solve(task, instance) else {
        return false;
    };
    if plan.len() > 100 || !run_reaches_goal(instance, &plan) {
        return false;
    }
    if task.is_perturbed() {
        let naive = PaintEnv::unperturbed(instance);
        return match PaintEnv::solve(task, &naive) {
            Some(naive_plan) => !run_reaches_goal(instance, &naive_plan),
            None => true,
        };
    }
    true
}

const FORMS: [&str; 4] = [
    "Add <tube> to <container>",
    "Clean <container>",
    "Check <container>",
    "Help",
];

const HELP: &str = "Actions:\n\
- Add <tube> to <container>: put 1 ml of paste from the tube with that label (red, yellow, blue, white or black) into container A or B; fails when the container already holds 10 ml.\n\
- Clean <container>: empty container A or B.\n\
- Check <container>: tell how many ml the container holds and the colour of its paint.\n\
- Help: show this list.\n\
Example: Add red to A";

fn domain_text() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        format!(
            "You mix paint. On the table are five tubes of paste, labelled red, yellow, blue, \
white and black, and two containers, A and B, each holding at most {CAPACITY} ml.\n\
\n\
{HELP}\n\
\n\
The colour of the paint in a container depends only on the ratio of the pigments in it: the \
amounts are reduced to lowest terms (2 ml red with 2 ml blue is the ratio 1:1, so purple; 2 ml \
red with 1 ml blue is 2:1) and the ratio is looked up in this table:\n\
{}\
A task is done when the named container holds exactly the asked amount of paint of the asked \
colour.\n",
            colour::table_text()
        )
    })
}

impl Dynamics for PaintEnv {
    type Instance = PaintInstance;
    type View = PaintView;
    type Hidden = PaintHidden;

    fn new(_task: TaskId, instance: &Self::Instance) -> Self {
        PaintEnv {
            instance: instance.clone(),
            contents: instance.initial,
            last_answer: None,
        }
    }

    fn generate(task: TaskId, rng: &mut SuiteRng) -> Self::Instance {
        // Rejection sampling: each draw is certified or thrown away; a valid draw has a
        // probability well above 1/4 in every configuration, so the loop ends.
        loop {
            let (target_colour, target_ml) = draw_target(rng);
            let target_container = *rng.pick(&Container::ALL);
            let mut instance = PaintInstance {
                target_colour,
                target_ml,
                target_container,
                tube_holds: Pigment::ALL,
                initial: [Mixture::EMPTY; 2],
            };
            match task {
                TaskId::PaintContaminated => {
                    instance.initial[target_container.index()] = contamination(rng);
                    if rng.chance(1, 3) {
                        let other = 1 - target_container.index();
                        instance.initial[other] = contamination(rng);
                    }
                }
                TaskId::PaintWronglabel => {
                    let mut holds = Pigment::ALL;
                    rng.shuffle(&mut holds);
                    instance.tube_holds = holds;
                    let recipe = instance.final_contents().unwrap_or_default();
                    let touches_recipe = Pigment::ALL
                        .into_iter()
                        .any(|p| recipe.amount(p) > 0 && holds[p.index()] != p);
                    if !touches_recipe {
                        continue;
                    }
                }
                _ => {}
            }
            if certified(task, &instance) {
                return instance;
            }
        }
    }

    fn unperturbed(instance: &Self::Instance) -> Self::Instance {
        PaintInstance {
            tube_holds: Pigment::ALL,
            initial: [Mixture::EMPTY; 2],
            ..instance.clone()
        }
    }

    fn solve(_task: TaskId, instance: &Self::Instance) -> Option<Vec<String>> {
        plan_for(instance)
    }

    fn solve_from(&self) -> Option<Vec<String>> {
        // The containers' current contents are all the state there is.
        plan_for(&PaintInstance {
            initial: self.contents,
            ..self.instance.clone()
        })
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
        format!(
            "Create {} ml of {} paint in container {}",
            self.instance.target_ml, self.instance.target_colour, self.instance.target_container
        )
    }

    /// The same text in every configuration: it names the tubes and containers and says
    /// nothing about their contents, so it is never false and never hints at a perturbation.
    fn initial_observation(&self) -> String {
        format!(
            "There are five tubes, labelled red, yellow, blue, white and black, and two \
containers, A and B, each holding at most {CAPACITY} ml."
        )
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
        let now = self.contents[self.instance.target_container.index()];
        now.total() == self.instance.target_ml
            && now.colour() == Some(self.instance.target_colour.as_str())
    }

    fn view(&self) -> Self::View {
        let containers = Container::ALL
            .into_iter()
            .map(|c| {
                let m = self.contents[c.index()];
                let name = m.colour();
                ContainerView {
                    name: c.name(),
                    amounts: m,
                    total: m.total(),
                    colour: name,
                    rgb: name.and_then(colour::rgb_of),
                }
            })
            .collect();
        PaintView {
            containers,
            tube_labels: Pigment::ALL.into_iter().map(Pigment::name).collect(),
            capacity: CAPACITY,
            target_colour: self.instance.target_colour.clone(),
            target_ml: self.instance.target_ml,
            target_container: self.instance.target_container,
            target_rgb: colour::rgb_of(&self.instance.target_colour),
            last_answer: self.last_answer.clone(),
        }
    }

    fn hidden(&self) -> Self::Hidden {
        PaintHidden {
            tube_holds: self.instance.tube_holds,
            initial: self.instance.initial,
        }
    }
}

#[cfg(test)]
mod tests;
