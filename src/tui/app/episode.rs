//! The episode's lifecycle: starting one (fresh, forked or re-run from an edited prompt),
//! stopping it, taking in its updates and its end, and the scene at the viewed event.

use super::{App, RunState, Scene, Waiting};
use crate::agent::{AgentKind, Control, Granularity, Update};
use crate::env::Env;
use crate::trace::{Event, Summary};
use crate::tui::event::{Effect, Launch};
use std::time::Instant;
use tokio::sync::mpsc;

impl App {
    // ----- starting episodes -----

    pub(super) fn base_env(&mut self) -> Result<Env, String> {
        if self.setup.task.bridged().is_some() {
            return Err("a bridged task is drawn from its trace".to_string());
        }
        let (task, instance) = (self.setup.task, self.setup.instance);
        self.base_env
            .get_or_insert_with(|| Env::open(task, instance).map_err(|e| e.to_string()))
            .clone()
    }

    /// Starts a fresh episode with the current setup.
    pub fn start(&mut self) -> Vec<Effect> {
        self.launch(None, Granularity::Event, false)
    }

    /// Starts an episode that replays `upto` recorded events after the header, then goes on
    /// live: paused (`step` None) or by one step of `by`.
    pub(super) fn launch(
        &mut self,
        replay: Option<usize>,
        by: Granularity,
        step_once: bool,
    ) -> Vec<Effect> {
        self.stop_episode();
        self.run += 1;
        let replay = replay.map(|n| {
            let n = n.min(self.events.len().saturating_sub(1));
            (self.events.clone(), n)
        });
        match &replay {
            Some((_, n)) => self.events.truncate(n + 1),
            None => self.events.clear(),
        }
        self.cursor = None;
        self.stream.clear();
        self.waiting = None;
        self.asked = None;
        self.state = RunState::Starting;
        self.trace_file = None;
        self.message = None;
        // The human agent acts as you type; the others wait for a step key.
        let human = self.setup.agent == AgentKind::Human;
        let control = Control::new(!human);
        if step_once {
            control.step(by);
        }
        self.control = Some(control.clone());
        let (human_tx, human_rx) = if human {
            let (tx, rx) = mpsc::channel(16);
            (Some(tx), Some(rx))
        } else {
            (None, None)
        };
        self.human_tx = human_tx;
        self.input_focus = human;
        let (answer_tx, answers) = if self.setup.model == "human" {
            let (tx, rx) = mpsc::channel(4);
            (Some(tx), Some(rx))
        } else {
            (None, None)
        };
        self.answer_tx = answer_tx;
        self.started = Instant::now();
        self.refresh_scene();
        vec![Effect::Start(Box::new(Launch {
            run: self.run,
            task: self.setup.task,
            instance: self.setup.instance,
            agent: self.setup.agent,
            config: self.setup.config.clone(),
            model: self.setup.model.clone(),
            prompts: self.prompts.clone(),
            control,
            replay,
            human: human_rx,
            answers,
        }))]
    }

    pub(super) fn stop_episode(&mut self) {
        if let Some(c) = self.control.take() {
            c.cancel();
        }
        self.human_tx = None;
        self.answer_tx = None;
    }

    // ----- the environment at the viewed event -----

    /// Rebuilds the environment at the viewed event by replaying the recorded actions on a
    /// fresh instance (the environments are deterministic).
    pub fn refresh_scene(&mut self) {
        let base = self.base_env();
        let upto = self.upto();
        let shown: Vec<Event> = if self.events.is_empty() {
            Vec::new()
        } else {
            self.events[..=upto].to_vec()
        };
        if self.setup.task.bridged().is_some() {
            self.scene = bridged_scene(&shown);
            return;
        }
        self.scene = match base {
            Err(e) => Scene {
                error: Some(e),
                ..Scene::default()
            },
            Ok(mut env) => {
                let mut last = None;
                for e in &shown {
                    match e {
                        Event::Action {
                            action,
                            observation,
                            ..
                        } => {
                            env.step(action);
                            last = Some(observation.clone());
                        }
                        Event::Reset { .. } => {
                            env.reset();
                            last = None;
                        }
                        _ => {}
                    }
                }
                Scene {
                    view: Some(env.view()),
                    hidden: Some(env.hidden()),
                    goal: env.goal(),
                    last_observation: last,
                    error: None,
                    bridged: None,
                }
            }
        };
    }

