//! Runs one episode: builds the environment and the Ctx, writes the trace header, runs the
//! agent, turns how it stopped into the summary.

use super::control::{Control, Update};
use super::ctx::{Brief, Ctx, CtxParts, Generation, Limits, Stop, off_runtime};
use super::{AgentConfig, AgentKind, run_agent};
use crate::bayes::Observer;
use crate::env::world::OpenError;
use crate::env::{EnvError, SUITE, TaskId, World};
use crate::llm::Llm;
use crate::prompt::PromptSet;
use crate::trace::{Event, Header, StopReason, Summary, TraceError, TraceWriter};
use std::path::PathBuf;
use std::sync::Arc;
use tokio::sync::mpsc::{Receiver, UnboundedSender};

/// Everything that defines an episode.
pub struct EpisodeSpec {
    pub task: TaskId,
    pub instance: usize,
    pub agent: AgentKind,
    pub config: AgentConfig,
    /// 0-based repeat (`bench --repeats`): repeats are different episodes, also to the
    /// response cache.
    pub repeat: u32,
    pub llm: Option<Arc<dyn Llm>>,
    pub prompts: PromptSet,
    pub limits: Limits,
    pub generation: Generation,
    pub trace_path: Option<PathBuf>,
    pub control: Option<Control>,
    pub updates: Option<UnboundedSender<Update>>,
    pub observer: Option<Box<dyn Observer>>,
    /// A recorded episode and the number of its events (after the header) to replay before
    /// going live: replay-then-live.
    pub replay: Option<(Vec<Event>, usize)>,
    /// Lines typed by a person (the `human` agent).
    pub human: Option<Receiver<String>>,
}

