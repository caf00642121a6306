//! The ideal observer: the hook the Ctx calls after every action, and the reference agent's
//! belief behind it, telling after each step what an ideal agent would now know.

use super::belief::{Belief, Deterministic, Updated};
use super::hypotheses;
use crate::env::{Env, Outcome, TaskId};

/// What an ideal observer knows after one step.
#[derive(Clone, Debug, PartialEq)]
pub struct BeliefReport {
    /// Hypotheses still consistent with everything observed.
    pub hypotheses: usize,
    /// Entropy of the posterior, in bits.
    pub entropy_bits: f64,
    /// Entropy removed by this step, in bits.
    pub bits_learned: f64,
}

/// Watches a trajectory; never acts.
pub trait Observer: Send {
    /// Updates on one action and its answer; `None` when the observer has nothing to say.
    fn observe(&mut self, action: &str, outcome: &Outcome) -> Option<BeliefReport>;
    /// The environment was reset to its initial state (knowledge is kept).
    fn on_reset(&mut self);
    /// Whether the decision-relevant hidden state is now certain (for failure attribution).
    fn decision_certain(&self) -> bool;
}

/// The ideal observer for an episode of `task`, where the reference agent provides one.
pub fn for_task(task: TaskId, instance: usize) -> Option<Box<dyn Observer>> {
    let env = Env::open(task, instance).ok()?;
    Some(Box::new(IdealObserver::new(&env)))
}

/// Hypotheses beyond this are not enumerated for the decision-certainty test.
pub const CERTAINTY_CAP: usize = 4096;

pub struct IdealObserver {
    task: TaskId,
    belief: Belief,
}

impl IdealObserver {
    /// An observer of an episode on `env`'s instance (only its visible part shapes the prior).
    pub fn new(env: &Env) -> Self {
        let task = env.task();
        let belief = Belief::uniform(
            task,
            hypotheses::space(env.instance()),
            &env.initial_observation(),
        );
        IdealObserver { task, belief }
    }

    pub fn belief(&self) -> &Belief {
        &self.belief
    }
}

impl Observer for IdealObserver {
    fn observe(&mut self, action: &str, outcome: &Outcome) -> Option<BeliefReport> {
        let bits_learned = match self
            .belief
            .update(action, &outcome.observation, &Deterministic)
        {
            Updated::Posterior { bits_learned } => bits_learned,
            Updated::Unpredicted => 0.0,
        };
        Some(BeliefReport {
            hypotheses: self.belief.len(),
            entropy_bits: self.belief.entropy_bits(),
            bits_learned,
        })
    }

    fn on_reset(&mut self) {
        self.belief.reset_states();
    }

    fn decision_certain(&self) -> bool {
        self.belief.decision_certain(self.task, CERTAINTY_CAP)
    }
}
