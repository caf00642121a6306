//! The one owner of the playground's state. Everything changes here, in [`App::handle`], in
//! answer to one [`AppEvent`]; what the app needs done outside (start an episode, suspend,
//! quit) it returns as [`Effect`]s. Drawing reads the state and changes nothing.

use super::editor::{PromptEditor, prompt_dir, prompt_file};
use super::event::{AppEvent, Effect, Launch, ModelEntry};
use super::glyphs::Glyphs;
use super::input::InputLine;
use super::keymap::{self, Action, Context};
use super::pickers::{Picker, PickerKind};
use super::theme::{Meaning, Theme};
use crate::agent::{AgentConfig, AgentKind, Control, Granularity, Update};
use crate::env::{Env, Hidden, TaskId, View};
use crate::prompt::PromptSet;
use crate::trace::{Event, Phase, Summary};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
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

    // ----- starting episodes -----

    fn base_env(&mut self) -> Result<Env, String> {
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
    fn launch(&mut self, replay: Option<usize>, by: Granularity, step_once: bool) -> Vec<Effect> {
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

    fn stop_episode(&mut self) {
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
            AppEvent::Terminate => vec![Effect::Quit],
        };
        let busy = self.busy();
        if busy != self.ticking {
            self.ticking = busy;
            fx.push(Effect::Ticking(busy));
        }
        fx
    }

    fn update(&mut self, update: Update) {
        match update {
            Update::Event { index, event } => {
                let moves_env = matches!(event, Event::Action { .. } | Event::Reset { .. });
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

    fn finish(&mut self, s: Summary) {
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

    fn ended(&mut self, outcome: Result<Summary, String>) {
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

    fn paste(&mut self, s: &str) {
        let s = s.replace("\r\n", "\n").replace('\r', "\n");
        match &mut self.overlay {
            Overlay::Editor(ed) => ed.paste(&s),
            Overlay::None if self.input_focus => self.input.paste(&s),
            _ => {}
        }
    }

    // ----- keys -----

    fn key(&mut self, k: KeyEvent) -> Vec<Effect> {
        self.message = None;
        if k.kind == ratatui::crossterm::event::KeyEventKind::Release {
            return Vec::new();
        }
        let ctx = self.context();
        // The application's keys come before the editor's and the input line's.
        match keymap::lookup(ctx, &k) {
            Some(a) => self.act(a),
            None => {
                match &mut self.overlay {
                    Overlay::Editor(ed) => ed.key(k),
                    Overlay::None if self.input_focus => self.type_key(k),
                    _ => {}
                }
                Vec::new()
            }
        }
    }

    fn type_key(&mut self, k: KeyEvent) {
        let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
        match k.code {
            KeyCode::Char(c) if !ctrl => self.input.push(c),
            KeyCode::Backspace => self.input.backspace(),
            _ => {}
        }
    }

    fn say(&mut self, text: impl Into<String>, m: Meaning) {
        self.message = Some((text.into(), m));
    }

    fn move_cursor(&mut self, to: Option<usize>) {
        let last = self.events.len().saturating_sub(1);
        self.cursor = to.map(|c| c.min(last));
        if self.state != RunState::Recorded && self.cursor == Some(last) {
            self.cursor = None;
        }
        self.refresh_scene();
    }

    /// In a recorded trace, the index after `from` where a step of `by` ends.
    fn recorded_step(&self, from: usize, by: Granularity) -> usize {
        let last = self.events.len().saturating_sub(1);
        let key = |e: &Event| -> Option<(Phase, u32)> {
            match e {
                Event::Llm { phase, attempt, .. }
                | Event::Action { phase, attempt, .. }
                | Event::Meta { phase, attempt, .. }
                | Event::Note { phase, attempt, .. } => Some((*phase, *attempt)),
                _ => None,
            }
        };
        if by == Granularity::Event || from >= last {
            return (from + 1).min(last);
        }
        // The phase and attempt being stepped through: the last known at the cursor, or the
        // first one after it.
        let start = self.events[..=from]
            .iter()
            .rev()
            .find_map(key)
            .or_else(|| self.events[from + 1..].iter().find_map(key));
        let Some(start) = start else {
            return last;
        };
        for i in from + 1..last {
            if let Some(here) = key(&self.events[i]) {
                let ends = match by {
                    Granularity::Phase => here != start,
                    _ => here.1 != start.1,
                };
                if ends {
                    return (i - 1).max(from + 1);
                }
            }
        }
        last
    }

    fn step(&mut self, by: Granularity) {
        if self.state == RunState::Recorded {
            let from = self.upto();
            let to = self.recorded_step(from, by);
            self.move_cursor(Some(to));
            return;
        }
        match self.control.clone() {
            Some(c) => {
                self.cursor = None;
                self.refresh_scene();
                c.step(by);
                self.state = RunState::Running;
            }
            None => self.say(
                "the episode has ended: R starts it again, f forks",
                Meaning::Warning,
            ),
        }
    }

    fn act(&mut self, a: Action) -> Vec<Effect> {
        match a {
            Action::Quit => {
                self.stop_episode();
                return vec![Effect::Quit];
            }
            Action::Help => self.overlay = Overlay::Help { scroll: 0 },
            Action::Suspend => return vec![Effect::Suspend],
            Action::Redraw => return vec![Effect::Redraw],
            Action::ClearLine => self.input.clear(),
            Action::DeleteWord => self.input.delete_word(),
            Action::StepEvent => self.step(Granularity::Event),
            Action::StepPhase => self.step(Granularity::Phase),
            Action::StepAttempt => self.step(Granularity::Attempt),
            Action::Run => {
                if self.state == RunState::Recorded {
                    self.move_cursor(Some(self.events.len().saturating_sub(1)));
                } else if let Some(c) = self.control.clone() {
                    c.run();
                    self.cursor = None;
                    self.state = RunState::Running;
                    self.refresh_scene();
                }
            }
            Action::Pause => {
                if let Some(c) = &self.control {
                    c.pause();
                }
            }
            Action::CursorUp => {
                let c = self.upto().saturating_sub(1);
                self.move_cursor(Some(c));
            }
            Action::CursorDown => {
                let c = self.upto() + 1;
                self.move_cursor(Some(c));
            }
            Action::CursorPageUp => {
                let c = self.upto().saturating_sub(10);
                self.move_cursor(Some(c));
            }
            Action::CursorPageDown => {
                let c = self.upto() + 10;
                self.move_cursor(Some(c));
            }
            Action::CursorFirst => self.move_cursor(Some(0)),
            Action::FollowLive => {
                let last = self.events.len().saturating_sub(1);
                self.move_cursor(if self.state == RunState::Recorded {
                    Some(last)
                } else {
                    None
                });
            }
            Action::Fork => return self.fork(),
            Action::EditPrompt => self.open_editor(),
            Action::RawCall => match self.selected_call() {
                Some(index) => self.overlay = Overlay::Raw { index, scroll: 0 },
                None => self.say("no model call at or before the cursor", Meaning::Warning),
            },
            Action::Reveal => self.reveal = !self.reveal,
            Action::NextTab => self.tab = (self.tab + 1) % PANES.len(),
            Action::PrevTab => self.tab = (self.tab + PANES.len() - 1) % PANES.len(),
            Action::Restart => return self.start(),
            Action::PickTask => self.overlay = Overlay::Picker(Picker::tasks(self.setup.task)),
            Action::PickInstance => {
                self.overlay = Overlay::Picker(Picker::instances(self.setup.instance))
            }
            Action::PickAgent => {
                self.overlay = Overlay::Picker(Picker::agents(self.setup.agent, &self.setup.model))
            }
            Action::PickModel => {
                self.overlay = Overlay::Picker(Picker::models(&self.models, &self.setup.model))
            }
            Action::FocusInput => {
                if self.accepts_input() {
                    self.input_focus = true;
                } else {
                    self.say(
                        "nothing asks for input: pick the human agent (A) or the human model (M)",
                        Meaning::Warning,
                    );
                }
            }
            Action::Submit => self.submit(),
            Action::Complete => {
                let forms = self.action_forms();
                let forms: Vec<&str> = forms.iter().map(String::as_str).collect();
                self.input.complete(&forms);
            }
            Action::HistoryPrev => self.input.history_prev(),
            Action::HistoryNext => self.input.history_next(),
            Action::Leave => self.input_focus = false,
            Action::SaveRerun => return self.save_and_rerun(),
            Action::ResetPrompt => self.reset_prompt(),
            Action::Up => match &mut self.overlay {
                Overlay::Picker(p) => p.up(),
                Overlay::Raw { scroll, .. } | Overlay::Help { scroll } => {
                    *scroll = scroll.saturating_sub(1)
                }
                _ => {}
            },
            Action::Down => match &mut self.overlay {
                Overlay::Picker(p) => p.down(),
                Overlay::Raw { scroll, .. } | Overlay::Help { scroll } => {
                    *scroll = scroll.saturating_add(1)
                }
                _ => {}
            },
            Action::PageUp => {
                if let Overlay::Raw { scroll, .. } = &mut self.overlay {
                    *scroll = scroll.saturating_sub(10);
                }
            }
            Action::PageDown => {
                if let Overlay::Raw { scroll, .. } = &mut self.overlay {
                    *scroll = scroll.saturating_add(10);
                }
            }
            Action::Choose => return self.choose(),
            Action::Close => self.overlay = Overlay::None,
        }
        Vec::new()
    }

    fn submit(&mut self) {
        let line = self.input.take();
        if let Some(tx) = &self.answer_tx
            && self.asked.is_some()
        {
            if tx.try_send(line).is_ok() {
                self.asked = None;
                self.input_focus = self.setup.agent == AgentKind::Human;
            } else {
                self.say(
                    "the model call is gone; the answer was not sent",
                    Meaning::Warning,
                );
            }
            return;
        }
        if line.is_empty() {
            return;
        }
        match &self.human_tx {
            Some(tx) => {
                if tx.try_send(line).is_err() {
                    self.say("the episode is not taking actions now", Meaning::Warning);
                }
                self.cursor = None;
            }
            None => self.say("the episode has ended: R plays again", Meaning::Warning),
        }
    }

    fn fork(&mut self) -> Vec<Effect> {
        if self.events.len() < 2 && self.state != RunState::Recorded {
            return self.start();
        }
        let upto = self.upto();
        // The events after the header up to and including the cursor are replayed.
        let mut fx = self.launch(Some(upto), Granularity::Event, false);
        self.say(
            format!("forked at event {upto}: replayed, now live and paused"),
            Meaning::Accent,
        );
        fx.shrink_to_fit();
        fx
    }

    fn open_editor(&mut self) {
        let Some(index) = self.selected_call() else {
            self.say(
                "no model call at or before the cursor: this agent may not use prompts",
                Meaning::Warning,
            );
            return;
        };
        let Some(Event::Llm { template, .. }) = self.events.get(index) else {
            return;
        };
        let template = template.clone();
        match self.prompts.text(&template) {
            Ok(text) => {
                let ed = PromptEditor::new(&template, text, index);
                self.overlay = Overlay::Editor(Box::new(ed));
            }
            Err(e) => self.say(e.to_string(), Meaning::Failure),
        }
    }

    fn save_and_rerun(&mut self) -> Vec<Effect> {
        let Overlay::Editor(ed) = &mut self.overlay else {
            return Vec::new();
        };
        let text = ed.text();
        let template = ed.template.clone();
        let from = ed.from_event;
        if let Err(e) = self.prompts.set(&template, text.clone()) {
            ed.message = Some((e.to_string(), Meaning::Failure));
            return Vec::new();
        }
        let saved = match &self.prompt_dir {
            Some(dir) => {
                let file = prompt_file(dir, &template);
                let write = file
                    .parent()
                    .map_or(Ok(()), std::fs::create_dir_all)
                    .and_then(|()| std::fs::write(&file, &text));
                match write {
                    Ok(()) => format!("prompt saved to {}", file.display()),
                    Err(e) => format!("prompt not saved ({e}); used for this session"),
                }
            }
            None => "no config directory: the prompt is used for this session".to_string(),
        };
        self.overlay = Overlay::None;
        // Replay everything before the edited call, then make it live with the new prompt.
        let fx = self.launch(Some(from.saturating_sub(1)), Granularity::Event, true);
        self.say(
            format!("re-running from event {from}; {saved}"),
            Meaning::Success,
        );
        fx
    }

    fn reset_prompt(&mut self) {
        let Overlay::Editor(ed) = &mut self.overlay else {
            return;
        };
        let template = ed.template.clone();
        if let Err(e) = self.prompts.reset(&template) {
            ed.message = Some((e.to_string(), Meaning::Failure));
            return;
        }
        if let Ok(text) = self.prompts.text(&template) {
            ed.set_text(text);
        }
        let removed = self
            .prompt_dir
            .as_ref()
            .map(|d| prompt_file(d, &template))
            .filter(|f| f.exists())
            .map(std::fs::remove_file);
        ed.message = Some((
            match removed {
                Some(Err(e)) => format!("back to the shipped text; the saved copy stays: {e}"),
                Some(Ok(())) => "back to the shipped text; the saved copy is removed".to_string(),
                None => "back to the shipped text".to_string(),
            },
            Meaning::Success,
        ));
    }

    fn choose(&mut self) -> Vec<Effect> {
        let Overlay::Picker(p) = std::mem::take(&mut self.overlay) else {
            return Vec::new();
        };
        let Some(value) = p.value().map(str::to_string) else {
            return Vec::new();
        };
        match p.kind {
            PickerKind::Task => {
                if let Ok(t) = value.parse() {
                    self.setup.task = t;
                    self.base_env = None;
                }
            }
            PickerKind::Instance => {
                if let Ok(i) = value.parse() {
                    self.setup.instance = i;
                    self.base_env = None;
                }
            }
            PickerKind::Agent => {
                if let Ok(a) = value.parse() {
                    self.setup.agent = a;
                }
            }
            PickerKind::Model => self.setup.model = value,
        }
        self.start()
    }

    /// Seconds since the model call began, for the spinner.
    pub fn waited(&self) -> Option<Duration> {
        self.waiting
            .as_ref()
            .map(|w| self.now.saturating_duration_since(w.since))
    }
}

#[cfg(test)]
mod tests;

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
