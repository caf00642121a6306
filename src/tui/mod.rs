//! The playground: a terminal UI over one episode at a time. One loop owns the [`App`]; the
//! keyboard (a reader thread), signals, the tick timer and the episode's task reach it as
//! [`AppEvent`]s on one channel, and it redraws only after something happened.

pub mod app;
pub mod bytes;
pub mod editor;
pub mod event;
pub mod glyphs;
pub mod human_llm;
pub mod input;
pub mod keymap;
pub mod models;
pub mod panes;
pub mod pickers;
pub mod remote;
pub mod session;
pub mod terminal;
pub mod text;
pub mod theme;
pub mod ui;
pub mod watch;

use crate::prompt::PromptSet;
use app::{App, Setup};
use event::AppEvent;
use glyphs::Glyphs;
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use ratatui::crossterm::event::{self as term, Event as TermEvent};
use session::SessionHooks;
use std::path::PathBuf;
use theme::Theme;
use tokio::sync::mpsc::{UnboundedSender, unbounded_channel};

#[derive(Debug, thiserror::Error)]
pub enum TuiError {
    #[error("terminal: {0}")]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Theme(#[from] theme::ThemeError),
    #[error(transparent)]
    Trace(#[from] crate::trace::TraceError),
    #[error(transparent)]
    Prompt(#[from] crate::prompt::PromptError),
}

/// How the playground starts.
#[derive(Clone, Debug)]
pub struct PlayOptions {
    pub setup: Setup,
    /// A built-in theme name or a `.toml` path; `None` for the default.
    pub theme: Option<String>,
    pub ascii: bool,
    /// A recorded episode to step through instead of a live one.
    pub trace: Option<PathBuf>,
}

/// Builds the app the options describe (no terminal involved: tests use it too).
pub fn build_app(opts: &PlayOptions) -> Result<App, TuiError> {
    build_app_in(opts, &|k: &str| std::env::var(k).ok(), true)
}

/// Builds the app with the environment variables `env` gives (a remote client's own `TERM`,
/// `NO_COLOR` and locale). Without `user_files` nothing of the user's directories is read:
/// themes are built-in ones, prompts the shipped ones, and prompt edits stay in memory.
pub fn build_app_in(
    opts: &PlayOptions,
    env: &dyn Fn(&str) -> Option<String>,
    user_files: bool,
) -> Result<App, TuiError> {
    let theme = match &opts.theme {
        Some(name) if !user_files && !theme::BUILTIN.iter().any(|(n, _)| n == name) => {
            return Err(theme::ThemeError::NotFound { name: name.clone() }.into());
        }
        Some(name) => {
            // A name that is neither built in nor a file may be one of the user's themes.
            let user = crate::paths::user_themes()
                .map(|d| d.join(format!("{name}.toml")))
                .filter(|p| p.is_file() && !theme::BUILTIN.iter().any(|(n, _)| n == name));
            match user {
                Some(p) => Theme::load(&p.display().to_string(), env)?,
                None => Theme::load(name, env)?,
            }
        }
        None => Theme::from_env(env),
    };
    let glyphs = Glyphs::choose(opts.ascii, env);
    let mut prompts = PromptSet::builtin();
    let dir = if user_files {
        editor::prompt_dir()
    } else {
        None
    };
    if let Some(d) = dir.as_ref().filter(|d| d.is_dir()) {
        prompts.overlay_dir(d)?;
    }
    let mut app = App::new(opts.setup.clone(), prompts, theme, glyphs);
    app.prompt_dir = dir;
    app.models = pickers::configured_models(env);
    if let Some(path) = opts.trace.as_ref().filter(|_| user_files) {
        let events = crate::trace::read(path)?;
        app.load_recorded(events, path.clone());
    }
    Ok(app)
}

/// Runs the playground until the person quits.
pub fn run(opts: PlayOptions) -> Result<(), TuiError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let app = build_app(&opts)?;
    let result = runtime.block_on(run_app(app));
    // A model call may still be computing on a blocking thread (the embedded model): quitting
    // does not wait for it.
    runtime.shutdown_background();
    result
}

async fn run_app(app: App) -> Result<(), TuiError> {
    run_on_terminal(app, SessionHooks::local()).await
}

/// Runs `app` on the process's own terminal with `hooks` (the local playground, or a server's
/// presenter), until the person quits.
pub async fn run_on_terminal(app: App, hooks: SessionHooks) -> Result<(), TuiError> {
    let (tx, rx) = unbounded_channel::<AppEvent>();
    terminal::install_panic_hook();
    terminal::enter()?;
    let _guard = terminal::Guard;
    let mut term = Terminal::new(CrosstermBackend::new(std::io::stdout()))?;
    term.clear()?;

    spawn_input(tx.clone());
    spawn_signals(tx.clone());
    spawn_model_search(tx.clone());
    session::drive(app, &mut term, tx, rx, &hooks).await
}

/// The keyboard, paste and resize events, read on their own thread (the read blocks).
fn spawn_input(tx: UnboundedSender<AppEvent>) {
    std::thread::spawn(move || {
        loop {
            let ev = match term::read() {
                Ok(TermEvent::Key(k)) => AppEvent::Key(k),
                Ok(TermEvent::Paste(s)) => {
                    AppEvent::Paste(s.replace("\r\n", "\n").replace('\r', "\n"))
                }
                Ok(TermEvent::Resize(..)) => AppEvent::Resize,
                Ok(_) => continue,
                Err(_) => AppEvent::Terminate,
            };
            let stop = matches!(ev, AppEvent::Terminate);
            if tx.send(ev).is_err() || stop {
                return;
            }
        }
    });
}

fn spawn_signals(tx: UnboundedSender<AppEvent>) {
    #[cfg(unix)]
    tokio::spawn(async move {
        use tokio::signal::unix::{SignalKind, signal};
        let (Ok(mut term), Ok(mut hup), Ok(mut int)) = (
            signal(SignalKind::terminate()),
            signal(SignalKind::hangup()),
            signal(SignalKind::interrupt()),
        ) else {
            return;
        };
        tokio::select! {
            _ = term.recv() => {}
            _ = hup.recv() => {}
            _ = int.recv() => {}
        }
        let _ = tx.send(AppEvent::Terminate);
    });
}

fn spawn_model_search(tx: UnboundedSender<AppEvent>) {
    tokio::spawn(async move {
        let host = pickers::ollama_host(&|k| std::env::var(k).ok());
        let found = pickers::ollama_models(&host).await;
        if !found.is_empty() {
            let _ = tx.send(AppEvent::Models(found));
        }
    });
}
