//! The playground: a terminal UI over one episode at a time. One loop owns the [`App`]; the
//! keyboard (a reader thread), signals, the tick timer and the episode's task reach it as
//! [`AppEvent`]s on one channel, and it redraws only after something happened.

pub mod app;
pub mod editor;
pub mod event;
pub mod glyphs;
pub mod human_llm;
pub mod input;
pub mod keymap;
pub mod models;
pub mod panes;
pub mod pickers;
pub mod terminal;
pub mod text;
pub mod theme;
pub mod ui;

use crate::agent::{EpisodeSpec, run_episode};
use crate::prompt::PromptSet;
use app::{App, Setup};
use event::{AppEvent, Effect, Launch};
use glyphs::Glyphs;
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use ratatui::crossterm::event::{self as term, Event as TermEvent};
use std::path::PathBuf;
use std::time::Duration;
use theme::Theme;
use tokio::sync::mpsc::{UnboundedReceiver, UnboundedSender, unbounded_channel};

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
    let env = |k: &str| std::env::var(k).ok();
    let theme = match &opts.theme {
        Some(name) => {
            // A name that is neither built in nor a file may be one of the user's themes.
            let user = crate::paths::user_themes()
                .map(|d| d.join(format!("{name}.toml")))
                .filter(|p| p.is_file() && !theme::BUILTIN.iter().any(|(n, _)| n == name));
            match user {
                Some(p) => Theme::load(&p.display().to_string(), &env)?,
                None => Theme::load(name, &env)?,
            }
        }
        None => Theme::from_env_default(),
    };
    let glyphs = Glyphs::choose(opts.ascii, &env);
    let mut prompts = PromptSet::builtin();
    let dir = editor::prompt_dir();
    if let Some(d) = dir.as_ref().filter(|d| d.is_dir()) {
        prompts.overlay_dir(d)?;
    }
    let mut app = App::new(opts.setup.clone(), prompts, theme, glyphs);
    app.models = pickers::configured_models(&env);
    if let Some(path) = &opts.trace {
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

async fn run_app(mut app: App) -> Result<(), TuiError> {
    let (tx, mut rx) = unbounded_channel::<AppEvent>();
    terminal::install_panic_hook();
    terminal::enter()?;
    let _guard = terminal::Guard;
    let mut term = Terminal::new(CrosstermBackend::new(std::io::stdout()))?;
    term.clear()?;

    spawn_input(tx.clone());
    spawn_signals(tx.clone());
    spawn_model_search(tx.clone());

    let mut ticker: Option<tokio::task::JoinHandle<()>> = None;
    let first = if app.state == app::RunState::Recorded {
        Vec::new()
    } else {
        app.start()
    };
    let mut pending = first;
    // Each pass handles what arrived, then draws once: a redraw happens only after an event.
    loop {
        for fx in std::mem::take(&mut pending) {
            match fx {
                Effect::Start(l) => start_episode(*l, &tx),
                Effect::Ticking(on) => {
                    if let Some(t) = ticker.take() {
                        t.abort();
                    }
                    if on {
                        ticker = Some(spawn_ticker(tx.clone()));
                    }
                }
                Effect::Suspend => {
                    terminal::suspend()?;
                    repaint(&mut term)?;
                }
                Effect::Redraw => repaint(&mut term)?,
                Effect::Quit => return Ok(()),
            }
        }
        term.draw(|f| ui::draw(f, &mut app))?;
        let Some(ev) = rx.recv().await else {
            return Ok(());
        };
        forced_panic(&ev);
        pending.extend(app.handle(ev));
        // Take whatever else is queued (a burst of tokens) before drawing once.
        drain(&mut rx, &mut app, &mut pending);
    }
}

/// Makes the next frame draw the whole screen: whatever wrote to the terminal behind the
/// playground's back is gone. `Terminal::clear` would ask the terminal for the cursor position
/// while the reader thread holds the input, so the screen is cleared by hand and a blank frame
/// resets ratatui's idea of what is shown.
fn repaint(term: &mut Terminal<CrosstermBackend<std::io::Stdout>>) -> std::io::Result<()> {
    ratatui::crossterm::execute!(
        std::io::stdout(),
        ratatui::crossterm::terminal::Clear(ratatui::crossterm::terminal::ClearType::All)
    )?;
    term.draw(|f| f.render_widget(ratatui::widgets::Clear, f.area()))?;
    Ok(())
}

/// Debug builds only: with `INFOSEEKER_TEST_PANIC=KEY` set, pressing that key panics on the
/// UI thread, so that tests can check that a panic gives the terminal back.
fn forced_panic(ev: &AppEvent) {
    #[cfg(debug_assertions)]
    if let AppEvent::Key(k) = ev
        && let ratatui::crossterm::event::KeyCode::Char(c) = k.code
        && std::env::var("INFOSEEKER_TEST_PANIC").is_ok_and(|v| v == c.to_string())
    {
        panic!("forced by INFOSEEKER_TEST_PANIC={c}");
    }
    #[cfg(not(debug_assertions))]
    let _ = ev;
}

fn drain(rx: &mut UnboundedReceiver<AppEvent>, app: &mut App, pending: &mut Vec<Effect>) {
    for _ in 0..256 {
        match rx.try_recv() {
            Ok(ev) => {
                forced_panic(&ev);
                pending.extend(app.handle(ev));
            }
            Err(_) => break,
        }
    }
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

fn spawn_ticker(tx: UnboundedSender<AppEvent>) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let mut every = tokio::time::interval(Duration::from_millis(100));
        loop {
            every.tick().await;
            if tx.send(AppEvent::Tick).is_err() {
                return;
            }
        }
    })
}

