//! The Ctx: the one object through which an agent touches the world. Every model call, action
//! and note passes here, so the budgets, the trace, stepping, cancelling and replay-then-live
//! live in this one place.

use super::control::{Control, Position, Update};
use super::replay::Replay;
use crate::bayes::Observer;
use crate::env::parse::{self, Meta};
use crate::env::world::{EnvState, Stepped};
use crate::env::{Env, TaskId, World};
use crate::llm::{CallScope, Llm, LlmError, Request, Response};
use crate::prompt::{Prompt, PromptSet};
use crate::trace::{Event, NoteKind, Phase, SuccessPhase, TraceWriter};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc::UnboundedSender;

/// What the runner takes back from a Ctx when the agent is done.
pub(crate) type Finished = (
    Vec<Event>,
    Option<TraceWriter>,
    Tally,
    Option<Box<dyn Observer>>,
);

/// Largest answer of a one-line call ([`Ctx::llm_line`]): ReAct's own code asks for 100.
pub const LINE_MAX_TOKENS: u32 = 100;

/// Budgets of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// K_max: interaction steps over the whole episode.
    pub max_steps: u32,
    /// N_max: planning attempts.
    pub max_attempts: u32,
    /// Model calls (ReAct-style agents get 2·K_max).
    pub max_llm_calls: Option<u32>,
    /// A fixed wall-clock time for the episode (the paper's Table 5 uses one minute).
    pub wall_clock: Option<Duration>,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_steps: 100,
            max_attempts: 20,
            max_llm_calls: None,
            wall_clock: None,
        }
    }
}

/// Why an agent stops before it returns on its own. Agents propagate it with `?`.
#[derive(Clone, Debug, PartialEq)]
pub enum Stop {
    /// The goal was reached.
    Success,
    StepBudget,
    AttemptBudget,
    ModelCallBudget,
    WallClock,
    Cancelled,
    /// A model call failed after the backend's own retries.
    Model(LlmError),
    /// The trace could not be written (nothing would be recorded: stop rather than lose it).
    Trace(String),
    /// A prompt could not be rendered (an edited or overridden template); the episode stops
    /// before asking the model anything.
    Prompt(String),
    /// A recorded prefix did not replay as recorded.
    Replay(String),
    /// A bridge crashed, wrote a malformed line or missed its step timeout; the text says
    /// which, with the tail of its stderr.
    Env(String),
    /// A bridge ended the episode without the goal (a lost game).
    EnvDone,
}

/// How a plan's execution treats a failed action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnFailure {
    /// Task plans stop at their first failed action.
    Stop,
    /// Information-seeking plans run through failures: they are informative.
    Continue,
}

/// One executed action with its answer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exchange {
    pub action: String,
    pub observation: String,
    pub ok: bool,
    /// Not an interaction step (`think:`).
    pub meta: bool,
}

/// The result of running a plan.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Executed {
    pub exchanges: Vec<Exchange>,
    /// The plan stopped at a failed action (task plans) or at `End`.
    pub stopped_early: bool,
    pub ended: bool,
}

/// Generation options applied to every model call of the episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Generation {
    pub temperature: Option<f32>,
    pub max_tokens: Option<u32>,
    pub seed: Option<u64>,
    /// Send a JSON schema with plan requests (structured output).
    pub structured: bool,
}

/// What every prompt says about the task, the same words for every agent: the domain
/// description, the goal, the initial observation, the family's action grammar (for schemas),
/// and the shared uncertainty text when this agent gets it (empty otherwise).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Brief {
    pub domain: String,
    pub goal: String,
    pub observation: String,
    pub action_pattern: String,
    pub uncertainty: String,
    /// A bridged task's worked examples, when its bridge gives some.
    pub examples: Option<String>,
}

/// Counters the runner reads for the summary.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tally {
    pub steps: u32,
    pub attempts: u32,
    pub llm_calls: u32,
    pub tokens_in: u64,
    pub tokens_out: u64,
    /// Some call's counts were estimated (its server reported no usage).
    pub tokens_estimated: bool,
    pub cost_usd: Option<f64>,
    /// Where the goal first held: set by the action that reached it.
    pub success_phase: Option<SuccessPhase>,
}

