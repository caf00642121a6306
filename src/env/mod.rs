//! The benchmark: the five task families in eleven configurations, their seeded instances and
//! the one `Env` type that agents, the playground and the evaluator step.
//!
//! Each family lives in its own file and implements [`Dynamics`]; this module only dispatches.

pub mod arm;
pub mod bridge;
pub mod colour;
pub mod grammar;
pub mod nav;
pub mod paint;
pub mod parse;
pub mod rng;
pub mod stack;
pub mod world;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fmt;
use std::str::FromStr;

pub use bridge::BridgedTask;
pub use rng::SuiteRng;
pub use world::World;

/// Version of the instance suite. Any change to generation, answers or descriptions that
/// alters an instance bumps it; it is printed in every trace and result.
pub const SUITE: &str = "v1";
/// Instances per configuration, indices `0..INSTANCES`.
pub const INSTANCES: usize = 50;

/// The five task families, and the tasks of registered bridges.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    Arm,
    Paint,
    Nav,
    StackSingle,
    StackMultiple,
    /// A task served by a bridge process (`NAME/TASK`).
    Bridge,
}

impl Family {
    pub fn as_str(self) -> &'static str {
        match self {
            Family::Arm => "arm",
            Family::Paint => "paint",
            Family::Nav => "nav",
            Family::StackSingle => "stack-single",
            Family::StackMultiple => "stack-multiple",
            Family::Bridge => "bridge",
        }
    }
}

/// The eleven task configurations of the benchmark, and the tasks of registered bridges.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TaskId {
    ArmBasic,
    ArmPerturbed,
    PaintBasic,
    PaintContaminated,
    PaintWronglabel,
    NavBasic,
    NavPerturbed,
    StackSingleBasic,
    StackSinglePerturbed,
    StackMultipleBasic,
    StackMultiplePerturbed,
    /// A bridge's task, `NAME/TASK`.
    Bridged(BridgedTask),
}

impl TaskId {
    /// All configurations, in the column order of the paper's Table 1 as this project prints it.
    pub const ALL: [TaskId; 11] = [
        TaskId::ArmBasic,
        TaskId::ArmPerturbed,
        TaskId::PaintBasic,
        TaskId::PaintContaminated,
        TaskId::PaintWronglabel,
        TaskId::NavBasic,
        TaskId::NavPerturbed,
        TaskId::StackSingleBasic,
        TaskId::StackSinglePerturbed,
        TaskId::StackMultipleBasic,
        TaskId::StackMultiplePerturbed,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            TaskId::ArmBasic => "arm/basic",
            TaskId::ArmPerturbed => "arm/perturbed",
            TaskId::PaintBasic => "paint/basic",
            TaskId::PaintContaminated => "paint/contaminated",
            TaskId::PaintWronglabel => "paint/wronglabel",
            TaskId::NavBasic => "nav/basic",
            TaskId::NavPerturbed => "nav/perturbed",
            TaskId::StackSingleBasic => "stack-single/basic",
            TaskId::StackSinglePerturbed => "stack-single/perturbed",
            TaskId::StackMultipleBasic => "stack-multiple/basic",
            TaskId::StackMultiplePerturbed => "stack-multiple/perturbed",
            TaskId::Bridged(b) => b.id(),
        }
    }

    pub fn family(self) -> Family {
        match self {
            TaskId::ArmBasic | TaskId::ArmPerturbed => Family::Arm,
            TaskId::PaintBasic | TaskId::PaintContaminated | TaskId::PaintWronglabel => {
                Family::Paint
            }
            TaskId::NavBasic | TaskId::NavPerturbed => Family::Nav,
            TaskId::StackSingleBasic | TaskId::StackSinglePerturbed => Family::StackSingle,
            TaskId::StackMultipleBasic | TaskId::StackMultiplePerturbed => Family::StackMultiple,
            TaskId::Bridged(_) => Family::Bridge,
        }
    }

    /// The bridged task, for tasks served by a bridge.
    pub fn bridged(self) -> Option<BridgedTask> {
        match self {
            TaskId::Bridged(b) => Some(b),
            _ => None,
        }
    }

    /// How many instances the task has (indices `0..instances()`).
    pub fn instances(self) -> usize {
        match self {
            TaskId::Bridged(b) => b.info().instances,
            _ => INSTANCES,
        }
    }

    /// Whether the configuration hides something from the agent beyond the basic version.
    pub fn is_perturbed(self) -> bool {
        if let TaskId::Bridged(b) = self {
            return b.info().perturbed;
        }
        !matches!(
            self,
            TaskId::ArmBasic
                | TaskId::PaintBasic
                | TaskId::NavBasic
                | TaskId::StackSingleBasic
                | TaskId::StackMultipleBasic
        )
    }

    /// The configuration's name within its family (`basic`, `perturbed`, `contaminated`, ...).
    pub fn variant(self) -> &'static str {
        self.as_str().split_once('/').map_or("", |(_, v)| v)
    }
}