/// Where the playground records its episodes: `<data dir>/traces/`.
fn trace_path(l: &Launch) -> Option<PathBuf> {
    let stamp = crate::agent::runner::now_rfc3339().replace(':', "");
    let task = l.task.as_str().replace('/', "-");
    let dir = crate::paths::traces()?;
    // No trace rather than no episode when the directory cannot be made.
    std::fs::create_dir_all(&dir).ok()?;
    Some(dir.join(format!(
        "{stamp}-{task}-{}-{}-r{}.jsonl",
        l.instance, l.agent, l.run
    )))
}

fn panic_text(e: tokio::task::JoinError) -> String {
    if e.is_cancelled() {
        return "the episode was cancelled".to_string();
    }
    let p = e.into_panic();
    let msg = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown".to_string());
    format!("the episode crashed: {msg}")
}

/// Spawns the episode (its model is built there, off the UI thread); everything it says comes
/// back as events.
fn start_episode(l: Launch, tx: &UnboundedSender<AppEvent>) {
    let run = l.run;
    let tx = tx.clone();
    tokio::spawn(async move {
        let outcome = episode(l, &tx).await;
        let _ = tx.send(AppEvent::Ended { run, outcome });
    });
}

async fn episode(
    l: Launch,
    tx: &UnboundedSender<AppEvent>,
) -> Result<crate::trace::Summary, String> {
    let run = l.run;
    let trace = trace_path(&l);
    let llm = if l.agent.needs_model() {
        let (spec, answers) = (l.model.clone(), l.answers);
        let ui = tx.clone();
        let built = tokio::task::spawn_blocking(move || models::build(&spec, run, &ui, answers))
            .await
            .map_err(panic_text)??;
        match built {
            Some(m) => Some(m),
            None => {
                return Err(format!(
                    "no model configured: the {} agent needs one (pick it with M, or pick the \
                     bayes, human or scripted agent with A)",
                    l.agent
                ));
            }
        }
    } else {
        None
    };
    let (utx, mut urx) = unbounded_channel();
    let mut spec = EpisodeSpec::new(l.task, l.instance, l.agent);
    spec.config = l.config;
    spec.llm = llm;
    spec.prompts = l.prompts;
    spec.control = Some(l.control);
    spec.updates = Some(utx);
    spec.replay = l.replay;
    spec.human = l.human;
    spec.trace_path = trace;
    spec.generation.structured = crate::llm::options::structured_by_default(&l.model);
    spec.observer = crate::bayes::observer::for_task(l.task, l.instance);
    let fwd = tx.clone();
    let forward = tokio::spawn(async move {
        while let Some(update) = urx.recv().await {
            if fwd.send(AppEvent::Episode { run, update }).is_err() {
                return;
            }
        }
    });
    let joined = tokio::spawn(run_episode(spec)).await;
    let _ = forward.await;
    match joined {
        Ok(Ok(r)) => Ok(r.summary),
        Ok(Err(e)) => Err(e.to_string()),
        Err(e) => Err(panic_text(e)),
    }
}