impl EpisodeSpec {
    /// An episode with default budgets and prompts, no trace, no driver.
    pub fn new(task: TaskId, instance: usize, agent: AgentKind) -> Self {
        EpisodeSpec {
            task,
            instance,
            agent,
            config: AgentConfig::default(),
            repeat: 0,
            llm: None,
            prompts: PromptSet::builtin(),
            limits: Limits::default(),
            generation: Generation::default(),
            trace_path: None,
            control: None,
            updates: None,
            observer: None,
            replay: None,
            human: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Open(#[from] OpenError),
    #[error("the {0} agent needs a hypothesis space, which a bridged task does not have")]
    NoHypotheses(AgentKind),
    #[error(transparent)]
    Trace(#[from] TraceError),
    #[error("the trace could not be written: {0}")]
    TraceWrite(String),
    #[error("replay failed: {0}")]
    Replay(String),
    #[error("{0}")]
    Prompt(String),
}

/// The outcome of one episode.
#[derive(Clone, Debug)]
pub struct EpisodeResult {
    pub summary: Summary,
    /// Every event, header first, summary last.
    pub events: Vec<Event>,
    pub trace_path: Option<PathBuf>,
}

/// The episode's identity for the response cache: suite, task, instance, agent with its
/// switches, model, seed and repeat, as canonical JSON. Budgets, prompts and the program
/// version are left out: they change a call only through its request, which the cache key
/// holds as well, so a rerun with a larger budget replays the calls both runs share.
pub fn episode_identity(h: &Header) -> String {
    #[derive(serde::Serialize)]
    struct Identity<'a> {
        suite: &'a str,
        task: &'a str,
        instance: usize,
        agent: &'a str,
        agent_config: &'a std::collections::BTreeMap<String, serde_json::Value>,
        model: &'a str,
        seed: Option<u64>,
        repeat: u32,
    }
    let id = Identity {
        suite: &h.suite,
        task: &h.task,
        instance: h.instance,
        agent: &h.agent,
        agent_config: &h.agent_config,
        model: &h.model,
        seed: h.seed,
        repeat: h.repeat,
    };
    // Plain data with derived impls (maps with string keys) always serialises.
    serde_json::to_string(&id).unwrap_or_else(|_| format!("{h:?}"))
}

/// RFC 3339 time of now, UTC, to the second.
pub fn now_rfc3339() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60
    )
}

/// What every prompt of this episode says about the task. The shared uncertainty text goes
/// to InfoSeeker always (its later seeking prompt carries it) and to a baseline under
/// `--uncertain-prompt`; no agent gets other words about uncertainty.
fn brief(
    env: &World,
    agent: AgentKind,
    config: &AgentConfig,
    prompts: &PromptSet,
) -> Result<Brief, RunError> {
    let uncertain =
        agent == AgentKind::Infoseeker || (agent.is_baseline() && config.uncertain_prompt);
    let uncertainty = if uncertain {
        let text = prompts
            .text("common/uncertainty")
            .map_err(|e| RunError::Prompt(e.to_string()))?;
        format!("{}\n", text.trim())
    } else {
        String::new()
    };
    Ok(Brief {
        domain: env.domain(),
        goal: env.goal(),
        observation: env.initial_observation(),
        action_pattern: crate::env::grammar::action_pattern(env.task()),
        uncertainty,
        examples: env.task().bridged().and_then(|b| b.info().examples.clone()),
    })
}

/// The episode of a bridge that failed before the agent could start (it did not start, or
/// spoke another protocol version): its header, the error with the bridge's stderr tail, and
/// an `env_error` summary.
fn failed_start(
    header: Header,
    mut trace: Option<TraceWriter>,
    (trace_path, updates): (Option<PathBuf>, Option<UnboundedSender<Update>>),
    error: String,
) -> Result<EpisodeResult, RunError> {
    let summary = Summary {
        success: false,
        steps: 0,
        attempts: 0,
        llm_calls: 0,
        tokens_in: 0,
        tokens_out: 0,
        tokens_estimated: false,
        wall_ms: 0,
        stop: StopReason::EnvError,
        cost_usd: None,
        bits_per_step: None,
        failure: None,
        success_phase: None,
    };
    let events = vec![
        Event::Header(header),
        Event::Note {
            phase: crate::trace::Phase::Plan,
            attempt: 0,
            kind: crate::trace::NoteKind::EnvError,
            text: error,
        },
        Event::Summary(summary.clone()),
    ];
    for (index, e) in events.iter().enumerate() {
        if let Some(w) = trace.as_mut() {
            w.write(e)?;
        }
        if let Some(tx) = &updates {
            let _ = tx.send(Update::Event {
                index,
                event: e.clone(),
            });
        }
    }
    if let Some(tx) = &updates {
        let _ = tx.send(Update::Finished(summary.clone()));
    }
    Ok(EpisodeResult {
        summary,
        events,
        trace_path,
    })
}

/// Runs one episode to its verdict.
pub async fn run_episode(spec: EpisodeSpec) -> Result<EpisodeResult, RunError> {
    if spec.agent == AgentKind::Bayes && spec.task.bridged().is_some() {
        return Err(RunError::NoHypotheses(spec.agent));
    }
    let trace = match &spec.trace_path {
        Some(p) => Some(TraceWriter::create(p)?),
        None => None,
    };
    let model = spec
        .llm
        .as_ref()
        .filter(|_| spec.agent.needs_model())
        .map(|l| l.name())
        .unwrap_or_else(|| "none".to_string());
    let header = Header {
        suite: SUITE.to_string(),
        task: spec.task.as_str().to_string(),
        instance: spec.instance,
        agent: spec.agent.as_str().to_string(),
        agent_config: spec.config.as_map(),
        model,
        prompt_hashes: spec.prompts.hashes(),
        program_version: env!("CARGO_PKG_VERSION").to_string(),
        max_steps: spec.limits.max_steps,
        max_attempts: spec.limits.max_attempts,
        wall_clock_ms: spec.limits.wall_clock.map(|d| d.as_millis() as u64),
        seed: spec.generation.seed,
        repeat: spec.repeat,
        started_at: now_rfc3339(),
    };
    let episode = episode_identity(&header);
    // A bridge gets the episode's seed (0 without one): same seed, same episode.
    let seed = spec.generation.seed.unwrap_or(0);
    let env = match off_runtime(|| World::open(spec.task, spec.instance, seed)) {
        Ok(w) => w,
        Err(OpenError::Bridge(e)) => {
            let at = (spec.trace_path.clone(), spec.updates.clone());
            return failed_start(header, trace, at, e.to_string());
        }
        Err(e) => return Err(e.into()),
    };
    let replay = match spec.replay {
        Some((events, upto)) => {
            let body: Vec<Event> = events
                .into_iter()
                .skip(1)
                .filter(|e| !matches!(e, Event::Summary(_)))
                .collect();
            if upto > body.len() {
                return Err(RunError::Replay(format!(
                    "the recording has {} events after its header; cannot replay {upto}",
                    body.len()
                )));
            }
            body.into_iter().take(upto).collect()
        }
        None => Vec::new(),
    };
    let mut limits = spec.limits.clone();
    if spec.agent == AgentKind::React && limits.max_llm_calls.is_none() {
        limits.max_llm_calls = Some(2 * limits.max_steps);
    }
    let brief = brief(&env, spec.agent, &spec.config, &spec.prompts)?;
    let updates = spec.updates.clone();
    let mut ctx = Ctx::new(CtxParts {
        world: env,
        llm: spec.llm.clone(),
        episode: Some(episode),
        prompts: spec.prompts,
        brief,
        limits,
        generation: spec.generation,
        trace,
        control: spec.control,
        updates: spec.updates,
        observer: spec.observer,
        replay,
        human: spec.human,
    });
    ctx.record(Event::Header(header))
        .map_err(|e| RunError::TraceWrite(format!("{e:?}")))?;
    ctx.note_env_state()
        .map_err(|e| RunError::TraceWrite(format!("{e:?}")))?;

    let outcome = run_agent(spec.agent, &spec.config, &mut ctx).await;
    let stop = match outcome {
        Ok(()) => StopReason::AgentEnded,
        Err(Stop::Success) => StopReason::Success,
        Err(Stop::StepBudget) => StopReason::StepBudget,
        Err(Stop::AttemptBudget) => StopReason::AttemptBudget,
        Err(Stop::ModelCallBudget) => StopReason::ModelCallBudget,
        Err(Stop::WallClock) => StopReason::WallClock,
        Err(Stop::Cancelled) => StopReason::Cancelled,
        Err(Stop::Model(_)) => StopReason::ModelError,
        Err(Stop::Prompt(_)) => StopReason::PromptError,
        Err(Stop::Env(_)) => StopReason::EnvError,
        Err(Stop::EnvDone) => StopReason::EnvDone,
        Err(Stop::Trace(e)) => return Err(RunError::TraceWrite(e)),
        Err(Stop::Replay(e)) => return Err(RunError::Replay(e)),
    };
    let elapsed = ctx.elapsed();
    let (mut events, mut trace, tally, observer) = ctx.finish();
    let success = stop == StopReason::Success;
    let bits: f64 = events
        .iter()
        .filter_map(|e| match e {
            Event::Belief { bits_learned, .. } => Some(*bits_learned),
            _ => None,
        })
        .sum();
    let bits_per_step = observer.as_ref().map(|_| {
        if tally.steps > 0 {
            bits / f64::from(tally.steps)
        } else {
            0.0
        }
    });
    let failure = match (&observer, success) {
        (Some(o), false) => Some(
            if o.decision_certain() {
                "downstream"
            } else {
                "information-seeking"
            }
            .to_string(),
        ),
        _ => None,
    };
    let summary = Summary {
        success,
        steps: tally.steps,
        attempts: tally.attempts,
        llm_calls: tally.llm_calls,
        tokens_in: tally.tokens_in,
        tokens_out: tally.tokens_out,
        tokens_estimated: tally.tokens_estimated,
        wall_ms: elapsed.as_millis() as u64,
        stop,
        cost_usd: tally.cost_usd,
        bits_per_step,
        failure,
        success_phase: if success { tally.success_phase } else { None },
    };
    let last = Event::Summary(summary.clone());
    if let Some(w) = trace.as_mut() {
        w.write(&last)?;
    }
    if let Some(tx) = &updates {
        let _ = tx.send(Update::Event {
            index: events.len(),
            event: last.clone(),
        });
        let _ = tx.send(Update::Finished(summary.clone()));
    }
    events.push(last);
    Ok(EpisodeResult {
        summary,
        events,
        trace_path: spec.trace_path,
    })
}
