//! Registered bridges: read from a TOML file (`[[bridge]]` tables), each shaken hands with on
//! first use, its tasks then known as `NAME/TASK` for the rest of the program's life.

use super::{BridgeError, BridgedTask, Session, TaskInfo};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

/// Default time a bridge gets to answer one step.
pub const STEP_TIMEOUT: Duration = Duration::from_secs(10);
/// Default time a bridge gets to start and to reset (generating a game may take seconds).
pub const START_TIMEOUT: Duration = Duration::from_secs(120);

/// How to start one bridge.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BridgeConfig {
    pub name: String,
    /// Program and arguments, run directly (no shell).
    pub command: Vec<String>,
    pub cwd: Option<PathBuf>,
    pub step_timeout: Duration,
    pub start_timeout: Duration,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileEntry {
    name: String,
    command: Vec<String>,
    #[serde(default)]
    cwd: Option<PathBuf>,
    /// Seconds.
    #[serde(default)]
    step_timeout: Option<f64>,
    /// Seconds.
    #[serde(default)]
    start_timeout: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    bridge: Vec<FileEntry>,
}

fn seconds(
    path: &Path,
    name: &str,
    what: &str,
    v: Option<f64>,
    default: Duration,
) -> Result<Duration, BridgeError> {
    match v {
        None => Ok(default),
        Some(s) if s.is_finite() && s > 0.0 && s < 86_400.0 => Ok(Duration::from_secs_f64(s)),
        Some(s) => Err(BridgeError::Config {
            path: path.to_path_buf(),
            message: format!(
                "bridge '{name}': {what} must be a positive number of seconds, not {s}"
            ),
        }),
    }
}

/// Whether `name` can prefix a task id: lower-case letters, digits, `-` and `_`.
fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_')
}

