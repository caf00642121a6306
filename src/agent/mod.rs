//! The agents and what they share; `sandbox` runs the Python that the AdaPlanner baseline writes.
pub mod sandbox;
