//! The models a server offers its sessions: only those named at start, each built once and
//! shared by every session (one copy of the embedded model's weights), with one queue in
//! front of them. The queue is first-come first-served and every episode waits for its call
//! before asking again, so sessions take turns.

use crate::llm::{Llm, LlmError, Request, Response, TokenSink};
use async_trait::async_trait;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use tokio::sync::Semaphore;

/// The offered models, built on first use.
pub struct SharedModels {
    offered: Vec<String>,
    built: Mutex<HashMap<String, Arc<dyn Llm>>>,
    queue: Arc<Semaphore>,
}

impl std::fmt::Debug for SharedModels {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SharedModels")
            .field("offered", &self.offered)
            .finish_non_exhaustive()
    }
}

/// A shared model behind the server's queue.
struct Queued {
    inner: Arc<dyn Llm>,
    queue: Arc<Semaphore>,
}

#[async_trait]
impl Llm for Queued {
    fn name(&self) -> String {
        self.inner.name()
    }

    async fn complete(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError> {
        // Tokio's semaphore hands out permits in the order they were asked for. The permit is
        // only dropped with the call (a cancelled call leaves the queue too); the semaphore is
        // never closed, so the error arm is unreachable in practice and falls back to calling.
        let _turn = self.queue.acquire().await.ok();
        self.inner.complete(request, sink).await
    }
}

impl SharedModels {
    /// The models named in `offered` (`none` and `human` are always there).
    pub fn new(offered: Vec<String>) -> Self {
        SharedModels {
            offered,
            built: Mutex::new(HashMap::new()),
            queue: Arc::new(Semaphore::new(1)),
        }
    }

    /// A model spec a session may pick.
    pub fn offers(&self, spec: &str) -> bool {
        matches!(spec, "none" | "human") || self.offered.iter().any(|o| o == spec)
    }

    pub fn offered(&self) -> &[String] {
        &self.offered
    }

    /// The shared backend of `spec`; built here the first time (on a blocking thread: the
    /// session's episode task calls this off its UI).
    pub fn get(&self, spec: &str) -> Result<Option<Arc<dyn Llm>>, String> {
        if !self.offered.iter().any(|o| o == spec) {
            return Err(format!(
                "the model {spec} is not offered by this server (it offers: none, human{})",
                self.offered
                    .iter()
                    .map(|o| format!(", {o}"))
                    .collect::<String>()
            ));
        }
        let mut built = self
            .built
            .lock()
            .map_err(|_| "the model store is broken: a build panicked".to_string())?;
        if let Some(m) = built.get(spec) {
            return Ok(Some(m.clone()));
        }
        let opts = crate::llm::options::ModelOptions {
            model: Some(spec.to_string()),
            ..Default::default()
        };
        let (llm, _notices) = opts.build_with_notices().map_err(|e| format!("{e:#}"))?;
        let shared: Arc<dyn Llm> = Arc::new(Queued {
            inner: llm,
            queue: self.queue.clone(),
        });
        built.insert(spec.to_string(), shared.clone());
        Ok(Some(shared))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_offered_models_are_built() {
        let m = SharedModels::new(vec!["local".into()]);
        assert!(m.offers("none") && m.offers("human") && m.offers("local"));
        assert!(!m.offers("openai:gpt-4o"));
        let e = m.get("openai:gpt-4o").err().unwrap_or_default();
        assert!(e.contains("not offered"), "{e}");
    }
}
