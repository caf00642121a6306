//! Environments outside this program: a bridge is a subprocess speaking JSON lines (see
//! docs/bridge.md); this module owns its tasks as the benchmark names them (`NAME/TASK`) and
//! one episode's session with it.

pub mod process;
pub mod protocol;
pub mod registry;

use process::{Failure, Launch, Process};
use protocol::{Answer, Hello, PROTOCOL, Request, Reset, Step};
use serde::de::DeserializeOwned;
use std::fmt;
use std::hash::{Hash, Hasher};
use std::path::PathBuf;
use std::time::Duration;

pub use registry::BridgeConfig;

/// One task of a registered bridge.
#[derive(Debug)]
pub struct TaskInfo {
    /// `NAME/TASK`, the id every command takes.
    pub id: String,
    /// The task's name within its bridge.
    pub name: String,
    pub instances: usize,
    pub perturbed: bool,
    pub examples: Option<String>,
    /// The task's fixed action set, when its bridge declares one (never empty).
    pub actions: Option<Vec<String>>,
    pub bridge: BridgeConfig,
}

/// A bridged task: a handle on its registration, which lives as long as the program (tasks
/// are registered once per bridge and never dropped, so the handle can be copied freely).
#[derive(Clone, Copy)]
pub struct BridgedTask(pub(crate) &'static TaskInfo);

impl BridgedTask {
    pub fn info(self) -> &'static TaskInfo {
        self.0
    }
    pub fn id(self) -> &'static str {
        &self.0.id
    }

    /// A task `id` (`NAME/TASK`) of a bridge that is never started, for tests that only draw
    /// or describe a bridged task (the registration is leaked, as registered tasks are).
    #[cfg(test)]
    pub(crate) fn unstarted(id: &str, instances: usize, actions: Option<Vec<String>>) -> Self {
        let (bridge, name) = id.split_once('/').unwrap_or(("test", id));
        BridgedTask(Box::leak(Box::new(TaskInfo {
            id: id.into(),
            name: name.into(),
            instances,
            perturbed: false,
            examples: None,
            actions,
            bridge: BridgeConfig {
                name: bridge.into(),
                command: vec!["false".into()],
                cwd: None,
                step_timeout: Duration::from_secs(1),
                start_timeout: Duration::from_secs(1),
            },
        })))
    }
}

impl fmt::Debug for BridgedTask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Bridged({})", self.0.id)
    }
}
impl PartialEq for BridgedTask {
    fn eq(&self, other: &Self) -> bool {
        self.0.id == other.0.id
    }
}
impl Eq for BridgedTask {}
impl Hash for BridgedTask {
    fn hash<H: Hasher>(&self, h: &mut H) {
        self.0.id.hash(h);
    }
}
impl PartialOrd for BridgedTask {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for BridgedTask {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.id.cmp(&other.0.id)
    }
}

/// How a bridge failed. The stderr tail is already made inert for a terminal.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BridgeError {
    #[error("bridge '{bridge}' could not be started: {message}")]
    Start { bridge: String, message: String },
    #[error("bridge '{bridge}' speaks protocol version {got}; this program speaks {PROTOCOL}{}", tail_text(.tail))]
    Version {
        bridge: String,
        got: u32,
        tail: String,
    },
    #[error("bridge '{bridge}' gave no answer within {after:?} (the step timeout){}", tail_text(.tail))]
    Timeout {
        bridge: String,
        after: Duration,
        tail: String,
    },
    #[error("bridge '{bridge}' ended ({status}){}", tail_text(.tail))]
    Crashed {
        bridge: String,
        status: String,
        tail: String,
    },
    #[error("bridge '{bridge}' wrote a malformed line ({what}){}", tail_text(.tail))]
    Malformed {
        bridge: String,
        what: String,
        tail: String,
    },
    #[error("bridge '{bridge}' refused: {message}{}", tail_text(.tail))]
    Refused {
        bridge: String,
        message: String,
        tail: String,
    },
    #[error("bridge '{bridge}' has no task '{task}'")]
    NoTask { bridge: String, task: String },
    #[error("the bridge file {path}: {message}")]
    Config { path: PathBuf, message: String },
}

