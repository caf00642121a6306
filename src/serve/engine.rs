//! The models a server offers its sessions: only those named at start, each built once and
//! shared by every session (one copy of the embedded model's weights). The embedded model
//! decodes concurrent calls together on its own thread, so its calls go straight in; every
//! other model (a provider over HTTP) has a first-come first-served queue of its own, one call
//! at a time, so a class cannot stampede a provider.

use crate::llm::spec::ModelSpec;
use crate::llm::{Llm, LlmError, Request, Response, TokenSink};
use crate::store::cache::CacheMode;
use async_trait::async_trait;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use tokio::sync::Semaphore;

/// The offered models, built on first use.
pub struct SharedModels {
    offered: Vec<String>,
    built: Mutex<HashMap<String, Arc<dyn Llm>>>,
}

impl std::fmt::Debug for SharedModels {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SharedModels")
            .field("offered", &self.offered)
            .finish_non_exhaustive()
    }
}

/// A shared model behind its queue.
struct Queued {
    inner: Arc<dyn Llm>,
    queue: Semaphore,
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
        // Tokio's semaphore hands out permits in the order they were asked for, and an
        // episode waits for its call before asking again, so sessions take turns. The permit
        // is dropped with the call (a cancelled call leaves the queue too). The semaphore is
        // never closed, so the error arm cannot happen; it would fall back to calling.
        let _turn = self.queue.acquire().await.ok();
        self.inner.complete(request, sink).await
    }
}

/// Whether calls to `spec` may run at once: the embedded engine batches them itself.
pub fn batches_itself(spec: &str) -> bool {
    matches!(ModelSpec::parse(spec), Ok(ModelSpec::Local))
}

impl SharedModels {
    /// The models named in `offered` (`none` and `human` are always there).
    pub fn new(offered: Vec<String>) -> Self {
        SharedModels {
            offered,
            built: Mutex::new(HashMap::new()),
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
    /// session's episode task calls this off its UI). No response cache is put in front: a
    /// remote session writes no file on the server.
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
            cache: CacheMode::Off,
            ..Default::default()
        };
        let (llm, _notices) = opts.build_with_notices().map_err(|e| format!("{e:#}"))?;
        let shared: Arc<dyn Llm> = if batches_itself(spec) {
            llm
        } else {
            Arc::new(Queued {
                inner: llm,
                queue: Semaphore::new(1),
            })
        };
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

    #[test]
    fn only_the_embedded_engine_skips_the_queue() {
        assert!(batches_itself("local"));
        assert!(!batches_itself("openai:gpt-4o"));
        assert!(!batches_itself("ollama:qwen3"));
        assert!(!batches_itself("scripted:answers.json"));
    }
}
