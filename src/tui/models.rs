//! From the model picker's choice to a backend. The one place that knows which specs the
//! playground can build itself (`none`, `human`, `scripted:FILE`) and which it hands on.

use super::event::AppEvent;
use super::human_llm::HumanLlm;
use crate::llm::Llm;
use crate::llm::scripted::ScriptedLlm;
use std::sync::Arc;
use tokio::sync::mpsc::{Receiver, UnboundedSender};

/// The backend for `spec`, `None` for `none`; an error says why it cannot be built.
pub fn build(
    spec: &str,
    run: u64,
    ui: &UnboundedSender<AppEvent>,
    answers: Option<Receiver<String>>,
) -> Result<Option<Arc<dyn Llm>>, String> {
    let spec = spec.trim();
    if spec.is_empty() || spec == "none" {
        return Ok(None);
    }
    if spec == "human" {
        let answers = answers.ok_or("no answer channel for the human model")?;
        return Ok(Some(Arc::new(HumanLlm::new(run, ui.clone(), answers))));
    }
    if let Some(path) = spec.strip_prefix("scripted:") {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read scripted answers {path}: {e}"))?;
        let answers: Vec<String> = serde_json::from_str(&text)
            .map_err(|e| format!("{path}: expected a JSON list of answer strings: {e}"))?;
        return Ok(Some(Arc::new(ScriptedLlm::new(answers))));
    }
    Err(format!(
        "no model configured: '{spec}' cannot be built in this build of the playground \
         (pick another with M)"
    ))
}