pub struct Ctx {
    world: World,
    llm: Option<Arc<dyn Llm>>,
    /// The episode's identity, attached with the call's index to every live model request.
    episode: Option<String>,
    prompts: PromptSet,
    brief: Brief,
    limits: Limits,
    generation: Generation,
    tally: Tally,
    phase: Phase,
    started: Instant,
    events: Vec<Event>,
    trace: Option<TraceWriter>,
    control: Option<Control>,
    updates: Option<UnboundedSender<Update>>,
    observer: Option<Box<dyn Observer>>,
    /// Recorded events still to be replayed before going live.
    replay: Replay,
    human: Option<tokio::sync::mpsc::Receiver<String>>,
    /// A bridged world's state as the trace last recorded it.
    env_state: Option<EnvState>,
}

impl std::fmt::Debug for Ctx {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ctx")
            .field("task", &self.world.task())
            .field("tally", &self.tally)
            .field("events", &self.events.len())
            .finish_non_exhaustive()
    }
}

/// Everything a Ctx is built from (the runner fills it from an episode spec).
pub struct CtxParts {
    pub world: World,
    pub llm: Option<Arc<dyn Llm>>,
    /// The episode's identity for the response cache (`None`: requests are cached by their
    /// content alone).
    pub episode: Option<String>,
    pub prompts: PromptSet,
    pub brief: Brief,
    pub limits: Limits,
    pub generation: Generation,
    pub trace: Option<TraceWriter>,
    pub control: Option<Control>,
    pub updates: Option<UnboundedSender<Update>>,
    pub observer: Option<Box<dyn Observer>>,
    /// Events to replay (after the header) before going live.
    pub replay: Vec<Event>,
    pub human: Option<tokio::sync::mpsc::Receiver<String>>,
}

impl Ctx {
    pub fn new(parts: CtxParts) -> Self {
        Ctx {
            world: parts.world,
            llm: parts.llm,
            episode: parts.episode,
            prompts: parts.prompts,
            brief: parts.brief,
            limits: parts.limits,
            generation: parts.generation,
            tally: Tally::default(),
            phase: Phase::Plan,
            started: Instant::now(),
            events: Vec::new(),
            trace: parts.trace,
            control: parts.control,
            updates: parts.updates,
            observer: parts.observer,
            replay: Replay::new(parts.replay),
            human: parts.human,
            env_state: None,
        }
    }

    // ----- what agents may read -----

    pub fn task(&self) -> TaskId {
        self.world.task()
    }
    /// What every prompt says about the task.
    pub fn brief(&self) -> &Brief {
        &self.brief
    }
    /// Action forms for completion: the family's forms, or a bridge's admissible actions.
    pub fn action_forms(&self) -> Vec<String> {
        self.world.action_forms()
    }
    pub fn prompts(&self) -> &PromptSet {
        &self.prompts
    }

    /// Renders a prompt with `vars`, the brief filling `{domain}`, `{goal}`, `{observation}`
    /// (also `{state}`) and `{uncertainty}`. A prompt that cannot be rendered is recorded and
    /// stops the episode: it is the user's template to fix, not the model's failure.
    pub fn prompt(&mut self, name: &str, vars: &[(&str, &str)]) -> Result<Prompt, Stop> {
        let b = &self.brief;
        let mut all: Vec<(&str, &str)> = vars.to_vec();
        all.extend([
            ("domain", b.domain.as_str()),
            ("goal", b.goal.as_str()),
            ("observation", b.observation.as_str()),
            ("state", b.observation.as_str()),
            ("uncertainty", b.uncertainty.as_str()),
        ]);
        let rendered = self.prompts.render(name, &all);
        rendered.or_else(|e| self.prompt_failed(e))
    }

    /// The text of a prompt file that is shown as it is (examples, demonstrations, APIs).
    pub fn prompt_text(&mut self, name: &str) -> Result<String, Stop> {
        let text = self.prompts.text(name).map(str::to_string);
        text.or_else(|e| self.prompt_failed(e))
    }

    fn prompt_failed<T>(&mut self, e: crate::prompt::PromptError) -> Result<T, Stop> {
        let text = e.to_string();
        self.note(self.phase, NoteKind::PromptError, text.clone())?;
        Err(Stop::Prompt(text))
    }
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
    pub fn generation(&self) -> &Generation {
        &self.generation
    }
    pub fn tally(&self) -> &Tally {
        &self.tally
    }
    pub fn steps_left(&self) -> u32 {
        self.limits.max_steps.saturating_sub(self.tally.steps)
    }
    pub fn attempt(&self) -> u32 {
        self.tally.attempts
    }
    pub fn events(&self) -> &[Event] {
        &self.events
    }
    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// The built-in environment itself, for agents that are allowed to see it: the reference
    /// agent's solver works on hypotheses built from the visible instance. `None` for a
    /// bridged task, which has no hypotheses.
    pub fn env(&self) -> Option<&Env> {
        self.world.builtin()
    }

