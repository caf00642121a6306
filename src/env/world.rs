//! The environment of one episode, built-in or bridged: what the agents' context steps,
//! whichever side of a process boundary the task lives on.

use super::bridge::{BridgeEnv, BridgeError};
use super::{Env, EnvError, Outcome, TaskId};

/// Why an episode's environment could not be opened.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
pub enum OpenError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Bridge(#[from] BridgeError),
}

/// One step's answer: the outcome, and whether the environment ended the episode.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stepped {
    pub outcome: Outcome,
    /// The environment ended the episode without the goal (only bridges say so).
    pub done: bool,
}

/// What the playground draws of a bridged task, recorded in the trace when it changes (every
/// field is optional: a later record updates the fields it has).
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct EnvState {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub view: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actions: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<String>,
}

impl EnvState {
    /// The state a bridged world starts in (`None` for a built-in one).
    pub fn initial(world: &World) -> Option<EnvState> {
        let b = world.bridge()?;
        Some(EnvState {
            goal: Some(b.goal().to_string()),
            view: b.view().map(str::to_string),
            actions: b.actions().map(<[String]>::to_vec),
            truth: b.truth().map(str::to_string),
        })
    }

    /// What changed from `before` to the world's state now (`None`: nothing did).
    pub fn changed(world: &World, before: &EnvState) -> Option<EnvState> {
        let b = world.bridge()?;
        let view = b
            .view()
            .map(str::to_string)
            .filter(|v| before.view.as_ref() != Some(v));
        let actions = b
            .actions()
            .map(<[String]>::to_vec)
            .filter(|a| before.actions.as_ref() != Some(a));
        (view.is_some() || actions.is_some()).then_some(EnvState {
            view,
            actions,
            ..EnvState::default()
        })
    }

    /// `self` with the fields `later` has.
    pub fn update(&mut self, later: EnvState) {
        if later.goal.is_some() {
            self.goal = later.goal;
        }
        if later.view.is_some() {
            self.view = later.view;
        }
        if later.actions.is_some() {
            self.actions = later.actions;
        }
        if later.truth.is_some() {
            self.truth = later.truth;
        }
    }
}

/// A running environment of any task.
#[derive(Debug)]
pub enum World {
    Builtin(Box<Env>),
    Bridge(Box<BridgeEnv>),
}

impl World {
    /// Instance `index` of `task`; a bridged task starts its bridge with `seed`.
    pub fn open(task: TaskId, index: usize, seed: u64) -> Result<World, OpenError> {
        if index >= task.instances() {
            return Err(EnvError::InstanceOutOfRange { task, index }.into());
        }
        Ok(match task.bridged() {
            Some(b) => World::Bridge(Box::new(BridgeEnv::open(b, index, seed)?)),
            None => World::Builtin(Box::new(Env::open(task, index)?)),
        })
    }

    pub fn task(&self) -> TaskId {
        match self {
            World::Builtin(e) => e.task(),
            World::Bridge(b) => TaskId::Bridged(b.task()),
        }
    }

    /// The built-in environment (the reference agent's hypotheses are built from it).
    pub fn builtin(&self) -> Option<&Env> {
        match self {
            World::Builtin(e) => Some(e),
            World::Bridge(_) => None,
        }
    }

    pub fn bridge(&self) -> Option<&BridgeEnv> {
        match self {
            World::Builtin(_) => None,
            World::Bridge(b) => Some(b),
        }
    }

    pub fn domain(&self) -> String {
        match self {
            World::Builtin(e) => e.domain().to_string(),
            World::Bridge(b) => b.domain().to_string(),
        }
    }
    pub fn goal(&self) -> String {
        match self {
            World::Builtin(e) => e.goal(),
            World::Bridge(b) => b.goal().to_string(),
        }
    }
    pub fn initial_observation(&self) -> String {
        match self {
            World::Builtin(e) => e.initial_observation(),
            World::Bridge(b) => b.initial_observation().to_string(),
        }
    }
    /// Action forms for completion: the family's forms, or the bridge's admissible actions.
    pub fn action_forms(&self) -> Vec<String> {
        match self {
            World::Builtin(e) => e.action_forms().iter().map(|f| f.to_string()).collect(),
            World::Bridge(b) => b.actions().map(<[String]>::to_vec).unwrap_or_default(),
        }
    }

    /// Sends one action (one interaction step).
    pub fn step(&mut self, action: &str) -> Result<Stepped, BridgeError> {
        match self {
            World::Builtin(e) => Ok(Stepped {
                outcome: e.step(action),
                done: false,
            }),
            World::Bridge(b) => {
                let s = b.step(action)?;
                Ok(Stepped {
                    done: s.done && !s.goal_reached,
                    outcome: Outcome {
                        observation: s.observation,
                        ok: s.ok,
                        goal_reached: s.goal_reached,
                    },
                })
            }
        }
    }

    /// Back to the instance's initial state (a bridge is reset to the same instance).
    pub fn reset(&mut self) -> Result<(), BridgeError> {
        match self {
            World::Builtin(e) => {
                e.reset();
                Ok(())
            }
            World::Bridge(b) => b.reset(),
        }
    }

    /// Ends a bridge's process; nothing for a built-in environment.
    pub fn close(&mut self) {
        if let World::Bridge(b) = self {
            b.close();
        }
    }

    /// Whether a step may block on another process.
    pub fn is_bridged(&self) -> bool {
        matches!(self, World::Bridge(_))
    }
}
