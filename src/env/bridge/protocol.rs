//! The bridge protocol's messages: one JSON object per line each way, a request from this
//! program and the bridge's answer to it.

use serde::{Deserialize, Serialize};

/// The protocol version this program speaks; a bridge answering `hello` with another one is
/// refused.
pub const PROTOCOL: u32 = 1;

/// A request to the bridge.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Request<'a> {
    Hello {
        protocol: u32,
    },
    Reset {
        task: &'a str,
        instance: usize,
        seed: u64,
    },
    Step {
        action: &'a str,
    },
    Close,
}

/// One task a bridge offers, as its `hello` answer lists it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TaskDecl {
    pub name: String,
    /// Instances `0..instances`.
    pub instances: usize,
    /// Whether the task hides something from the agent (its perturbed variant).
    #[serde(default)]
    pub perturbed: bool,
    /// Worked examples for the agents that are shown some (ReAct, ICL, AdaPlanner).
    #[serde(default)]
    pub examples: Option<String>,
    /// Every action the task ever accepts, when that set is fixed: structured output then
    /// constrains each planned action to one of them.
    #[serde(default)]
    pub actions: Option<Vec<String>>,
}

/// The answer to `hello`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Hello {
    pub protocol: u32,
    pub tasks: Vec<TaskDecl>,
}

/// The answer to `reset`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Reset {
    pub domain: String,
    pub goal: String,
    pub observation: String,
    /// The actions that make sense now (for completion and solvers).
    #[serde(default)]
    pub actions: Option<Vec<String>>,
    /// Text for the playground's Environment pane.
    #[serde(default)]
    pub view: Option<String>,
    /// The hidden truth, shown by the playground's reveal key.
    #[serde(default)]
    pub truth: Option<String>,
}

/// The answer to `step`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Step {
    pub observation: String,
    #[serde(default = "yes")]
    pub ok: bool,
    #[serde(default)]
    pub goal_reached: bool,
    /// The environment ended the episode (a lost game); the goal does not hold.
    #[serde(default)]
    pub done: bool,
    #[serde(default)]
    pub actions: Option<Vec<String>>,
    #[serde(default)]
    pub view: Option<String>,
}

fn yes() -> bool {
    true
}

/// An answer that may instead be the bridge's refusal (`{"error": "..."}`).
#[derive(Deserialize)]
#[serde(untagged)]
pub(crate) enum Answer<T> {
    Refused { error: String },
    Ok(T),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_one_line_objects_named_by_op() {
        let r = serde_json::to_string(&Request::Step { action: "go north" }).unwrap();
        assert_eq!(r, r#"{"op":"step","action":"go north"}"#);
        let r = serde_json::to_string(&Request::Close).unwrap();
        assert_eq!(r, r#"{"op":"close"}"#);
    }

    #[test]
    fn step_defaults_and_refusals() {
        let s: Answer<Step> = serde_json::from_str(r#"{"observation":"hi"}"#).unwrap();
        let Answer::Ok(s) = s else { panic!() };
        assert!(s.ok && !s.goal_reached && !s.done);
        let r: Answer<Step> = serde_json::from_str(r#"{"error":"no such task"}"#).unwrap();
        assert!(matches!(r, Answer::Refused { error } if error == "no such task"));
    }
}
