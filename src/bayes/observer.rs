//! The ideal observer: the reference agent's belief watching any agent's trajectory, telling
//! after each step what an ideal agent would now know.

use super::belief::{Belief, Deterministic, Updated};
use super::hypotheses;
use crate::agent::observer::{BeliefReport, Observer};
use crate::env::{Env, Outcome, TaskId};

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
