//! A histogram belief over a finite set of hypotheses, each a full environment kept in step
//! with the real one, updated by the paper's Eq. 1 (the updater shape of POMDPs.jl:
//! `update(belief, action, observation)`).

use crate::env::{Env, Instance, TaskId};

/// How likely an observation is under a hypothesis that predicts `predicted`.
pub trait Likelihood: Send + Sync {
    fn p(&self, predicted: &str, observed: &str) -> f64;
}

/// The benchmark's dynamics are deterministic: 1 if the hypothesis predicts the answer, else 0.
#[derive(Clone, Copy, Debug, Default)]
pub struct Deterministic;

impl Likelihood for Deterministic {
    fn p(&self, predicted: &str, observed: &str) -> f64 {
        if predicted == observed { 1.0 } else { 0.0 }
    }
}

/// One hypothesis: an instance the world might be, and that world's current state.
#[derive(Clone, Debug)]
pub struct Hypothesis {
    pub instance: Instance,
    pub env: Env,
}

/// What an update did.
#[derive(Clone, Debug, PartialEq)]
pub enum Updated {
    /// The posterior; `bits_learned` is the entropy it removed.
    Posterior { bits_learned: f64 },
    /// No hypothesis predicts the observation (P(o | b, a) = 0): the belief keeps its
    /// weights, the states advance, and the caller is told.
    Unpredicted,
}

/// Hypotheses enumerated when scoring a probe; larger beliefs are subsampled.
pub const EIG_SAMPLE: usize = 1024;

/// A normalised histogram over hypotheses; hypotheses of zero weight are dropped.
#[derive(Clone, Debug)]
pub struct Belief {
    hyps: Vec<Hypothesis>,
    weights: Vec<f64>,
}

fn entropy(weights: &[f64]) -> f64 {
    let h: f64 = weights
        .iter()
        .filter(|w| **w > 0.0)
        .map(|w| -w * w.log2())
        .sum();
    // Rounding can leave a tiny negative (or -0.0) for a certain belief.
    if h > 1e-12 { h } else { 0.0 }
}

impl Belief {
    /// A uniform belief over the instances that explain the initial observation.
    pub fn uniform(task: TaskId, instances: Vec<Instance>, initial_observation: &str) -> Self {
        let hyps: Vec<Hypothesis> = instances
            .into_iter()
            .filter_map(|instance| {
                let env = Env::from_instance(task, instance.clone()).ok()?;
                (env.initial_observation() == initial_observation)
                    .then_some(Hypothesis { instance, env })
            })
            .collect();
        let n = hyps.len().max(1) as f64;
        let weights = vec![1.0 / n; hyps.len()];
        Belief { hyps, weights }
    }

    pub fn len(&self) -> usize {
        self.hyps.len()
    }
    pub fn is_empty(&self) -> bool {
        self.hyps.is_empty()
    }
    pub fn hypotheses(&self) -> impl Iterator<Item = (&Hypothesis, f64)> {
        self.hyps.iter().zip(self.weights.iter().copied())
    }
    /// Entropy of the belief, in bits.
    pub fn entropy_bits(&self) -> f64 {
        entropy(&self.weights)
    }
    /// The most probable hypothesis (the first of equals).
    pub fn map(&self) -> Option<&Hypothesis> {
        let mut best: Option<(usize, f64)> = None;
        for (i, w) in self.weights.iter().enumerate() {
            if best.is_none_or(|(_, b)| *w > b) {
                best = Some((i, *w));
            }
        }
        best.map(|(i, _)| &self.hyps[i])
    }

    /// Eq. 1: every hypothesis takes `action`; weights are multiplied by the likelihood of
    /// `observation` and normalised by P(o | b, a).
    pub fn update(
        &mut self,
        action: &str,
        observation: &str,
        likelihood: &dyn Likelihood,
    ) -> Updated {
        let before = self.entropy_bits();
        let mut posterior = Vec::with_capacity(self.weights.len());
        for (h, w) in self.hyps.iter_mut().zip(&self.weights) {
            let predicted = h.env.step(action).observation;
            posterior.push(w * likelihood.p(&predicted, observation));
        }
        let evidence: f64 = posterior.iter().sum();
        if evidence <= 0.0 || !evidence.is_finite() {
            return Updated::Unpredicted;
        }
        let mut keep_h = Vec::with_capacity(self.hyps.len());
        let mut keep_w = Vec::with_capacity(self.hyps.len());
        for (h, w) in self.hyps.drain(..).zip(posterior) {
            if w > 0.0 {
                keep_h.push(h);
                keep_w.push(w / evidence);
            }
        }
        self.hyps = keep_h;
        self.weights = keep_w;
        Updated::Posterior {
            bits_learned: (before - self.entropy_bits()).max(0.0),
        }
    }

