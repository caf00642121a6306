//! What a watcher is shown of another person's playground: the episode, where its cursor is,
//! the pane on top, the message line and whatever covers the panes (help, a picker, the raw
//! call, the prompt editor), copied after each of the presenter's frames. The watcher keeps its
//! own size and (once it scrolls) its own cursor.

use super::{App, Overlay, RunState, Setup, Waiting};
use crate::trace::Event;
use crate::tui::editor::{EditorView, PromptEditor};
use crate::tui::keymap::{self, Action, Context};
use crate::tui::pickers::Picker;
use crate::tui::theme::Meaning;
use ratatui::crossterm::event::KeyEvent;
use std::time::Instant;

/// A copy of the presenter's state after one frame.
#[derive(Clone, Debug)]
pub struct Mirror {
    pub setup: Setup,
    pub events: Vec<Event>,
    pub cursor: Option<usize>,
    pub stream: String,
    pub waiting: Option<Waiting>,
    pub state: RunState,
    pub tab: usize,
    pub reveal: bool,
    pub message: Option<(String, Meaning)>,
    pub asked: Option<String>,
    pub input: String,
    pub input_focus: bool,
    pub overlay: Covering,
}

/// What covers the presenter's panes, as plain data a watcher can be sent.
#[derive(Clone, Debug, PartialEq)]
pub enum Covering {
    None,
    Help { scroll: u16 },
    Picker(Picker),
    Raw { index: usize, scroll: u16 },
    Editor(EditorView),
}

impl Covering {
    fn of(o: &Overlay) -> Covering {
        match o {
            Overlay::None => Covering::None,
            Overlay::Help { scroll } => Covering::Help { scroll: *scroll },
            Overlay::Picker(p) => Covering::Picker(p.clone()),
            Overlay::Raw { index, scroll } => Covering::Raw {
                index: *index,
                scroll: *scroll,
            },
            Overlay::Editor(e) => Covering::Editor(e.view()),
        }
    }

    fn overlay(&self) -> Overlay {
        match self {
            Covering::None => Overlay::None,
            Covering::Help { scroll } => Overlay::Help { scroll: *scroll },
            Covering::Picker(p) => Overlay::Picker(p.clone()),
            Covering::Raw { index, scroll } => Overlay::Raw {
                index: *index,
                scroll: *scroll,
            },
            Covering::Editor(v) => Overlay::Editor(Box::new(PromptEditor::from_view(v))),
        }
    }
}

/// What a watcher's key does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WatcherKey {
    Quit,
    /// It moved the watcher's own cursor (`None`: it follows the presenter again).
    Scrolled(Option<usize>),
    Ignored,
}

impl App {
    /// The state a watcher mirrors.
    pub fn mirror(&self) -> Mirror {
        Mirror {
            setup: self.setup.clone(),
            events: self.events.clone(),
            cursor: self.cursor,
            stream: self.stream.clone(),
            waiting: self.waiting.clone(),
            state: self.state.clone(),
            tab: self.tab,
            reveal: self.reveal,
            message: self.message.clone(),
            asked: self.asked.clone(),
            input: self.input.text.clone(),
            input_focus: self.input_focus,
            overlay: Covering::of(&self.overlay),
        }
    }

    /// Shows what `m` holds; `own` is the watcher's cursor once it has scrolled.
    pub fn follow(&mut self, m: &Mirror, own: Option<usize>) {
        if m.setup.task != self.setup.task || m.setup.instance != self.setup.instance {
            self.base_env = None;
        }
        self.setup = m.setup.clone();
        self.events.clone_from(&m.events);
        self.cursor = own.or(m.cursor);
        self.stream.clone_from(&m.stream);
        self.waiting.clone_from(&m.waiting);
        self.state = m.state.clone();
        self.tab = m.tab;
        self.reveal = m.reveal;
        self.message.clone_from(&m.message);
        self.asked.clone_from(&m.asked);
        self.input.text.clone_from(&m.input);
        self.input_focus = m.input_focus;
        self.overlay = m.overlay.overlay();
        self.now = Instant::now();
        self.refresh_scene();
    }

    /// A watcher's key: `q` and Ctrl-C leave, the cursor keys scroll, every other key does
    /// nothing.
    pub fn watcher_key(&mut self, k: &KeyEvent) -> WatcherKey {
        match keymap::lookup(Context::Main, k) {
            Some(Action::Quit) => WatcherKey::Quit,
            Some(
                a @ (Action::CursorUp
                | Action::CursorDown
                | Action::CursorPageUp
                | Action::CursorPageDown
                | Action::CursorFirst),
            ) => {
                self.act(a);
                WatcherKey::Scrolled(Some(self.upto()))
            }
            Some(Action::FollowLive) => WatcherKey::Scrolled(None),
            _ => WatcherKey::Ignored,
        }
    }
}