impl fmt::Display for TaskId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for TaskId {
    type Err = EnvError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let wanted = s.trim().to_ascii_lowercase();
        if let Some(t) = TaskId::ALL.into_iter().find(|t| t.as_str() == wanted) {
            return Ok(t);
        }
        match bridge::registry::lookup(&wanted) {
            Some(Ok(b)) => Ok(TaskId::Bridged(b)),
            Some(Err(e)) => Err(EnvError::Bridge(e.to_string())),
            None => Err(EnvError::UnknownTask(s.to_string())),
        }
    }
}

impl Serialize for TaskId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for TaskId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
pub enum EnvError {
    #[error("unknown task '{0}'; the tasks are: {all}, and NAME/TASK of a registered bridge", all = TaskId::ALL.map(TaskId::as_str).join(", "))]
    UnknownTask(String),
    #[error("instance {index} is out of range: {task} has instances 0 to {}", task.instances().saturating_sub(1))]
    InstanceOutOfRange { task: TaskId, index: usize },
    /// A bridge could not be started or asked for its tasks.
    #[error("{0}")]
    Bridge(String),
    #[error("{0} is served by a bridge: it has no built-in instances, hypotheses or solver")]
    Bridged(TaskId),
    #[error("the instance does not belong to task {0}")]
    WrongFamily(TaskId),
}

/// The environment's answer to one action.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Outcome {
    pub observation: String,
    /// False for answers starting `Failed!` or `Invalid action`.
    pub ok: bool,
    /// The goal predicate, evaluated after this action.
    pub goal_reached: bool,
}

impl Outcome {
    /// Builds an outcome, deriving `ok` from the answer text (the one place that rule lives).
    pub fn new(observation: String, goal_reached: bool) -> Self {
        let ok = !(observation.starts_with("Failed!") || observation.starts_with("Invalid action"));
        Outcome {
            observation,
            ok,
            goal_reached,
        }
    }
}

/// What every task family provides. The generic code in this module dispatches to it.
pub trait Dynamics: Clone + Send + Sync + fmt::Debug + 'static {
    /// Everything that defines an instance, visible parts and hidden truth alike.
    type Instance: Clone + fmt::Debug + PartialEq + Serialize + DeserializeOwned + Send + Sync;
    /// A structured view of the current state, for drawing.
    type View: Clone + fmt::Debug + Serialize;
    /// The hidden truth (the perturbation) of the instance.
    type Hidden: Clone + fmt::Debug + PartialEq + Serialize;

    fn new(task: TaskId, instance: &Self::Instance) -> Self;
    /// A certified instance drawn from `rng` (solvable; the perturbation matters when perturbed).
    fn generate(task: TaskId, rng: &mut SuiteRng) -> Self::Instance;
    /// The same instance as the agent would naively assume it: no perturbation.
    fn unperturbed(instance: &Self::Instance) -> Self::Instance;
    /// A shortest (or near-shortest) plan over the true dynamics, `None` if none within budget.
    fn solve(task: TaskId, instance: &Self::Instance) -> Option<Vec<String>>;

    /// Environment, actions and rules; identical for every configuration of the family.
    fn domain() -> &'static str;
    /// The answer to `Help`.
    fn help() -> &'static str;
    /// Action forms for completion, e.g. `Move <x> <y>`.
    fn action_forms() -> &'static [&'static str];

    fn goal(&self) -> String;
    fn initial_observation(&self) -> String;
    fn step(&mut self, action: &str) -> Outcome;
    fn goal_reached(&self) -> bool;
    fn view(&self) -> Self::View;
    fn hidden(&self) -> Self::Hidden;
    /// A shortest plan from the CURRENT state under this environment's true dynamics (the
    /// reference agent plans from where it is, under each hypothesis).
    fn solve_from(&self) -> Option<Vec<String>>;
}

/// One instance of any family.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "family", rename_all = "kebab-case")]
pub enum Instance {
    Arm(arm::ArmInstance),
    Nav(nav::NavInstance),
    Paint(paint::PaintInstance),
    Stack(stack::StackInstance),
}

