//! The reference agent's machinery: hypothesis spaces per family, a histogram belief updated
//! by Bayes' rule, probes scored by expected information gain, and the ideal observer with the hook the Ctx
//! calls after every action.

pub mod belief;
pub mod hypotheses;
pub mod observer;
pub mod probes;

pub use belief::{Belief, Deterministic, Likelihood, Updated};
pub use observer::{BeliefReport, IdealObserver, Observer};