/// Parses a bridge file; relative working directories are taken from the file's folder.
pub fn parse(text: &str, path: &Path) -> Result<Vec<BridgeConfig>, BridgeError> {
    let err = |message: String| BridgeError::Config {
        path: path.to_path_buf(),
        message,
    };
    let file: File = toml::from_str(text).map_err(|e| err(e.to_string()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut out: Vec<BridgeConfig> = Vec::new();
    for e in file.bridge {
        if !valid_name(&e.name) {
            return Err(err(format!(
                "'{}' is not a bridge name (lower-case letters, digits, - and _)",
                e.name
            )));
        }
        if crate::env::TaskId::ALL
            .iter()
            .any(|t| t.as_str().split('/').next() == Some(e.name.as_str()))
        {
            return Err(err(format!(
                "'{}' is the name of a built-in family",
                e.name
            )));
        }
        if out.iter().any(|c| c.name == e.name) {
            return Err(err(format!("bridge '{}' is named twice", e.name)));
        }
        if e.command.is_empty() || e.command[0].trim().is_empty() {
            return Err(err(format!("bridge '{}' has an empty command", e.name)));
        }
        out.push(BridgeConfig {
            step_timeout: seconds(path, &e.name, "step_timeout", e.step_timeout, STEP_TIMEOUT)?,
            start_timeout: seconds(
                path,
                &e.name,
                "start_timeout",
                e.start_timeout,
                START_TIMEOUT,
            )?,
            cwd: e
                .cwd
                .map(|d| if d.is_absolute() { d } else { base.join(d) }),
            command: e.command,
            name: e.name,
        });
    }
    Ok(out)
}

/// Reads a bridge file.
pub fn read(path: &Path) -> Result<Vec<BridgeConfig>, BridgeError> {
    let text = std::fs::read_to_string(path).map_err(|e| BridgeError::Config {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    parse(&text, path)
}

#[derive(Default)]
struct Registry {
    configs: Vec<BridgeConfig>,
    /// Tasks of the bridges shaken hands with, or why the handshake failed.
    loaded: BTreeMap<String, Result<Vec<BridgedTask>, BridgeError>>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    configs: Vec::new(),
    loaded: BTreeMap::new(),
});

fn with<T>(f: impl FnOnce(&mut Registry) -> T) -> T {
    // A panic while holding the lock leaves plain data behind: keep using it.
    let mut guard = REGISTRY.lock().unwrap_or_else(|p| p.into_inner());
    f(&mut guard)
}

/// Makes `configs` the registered bridges (replacing earlier ones).
pub fn install(configs: Vec<BridgeConfig>) {
    with(|r| {
        r.configs = configs;
        r.loaded.clear();
    });
}

/// The registered bridges' names.
pub fn names() -> Vec<String> {
    with(|r| r.configs.iter().map(|c| c.name.clone()).collect())
}

fn load(config: &BridgeConfig) -> Result<Vec<BridgedTask>, BridgeError> {
    let (mut session, hello) = Session::start(config)?;
    session.close();
    let mut tasks = Vec::new();
    for t in hello.tasks {
        if !valid_name(&t.name) {
            return Err(BridgeError::Malformed {
                bridge: config.name.clone(),
                what: format!(
                    "'{}' is not a task name (lower-case letters, digits, - and _)",
                    crate::text::excerpt(&crate::text::sanitize(&t.name), 60)
                ),
                tail: String::new(),
            });
        }
        let info = TaskInfo {
            id: format!("{}/{}", config.name, t.name),
            name: t.name,
            instances: t.instances,
            perturbed: t.perturbed,
            examples: t.examples,
            actions: t.actions.filter(|a| !a.is_empty()),
            bridge: config.clone(),
        };
        // Registered tasks live as long as the program: task ids are copied everywhere.
        tasks.push(BridgedTask(Box::leak(Box::new(info))));
    }
    Ok(tasks)
}

/// The tasks of bridge `name` (shaking hands with it the first time), `None` if no bridge has
/// that name.
pub fn tasks_of(name: &str) -> Option<Result<Vec<BridgedTask>, BridgeError>> {
    enum Found {
        Loaded(Result<Vec<BridgedTask>, BridgeError>),
        Config(BridgeConfig),
    }
    let found = with(|r| {
        r.loaded.get(name).cloned().map(Found::Loaded).or_else(|| {
            r.configs
                .iter()
                .find(|c| c.name == name)
                .cloned()
                .map(Found::Config)
        })
    })?;
    Some(match found {
        Found::Loaded(l) => l,
        Found::Config(c) => {
            let l = load(&c);
            with(|r| r.loaded.entry(name.to_string()).or_insert(l).clone())
        }
    })
}

/// The task `NAME/TASK`: `None` if no bridge is named `NAME`.
pub fn lookup(id: &str) -> Option<Result<BridgedTask, BridgeError>> {
    let (bridge, task) = id.split_once('/')?;
    let tasks = match tasks_of(bridge)? {
        Ok(t) => t,
        Err(e) => return Some(Err(e)),
    };
    Some(
        tasks
            .into_iter()
            .find(|t| t.info().name == task)
            .ok_or_else(|| BridgeError::NoTask {
                bridge: bridge.to_string(),
                task: task.to_string(),
            }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_entries_with_defaults_and_relative_dirs() {
        let text = r#"
[[bridge]]
name = "tiny"
command = ["python3", "tiny.py"]
cwd = "b"
step_timeout = 2.5
"#;
        let c = parse(text, Path::new("/etc/x/bridges.toml")).unwrap();
        assert_eq!(c[0].command, ["python3", "tiny.py"]);
        assert_eq!(c[0].cwd.as_deref(), Some(Path::new("/etc/x/b")));
        assert_eq!(c[0].step_timeout, Duration::from_millis(2500));
        assert_eq!(c[0].start_timeout, START_TIMEOUT);
    }

    #[test]
    fn refuses_bad_entries_with_the_reason() {
        let p = Path::new("b.toml");
        for (text, says) in [
            (
                "[[bridge]]\nname = \"Bad Name\"\ncommand = [\"x\"]",
                "not a bridge name",
            ),
            (
                "[[bridge]]\nname = \"nav\"\ncommand = [\"x\"]",
                "built-in family",
            ),
            ("[[bridge]]\nname = \"a\"\ncommand = []", "empty command"),
            (
                "[[bridge]]\nname = \"a\"\ncommand = [\"x\"]\nstep_timeout = -1",
                "positive",
            ),
            ("[[bridge]]\nname = \"a\"\ncommand = \"x y\"", "command"),
            (
                "[[bridge]]\nname = \"a\"\ncommand = [\"x\"]\n[[bridge]]\nname = \"a\"\ncommand = [\"x\"]",
                "named twice",
            ),
        ] {
            let e = parse(text, p).unwrap_err().to_string();
            assert!(e.contains(says), "{text}: {e}");
        }
    }
}