    /// The distribution of what a probe (a short action sequence) would show: each distinct
    /// list of answers with its probability. Nothing is changed.
    pub fn predict(&self, probe: &[String]) -> Vec<(Vec<String>, f64)> {
        let mut out: Vec<(Vec<String>, f64)> = Vec::new();
        for (h, w) in self.hypotheses() {
            let mut env = h.env.clone();
            let answers: Vec<String> = probe.iter().map(|a| env.step(a).observation).collect();
            match out.iter_mut().find(|(a, _)| *a == answers) {
                Some((_, p)) => *p += w,
                None => out.push((answers, w)),
            }
        }
        out
    }

    /// Expected information gain of a probe, in bits. With deterministic dynamics it is the
    /// entropy of the predicted-answer distribution. Beyond [`EIG_SAMPLE`] hypotheses it is
    /// estimated on an evenly strided subset (deterministic), which is enough to rank probes.
    pub fn expected_information_gain(&self, probe: &[String]) -> f64 {
        let stride = self.hyps.len().div_ceil(EIG_SAMPLE).max(1);
        let mut out: Vec<(Vec<String>, f64)> = Vec::new();
        for (h, w) in self.hypotheses().step_by(stride) {
            let mut env = h.env.clone();
            let answers: Vec<String> = probe.iter().map(|a| env.step(a).observation).collect();
            match out.iter_mut().find(|(a, _)| *a == answers) {
                Some((_, p)) => *p += w,
                None => out.push((answers, w)),
            }
        }
        let total: f64 = out.iter().map(|(_, p)| p).sum();
        let dist: Vec<f64> = out.into_iter().map(|(_, p)| p / total).collect();
        entropy(&dist)
    }

    /// The plan from the current state if every hypothesis agrees on it (decision-relevant
    /// certainty), `None` if they disagree or some hypothesis has no plan. Hypotheses beyond
    /// `cap` are not enumerated: the answer is then `None`.
    pub fn agreed_plan(&self, cap: usize) -> Option<Vec<String>> {
        if self.hyps.is_empty() || self.hyps.len() > cap {
            return None;
        }
        let first = self.hyps[0].env.solve_from()?;
        for h in &self.hyps[1..] {
            if h.env.solve_from()? != first {
                return None;
            }
        }
        Some(first)
    }

    /// Whether every hypothesis agrees on how to solve the instance from its start: the
    /// decision-relevant hidden state is known.
    pub fn decision_certain(&self, task: TaskId, cap: usize) -> bool {
        if self.hyps.is_empty() || self.hyps.len() > cap {
            return false;
        }
        let first = crate::env::solve(task, &self.hyps[0].instance);
        first.is_some()
            && self.hyps[1..]
                .iter()
                .all(|h| crate::env::solve(task, &h.instance) == first)
    }

    /// Back to each hypothesis's initial state (the real environment was reset).
    pub fn reset_states(&mut self) {
        for h in &mut self.hyps {
            h.env.reset();
        }
    }
}

