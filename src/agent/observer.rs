//! The ideal-observer hook: after every action the Ctx tells the observer what happened and
//! records what an ideal agent would now know. The reference agent's belief implements it.

use crate::env::Outcome;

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
pub fn for_task(task: crate::env::TaskId, instance: usize) -> Option<Box<dyn Observer>> {
    let env = crate::env::Env::open(task, instance).ok()?;
    Some(Box::new(crate::bayes::IdealObserver::new(&env)))
}
