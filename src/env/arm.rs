//! STUB: to be written (family arm).

use super::{Dynamics, Outcome, SuiteRng, TaskId};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmInstance {}

#[derive(Clone, Debug, Serialize)]
pub struct ArmView {}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArmHidden {}

#[derive(Clone, Debug)]
pub struct ArmEnv {}

impl Dynamics for ArmEnv {
    type Instance = ArmInstance;
    type View = ArmView;
    type Hidden = ArmHidden;
    fn new(_task: TaskId, _instance: &Self::Instance) -> Self {
        todo!()
    }
    fn generate(_task: TaskId, _rng: &mut SuiteRng) -> Self::Instance {
        todo!()
    }
    fn unperturbed(_instance: &Self::Instance) -> Self::Instance {
        todo!()
    }
    fn solve(_task: TaskId, _instance: &Self::Instance) -> Option<Vec<String>> {
        todo!()
    }
    fn domain() -> &'static str {
        todo!()
    }
    fn help() -> &'static str {
        todo!()
    }
    fn action_forms() -> &'static [&'static str] {
        todo!()
    }
    fn goal(&self) -> String {
        todo!()
    }
    fn initial_observation(&self) -> String {
        todo!()
    }
    fn step(&mut self, _action: &str) -> Outcome {
        todo!()
    }
    fn goal_reached(&self) -> bool {
        todo!()
    }
    fn view(&self) -> Self::View {
        todo!()
    }
    fn hidden(&self) -> Self::Hidden {
        todo!()
    }
    fn solve_from(&self) -> Option<Vec<String>> {
        todo!()
    }
}
