//! The one enum of everything the playground's loop reacts to, and the effects the app asks
//! the loop to carry out. The episode runs on its own task and reaches the app only as
//! [`AppEvent::Episode`] and [`AppEvent::Ended`]; the app never awaits anything.

use crate::agent::{AgentConfig, AgentKind, Control, Update};
use crate::env::TaskId;
use crate::prompt::PromptSet;
use crate::trace::{Event, Summary};
use ratatui::crossterm::event::KeyEvent;
use tokio::sync::mpsc::Receiver;

/// A model the model picker offers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelEntry {
    pub spec: String,
    pub detail: String,
}

// Events are handled as they arrive; boxing the large variant would only add allocations.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub enum AppEvent {
    Key(KeyEvent),
    /// Bracketed paste, carriage returns already normalised.
    Paste(String),
    Resize,
    /// An update from episode number `run`.
    Episode {
        run: u64,
        update: Update,
    },
    /// Episode `run` ended: its summary, or why it could not run.
    Ended {
        run: u64,
        outcome: Result<Summary, String>,
    },
    /// You answer in place of the model: the prompt of episode `run` waits for your answer.
    AskHuman {
        run: u64,
        prompt: String,
    },
    /// The models found reachable (checked off the UI thread).
    Models(Vec<ModelEntry>),
    /// The spinner's clock (only while something waits).
    Tick,
    /// A line for the message bar from outside the app (a server's idle warning).
    Notice(String),
    /// SIGTERM, SIGHUP or SIGINT: restore the terminal and leave.
    Terminate,
}

/// Everything needed to start an episode; the loop builds the model and spawns it.
#[derive(Debug)]
pub struct Launch {
    pub run: u64,
    pub task: TaskId,
    pub instance: usize,
    pub agent: AgentKind,
    pub config: AgentConfig,
    pub model: String,
    pub prompts: PromptSet,
    pub control: Control,
    pub replay: Option<(Vec<Event>, usize)>,
    /// Lines for the `human` agent.
    pub human: Option<Receiver<String>>,
    /// Answers for the person-as-model backend.
    pub answers: Option<Receiver<String>>,
}

/// What the app asks its loop to do.
#[derive(Debug)]
pub enum Effect {
    Start(Box<Launch>),
    /// Ctrl+Z: restore the terminal, stop the process, take the terminal back on resume.
    Suspend,
    /// Ctrl+L: forget what is on the screen and draw all of it again.
    Redraw,
    /// Start or stop the spinner's tick timer.
    Ticking(bool),
    Quit,
}