impl BridgeError {
    /// The tail of the bridge's stderr (sanitised), when it had one.
    pub fn stderr_tail(&self) -> &str {
        match self {
            BridgeError::Version { tail, .. }
            | BridgeError::Timeout { tail, .. }
            | BridgeError::Crashed { tail, .. }
            | BridgeError::Malformed { tail, .. }
            | BridgeError::Refused { tail, .. } => tail,
            _ => "",
        }
    }
}

fn tail_text(tail: &str) -> String {
    if tail.trim().is_empty() {
        "; its stderr was empty".to_string()
    } else {
        format!("; its stderr ended with:\n{}", tail.trim_end())
    }
}

/// A bridge's stderr tail made inert before anyone reads it.
fn clean(tail: &str) -> String {
    crate::text::sanitize(tail)
}

/// A connection to a bridge process: handshake, then requests, each within its timeout.
/// Any failure kills the process; later requests fail at once.
#[derive(Debug)]
pub struct Session {
    config: BridgeConfig,
    process: Option<Process>,
    /// The failure that ended the process, repeated to later requests.
    failed: Option<BridgeError>,
    pid: Option<u32>,
}

impl Session {
    /// Starts the bridge and shakes hands within its start timeout.
    pub fn start(config: &BridgeConfig) -> Result<(Session, Hello), BridgeError> {
        let launch = Launch {
            argv: config.command.clone(),
            cwd: config.cwd.clone(),
        };
        let process = Process::spawn(&launch).map_err(|f| BridgeError::Start {
            bridge: config.name.clone(),
            message: match f {
                Failure::Spawn(m) => m,
                other => format!("{other:?}"),
            },
        })?;
        let pid = Some(process.pid());
        let mut s = Session {
            config: config.clone(),
            process: Some(process),
            failed: None,
            pid,
        };
        let hello: Hello =
            s.request(&Request::Hello { protocol: PROTOCOL }, config.start_timeout)?;
        if hello.protocol != PROTOCOL {
            let tail = s.kill();
            let e = BridgeError::Version {
                bridge: config.name.clone(),
                got: hello.protocol,
                tail,
            };
            s.failed = Some(e.clone());
            return Err(e);
        }
        Ok((s, hello))
    }

    /// The process id of the bridge (tests check it is gone after the episode).
    pub fn pid(&self) -> Option<u32> {
        self.pid
    }

    /// One request and its answer, or the failure that ended the process.
    pub fn request<T: DeserializeOwned>(
        &mut self,
        req: &Request<'_>,
        timeout: Duration,
    ) -> Result<T, BridgeError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        let bridge = self.config.name.clone();
        let line = serde_json::to_string(req).map_err(|e| BridgeError::Malformed {
            bridge: bridge.clone(),
            what: format!("the request could not be encoded: {e}"),
            tail: String::new(),
        })?;
        let Some(p) = self.process.as_mut() else {
            return Err(BridgeError::Crashed {
                bridge,
                status: "it was closed".to_string(),
                tail: String::new(),
            });
        };
        let (kind, message) = match p.round_trip(&line, timeout) {
            Ok(answer) => match serde_json::from_str::<Answer<T>>(answer.trim_end()) {
                Ok(Answer::Ok(t)) => return Ok(t),
                Ok(Answer::Refused { error }) => {
                    (Kind::Refused, crate::text::excerpt(&clean(&error), 500))
                }
                Err(e) => (
                    Kind::Malformed,
                    format!(
                        "{e}: {}",
                        crate::text::excerpt(&clean(answer.trim_end()), 200)
                    ),
                ),
            },
            Err(Failure::Timeout(_)) => (Kind::Timeout, String::new()),
            Err(Failure::Exited(status)) => (Kind::Exited, status),
            Err(Failure::Write(e)) => (Kind::Exited, format!("its input closed: {e}")),
            Err(Failure::Unreadable(e)) | Err(Failure::Spawn(e)) => (Kind::Malformed, e),
        };
        let tail = self.kill();
        let e = match kind {
            Kind::Refused => BridgeError::Refused {
                bridge,
                message,
                tail,
            },
            Kind::Timeout => BridgeError::Timeout {
                bridge,
                after: timeout,
                tail,
            },
            Kind::Exited => BridgeError::Crashed {
                bridge,
                status: message,
                tail,
            },
            Kind::Malformed => BridgeError::Malformed {
                bridge,
                what: message,
                tail,
            },
        };
        self.failed = Some(e.clone());
        Err(e)
    }

    /// Kills the process; returns its stderr tail, sanitised.
    fn kill(&mut self) -> String {
        match self.process.take() {
            Some(mut p) => clean(&p.kill()),
            None => String::new(),
        }
    }

    /// Asks the bridge to close, gives it a moment to exit, then kills it.
    pub fn close(&mut self) {
        if let Some(mut p) = self.process.take() {
            if self.failed.is_none() {
                let _ = p.round_trip(
                    r#"{"op":"close"}"#,
                    Duration::from_millis(500).min(self.config.step_timeout),
                );
            }
            p.close(Duration::from_millis(200));
        }
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        self.close();
    }
}

