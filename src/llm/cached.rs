//! `CachedLlm`: any backend behind the SQLite response cache, so reruns are free and exact.
//! A cache that fails is reported as a warning on the answer, never as a failed call.

use super::{Llm, LlmError, Request, Response, TokenSink};
use crate::store::cache::{CacheMode, ResponseCache, cache_key};
use async_trait::async_trait;
use std::sync::Arc;

pub struct CachedLlm {
    inner: Arc<dyn Llm>,
    cache: Arc<ResponseCache>,
    mode: CacheMode,
}

impl CachedLlm {
    pub fn new(inner: Arc<dyn Llm>, cache: Arc<ResponseCache>, mode: CacheMode) -> Self {
        CachedLlm { inner, cache, mode }
    }
}

#[async_trait]
impl Llm for CachedLlm {
    fn name(&self) -> String {
        self.inner.name()
    }

    async fn complete(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError> {
        let backend = self.inner.name();
        let key = cache_key(&backend, request);
        let mut warnings = Vec::new();
        if self.mode.reads() {
            let (cache, k) = (self.cache.clone(), key.clone());
            match tokio::task::spawn_blocking(move || cache.get(&k)).await {
                Ok(Ok(Some(r))) => {
                    if let Some(s) = sink {
                        let _ = s.send(r.text.clone());
                    }
                    return Ok(r);
                }
                Ok(Ok(None)) => {}
                Ok(Err(e)) => warnings.push(format!("cache lookup failed: {e}")),
                Err(e) => warnings.push(format!("cache lookup failed: {e}")),
            }
        }
        let mut r = self.inner.complete(request, sink).await?;
        if self.mode.writes() {
            let (cache, req, resp) = (self.cache.clone(), request.clone(), r.clone());
            let stored =
                tokio::task::spawn_blocking(move || cache.put(&key, &backend, &req, &resp)).await;
            match stored {
                Ok(Ok(())) => {}
                Ok(Err(e)) => warnings.push(format!("cache store failed: {e}")),
                Err(e) => warnings.push(format!("cache store failed: {e}")),
            }
        }
        r.warnings.extend(warnings);
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::llm::scripted::ScriptedLlm;

    async fn run(mode: CacheMode, cache: &Arc<ResponseCache>, answers: &[&str]) -> Vec<Response> {
        let inner = Arc::new(ScriptedLlm::new(answers.iter().copied()));
        let llm = CachedLlm::new(inner, cache.clone(), mode);
        let mut out = Vec::new();
        for _ in answers {
            out.push(llm.complete(&Request::user("same"), None).await.unwrap());
        }
        out
    }

    #[tokio::test]
    async fn modes_decide_lookup_and_store() {
        let dir = tempfile::tempdir().unwrap();
        let cache = Arc::new(ResponseCache::open(&dir.path().join("c.sqlite")).unwrap());
        // off: always the model, nothing stored.
        let r = run(CacheMode::Off, &cache, &["a", "b"]).await;
        assert_eq!((r[1].text.as_str(), r[1].cached), ("b", false));
        assert_eq!(cache.len().unwrap(), 0);
        // read on an empty cache: the model, nothing stored.
        let r = run(CacheMode::Read, &cache, &["c"]).await;
        assert!(!r[0].cached);
        assert_eq!(cache.len().unwrap(), 0);
        // write: the model every time, the last answer stored.
        let r = run(CacheMode::Write, &cache, &["d", "e"]).await;
        assert_eq!((r[1].text.as_str(), r[1].cached), ("e", false));
        assert_eq!(cache.len().unwrap(), 1);
        // rw: a hit, the model is not asked.
        let r = run(CacheMode::ReadWrite, &cache, &["never"]).await;
        assert_eq!((r[0].text.as_str(), r[0].cached), ("e", true));
        // rw on a new request: miss, then hit.
        let inner = Arc::new(ScriptedLlm::new(["f", "unused"]));
        let llm = CachedLlm::new(inner.clone(), cache.clone(), CacheMode::ReadWrite);
        let q = Request::user("other");
        assert!(!llm.complete(&q, None).await.unwrap().cached);
        let hit = llm.complete(&q, None).await.unwrap();
        assert_eq!((hit.text.as_str(), hit.cached), ("f", true));
        assert_eq!(inner.requests().len(), 1);
    }
}