/// A view of any family's state, for drawing.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "family", rename_all = "kebab-case")]
pub enum View {
    Arm(arm::ArmView),
    Nav(nav::NavView),
    Paint(paint::PaintView),
    Stack(stack::StackView),
}

/// The hidden truth of any family's instance.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "family", rename_all = "kebab-case")]
pub enum Hidden {
    Arm(arm::ArmHidden),
    Nav(nav::NavHidden),
    Paint(paint::PaintHidden),
    Stack(stack::StackHidden),
}

/// A running environment of any family.
#[derive(Clone, Debug)]
pub struct Env {
    task: TaskId,
    index: Option<usize>,
    instance: Instance,
    state: State,
}

#[derive(Clone, Debug)]
enum State {
    Arm(arm::ArmEnv),
    Nav(nav::NavEnv),
    Paint(paint::PaintEnv),
    Stack(stack::StackEnv),
}

/// Calls `$body` with `$d` bound to the family's dynamics value.
macro_rules! each {
    ($state:expr, $d:ident => $body:expr) => {
        match $state {
            State::Arm($d) => $body,
            State::Nav($d) => $body,
            State::Paint($d) => $body,
            State::Stack($d) => $body,
        }
    };
}

fn family_of(instance: &Instance) -> &'static str {
    match instance {
        Instance::Arm(_) => "arm",
        Instance::Nav(_) => "nav",
        Instance::Paint(_) => "paint",
        Instance::Stack(_) => "stack",
    }
}

fn family_matches(task: TaskId, instance: &Instance) -> bool {
    let want = match task.family() {
        Family::Arm => "arm",
        Family::Nav => "nav",
        Family::Paint => "paint",
        Family::StackSingle | Family::StackMultiple => "stack",
        Family::Bridge => return false,
    };
    family_of(instance) == want
}

/// The seeded RNG stream of one instance.
pub fn instance_rng(task: TaskId, index: usize) -> SuiteRng {
    SuiteRng::for_instance(SUITE, task.as_str(), index)
}

/// Generates instance `index` of `task` (deterministic: same inputs, same instance).
pub fn instance(task: TaskId, index: usize) -> Result<Instance, EnvError> {
    if task.bridged().is_some() {
        return Err(EnvError::Bridged(task));
    }
    if index >= INSTANCES {
        return Err(EnvError::InstanceOutOfRange { task, index });
    }
    let mut rng = instance_rng(task, index);
    Ok(match task.family() {
        Family::Arm => Instance::Arm(arm::ArmEnv::generate(task, &mut rng)),
        Family::Nav => Instance::Nav(nav::NavEnv::generate(task, &mut rng)),
        Family::Paint => Instance::Paint(paint::PaintEnv::generate(task, &mut rng)),
        Family::StackSingle | Family::StackMultiple => {
            Instance::Stack(stack::StackEnv::generate(task, &mut rng))
        }
        Family::Bridge => return Err(EnvError::Bridged(task)),
    })
}

impl Env {
    /// The environment of instance `index` of `task`.
    pub fn open(task: TaskId, index: usize) -> Result<Env, EnvError> {
        let inst = instance(task, index)?;
        let mut env = Env::from_instance(task, inst)?;
        env.index = Some(index);
        Ok(env)
    }

    /// An environment for an explicit instance (a hypothesis, a test fixture).
    pub fn from_instance(task: TaskId, instance: Instance) -> Result<Env, EnvError> {
        if !family_matches(task, &instance) {
            return Err(EnvError::WrongFamily(task));
        }
        let state = match &instance {
            Instance::Arm(i) => State::Arm(arm::ArmEnv::new(task, i)),
            Instance::Nav(i) => State::Nav(nav::NavEnv::new(task, i)),
            Instance::Paint(i) => State::Paint(paint::PaintEnv::new(task, i)),
            Instance::Stack(i) => State::Stack(stack::StackEnv::new(task, i)),
        };
        Ok(Env {
            task,
            index: None,
            instance,
            state,
        })
    }

    pub fn task(&self) -> TaskId {
        self.task
    }
    pub fn index(&self) -> Option<usize> {
        self.index
    }
    pub fn instance(&self) -> &Instance {
        &self.instance
    }

    /// Back to the instance's initial state.
    pub fn reset(&mut self) {
        let index = self.index;
        // Invariant: `self.instance` was accepted for `self.task` when this Env was built.
        if let Ok(fresh) = Env::from_instance(self.task, self.instance.clone()) {
            *self = fresh;
            self.index = index;
        }
    }