    pub(super) fn update(&mut self, update: Update) {
        match update {
            Update::Event { index, event } => {
                // A bridged task's state arrives as a note after the header (its goal and
                // first drawing) and after each action or reset (what changed): it moves the
                // scene as much as the action does.
                let moves_env = matches!(
                    event,
                    Event::Action { .. }
                        | Event::Reset { .. }
                        | Event::Note {
                            kind: crate::trace::NoteKind::EnvState,
                            ..
                        }
                );
                if matches!(event, Event::Llm { .. }) {
                    self.waiting = None;
                    self.stream.clear();
                    self.asked = None;
                }
                if index < self.events.len() {
                    self.events[index] = event;
                } else {
                    self.events.push(event);
                }
                if matches!(self.state, RunState::Starting | RunState::Paused) {
                    self.state = RunState::Running;
                }
                if moves_env && self.following() {
                    self.refresh_scene();
                }
            }
            // You answering in place of the model is not a wait for the network.
            Update::Waiting { .. } if self.asked.is_some() => {}
            Update::Waiting { phase, template } => {
                self.waiting = Some(Waiting {
                    phase,
                    template,
                    since: Instant::now(),
                });
                self.now = Instant::now();
                self.stream.clear();
            }
            Update::Token(t) => self.stream.push_str(&t),
            Update::Paused => {
                if !matches!(self.state, RunState::Finished(_) | RunState::Failed(_)) {
                    self.state = RunState::Paused;
                }
            }
            Update::Finished(s) => self.finish(s),
        }
    }

    pub(super) fn finish(&mut self, s: Summary) {
        self.waiting = None;
        self.asked = None;
        self.input_focus = false;
        self.human_tx = None;
        let model_error = self.events.iter().rev().find_map(|e| match e {
            Event::Llm {
                error: Some(err), ..
            } => Some(err.clone()),
            _ => None,
        });
        self.state = match (&s.stop, model_error) {
            (crate::trace::StopReason::ModelError, Some(err)) => {
                RunState::Failed(format!("the model call failed: {err}"))
            }
            (crate::trace::StopReason::PromptError, _) => {
                let why = self.events.iter().rev().find_map(|e| match e {
                    Event::Note {
                        kind: crate::trace::NoteKind::PromptError,
                        text,
                        ..
                    } => Some(text.clone()),
                    _ => None,
                });
                RunState::Failed(why.unwrap_or_else(|| "a prompt could not be rendered".into()))
            }
            (crate::trace::StopReason::ModelError, None) => RunState::Failed(format!(
                "the {} agent stopped with a model error before any call \
                 (is it available in this build, and is a model picked with M?)",
                self.setup.agent
            )),
            _ => RunState::Finished(s),
        };
    }

    pub(super) fn ended(&mut self, outcome: Result<Summary, String>) {
        match outcome {
            Ok(s) => {
                if !matches!(self.state, RunState::Finished(_) | RunState::Failed(_)) {
                    self.finish(s);
                }
            }
            Err(e) => {
                self.waiting = None;
                self.input_focus = false;
                self.state = RunState::Failed(e);
            }
        }
        self.control = None;
    }
}

/// A bridged task's scene from its trace: the recorded states folded up to the viewed event,
/// the last answer after them.
fn bridged_scene(shown: &[Event]) -> Scene {
    let mut state = crate::env::world::EnvState::default();
    let mut last = None;
    for e in shown {
        match e {
            Event::Note {
                kind: crate::trace::NoteKind::EnvState,
                text,
                ..
            } => {
                if let Ok(s) = serde_json::from_str(text) {
                    state.update(s);
                }
            }
            Event::Action { observation, .. } => last = Some(observation.clone()),
            Event::Reset { .. } => last = None,
            _ => {}
        }
    }
    Scene {
        goal: state.goal.clone().unwrap_or_default(),
        last_observation: last,
        bridged: Some(state),
        ..Scene::default()
    }
}
