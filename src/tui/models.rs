//! From the model picker's choice to a backend. The playground builds `none` and `human`
//! itself and hands every other spec to the shared model options (`from_spec`, behind the
//! response cache). Called on the episode's task, never on the UI thread.

use super::event::AppEvent;
use super::human_llm::HumanLlm;
use crate::llm::Llm;
use std::sync::Arc;
use tokio::sync::mpsc::{Receiver, UnboundedSender};

/// The backend for `spec`, `None` for `none`; an error says why it cannot be built. Specs
/// other than `none` and `human` come from `source` when one is given (a server's shared
/// models).
pub fn build(
    spec: &str,
    run: u64,
    ui: &UnboundedSender<AppEvent>,
    answers: Option<Receiver<String>>,
    source: Option<&super::session::ModelSource>,
) -> Result<Option<Arc<dyn Llm>>, String> {
    let spec = spec.trim();
    if spec.is_empty() || spec == "none" {
        return Ok(None);
    }
    if spec == "human" {
        let answers = answers.ok_or("no answer channel for the human model")?;
        return Ok(Some(Arc::new(HumanLlm::new(run, ui.clone(), answers))));
    }
    if let Some(source) = source {
        return source(spec);
    }
    let opts = crate::llm::options::ModelOptions {
        model: Some(spec.to_string()),
        ..Default::default()
    };
    // Printing would tear the screen; the command-line tools show the cache's notices.
    opts.build_with_notices()
        .map(|(llm, _notices)| Some(llm))
        .map_err(|e| format!("{e:#}"))
}