/// What went wrong with one request.
enum Kind {
    Refused,
    Timeout,
    Exited,
    Malformed,
}

/// One episode of a bridged task: the bridge's process, reset to the instance.
#[derive(Debug)]
pub struct BridgeEnv {
    task: BridgedTask,
    instance: usize,
    seed: u64,
    session: Session,
    start: Reset,
    actions: Option<Vec<String>>,
    view: Option<String>,
    last: Option<String>,
}

impl BridgeEnv {
    /// Starts the bridge for one episode and resets it to `instance`.
    pub fn open(task: BridgedTask, instance: usize, seed: u64) -> Result<BridgeEnv, BridgeError> {
        let info = task.info();
        let (session, _) = Session::start(&info.bridge)?;
        let mut env = BridgeEnv {
            task,
            instance,
            seed,
            session,
            start: Reset::default(),
            actions: None,
            view: None,
            last: None,
        };
        env.reset()?;
        Ok(env)
    }

    /// Back to the instance's initial state (the same instance and seed).
    pub fn reset(&mut self) -> Result<(), BridgeError> {
        let info = self.task.info();
        let r: Reset = self.session.request(
            &Request::Reset {
                task: &info.name,
                instance: self.instance,
                seed: self.seed,
            },
            info.bridge.start_timeout,
        )?;
        self.actions = r.actions.clone();
        self.view = r.view.clone();
        self.last = None;
        self.start = r;
        Ok(())
    }

    /// Sends one action.
    pub fn step(&mut self, action: &str) -> Result<Step, BridgeError> {
        let timeout = self.task.info().bridge.step_timeout;
        let s: Step = self.session.request(&Request::Step { action }, timeout)?;
        if s.actions.is_some() {
            self.actions = s.actions.clone();
        }
        if s.view.is_some() {
            self.view = s.view.clone();
        }
        self.last = Some(s.observation.clone());
        Ok(s)
    }

    pub fn task(&self) -> BridgedTask {
        self.task
    }
    pub fn instance(&self) -> usize {
        self.instance
    }
    pub fn domain(&self) -> &str {
        &self.start.domain
    }
    pub fn goal(&self) -> &str {
        &self.start.goal
    }
    pub fn initial_observation(&self) -> &str {
        &self.start.observation
    }
    /// The admissible actions now, when the bridge gives them.
    pub fn actions(&self) -> Option<&[String]> {
        self.actions.as_deref()
    }
    /// The bridge's drawing of the state now, or its last observation.
    pub fn view(&self) -> Option<&str> {
        self.view.as_deref().or(self.last.as_deref())
    }
    pub fn truth(&self) -> Option<&str> {
        self.start.truth.as_deref()
    }
    pub fn pid(&self) -> Option<u32> {
        self.session.pid()
    }
    /// Ends the bridge's process (also done when dropped).
    pub fn close(&mut self) {
        self.session.close();
    }

    /// Hash of the instance's goal, initial observation and truth, as the built-in suite pins
    /// its instances: the same fingerprint, the same instance.
    pub fn fingerprint(&self) -> String {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        for part in [
            self.goal(),
            self.initial_observation(),
            self.truth().unwrap_or(""),
        ] {
            h.update(part.as_bytes());
            h.update([0]);
        }
        hex::encode(&h.finalize()[..12])
    }
}