    pub fn domain(&self) -> &'static str {
        each!(&self.state, d => domain_of(d))
    }
    pub fn help(&self) -> &'static str {
        each!(&self.state, d => help_of(d))
    }
    pub fn action_forms(&self) -> &'static [&'static str] {
        each!(&self.state, d => forms_of(d))
    }
    pub fn goal(&self) -> String {
        each!(&self.state, d => d.goal())
    }
    pub fn initial_observation(&self) -> String {
        each!(&self.state, d => d.initial_observation())
    }
    /// Sends one action (one interaction step) to the environment.
    pub fn step(&mut self, action: &str) -> Outcome {
        each!(&mut self.state, d => d.step(action))
    }
    pub fn goal_reached(&self) -> bool {
        each!(&self.state, d => d.goal_reached())
    }
    pub fn view(&self) -> View {
        match &self.state {
            State::Arm(d) => View::Arm(d.view()),
            State::Nav(d) => View::Nav(d.view()),
            State::Paint(d) => View::Paint(d.view()),
            State::Stack(d) => View::Stack(d.view()),
        }
    }
    pub fn hidden(&self) -> Hidden {
        match &self.state {
            State::Arm(d) => Hidden::Arm(d.hidden()),
            State::Nav(d) => Hidden::Nav(d.hidden()),
            State::Paint(d) => Hidden::Paint(d.hidden()),
            State::Stack(d) => Hidden::Stack(d.hidden()),
        }
    }

    /// A shortest plan from the current state under the true dynamics.
    pub fn solve_from(&self) -> Option<Vec<String>> {
        each!(&self.state, d => d.solve_from())
    }

    /// A plan over the true dynamics of this environment's instance.
    pub fn solve(&self) -> Option<Vec<String>> {
        solve(self.task, &self.instance)
    }

    /// The same instance without its perturbation.
    pub fn unperturbed_instance(&self) -> Instance {
        unperturbed(&self.instance)
    }
}

fn domain_of<D: Dynamics>(_: &D) -> &'static str {
    D::domain()
}
fn help_of<D: Dynamics>(_: &D) -> &'static str {
    D::help()
}
fn forms_of<D: Dynamics>(_: &D) -> &'static [&'static str] {
    D::action_forms()
}

/// A plan over the true dynamics of `instance`.
pub fn solve(task: TaskId, instance: &Instance) -> Option<Vec<String>> {
    match instance {
        Instance::Arm(i) => arm::ArmEnv::solve(task, i),
        Instance::Nav(i) => nav::NavEnv::solve(task, i),
        Instance::Paint(i) => paint::PaintEnv::solve(task, i),
        Instance::Stack(i) => stack::StackEnv::solve(task, i),
    }
}

/// The instance as an agent that ignores the perturbation would assume it.
pub fn unperturbed(instance: &Instance) -> Instance {
    match instance {
        Instance::Arm(i) => Instance::Arm(arm::ArmEnv::unperturbed(i)),
        Instance::Nav(i) => Instance::Nav(nav::NavEnv::unperturbed(i)),
        Instance::Paint(i) => Instance::Paint(paint::PaintEnv::unperturbed(i)),
        Instance::Stack(i) => Instance::Stack(stack::StackEnv::unperturbed(i)),
    }
}

/// Hash of goal, initial observation and hidden truth: pins the suite in tests.
pub fn fingerprint(env: &Env) -> String {
    let mut h = Sha256::new();
    h.update(env.goal().as_bytes());
    h.update([0]);
    h.update(env.initial_observation().as_bytes());
    h.update([0]);
    // Serialising plain data types cannot fail.
    h.update(serde_json::to_vec(&env.hidden()).unwrap_or_default());
    hex::encode(&h.finalize()[..12])
}

/// Runs `plan` on `env` and tells whether the goal was reached (used by generators and tests).
pub fn plan_succeeds(env: &mut Env, plan: &[String]) -> bool {
    for a in plan {
        if env.step(a).goal_reached {
            return true;
        }
    }
    env.goal_reached()
}

/// Runs `plan` on a fresh environment of `instance` under its true dynamics.
pub fn plan_reaches_goal<D: Dynamics>(
    task: TaskId,
    instance: &D::Instance,
    plan: &[String],
) -> bool {
    let mut d = D::new(task, instance);
    for a in plan {
        if d.step(a).goal_reached {
            return true;
        }
    }
    d.goal_reached()
}

/// Formats a number as observations print it: two decimals, `-0.00` shown as `0.00`.
pub fn fmt2(x: f64) -> String {
    let s = format!("{x:.2}");
    if s == "-0.00" { "0.00".to_string() } else { s }
}
