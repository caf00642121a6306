//! The record of an episode: one JSON object per line, written as it happens (flushed per
//! event, readable while being written), read back for replay and for the playground.

pub mod headline;

pub use headline::{Marks, headline};

use crate::llm::{Request, Response};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

/// Which part of an agent's loop an event belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// InfoSeeker's information-seeking plan and its execution.
    Seek,
    /// InfoSeeker's extraction of insights from the history.
    Extract,
    /// A task-oriented plan (InfoSeeker, LLM3, vanilla, ICL) and its execution.
    Plan,
    /// One ReAct step.
    React,
    /// AdaPlanner's code and its execution.
    Code,
    /// The reference agent's probes and plan.
    Probe,
    /// A person typing actions, or a fixed script.
    Manual,
}

impl Phase {
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Seek => "seek",
            Phase::Extract => "extract",
            Phase::Plan => "plan",
            Phase::React => "react",
            Phase::Code => "code",
            Phase::Probe => "probe",
            Phase::Manual => "manual",
        }
    }
}

/// Where the goal first held in a successful episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SuccessPhase {
    /// During the execution of an information-seeking plan (InfoSeeker's seeking phase).
    Seek,
    /// During a task plan, or any other agent's action.
    Task,
}

impl SuccessPhase {
    /// The phase of the action that reached the goal: only an information-seeking plan's
    /// execution is `seek`.
    pub fn of(phase: Phase) -> Self {
        match phase {
            Phase::Seek => SuccessPhase::Seek,
            _ => SuccessPhase::Task,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            SuccessPhase::Seek => "seek",
            SuccessPhase::Task => "task",
        }
    }

    /// Where the goal was reached, in words.
    pub fn describe(self) -> &'static str {
        match self {
            SuccessPhase::Seek => "goal reached during an information-seeking plan",
            SuccessPhase::Task => "goal reached by a task plan or action",
        }
    }
}

impl std::str::FromStr for SuccessPhase {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "seek" => Ok(SuccessPhase::Seek),
            "task" => Ok(SuccessPhase::Task),
            other => Err(format!("'{other}' is not a success phase (seek or task)")),
        }
    }
}

/// The first line of every trace.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub suite: String,
    pub task: String,
    pub instance: usize,
    pub agent: String,
    /// The agent's switches (`no_seek`, `uncertain_prompt`, ...), as given.
    #[serde(default)]
    pub agent_config: BTreeMap<String, serde_json::Value>,
    pub model: String,
    /// Hash of every prompt template the agent can use, by name.
    #[serde(default)]
    pub prompt_hashes: BTreeMap<String, String>,
    pub program_version: String,
    pub max_steps: u32,
    pub max_attempts: u32,
    #[serde(default)]
    pub wall_clock_ms: Option<u64>,
    #[serde(default)]
    pub seed: Option<u64>,
    /// 0-based repeat of the episode (`bench --repeats`); 0 for `run` and the playground.
    #[serde(default)]
    pub repeat: u32,
    /// Wall-clock start, RFC 3339 (a timestamp: ignored when traces are compared).
    #[serde(default)]
    pub started_at: String,
}

/// Why an episode ended.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Success,
    StepBudget,
    AttemptBudget,
    WallClock,
    AgentEnded,
    ModelCallBudget,
    ModelError,
    /// A prompt could not be rendered (an edited or overridden template).
    PromptError,
    Cancelled,
    /// A bridge crashed, wrote a malformed line, missed its timeout or spoke another
    /// protocol version (the trace's last note says which, with its stderr tail).
    EnvError,
    /// A bridge ended the episode without the goal.
    EnvDone,
}

