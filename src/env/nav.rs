//! STUB: to be written (family nav).

use super::{Dynamics, Outcome, SuiteRng, TaskId};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavInstance {}

#[derive(Clone, Debug, Serialize)]
pub struct NavView {}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NavHidden {}

#[derive(Clone, Debug)]
pub struct NavEnv {}

impl Dynamics for NavEnv {
    type Instance = NavInstance;
    type View = NavView;
    type Hidden = NavHidden;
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
