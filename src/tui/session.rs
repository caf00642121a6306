//! The playground's loop over any screen: the process's own terminal or a remote one (an SSH
//! channel). It owns the [`App`], handles what arrives on its channel, carries out the app's
//! effects and draws once per pass; the episodes it starts end with it.

use super::app::{self, App, Mirror};
use super::event::{AppEvent, Effect, Launch};
use super::{TuiError, models, terminal, ui};
use crate::agent::{AgentConfig, AgentKind, EpisodeResult, EpisodeSpec, run_episode};
use crate::env::TaskId;
use crate::llm::Llm;
use ratatui::Terminal;
use ratatui::backend::Backend;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc::{UnboundedReceiver, UnboundedSender, unbounded_channel};
use tokio::task::{JoinHandle, JoinSet};

/// A screen the playground draws on: the process's terminal or a remote one.
pub trait Screen: Backend<Error = std::io::Error> {}
impl<B: Backend<Error = std::io::Error>> Screen for B {}

/// Builds the backend of a model spec other than `none` and `human`.
pub type ModelSource = dyn Fn(&str) -> Result<Option<Arc<dyn Llm>>, String> + Send + Sync;

/// An episode that ran to its end (not cancelled), with what it was.
#[derive(Debug)]
pub struct FinishedEpisode {
    pub task: TaskId,
    pub instance: usize,
    pub agent: AgentKind,
    pub config: AgentConfig,
    pub model: String,
    pub result: EpisodeResult,
}

/// What a session may do besides drawing. The local playground does everything; a remote
/// session writes no file, builds models only through its server and cannot stop the process.
#[derive(Clone)]
pub struct SessionHooks {
    /// Record each episode's trace under the user's data directory.
    pub record_traces: bool,
    /// Ctrl+Z stops the process (only on the process's own terminal).
    pub can_suspend: bool,
    /// Where models come from; `None` builds each spec afresh.
    pub models: Option<Arc<ModelSource>>,
    /// Told of every episode that ends with a verdict.
    pub on_finished: Option<Arc<dyn Fn(FinishedEpisode) + Send + Sync>>,
    /// Receives the app's state after every frame, for watchers.
    pub publish: Option<tokio::sync::watch::Sender<Option<Arc<Mirror>>>>,
}

impl SessionHooks {
    /// The process's own playground.
    pub fn local() -> Self {
        SessionHooks {
            record_traces: true,
            can_suspend: true,
            models: None,
            on_finished: None,
            publish: None,
        }
    }
}

/// Aborts its task when dropped: a session that ends takes its timer and episodes with it.
struct AbortOnDrop<T>(JoinHandle<T>);

impl<T> Drop for AbortOnDrop<T> {
    fn drop(&mut self) {
        self.0.abort();
    }
}

/// Runs the app on `term` until it quits or its channel closes. Dropping the future (a
/// dropped connection) aborts every episode it started.
pub async fn drive<B: Screen>(
    mut app: App,
    term: &mut Terminal<B>,
    tx: UnboundedSender<AppEvent>,
    mut rx: UnboundedReceiver<AppEvent>,
    hooks: &SessionHooks,
) -> Result<(), TuiError> {
    let mut episodes = JoinSet::new();
    let mut _ticker: Option<AbortOnDrop<()>> = None;
    let mut pending = if app.state == app::RunState::Recorded {
        Vec::new()
    } else {
        app.start()
    };
    // Each pass handles what arrived, then draws once: a redraw happens only after an event.
    loop {
        for fx in std::mem::take(&mut pending) {
            match fx {
                Effect::Start(l) => start_episode(*l, &tx, &mut episodes, hooks),
                Effect::Ticking(on) => {
                    _ticker = on.then(|| AbortOnDrop(spawn_ticker(tx.clone())));
                }
                Effect::Suspend if hooks.can_suspend => {
                    terminal::suspend()?;
                    repaint(term)?;
                }
                Effect::Suspend => {}
                Effect::Redraw => repaint(term)?,
                Effect::Quit => return Ok(()),
            }
        }
        // Finished episode tasks are reaped so the set does not grow over a long session.
        while episodes.try_join_next().is_some() {}
        term.draw(|f| ui::draw(f, &mut app))?;
        if let Some(p) = &hooks.publish {
            p.send_replace(Some(Arc::new(app.mirror())));
        }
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
/// while the reader holds the input, so the screen is cleared through the backend and a blank
/// frame resets ratatui's idea of what is shown.
pub fn repaint<B: Screen>(term: &mut Terminal<B>) -> std::io::Result<()> {
    term.backend_mut().clear()?;
    Backend::flush(term.backend_mut())?;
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

fn spawn_ticker(tx: UnboundedSender<AppEvent>) -> JoinHandle<()> {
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
fn start_episode(
    l: Launch,
    tx: &UnboundedSender<AppEvent>,
    set: &mut JoinSet<()>,
    hooks: &SessionHooks,
) {
    let run = l.run;
    let tx = tx.clone();
    let hooks = hooks.clone();
    set.spawn(async move {
        let outcome = episode(l, &tx, &hooks).await;
        let _ = tx.send(AppEvent::Ended { run, outcome });
    });
}

async fn episode(
    l: Launch,
    tx: &UnboundedSender<AppEvent>,
    hooks: &SessionHooks,
) -> Result<crate::trace::Summary, String> {
    let run = l.run;
    let trace = if hooks.record_traces {
        trace_path(&l)
    } else {
        None
    };
    let llm = if l.agent.needs_model() {
        let (spec, answers) = (l.model.clone(), l.answers);
        let ui = tx.clone();
        let source = hooks.models.clone();
        let built = tokio::task::spawn_blocking(move || {
            models::build(&spec, run, &ui, answers, source.as_deref())
        })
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
    spec.config = l.config.clone();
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
    // Both tasks are aborted with this one (a session that ends leaves nothing running).
    let mut forward = AbortOnDrop(tokio::spawn(async move {
        while let Some(update) = urx.recv().await {
            if fwd.send(AppEvent::Episode { run, update }).is_err() {
                return;
            }
        }
    }));
    let mut runner = AbortOnDrop(tokio::spawn(run_episode(spec)));
    let joined = (&mut runner.0).await;
    let _ = (&mut forward.0).await;
    let finished = joined.map_err(panic_text)?;
    match finished {
        Ok(r) => {
            let summary = r.summary.clone();
            if let Some(on_finished) = &hooks.on_finished
                && summary.stop != crate::trace::StopReason::Cancelled
            {
                on_finished(FinishedEpisode {
                    task: l.task,
                    instance: l.instance,
                    agent: l.agent,
                    config: l.config,
                    model: l.model,
                    result: r,
                });
            }
            Ok(summary)
        }
        Err(e) => Err(e.to_string()),
    }
}
