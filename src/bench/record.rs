//! From an episode's key and result to its store row: the status it is stored under and the
//! step and attempt at which the goal was reached (for the success curves).

use super::matrix::EpisodeKey;
use crate::agent::EpisodeResult;
use crate::agent::runner::{RunError, now_rfc3339};
use crate::store::results::{ERROR, EpisodeRecord, FINISHED, MODEL_ERROR};
use crate::trace::{Event, StopReason};

/// The step and planning attempt of the action that reached the goal.
pub fn success_point(events: &[Event]) -> Option<(u32, u32)> {
    events.iter().find_map(|e| match e {
        Event::Action {
            step,
            attempt,
            goal_reached: true,
            ..
        } => Some((*step, *attempt)),
        _ => None,
    })
}

fn base(key: &EpisodeKey, run_id: i64, status: &str) -> EpisodeRecord {
    let to_i = |v: u64| i64::try_from(v).unwrap_or(i64::MAX);
    EpisodeRecord {
        episode_key: key.id(),
        run_id,
        suite: key.suite.clone(),
        task: key.task.as_str().to_string(),
        instance: key.instance as i64,
        agent: key.agent.as_str().to_string(),
        agent_config: serde_json::to_string(&key.config.as_map()).unwrap_or_default(),
        model: key.model.clone(),
        repeat: i64::from(key.repeat),
        seed: key.seed.map(to_i),
        max_steps: i64::from(key.max_steps),
        max_attempts: i64::from(key.max_attempts),
        wall_clock_ms: key.wall_clock_ms.map(to_i),
        generation: serde_json::to_string(&key.generation).unwrap_or_default(),
        prompts: key.prompts.clone(),
        status: status.to_string(),
        success: None,
        steps: None,
        attempts: None,
        llm_calls: None,
        tokens_in: None,
        tokens_out: None,
        cost_usd: None,
        wall_ms: None,
        stop: None,
        success_step: None,
        success_attempt: None,
        success_phase: None,
        bits_per_step: None,
        failure: None,
        error: None,
        trace_path: None,
        finished_at: now_rfc3339(),
        player: None,
    }
}

/// The row of an episode that ran to a verdict, or `None` when it was cancelled (an
/// abandoned episode is not stored: a rerun runs it again).
pub fn from_result(key: &EpisodeKey, run_id: i64, result: &EpisodeResult) -> Option<EpisodeRecord> {
    let s = &result.summary;
    let status = match s.stop {
        StopReason::Cancelled => return None,
        StopReason::ModelError => MODEL_ERROR,
        // The template is the user's to fix; a rerun with the fixed prompt runs it again.
        StopReason::PromptError => ERROR,
        // A bridge that failed is the environment's fault, not the agent's: a rerun runs the
        // episode again.
        StopReason::EnvError => ERROR,
        _ => FINISHED,
    };
    let to_i = |v: u64| i64::try_from(v).unwrap_or(i64::MAX);
    let point = if s.success {
        success_point(&result.events)
    } else {
        None
    };
    let stop = serde_json::to_value(&s.stop)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string));
    let env_error = (s.stop == StopReason::EnvError).then(|| {
        result
            .events
            .iter()
            .rev()
            .find_map(|e| match e {
                Event::Note {
                    kind: crate::trace::NoteKind::EnvError,
                    text,
                    ..
                } => Some(text.clone()),
                _ => None,
            })
            .unwrap_or_else(|| "the environment failed".to_string())
    });
    let error = env_error.or_else(|| {
        (status == MODEL_ERROR).then(|| {
            result
                .events
                .iter()
                .rev()
                .find_map(|e| match e {
                    Event::Llm { error: Some(e), .. } => Some(e.clone()),
                    _ => None,
                })
                .unwrap_or_else(|| "a model call failed".to_string())
        })
    });
    Some(EpisodeRecord {
        success: Some(s.success),
        steps: Some(i64::from(s.steps)),
        attempts: Some(i64::from(s.attempts)),
        llm_calls: Some(i64::from(s.llm_calls)),
        tokens_in: Some(to_i(s.tokens_in)),
        tokens_out: Some(to_i(s.tokens_out)),
        cost_usd: s.cost_usd,
        wall_ms: Some(to_i(s.wall_ms)),
        stop,
        success_step: point.map(|(step, _)| i64::from(step)),
        success_attempt: point.map(|(_, attempt)| i64::from(attempt)),
        success_phase: s.success_phase.map(|p| p.as_str().to_string()),
        bits_per_step: s.bits_per_step,
        failure: s.failure.clone(),
        error,
        trace_path: result.trace_path.as_ref().map(|p| p.display().to_string()),
        ..base(key, run_id, status)
    })
}

/// The row of an episode that could not run; a rerun tries it again.
pub fn from_error(key: &EpisodeKey, run_id: i64, err: &RunError) -> EpisodeRecord {
    EpisodeRecord {
        error: Some(err.to_string()),
        ..base(key, run_id, ERROR)
    }
}
