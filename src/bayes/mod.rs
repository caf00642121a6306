//! The reference agent's machinery: hypothesis spaces per family, a histogram belief updated
//! by Bayes' rule, probes scored by expected information gain, and the ideal observer.

pub mod belief;
pub mod figures;
pub mod hypotheses;
pub mod observer;
pub mod probes;

pub use belief::{Belief, Deterministic, Likelihood, Updated};
pub use observer::IdealObserver;