/// One line of a trace after the header.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Event {
    Header(Header),
    /// A planning attempt begins (1-based).
    Attempt {
        n: u32,
    },
    /// The environment was reset to the instance's initial state.
    Reset {
        attempt: u32,
    },
    /// One model call. `template` names the prompt file it was rendered from.
    Llm {
        phase: Phase,
        attempt: u32,
        template: String,
        request: Request,
        #[serde(default)]
        response: Option<Response>,
        #[serde(default)]
        error: Option<String>,
    },
    /// One interaction step (counts against the budget).
    Action {
        phase: Phase,
        attempt: u32,
        step: u32,
        action: String,
        observation: String,
        ok: bool,
        goal_reached: bool,
    },
    /// A meta-action handled by the runner (`think: ...`, `End`); not a step.
    Meta {
        phase: Phase,
        attempt: u32,
        action: String,
        observation: String,
    },
    /// Something the agent derived: a parsed plan, insights, a parse failure, a sandbox error.
    Note {
        phase: Phase,
        attempt: u32,
        kind: NoteKind,
        text: String,
    },
    /// What an ideal observer knows after a step.
    Belief {
        step: u32,
        hypotheses: usize,
        entropy_bits: f64,
        bits_learned: f64,
    },
    /// The last line.
    Summary(Summary),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoteKind {
    /// The model's reasoning text.
    Reasoning,
    /// A seeking step's goal.
    StepGoal,
    /// A parsed plan (one action per line).
    Plan,
    /// Extracted insights.
    Insights,
    /// Model output that did not parse; the text is the raw output.
    ParseError,
    /// Generated code.
    Code,
    /// A sandbox or assertion error from generated code.
    CodeError,
    /// A model call that failed after retries.
    ModelError,
    /// A prompt that could not be rendered; the text is the error.
    PromptError,
    /// A bridge that failed; the text is the error with the tail of its stderr.
    EnvError,
    /// A bridged task's state for the playground (goal, drawing, admissible actions, hidden
    /// truth), as JSON; no agent reads it.
    EnvState,
    /// Anything else worth showing.
    Info,
}

impl NoteKind {
    /// What a person reads before the note's text, in transcripts and the playground.
    pub fn label(self) -> &'static str {
        match self {
            NoteKind::Reasoning => "reasoning",
            NoteKind::StepGoal => "step goal",
            NoteKind::Plan => "plan",
            NoteKind::Insights => "insights",
            NoteKind::ParseError => "unparseable answer",
            NoteKind::Code => "code",
            NoteKind::CodeError => "code error",
            NoteKind::ModelError => "model error",
            NoteKind::PromptError => "prompt error",
            NoteKind::EnvError => "environment error",
            NoteKind::EnvState => "environment state",
            NoteKind::Info => "note",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub success: bool,
    pub steps: u32,
    pub attempts: u32,
    pub llm_calls: u32,
    pub tokens_in: u64,
    pub tokens_out: u64,
    /// The token counts include estimates: a server reported no usage for some call.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub tokens_estimated: bool,
    pub wall_ms: u64,
    pub stop: StopReason,
    #[serde(default)]
    pub cost_usd: Option<f64>,
    /// Information gained per step, in bits, by the ideal observer's measure.
    #[serde(default)]
    pub bits_per_step: Option<f64>,
    /// For failures: `information-seeking` or `downstream` (see the ideal observer).
    #[serde(default)]
    pub failure: Option<String>,
    /// For successes: where the goal first held (`seek` or `task`); `null` otherwise.
    #[serde(default)]
    pub success_phase: Option<SuccessPhase>,
}

#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("cannot write trace {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot read trace {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("trace {path}, line {line}: {detail}")]
    Corrupt {
        path: PathBuf,
        line: usize,
        detail: String,
    },
}

/// Appends events to a JSONL file, flushing each line.
#[derive(Debug)]
pub struct TraceWriter {
    path: PathBuf,
    file: File,
}

impl TraceWriter {
    pub fn create(path: &Path) -> Result<Self, TraceError> {
        let err = |source| TraceError::Write {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        let file = File::create(path).map_err(err)?;
        Ok(TraceWriter {
            path: path.to_path_buf(),
            file,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn write(&mut self, event: &Event) -> Result<(), TraceError> {
        let err = |source| TraceError::Write {
            path: self.path.clone(),
            source,
        };
        let mut line = serde_json::to_string(event).map_err(|e| err(std::io::Error::other(e)))?;
        line.push('\n');
        self.file.write_all(line.as_bytes()).map_err(err)?;
        self.file.flush().map_err(err)
    }
}

/// Reads every event of a trace. A trace still being written may end in a partial line: that
/// last line is ignored; a bad line elsewhere is an error naming it.
pub fn read(path: &Path) -> Result<Vec<Event>, TraceError> {
    let file = File::open(path).map_err(|source| TraceError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let lines: Vec<String> = BufReader::new(file)
        .lines()
        .collect::<Result<_, _>>()
        .map_err(|source| TraceError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    let last = lines.len();
    let mut events = Vec::with_capacity(last);
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Event>(line) {
            Ok(e) => events.push(e),
            Err(_) if i + 1 == last && !line.ends_with('}') => break,
            Err(e) => {
                return Err(TraceError::Corrupt {
                    path: path.to_path_buf(),
                    line: i + 1,
                    detail: e.to_string(),
                });
            }
        }
    }
    if !matches!(events.first(), Some(Event::Header(_))) {
        return Err(TraceError::Corrupt {
            path: path.to_path_buf(),
            line: 1,
            detail: "the first line is not a trace header".to_string(),
        });
    }
    Ok(events)
}
