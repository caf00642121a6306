//! `bayes`, the reference agent: no model; an explicit belief over the family's hypotheses,
//! probes chosen by expected information gain until every remaining hypothesis agrees on the
//! best plan, then that plan; a surprise sends it back to probing.

use super::ctx::{Ctx, Stop};
use crate::bayes::belief::{Belief, Deterministic, Updated};
use crate::bayes::{hypotheses, probes};
use crate::trace::{NoteKind, Phase};

/// Hypotheses beyond this are not checked for agreement (the agent probes instead).
const AGREE_CAP: usize = 256;

pub async fn run(ctx: &mut Ctx) -> Result<(), Stop> {
    let task = ctx.task();
    let Some(env) = ctx.env() else {
        // A bridged task has no hypothesis space; the runner refuses it before we get here.
        return Ok(());
    };
    let space = hypotheses::space(env.instance());
    let mut belief = Belief::uniform(task, space, &ctx.brief().observation);
    ctx.begin_attempt()?;
    ctx.note(
        Phase::Probe,
        NoteKind::Info,
        format!(
            "{} hypotheses fit the first observation ({:.2} bits)",
            belief.len(),
            belief.entropy_bits()
        ),
    )?;
    let candidates = probes::candidates(task);
    loop {
        let (plan, phase) = match belief.agreed_plan(AGREE_CAP) {
            Some(plan) => (plan, Phase::Plan),
            None => {
                let best = candidates
                    .iter()
                    .map(|p| (belief.expected_information_gain(p) / p.len() as f64, p))
                    .filter(|(g, _)| *g > 1e-9)
                    .max_by(|a, b| a.0.total_cmp(&b.0));
                match best {
                    Some((gain, probe)) => {
                        ctx.note(
                            Phase::Probe,
                            NoteKind::StepGoal,
                            format!("probe ({gain:.2} bits per step expected)"),
                        )?;
                        (probe.clone(), Phase::Probe)
                    }
                    None => {
                        // Nothing left to learn from the probes: act on the likeliest world.
                        let plan = belief
                            .hypotheses()
                            .filter_map(|(h, _)| h.env.solve_from())
                            .next()
                            .unwrap_or_default();
                        (plan, Phase::Plan)
                    }
                }
            }
        };
        if plan.is_empty() {
            ctx.note(
                Phase::Plan,
                NoteKind::Info,
                "no hypothesis has a plan; giving up",
            )?;
            return Ok(());
        }
        if phase == Phase::Plan {
            ctx.note(Phase::Plan, NoteKind::Plan, plan.join("\n"))?;
        }
        for action in &plan {
            let before = belief.len();
            let ex = ctx.act(phase, action).await?;
            let surprised = match belief.update(action, &ex.observation, &Deterministic) {
                Updated::Posterior { .. } => belief.len() < before,
                Updated::Unpredicted => true,
            };
            if phase == Phase::Plan && (surprised || !ex.ok) {
                ctx.note(Phase::Plan, NoteKind::Info, "surprise: replanning")?;
                break;
            }
        }
    }
}