/// The updater as a free function, POMDPs.jl style: a new belief from the old one.
pub fn update(belief: &Belief, action: &str, observation: &str) -> (Belief, Updated) {
    let mut b = belief.clone();
    let u = b.update(action, observation, &Deterministic);
    (b, u)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bayes::hypotheses;
    use crate::env::Env;

    fn belief_for(task: TaskId, index: usize) -> (Env, Belief) {
        let env = Env::open(task, index).unwrap();
        let b = Belief::uniform(
            task,
            hypotheses::space(env.instance()),
            &env.initial_observation(),
        );
        (env, b)
    }

    fn observe(env: &mut Env, b: &mut Belief, action: &str) -> Updated {
        let o = env.step(action).observation;
        b.update(action, &o, &Deterministic)
    }

    #[test]
    fn arm_move_then_check_pins_the_offset() {
        // 121 offsets, uniform: log2(121) bits. `Check` at the start says nothing (every
        // hypothesis predicts the start pose); after a successful move, `Check` shows where the
        // gripper really went, which only the true offset predicts.
        let (mut env, mut b) = belief_for(TaskId::ArmPerturbed, 0);
        assert_eq!(b.len(), 121);
        assert!((b.entropy_bits() - 121f64.log2()).abs() < 1e-12);
        assert_eq!(
            observe(&mut env, &mut b, "Check"),
            Updated::Posterior { bits_learned: 0.0 }
        );
        observe(&mut env, &mut b, "Move 2.0 0.0");
        observe(&mut env, &mut b, "Check");
        assert_eq!(b.len(), 1);
        assert_eq!(b.entropy_bits(), 0.0);
        let Instance::Arm(truth) = env.instance() else {
            panic!()
        };
        let Instance::Arm(h) = &b.map().unwrap().instance else {
            panic!()
        };
        assert_eq!(h.offset, truth.offset);
    }

    #[test]
    fn nav_one_move_halves_or_better() {
        // Eight mappings. Driving `right` then `check` shows which way `right` goes: it is one
        // of four directions, and exactly two of the eight symmetries send `right` each way.
        let (mut env, mut b) = belief_for(TaskId::NavPerturbed, 0);
        assert_eq!(b.len(), 8);
        let gain_check = b.expected_information_gain(&["check".to_string()]);
        assert_eq!(gain_check, 0.0);
        let probe = vec!["right".to_string(), "check".to_string()];
        let expected = b.expected_information_gain(&probe);
        assert!(expected > 0.0 && expected <= 2.0 + 1e-12, "{expected}");
        let before = b.len();
        for a in &probe {
            observe(&mut env, &mut b, a);
        }
        assert!(b.len() < before);
    }

    #[test]
    fn paint_checks_reveal_contamination_and_labels() {
        let (mut env, mut b) = belief_for(TaskId::PaintWronglabel, 0);
        assert_eq!(b.len(), 120 * 11 * 11);
        // Checking both containers leaves only the label permutation unknown: 120 hypotheses.
        observe(&mut env, &mut b, "Check A");
        observe(&mut env, &mut b, "Check B");
        assert_eq!(b.len(), 120);
        // One ml of the "red" tube shows what it holds: 24 permutations remain.
        observe(&mut env, &mut b, "Add red to A");
        observe(&mut env, &mut b, "Check A");
        assert_eq!(b.len(), 24);
        assert!((b.entropy_bits() - 24f64.log2()).abs() < 1e-9);
    }

    #[test]
    fn stack_check_inventory_settles_it_and_basic_is_known_from_the_start() {
        let (mut env, mut b) = belief_for(TaskId::StackSinglePerturbed, 0);
        assert!(b.len() >= 2);
        observe(&mut env, &mut b, "check inventory");
        assert_eq!(b.len(), 1);
        // In the basic configuration the first observation shows the inventory.
        let (_, b) = belief_for(TaskId::StackSingleBasic, 0);
        assert_eq!(b.len(), 1);
    }

    #[test]
    fn an_unpredicted_observation_is_reported_not_divided_by_zero() {
        let (_, mut b) = belief_for(TaskId::NavBasic, 0);
        let before = b.entropy_bits();
        assert_eq!(
            b.update("check", "You are on the moon.", &Deterministic),
            Updated::Unpredicted
        );
        assert_eq!(b.len(), 8);
        assert_eq!(b.entropy_bits(), before);
    }

    /// A noisy likelihood slots in: a wrong prediction keeps a little weight.
    struct Noisy;
    impl Likelihood for Noisy {
        fn p(&self, predicted: &str, observed: &str) -> f64 {
            if predicted == observed { 0.9 } else { 0.1 }
        }
    }

    #[test]
    fn a_noisy_likelihood_reweights_without_eliminating() {
        let (mut env, mut b) = belief_for(TaskId::NavPerturbed, 0);
        let o1 = env.step("right").observation;
        b.update("right", &o1, &Noisy);
        let o2 = env.step("check").observation;
        b.update("check", &o2, &Noisy);
        assert_eq!(b.len(), 8, "nothing is eliminated");
        assert!(b.entropy_bits() < 3.0);
        let total: f64 = b.hypotheses().map(|(_, w)| w).sum();
        assert!((total - 1.0).abs() < 1e-12);
    }
}