    // ----- recording -----

    /// Records an event: trace file, driver updates, in-memory list.
    pub(crate) fn record(&mut self, event: Event) -> Result<(), Stop> {
        if let Some(w) = self.trace.as_mut() {
            w.write(&event).map_err(|e| Stop::Trace(e.to_string()))?;
        }
        if let Some(tx) = &self.updates {
            let _ = tx.send(Update::Event {
                index: self.events.len(),
                event: event.clone(),
            });
        }
        self.events.push(event);
        Ok(())
    }

    /// Notes something the agent derived (a plan, insights, a parse failure).
    pub fn note(
        &mut self,
        phase: Phase,
        kind: NoteKind,
        text: impl Into<String>,
    ) -> Result<(), Stop> {
        let attempt = self.tally.attempts;
        self.derived(Event::Note {
            phase,
            attempt,
            kind,
            text: text.into(),
        })
    }

    /// Records a bridged world's state for the playground when it changed (nothing for a
    /// built-in task, whose state the playground computes itself).
    pub(crate) fn note_env_state(&mut self) -> Result<(), Stop> {
        let change = match &self.env_state {
            None => EnvState::initial(&self.world),
            Some(before) => EnvState::changed(&self.world, before),
        };
        let Some(change) = change else {
            return Ok(());
        };
        // Plain strings always serialise.
        let text = serde_json::to_string(&change).unwrap_or_default();
        self.env_state
            .get_or_insert_with(EnvState::default)
            .update(change);
        self.note(self.phase, NoteKind::EnvState, text)
    }

    /// Records an event the agent derived again in a replayed prefix, in place of its
    /// recorded copy.
    fn derived(&mut self, event: Event) -> Result<(), Stop> {
        self.replay.rederived(&event);
        self.record(event)
    }

    // ----- budgets and gates -----

    fn check_wall_clock(&self) -> Result<(), Stop> {
        match self.limits.wall_clock {
            Some(w) if self.started.elapsed() >= w && self.replay.is_done() => Err(Stop::WallClock),
            _ => Ok(()),
        }
    }

    async fn gate(&mut self, phase: Phase) -> Result<(), Stop> {
        self.phase = phase;
        self.check_wall_clock()?;
        if !self.replay.is_done() {
            return Ok(()); // a replayed prefix runs straight through
        }
        if let Some(c) = &self.control {
            if c.is_paused()
                && let Some(tx) = &self.updates
            {
                let _ = tx.send(Update::Paused);
            }
            let at = Position {
                phase,
                attempt: self.tally.attempts,
            };
            c.gate(at).await.map_err(|_| Stop::Cancelled)?;
        }
        Ok(())
    }

    /// Begins a planning attempt (1-based); fails once N_max attempts have been used.
    pub fn begin_attempt(&mut self) -> Result<u32, Stop> {
        if self.tally.attempts >= self.limits.max_attempts {
            return Err(Stop::AttemptBudget);
        }
        if self.tally.steps >= self.limits.max_steps {
            return Err(Stop::StepBudget);
        }
        self.tally.attempts += 1;
        let n = self.tally.attempts;
        self.derived(Event::Attempt { n })?;
        Ok(n)
    }

    /// Resets the environment to the instance's initial state (LLM3's rule; the observer keeps
    /// what it knows).
    pub fn reset_env(&mut self) -> Result<(), Stop> {
        let world = &mut self.world;
        let reset = if world.is_bridged() {
            off_runtime(|| world.reset())
        } else {
            world.reset()
        };
        if let Err(e) = reset {
            return self.env_failed(e.to_string());
        }
        if let Some(o) = self.observer.as_mut() {
            o.on_reset();
        }
        let attempt = self.tally.attempts;
        self.derived(Event::Reset { attempt })?;
        self.note_env_state()
    }

    // ----- model calls -----

    /// One model call with a rendered prompt; returns the model's text.
    pub async fn llm(
        &mut self,
        phase: Phase,
        prompt: Prompt,
        schema: Option<serde_json::Value>,
    ) -> Result<String, Stop> {
        let max = self.generation.max_tokens;
        self.call(phase, prompt, schema, Vec::new(), max).await
    }

    /// A model call for one line: the answer ends at its first line break and takes at most
    /// [`LINE_MAX_TOKENS`] tokens (the stop and the limit ReAct's own code sends), so a model
    /// that never breaks the line cannot flood the transcript.
    pub async fn llm_line(&mut self, phase: Phase, prompt: Prompt) -> Result<String, Stop> {
        let max = self
            .generation
            .max_tokens
            .map_or(LINE_MAX_TOKENS, |m| m.min(LINE_MAX_TOKENS));
        self.call(phase, prompt, None, vec!["\n".to_string()], Some(max))
            .await
    }

