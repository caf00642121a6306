//! `infoseeker serve`: a classroom over SSH. Every connection with a terminal gets a
//! playground of its own (or watches the presenter's); the server authenticates, limits and
//! refuses everything else, shares one copy of each model and stores games played by hand.

pub mod auth;
pub mod baseline;
pub mod engine;
pub mod handler;
pub mod hostkey;
pub mod log;
pub mod session;

use crate::tui::app::{Mirror, Setup};
use crate::tui::session::SessionHooks;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;
use std::time::Duration;
use tokio::sync::watch;

#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Auth(#[from] auth::AuthError),
    #[error(transparent)]
    HostKey(#[from] hostkey::HostKeyError),
    #[error(transparent)]
    Store(#[from] crate::store::migrate::StoreError),
    #[error("cannot listen on {addr}: {source}")]
    Listen {
        addr: SocketAddr,
        source: std::io::Error,
    },
    #[error("cannot open the log {path}: {source}")]
    Log {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the default model {0} is not among --models")]
    DefaultModel(String),
    #[error("the presenter's playground stopped: {0}")]
    Presenter(#[from] crate::tui::TuiError),
}

/// What a session plays when it starts: the episode's setup and how it is drawn.
#[derive(Clone, Debug)]
pub struct Choice {
    pub setup: Setup,
    /// A built-in theme name (remote sessions read no theme file).
    pub theme: Option<String>,
    pub ascii: bool,
}

/// What a connection asked for.
#[derive(Clone, Debug)]
pub enum Request {
    Play(Choice),
    Watch,
}

/// Turns an exec request's words into a request (the command line's own parser, with the
/// server's defaults); an error is the one line the client is shown.
pub type ExecParser = dyn Fn(&[String], &Choice) -> Result<Request, String> + Send + Sync;

/// Everything `serve` was started with.
pub struct ServeOptions {
    pub listen: SocketAddr,
    pub host_key: Option<PathBuf>,
    pub authorized_keys: Option<PathBuf>,
    pub password_file: Option<PathBuf>,
    pub open: bool,
    pub present: bool,
    pub db: Option<PathBuf>,
    pub max_sessions: usize,
    pub idle_timeout: Duration,
    /// The model specs sessions may pick besides `none` and `human`.
    pub models: Vec<String>,
    pub log: Option<PathBuf>,
    /// Each session's starting choice.
    pub defaults: Choice,
    pub parse_exec: Arc<ExecParser>,
    /// For the results store's run row.
    pub command_line: String,
}

/// What every connection's handler shares.
pub struct Shared {
    pub policy: auth::Policy,
    pub defaults: Choice,
    pub parse_exec: Arc<ExecParser>,
    pub max_sessions: usize,
    pub idle_timeout: Duration,
    pub sessions: AtomicUsize,
    pub log: log::Log,
    pub models: Arc<engine::SharedModels>,
    pub baseline: Option<Arc<baseline::Baseline>>,
    pub presenter: Option<watch::Receiver<Option<Arc<Mirror>>>>,
}

/// Tells `baseline` of every episode a session's `player` ends by hand.
pub fn recorder(
    baseline: Option<Arc<baseline::Baseline>>,
    player: String,
    log: Option<Arc<Shared>>,
) -> Option<Arc<dyn Fn(crate::tui::session::FinishedEpisode) + Send + Sync>> {
    let baseline = baseline?;
    Some(Arc::new(move |ep| match baseline.record(&player, &ep) {
        Ok(true) => {
            if let Some(s) = &log {
                s.log.line(&format!(
                    "stored {} instance {} played by {} (success: {})",
                    ep.task,
                    ep.instance,
                    log::clean(&player),
                    ep.result.summary.success
                ));
            }
        }
        Ok(false) => {}
        Err(e) => {
            if let Some(s) = &log {
                s.log.line(&format!("could not store a game: {e}"));
            }
        }
    }))
}

/// Starts the server and runs until Ctrl-C (or, with `--present`, until the presenter quits).
pub async fn run(opts: ServeOptions) -> Result<(), ServeError> {
    let policy = auth::policy(
        opts.listen,
        opts.authorized_keys.as_deref(),
        opts.password_file.as_deref(),
        opts.open,
    )?;
    let models = Arc::new(engine::SharedModels::new(opts.models.clone()));
    if !models.offers(&opts.defaults.setup.model) {
        return Err(ServeError::DefaultModel(opts.defaults.setup.model.clone()));
    }
    let key_path = match &opts.host_key {
        Some(p) => p.clone(),
        None => hostkey::default_path().ok_or(hostkey::HostKeyError::NoDir)?,
    };
    let (key, made) = hostkey::load_or_create(&key_path)?;
    let fingerprint = hostkey::fingerprint(&key);
    // With a presenter on this terminal, log lines would tear its screen: they go to a file.
    let log_path = match (&opts.log, opts.present) {
        (Some(p), _) => Some(p.clone()),
        (None, true) => crate::paths::data_dir().map(|d| d.join("serve.log")),
        (None, false) => None,
    };
    let log = match &log_path {
        Some(p) => {
            if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                let _ = std::fs::create_dir_all(d);
            }
            log::Log::file(p).map_err(|source| ServeError::Log {
                path: p.clone(),
                source,
            })?
        }
        None => log::Log::stderr(),
    };
    let baseline = match &opts.db {
        Some(p) => Some(Arc::new(baseline::Baseline::open(p, &opts.command_line)?)),
        None => None,
    };
    let listener = tokio::net::TcpListener::bind(opts.listen)
        .await
        .map_err(|source| ServeError::Listen {
            addr: opts.listen,
            source,
        })?;
    let local = listener.local_addr().unwrap_or(opts.listen);
    let (publish, presenter) = if opts.present {
        let (tx, rx) = watch::channel(None);
        (Some(tx), Some(rx))
    } else {
        (None, None)
    };
    let shared = Arc::new(Shared {
        policy,
        defaults: opts.defaults.clone(),
        parse_exec: opts.parse_exec.clone(),
        max_sessions: opts.max_sessions,
        idle_timeout: opts.idle_timeout,
        sessions: AtomicUsize::new(0),
        log,
        models,
        baseline: baseline.clone(),
        presenter,
    });
    let config = Arc::new(handler::config(key, &shared.policy));
    eprintln!(
        "infoseeker serve: listening on {local}\n  host key {}{}\n  {fingerprint}\n  \
         authentication: {}\n  students type: ssh -p {} {}",
        key_path.display(),
        if made { " (made now)" } else { "" },
        shared.policy.describe(),
        local.port(),
        if local.ip().is_unspecified() {
            "HOST".to_string()
        } else {
            local.ip().to_string()
        },
    );
    if let Some(p) = &log_path {
        eprintln!("  log: {}", p.display());
    }
    shared
        .log
        .line(&format!("listening on {local}; host key {fingerprint}"));
    let accept = tokio::spawn(handler::accept_loop(listener, config, shared.clone()));
    let outcome = match publish {
        Some(publish) => {
            let app = crate::tui::build_app(&crate::tui::PlayOptions {
                setup: opts.defaults.setup.clone(),
                theme: opts.defaults.theme.clone(),
                ascii: opts.defaults.ascii,
                trace: None,
            })?;
            let player = std::env::var("USER").unwrap_or_else(|_| "presenter".to_string());
            let hooks = SessionHooks {
                publish: Some(publish),
                on_finished: recorder(baseline, player, Some(shared.clone())),
                ..SessionHooks::local()
            };
            crate::tui::run_on_terminal(app, hooks)
                .await
                .map_err(ServeError::from)
        }
        None => {
            let _ = tokio::signal::ctrl_c().await;
            Ok(())
        }
    };
    accept.abort();
    shared.log.line("stopped");
    outcome
}
