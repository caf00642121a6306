//! The one owner of the playground's state. Everything changes in [`App::handle`], in answer
//! to one [`AppEvent`] (the episode's lifecycle in `app/episode.rs`, the keys in
//! `app/keys.rs`); what the app needs done outside (start an episode, suspend, quit) it returns
//! as [`Effect`]s. Drawing reads the state and changes nothing.

use super::editor::{PromptEditor, prompt_dir};
use super::event::{AppEvent, Effect, ModelEntry};
use super::glyphs::Glyphs;
use super::input::InputLine;
use super::keymap::Context;
use super::pickers::Picker;
use super::theme::{Meaning, Theme};
use crate::agent::{AgentConfig, AgentKind, Control};
use crate::env::{Env, Hidden, TaskId, View};
use crate::prompt::PromptSet;
use crate::trace::{Event, Phase, Summary};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// What the next episode will be.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    pub task: TaskId,
    pub instance: usize,
    pub agent: AgentKind,
    pub model: String,
    pub config: AgentConfig,
}

/// Where the episode is.
#[derive(Clone, Debug, PartialEq)]
pub enum RunState {
    /// Started, nothing heard yet.
    Starting,
    Running,
    Paused,
    Finished(Summary),
    /// It could not run, or stopped on an error: the message is shown in place.
    Failed(String),
    /// Stepping through a recorded trace (no episode).
    Recorded,
}

/// A model call in flight.
#[derive(Clone, Debug, PartialEq)]
pub struct Waiting {
    pub phase: Phase,
    pub template: String,
    pub since: Instant,
}

/// What covers the panes.
#[derive(Debug, Default)]
pub enum Overlay {
    #[default]
    None,
    Help {
        scroll: u16,
    },
    Picker(Picker),
    /// The raw request and response of the model call at trace index `index`.
    Raw {
        index: usize,
        scroll: u16,
    },
    Editor(Box<PromptEditor>),
}

/// The environment as it was at the viewed event.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub view: Option<View>,
    pub hidden: Option<Hidden>,
    pub goal: String,
    pub last_observation: Option<String>,
    /// Why there is no drawing.
    pub error: Option<String>,
    /// A bridged task's state as its trace records it (its drawing, admissible actions and
    /// hidden truth); `None` for a built-in task.
    pub bridged: Option<crate::env::world::EnvState>,
}

/// The panes, in tab order.
pub const PANES: [&str; 4] = [
    "Environment",
    "Information seeking",
    "Insights",
    "Task plan",
];

pub struct App {
    pub setup: Setup,
    pub events: Vec<Event>,
    /// The viewed event; `None` follows the latest.
    pub cursor: Option<usize>,
    /// Model text as it streams in (raw; sanitised when drawn).
    pub stream: String,
    pub waiting: Option<Waiting>,
    pub state: RunState,
    pub prompts: PromptSet,
    pub prompt_dir: Option<PathBuf>,
    pub overlay: Overlay,
    pub input: InputLine,
    pub input_focus: bool,
    /// The prompt shown to you when you answer in place of the model.
    pub asked: Option<String>,
    pub tab: usize,
    pub reveal: bool,
    pub theme: Theme,
    pub glyphs: Glyphs,
    pub message: Option<(String, Meaning)>,
    pub models: Vec<ModelEntry>,
    pub scene: Scene,
    /// The number of the current episode; updates of older ones are dropped.
    pub run: u64,
    pub started: Instant,
    /// The clock used for the spinner (tests fix it).
    pub now: Instant,
    pub trace_file: Option<PathBuf>,
    control: Option<Control>,
    human_tx: Option<mpsc::Sender<String>>,
    answer_tx: Option<mpsc::Sender<String>>,
    base_env: Option<Result<Env, String>>,
    ticking: bool,
}

impl std::fmt::Debug for App {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("App")
            .field("setup", &self.setup)
            .field("events", &self.events.len())
            .field("cursor", &self.cursor)
            .field("state", &self.state)
            .finish_non_exhaustive()
    }
}

impl App {
    pub fn new(setup: Setup, prompts: PromptSet, theme: Theme, glyphs: Glyphs) -> Self {
        let now = Instant::now();
        App {
            setup,
            events: Vec::new(),
            cursor: None,
            stream: String::new(),
            waiting: None,
            state: RunState::Starting,
            prompts,
            prompt_dir: prompt_dir(),
            overlay: Overlay::None,
            input: InputLine::default(),
            input_focus: false,
            asked: None,
            tab: 0,
            reveal: false,
            theme,
            glyphs,
            message: None,
            models: Vec::new(),
            scene: Scene::default(),
            run: 0,
            started: now,
            now,
            trace_file: None,
            control: None,
            human_tx: None,
            answer_tx: None,
            base_env: None,
            ticking: false,
        }
    }

