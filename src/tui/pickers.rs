//! The pickers for task, instance, agent and model, and the search for models that are
//! configured or reachable (run off the UI thread; its answer arrives as an event).

use super::event::ModelEntry;
use crate::agent::AgentKind;
use crate::env::{INSTANCES, TaskId};
use std::time::Duration;

/// What a picker chooses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PickerKind {
    Task,
    Instance,
    Agent,
    Model,
}

impl PickerKind {
    pub fn title(self) -> &'static str {
        match self {
            PickerKind::Task => "Task",
            PickerKind::Instance => "Instance",
            PickerKind::Agent => "Agent",
            PickerKind::Model => "Model",
        }
    }
}

/// One list on screen.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Picker {
    pub kind: PickerKind,
    /// (value, description)
    pub items: Vec<(String, String)>,
    pub selected: usize,
}

impl Picker {
    pub fn tasks(current: TaskId) -> Self {
        // The built-in configurations, and the bridged task being played.
        let mut tasks = TaskId::ALL.to_vec();
        if current.bridged().is_some() {
            tasks.push(current);
        }
        let items: Vec<(String, String)> = tasks
            .iter()
            .map(|t| {
                let what = if t.is_perturbed() {
                    "something is hidden"
                } else {
                    "fully described"
                };
                (t.as_str().to_string(), what.to_string())
            })
            .collect();
        let selected = tasks.iter().position(|t| *t == current).unwrap_or(0);
        Picker {
            kind: PickerKind::Task,
            items,
            selected,
        }
    }

    pub fn instances(current: usize) -> Self {
        Picker {
            kind: PickerKind::Instance,
            items: (0..INSTANCES)
                .map(|i| (i.to_string(), String::new()))
                .collect(),
            selected: current.min(INSTANCES - 1),
        }
    }

    pub fn agents(current: AgentKind, model: &str) -> Self {
        let items = AgentKind::ALL
            .iter()
            .map(|a| {
                let note = if a.needs_model() && model == "none" {
                    " (needs a model: M)"
                } else {
                    ""
                };
                (a.as_str().to_string(), format!("{}{note}", a.describe()))
            })
            .collect();
        let selected = AgentKind::ALL
            .iter()
            .position(|a| *a == current)
            .unwrap_or(0);
        Picker {
            kind: PickerKind::Agent,
            items,
            selected,
        }
    }

    pub fn models(entries: &[ModelEntry], current: &str) -> Self {
        let mut items: Vec<(String, String)> = entries
            .iter()
            .map(|e| (e.spec.clone(), e.detail.clone()))
            .collect();
        if !items.iter().any(|(s, _)| s == current) {
            items.insert(0, (current.to_string(), "as given".to_string()));
        }
        let selected = items.iter().position(|(s, _)| s == current).unwrap_or(0);
        Picker {
            kind: PickerKind::Model,
            items,
            selected,
        }
    }

    pub fn up(&mut self) {
        self.selected = self.selected.saturating_sub(1);
    }

    pub fn down(&mut self) {
        if self.selected + 1 < self.items.len() {
            self.selected += 1;
        }
    }

    pub fn value(&self) -> Option<&str> {
        self.items.get(self.selected).map(|(v, _)| v.as_str())
    }
}

/// The two model rows every picker has, local or remote: no model, and a person answering.
pub fn always_models() -> Vec<ModelEntry> {
    vec![
        ModelEntry {
            spec: "none".to_string(),
            detail: "no model (bayes, human and scripted agents)".to_string(),
        },
        ModelEntry {
            spec: "human".to_string(),
            detail: "you answer each prompt in place of the model".to_string(),
        },
    ]
}

/// The models that need no search: always there, or configured by a key in the environment.
pub fn configured_models(env: &dyn Fn(&str) -> Option<String>) -> Vec<ModelEntry> {
    let mut out = always_models();
    out.push(ModelEntry {
        spec: "local".to_string(),
        detail: "the embedded model (no network)".to_string(),
    });
    if env("OPENAI_API_KEY").is_some_and(|k| !k.is_empty()) {
        out.push(ModelEntry {
            spec: "openai:gpt-4o-mini".to_string(),
            detail: "OPENAI_API_KEY is set".to_string(),
        });
        out.push(ModelEntry {
            spec: "openai:gpt-4o".to_string(),
            detail: "OPENAI_API_KEY is set".to_string(),
        });
    }
    if env("GEMINI_API_KEY").is_some_and(|k| !k.is_empty()) {
        out.push(ModelEntry {
            spec: "gemini:gemini-2.0-flash".to_string(),
            detail: "GEMINI_API_KEY is set".to_string(),
        });
    }
    out
}

/// The models an Ollama server lists, or nothing when it does not answer within a second.
pub async fn ollama_models(host: &str) -> Vec<ModelEntry> {
    let url = format!("{}/api/tags", host.trim_end_matches('/'));
    let Ok(client) = reqwest::Client::builder()
        .timeout(Duration::from_secs(1))
        .build()
    else {
        return Vec::new();
    };
    let Ok(resp) = client.get(&url).send().await else {
        return Vec::new();
    };
    let Ok(body) = resp.json::<serde_json::Value>().await else {
        return Vec::new();
    };
    body.get("models")
        .and_then(|m| m.as_array())
        .map(|models| {
            models
                .iter()
                .filter_map(|m| m.get("name").and_then(|n| n.as_str()))
                .map(|n| ModelEntry {
                    spec: format!("ollama:{n}"),
                    detail: format!("served by Ollama at {host}"),
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The Ollama address from `OLLAMA_HOST` (`host:port` or a URL), or the default.
pub fn ollama_host(env: &dyn Fn(&str) -> Option<String>) -> String {
    match env("OLLAMA_HOST").filter(|h| !h.is_empty()) {
        Some(h) if h.contains("://") => h,
        Some(h) => format!("http://{h}"),
        None => "http://localhost:11434".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configured_models_follow_keys() {
        let none = configured_models(&|_| None);
        assert!(none.iter().all(|m| !m.spec.starts_with("openai")));
        let with = configured_models(&|k| (k == "OPENAI_API_KEY").then(|| "sk".to_string()));
        assert!(with.iter().any(|m| m.spec.starts_with("openai:")));
    }

    #[test]
    fn pickers_start_on_the_current_value_and_stay_in_range() {
        let mut p = Picker::tasks(TaskId::NavBasic);
        assert_eq!(p.value(), Some("nav/basic"));
        for _ in 0..20 {
            p.down();
        }
        assert_eq!(p.value(), Some("stack-multiple/perturbed"));
        let mut p = Picker::instances(3);
        p.up();
        assert_eq!(p.value(), Some("2"));
        let p = Picker::models(&[], "ollama:x");
        assert_eq!(p.value(), Some("ollama:x"));
    }

    #[test]
    fn ollama_host_takes_host_port_or_url() {
        assert_eq!(ollama_host(&|_| None), "http://localhost:11434");
        assert_eq!(ollama_host(&|_| Some("h:1".to_string())), "http://h:1");
    }
}