    async fn call(
        &mut self,
        phase: Phase,
        prompt: Prompt,
        schema: Option<serde_json::Value>,
        stop: Vec<String>,
        max_tokens: Option<u32>,
    ) -> Result<String, Stop> {
        if let Some(max) = self.limits.max_llm_calls
            && self.tally.llm_calls >= max
        {
            return Err(Stop::ModelCallBudget);
        }
        self.gate(phase).await?;
        let request = Request {
            messages: vec![crate::llm::Message::user(prompt.text)],
            temperature: self.generation.temperature,
            max_tokens,
            seed: self.generation.seed,
            stop,
            schema: if self.generation.structured {
                schema
            } else {
                None
            },
            scope: None,
        };
        let attempt = self.tally.attempts;
        let result = match self.replay.model_call(&request, self.tally.llm_calls + 1) {
            Some(recorded) => recorded.map_err(Stop::Replay)?,
            None => {
                // The call's identity goes to the model wrappers (the cache keys by it); the
                // recorded request stays without it.
                let scoped = Request {
                    scope: self.episode.as_ref().map(|episode| CallScope {
                        episode: episode.clone(),
                        index: self.tally.llm_calls,
                    }),
                    ..request.clone()
                };
                self.call_live(phase, &prompt.template, &scoped).await
            }
        };
        self.tally.llm_calls += 1;
        match result {
            Ok(response) => {
                self.tally.tokens_in += response.usage.tokens_in;
                self.tally.tokens_out += response.usage.tokens_out;
                self.tally.tokens_estimated |= response.usage.estimated;
                if let Some(c) = response.cost_usd {
                    *self.tally.cost_usd.get_or_insert(0.0) += c;
                }
                let text = response.text.clone();
                self.record(Event::Llm {
                    phase,
                    attempt,
                    template: prompt.template,
                    request,
                    response: Some(response),
                    error: None,
                })?;
                Ok(text)
            }
            Err(e) => {
                let out_of_time = self.check_wall_clock().is_err();
                let error = if out_of_time {
                    "the wall-clock budget ran out during the call".to_string()
                } else {
                    e.to_string()
                };
                self.record(Event::Llm {
                    phase,
                    attempt,
                    template: prompt.template,
                    request,
                    response: None,
                    error: Some(error),
                })?;
                Err(if out_of_time {
                    Stop::WallClock
                } else {
                    Stop::Model(e)
                })
            }
        }
    }

    async fn call_live(
        &mut self,
        phase: Phase,
        template: &str,
        request: &Request,
    ) -> Result<Response, LlmError> {
        let Some(llm) = self.llm.clone() else {
            return Err(LlmError::Config(
                "this agent needs a model: pass --model".to_string(),
            ));
        };
        if let Some(tx) = &self.updates {
            let _ = tx.send(Update::Waiting {
                phase,
                template: template.to_string(),
            });
        }
        let (tok_tx, mut tok_rx) = tokio::sync::mpsc::unbounded_channel::<String>();
        let updates = self.updates.clone();
        let forward = async move {
            while let Some(t) = tok_rx.recv().await {
                if let Some(u) = &updates {
                    let _ = u.send(Update::Token(t));
                }
            }
        };
        let sink = self.updates.as_ref().map(|_| tok_tx);
        let call = async {
            let r = llm.complete(request, sink.as_ref()).await;
            drop(sink);
            r
        };
        let remaining = self
            .limits
            .wall_clock
            .map(|w| w.saturating_sub(self.started.elapsed()));
        let cancel = {
            let c = self.control.clone();
            async move {
                match c {
                    Some(c) => c.cancelled().await,
                    None => std::future::pending().await,
                }
            }
        };
        let timed = async {
            match remaining {
                Some(rem) => {
                    tokio::time::timeout(rem, call)
                        .await
                        .unwrap_or(Err(LlmError::Timeout {
                            backend: llm.name(),
                            after: rem,
                        }))
                }
                None => call.await,
            }
        };
        tokio::select! {
            (r, _) = futures::future::join(timed, forward) => r,
            _ = cancel => Err(LlmError::Cancelled),
        }
    }

    // ----- actions -----