    /// Shows a recorded trace: the cursor starts on its header and steps forward.
    pub fn load_recorded(&mut self, events: Vec<Event>, file: PathBuf) {
        if let Some(Event::Header(h)) = events.first() {
            if let Ok(t) = h.task.parse() {
                self.setup.task = t;
            }
            self.setup.instance = h.instance;
            if let Ok(a) = h.agent.parse() {
                self.setup.agent = a;
            }
            self.setup.model = h.model.clone();
        }
        self.events = events;
        self.cursor = Some(0);
        self.state = RunState::Recorded;
        self.trace_file = Some(file);
        self.base_env = None;
        self.refresh_scene();
    }

    // ----- what drawing reads -----

    /// The index of the last event shown.
    pub fn upto(&self) -> usize {
        match self.cursor {
            Some(c) => c.min(self.events.len().saturating_sub(1)),
            None => self.events.len().saturating_sub(1),
        }
    }

    /// The events shown (up to the cursor).
    pub fn shown(&self) -> &[Event] {
        if self.events.is_empty() {
            &[]
        } else {
            &self.events[..=self.upto()]
        }
    }

    /// The model call the cursor selects: the last one at or before it.
    pub fn selected_call(&self) -> Option<usize> {
        self.shown()
            .iter()
            .rposition(|e| matches!(e, Event::Llm { .. }))
    }

    /// Whether the app follows the latest event.
    pub fn following(&self) -> bool {
        self.cursor.is_none()
    }

    pub fn context(&self) -> Context {
        match &self.overlay {
            Overlay::Help { .. } => Context::Help,
            Overlay::Picker(_) => Context::Picker,
            Overlay::Raw { .. } => Context::Raw,
            Overlay::Editor(_) => Context::Editor,
            Overlay::None if self.input_focus => Context::Input,
            Overlay::None => Context::Main,
        }
    }

    /// Whether something waits that the spinner should show.
    pub fn busy(&self) -> bool {
        self.waiting.is_some()
    }

    /// The action forms of the current task, for completion.
    pub fn action_forms(&self) -> Vec<String> {
        match (&self.base_env, &self.scene.bridged) {
            (Some(Ok(env)), _) => env.action_forms().iter().map(|f| f.to_string()).collect(),
            (_, Some(state)) => state.actions.clone().unwrap_or_default(),
            _ => Vec::new(),
        }
    }

    pub fn accepts_input(&self) -> bool {
        self.asked.is_some() || (self.setup.agent == AgentKind::Human && self.human_tx.is_some())
    }

    // ----- events -----

    pub fn handle(&mut self, event: AppEvent) -> Vec<Effect> {
        let mut fx = match event {
            AppEvent::Key(k) => self.key(k),
            AppEvent::Paste(s) => {
                self.paste(&s);
                Vec::new()
            }
            AppEvent::Resize => Vec::new(),
            AppEvent::Episode { run, update } if run == self.run => {
                self.update(update);
                Vec::new()
            }
            AppEvent::Ended { run, outcome } if run == self.run => {
                self.ended(outcome);
                Vec::new()
            }
            AppEvent::AskHuman { run, prompt } if run == self.run => {
                self.asked = Some(prompt);
                self.input_focus = true;
                self.waiting = None;
                Vec::new()
            }
            AppEvent::Episode { .. } | AppEvent::Ended { .. } | AppEvent::AskHuman { .. } => {
                Vec::new()
            }
            AppEvent::Models(found) => {
                for m in found {
                    if !self.models.contains(&m) {
                        self.models.push(m);
                    }
                }
                Vec::new()
            }
            AppEvent::Tick => {
                self.now = Instant::now();
                Vec::new()
            }
            AppEvent::Notice(text) => {
                self.message = Some((text, Meaning::Warning));
                Vec::new()
            }
            AppEvent::Terminate => vec![Effect::Quit],
        };
        let busy = self.busy();
        if busy != self.ticking {
            self.ticking = busy;
            fx.push(Effect::Ticking(busy));
        }
        fx
    }

    /// Seconds since the model call began, for the spinner.
    pub fn waited(&self) -> Option<Duration> {
        self.waiting
            .as_ref()
            .map(|w| self.now.saturating_duration_since(w.since))
    }
}

mod episode;
mod keys;
mod mirror;

pub use mirror::{Mirror, WatcherKey};
#[cfg(test)]
mod tests;
