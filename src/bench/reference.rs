//! The reference figures per configuration: what it costs not to know (the reference agent's
//! steps beside the optimal steps under known dynamics) and how much there is to know (bits).

use crate::agent::{AgentKind, EpisodeSpec, run_episode};
use crate::bayes::IdealObserver;
use crate::env::{Env, TaskId};
use crate::trace::Event;

/// The figures of one configuration, averaged over its instances.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceRow {
    pub task: TaskId,
    pub instances: usize,
    pub successes: usize,
    /// Mean steps of the `bayes` agent.
    pub bayes_steps: f64,
    /// Mean length of the optimal plan when the hidden truth is known.
    pub optimal_steps: f64,
    /// Mean entropy of the prior after the first observation, in bits.
    pub prior_bits: f64,
    /// Mean bits the `bayes` agent learned before it finished.
    pub learned_bits: f64,
}

/// Runs the reference agent over `instances` of `task`.
pub async fn reference_row(
    task: TaskId,
    instances: &[usize],
) -> Result<ReferenceRow, crate::agent::runner::RunError> {
    let mut row = ReferenceRow {
        task,
        instances: instances.len(),
        successes: 0,
        bayes_steps: 0.0,
        optimal_steps: 0.0,
        prior_bits: 0.0,
        learned_bits: 0.0,
    };
    for &i in instances {
        let env = Env::open(task, i)?;
        row.optimal_steps += env.solve().map_or(0, |p| p.len()) as f64;
        row.prior_bits += IdealObserver::new(&env).belief().entropy_bits();
        let mut spec = EpisodeSpec::new(task, i, AgentKind::Bayes);
        spec.observer = crate::bayes::observer::for_task(task, i);
        let r = run_episode(spec).await?;
        row.successes += usize::from(r.summary.success);
        row.bayes_steps += f64::from(r.summary.steps);
        row.learned_bits += r
            .events
            .iter()
            .filter_map(|e| match e {
                Event::Belief { bits_learned, .. } => Some(*bits_learned),
                _ => None,
            })
            .sum::<f64>();
    }
    let n = instances.len().max(1) as f64;
    row.bayes_steps /= n;
    row.optimal_steps /= n;
    row.prior_bits /= n;
    row.learned_bits /= n;
    Ok(row)
}

/// A Markdown table of rows.
pub fn markdown(rows: &[ReferenceRow]) -> String {
    let mut s = String::from(
        "| configuration | solved | bayes steps | optimal steps (known dynamics) | cost of not knowing | prior bits | bits learned |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| `{}` | {}/{} | {:.2} | {:.2} | {:+.2} | {:.2} | {:.2} |\n",
            r.task,
            r.successes,
            r.instances,
            r.bayes_steps,
            r.optimal_steps,
            r.bayes_steps - r.optimal_steps,
            r.prior_bits,
            r.learned_bits
        ));
    }
    s
}
