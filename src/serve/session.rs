//! One remote session: the playground (or a watcher's view of the presenter's) drawn into an
//! SSH channel at the client's size, fed by the channel's bytes, ended by `q`, by the idle
//! timer or by the connection going away; then the client is told exit status 0.

use super::{Request, Shared};
use crate::tui::app::App;
use crate::tui::bytes::ByteInput;
use crate::tui::event::{AppEvent, ModelEntry};
use crate::tui::remote::{ENTER, LEAVE, RemoteBackend, RemoteSize};
use crate::tui::session::SessionHooks;
use crate::tui::{PlayOptions, TuiError, build_app_in};
use ratatui::Terminal;
use russh::ChannelId;
use russh::server::Handle;
use std::io::Write;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc::{UnboundedReceiver, UnboundedSender, unbounded_channel};

/// What the connection passes on to its session.
pub enum Input {
    Bytes(Vec<u8>),
    /// The client's window changed (the new size is in the session's [`RemoteSize`]).
    Resize,
}

/// Everything a session starts from.
pub struct Start {
    pub request: Request,
    pub user: String,
    pub size: RemoteSize,
    /// `TERM`, `NO_COLOR` and the locale, as the client sent them (cleaned).
    pub env: Vec<(String, String)>,
    pub input: UnboundedReceiver<Input>,
    pub handle: Handle,
    pub channel: ChannelId,
}

/// Bytes for the channel: collected on write, sent on flush (ratatui flushes once a frame).
struct ChannelWriter {
    out: UnboundedSender<Vec<u8>>,
    buf: Vec<u8>,
}

impl Write for ChannelWriter {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.buf.extend_from_slice(b);
        Ok(b.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.buf.is_empty() {
            return Ok(());
        }
        self.out
            .send(std::mem::take(&mut self.buf))
            .map_err(|_| std::io::Error::new(std::io::ErrorKind::BrokenPipe, "channel closed"))
    }
}

/// Runs the session to its end and closes the channel with exit status 0.
pub async fn run(shared: Arc<Shared>, start: Start) {
    let Start {
        request,
        user,
        size,
        env,
        input,
        handle,
        channel,
    } = start;
    let (out_tx, mut out_rx) = unbounded_channel::<Vec<u8>>();
    let pump_handle = handle.clone();
    let pump = tokio::spawn(async move {
        while let Some(bytes) = out_rx.recv().await {
            if pump_handle.data(channel, bytes).await.is_err() {
                return;
            }
        }
    });
    let mut writer = ChannelWriter {
        out: out_tx.clone(),
        buf: Vec::new(),
    };
    let _ = writer.write_all(ENTER).and_then(|()| writer.flush());
    let mut term = match Terminal::new(RemoteBackend::new(writer, size)) {
        Ok(t) => t,
        Err(_) => return,
    };
    let farewell = match play(&shared, request, &user, &env, &mut term, input).await {
        Ok(Ended::Quit) => None,
        Ok(Ended::Idle) => Some("the session ended after its idle time".to_string()),
        Err(e) => Some(format!("the session stopped: {e}")),
    };
    drop(term);
    let mut last = LEAVE.to_vec();
    if let Some(f) = farewell {
        last.extend(format!("infoseeker serve: {}\r\n", crate::text::sanitize(&f)).bytes());
    }
    let _ = out_tx.send(last);
    drop(out_tx);
    let _ = pump.await;
    let _ = handle.exit_status_request(channel, 0).await;
    let _ = handle.eof(channel).await;
    let _ = handle.close(channel).await;
}

enum Ended {
    Quit,
    Idle,
}

/// The client's value of the variable `k`.
fn lookup(env: &[(String, String)], k: &str) -> Option<String> {
    env.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone())
}

/// The models a remote session may pick, for its model picker.
fn offered_entries(shared: &Shared) -> Vec<ModelEntry> {
    let mut out = crate::tui::pickers::always_models();
    out.extend(shared.models.offered().iter().map(|m| ModelEntry {
        spec: m.clone(),
        detail: "offered by this server (shared by every session)".to_string(),
    }));
    out
}

async fn play<W: Write>(
    shared: &Arc<Shared>,
    request: Request,
    user: &str,
    env: &[(String, String)],
    term: &mut Terminal<RemoteBackend<W>>,
    input: UnboundedReceiver<Input>,
) -> Result<Ended, TuiError> {
    let (tx, rx) = unbounded_channel::<AppEvent>();
    let idle = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let feed = feed_input(input, tx.clone(), shared.idle_timeout, idle.clone());
    match request {
        Request::Play(choice) => {
            let opts = PlayOptions {
                setup: choice.setup,
                theme: choice.theme,
                ascii: choice.ascii,
                trace: None,
            };
            let mut app: App = build_app_in(&opts, &|k| lookup(env, k), false)?;
            app.models = offered_entries(shared);
            let models = shared.models.clone();
            let hooks = SessionHooks {
                record_traces: false,
                can_suspend: false,
                models: Some(Arc::new(move |spec: &str| models.get(spec))),
                on_finished: super::recorder(
                    shared.baseline.clone(),
                    user.to_string(),
                    Some(shared.clone()),
                ),
                publish: None,
            };
            tokio::select! {
                r = crate::tui::session::drive(app, term, tx, rx, &hooks) => r?,
                () = feed => {}
            }
        }
        Request::Watch => {
            let Some(presenter) = shared.presenter.clone() else {
                return Ok(Ended::Quit);
            };
            let mut d = shared.defaults.clone();
            d.setup.agent = crate::agent::AgentKind::Human;
            let opts = PlayOptions {
                setup: d.setup,
                theme: d.theme,
                ascii: d.ascii,
                trace: None,
            };
            let app = build_app_in(&opts, &|k| lookup(env, k), false)?;
            drop(tx);
            tokio::select! {
                r = crate::tui::watch::follow(app, term, rx, presenter) => r?,
                () = feed => {}
            }
        }
    }
    Ok(if idle.load(std::sync::atomic::Ordering::SeqCst) {
        Ended::Idle
    } else {
        Ended::Quit
    })
}

/// Decodes the channel's bytes into the app's events and keeps the idle timer: a warning a
/// minute before the end (half-way for timeouts under two minutes), then the end. Returns
/// when the connection's input is gone (the session ends with it).
async fn feed_input(
    mut input: UnboundedReceiver<Input>,
    tx: UnboundedSender<AppEvent>,
    timeout: Duration,
    idle: Arc<std::sync::atomic::AtomicBool>,
) {
    let mut keys = ByteInput::default();
    let notice = Duration::from_secs(60).min(timeout / 2);
    let mut warned = false;
    loop {
        let wait = if warned { notice } else { timeout - notice };
        match tokio::time::timeout(wait, input.recv()).await {
            Ok(Some(Input::Bytes(b))) => {
                warned = false;
                for ev in keys.feed(&b) {
                    if tx.send(ev).is_err() {
                        return;
                    }
                }
            }
            Ok(Some(Input::Resize)) => {
                let _ = tx.send(AppEvent::Resize);
            }
            Ok(None) => return,
            Err(_) if !warned => {
                warned = true;
                let _ = tx.send(AppEvent::Notice(format!(
                    "no key for a while: this session ends in {} s unless you press one",
                    notice.as_secs()
                )));
            }
            Err(_) => {
                idle.store(true, std::sync::atomic::Ordering::SeqCst);
                let _ = tx.send(AppEvent::Terminate);
                // The session ends on the Terminate; this side waits to be dropped with it.
                std::future::pending::<()>().await;
            }
        }
    }
}