    /// Sends one action. Meta-actions (`think:`, `End`) are answered here and are not steps.
    /// Reaching the goal stops the agent with [`Stop::Success`].
    pub async fn act(&mut self, phase: Phase, action: &str) -> Result<Exchange, Stop> {
        let action = action.trim().to_string();
        let attempt = self.tally.attempts;
        if let Some(m) = parse::meta(&action) {
            let observation = match m {
                Meta::Think => parse::THINK_ANSWER.to_string(),
                Meta::End => String::new(),
            };
            self.derived(Event::Meta {
                phase,
                attempt,
                action: action.clone(),
                observation: observation.clone(),
            })?;
            return Ok(Exchange {
                action,
                observation,
                ok: true,
                meta: true,
            });
        }
        if self.tally.steps >= self.limits.max_steps {
            return Err(Stop::StepBudget);
        }
        self.gate(phase).await?;
        let world = &mut self.world;
        let stepped = if world.is_bridged() {
            off_runtime(|| world.step(&action))
        } else {
            world.step(&action)
        };
        let Stepped { outcome, done } = match stepped {
            Ok(s) => s,
            Err(e) => return self.env_failed(e.to_string()),
        };
        self.replay
            .action(&action, &outcome.observation)
            .map_err(Stop::Replay)?;
        self.tally.steps += 1;
        let step = self.tally.steps;
        self.record(Event::Action {
            phase,
            attempt,
            step,
            action: action.clone(),
            observation: outcome.observation.clone(),
            ok: outcome.ok,
            goal_reached: outcome.goal_reached,
        })?;
        self.note_env_state()?;
        if let Some(o) = self.observer.as_mut()
            && let Some(b) = o.observe(&action, &outcome)
        {
            self.derived(Event::Belief {
                step,
                hypotheses: b.hypotheses,
                entropy_bits: b.entropy_bits,
                bits_learned: b.bits_learned,
            })?;
        }
        if outcome.goal_reached {
            self.tally.success_phase = Some(SuccessPhase::of(phase));
            return Err(Stop::Success);
        }
        if done {
            return Err(Stop::EnvDone);
        }
        Ok(Exchange {
            action,
            observation: outcome.observation,
            ok: outcome.ok,
            meta: false,
        })
    }

    /// Records why the environment failed and stops the episode with it.
    fn env_failed<T>(&mut self, text: String) -> Result<T, Stop> {
        self.note(self.phase, NoteKind::EnvError, text.clone())?;
        Err(Stop::Env(text))
    }

    /// Runs a plan: task plans stop at the first failure, seeking plans run through; `End`
    /// stops the plan. Running out of steps stops the agent.
    pub async fn execute(
        &mut self,
        phase: Phase,
        plan: &[String],
        on_failure: OnFailure,
    ) -> Result<Executed, Stop> {
        let mut done = Executed::default();
        for action in plan {
            let ex = self.act(phase, action).await?;
            let failed = !ex.ok;
            let ended = ex.meta && parse::meta(&ex.action) == Some(Meta::End);
            done.exchanges.push(ex);
            if ended {
                done.ended = true;
                done.stopped_early = true;
                break;
            }
            if failed && on_failure == OnFailure::Stop {
                done.stopped_early = true;
                break;
            }
        }
        Ok(done)
    }

    /// The next line a person types (the `human` agent); `None` when input has ended.
    pub async fn human_line(&mut self) -> Result<Option<String>, Stop> {
        self.gate(Phase::Manual).await?;
        // Replayed human actions come from the recording.
        if let Some(line) = self.replay.typed_line() {
            return Ok(Some(line));
        }
        let Some(rx) = self.human.as_mut() else {
            return Ok(None);
        };
        let cancel = {
            let c = self.control.clone();
            async move {
                match c {
                    Some(c) => c.cancelled().await,
                    None => std::future::pending().await,
                }
            }
        };
        tokio::select! {
            line = rx.recv() => Ok(line),
            _ = cancel => Err(Stop::Cancelled),
        }
    }

    /// Whether the recorded prefix has been fully replayed (the episode is live).
    pub fn is_live(&self) -> bool {
        self.replay.is_done()
    }

    pub(crate) fn finish(mut self) -> Finished {
        self.world.close();
        (self.events, self.trace, self.tally, self.observer)
    }
}

/// Runs `f`, which may block on a bridge process for up to its timeout, without holding up
/// the runtime's other tasks where the runtime can hand them to another thread.
pub(crate) fn off_runtime<T>(f: impl FnOnce() -> T) -> T {
    use tokio::runtime::{Handle, RuntimeFlavor};
    match Handle::try_current() {
        Ok(h) if h.runtime_flavor() == RuntimeFlavor::MultiThread => tokio::task::block_in_place(f),
        _ => f(),
    }
}
