//! `CachedLlm`: any backend behind the SQLite response cache, so reruns are free and exact.
//! A call of an episode is found again only as the same call of the same episode (the request's
//! scope is part of the key); a lone request by its content. A cache that fails is reported as
//! a warning on the answer, never as a failed call.

use super::{Llm, LlmError, Request, Response, TokenSink};
use crate::store::cache::{CacheMode, ResponseCache};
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
        let mut warnings = Vec::new();
        if self.mode.reads() {
            let (cache, b, req) = (self.cache.clone(), backend.clone(), request.clone());
            match tokio::task::spawn_blocking(move || cache.get(&b, &req)).await {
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
                tokio::task::spawn_blocking(move || cache.put(&backend, &req, &resp)).await;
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

    fn call(episode: &str, index: u32) -> Request {
        Request {
            scope: Some(crate::llm::CallScope {
                episode: episode.into(),
                index,
            }),
            ..Request::user("same")
        }
    }

    #[tokio::test]
    async fn identical_prompts_of_one_episode_are_separate_calls_and_a_rerun_replays_them() {
        let dir = tempfile::tempdir().unwrap();
        let cache = Arc::new(ResponseCache::open(&dir.path().join("c.sqlite")).unwrap());
        let inner = Arc::new(ScriptedLlm::new(["a0", "a1", "a2", "b0"]));
        let llm = CachedLlm::new(inner.clone(), cache.clone(), CacheMode::ReadWrite);
        let mut first = Vec::new();
        for i in 0..3 {
            let r = llm.complete(&call("ep", i), None).await.unwrap();
            first.push((r.text, r.cached));
        }
        assert_eq!(
            first,
            [
                ("a0".into(), false),
                ("a1".into(), false),
                ("a2".into(), false)
            ]
        );
        assert_eq!(inner.requests().len(), 3, "every call reached the model");
        // The same episode again: every call from the cache, in order, none to the model.
        for i in 0..3 {
            let r = llm.complete(&call("ep", i), None).await.unwrap();
            assert_eq!((r.text, r.cached), (format!("a{i}"), true));
        }
        assert_eq!(inner.requests().len(), 3);
        // Another episode with the same prompt misses.
        let r = llm.complete(&call("other", 0), None).await.unwrap();
        assert_eq!((r.text.as_str(), r.cached), ("b0", false));
        assert_eq!(cache.len().unwrap(), 4);
    }

    #[tokio::test]
    async fn the_defaults_wrapper_passes_the_scope_to_the_cache() {
        use crate::llm::defaults::{RequestDefaults, WithDefaults};
        let dir = tempfile::tempdir().unwrap();
        let cache = Arc::new(ResponseCache::open(&dir.path().join("c.sqlite")).unwrap());
        let inner = Arc::new(ScriptedLlm::new(["x", "y"]));
        let cached = Arc::new(CachedLlm::new(inner.clone(), cache, CacheMode::ReadWrite));
        let defaults = RequestDefaults {
            seed: Some(7),
            ..RequestDefaults::default()
        };
        let llm = WithDefaults::new(cached, defaults);
        assert_eq!(llm.complete(&call("ep", 0), None).await.unwrap().text, "x");
        assert_eq!(llm.complete(&call("ep", 1), None).await.unwrap().text, "y");
        let again = llm.complete(&call("ep", 1), None).await.unwrap();
        assert_eq!((again.text.as_str(), again.cached), ("y", true));
        assert_eq!(inner.requests()[1].scope, call("ep", 1).scope);
        assert_eq!(inner.requests()[1].seed, Some(7));
    }

    #[tokio::test]
    async fn an_old_cache_file_answers_lone_requests_and_no_episode_call() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old.sqlite");
        {
            // The table earlier versions wrote, with an answer to the lone request "same".
            let conn = rusqlite::Connection::open(&path).unwrap();
            conn.execute_batch(
                "CREATE TABLE llm_cache (key TEXT PRIMARY KEY, backend TEXT NOT NULL,
                    request TEXT NOT NULL, response TEXT NOT NULL, created_unix INTEGER NOT NULL)",
            )
            .unwrap();
            let key = crate::store::cache::cache_key("scripted", &Request::user("same"));
            conn.execute(
                "INSERT INTO llm_cache VALUES (?1, 'scripted', '{}', ?2, 0)",
                [
                    key,
                    r#"{"text":"old","usage":{"tokens_in":1,"tokens_out":1},"latency_ms":3}"#
                        .to_string(),
                ],
            )
            .unwrap();
        }
        let cache = Arc::new(ResponseCache::open(&path).unwrap());
        assert!(
            cache
                .notice()
                .is_some_and(|n| n.contains("earlier version"))
        );
        let inner = Arc::new(ScriptedLlm::new(["fresh"]));
        let llm = CachedLlm::new(inner.clone(), cache, CacheMode::ReadWrite);
        let r = llm.complete(&call("ep", 0), None).await.unwrap();
        assert_eq!((r.text.as_str(), r.cached), ("fresh", false));
        let r = llm.complete(&Request::user("same"), None).await.unwrap();
        assert_eq!((r.text.as_str(), r.cached), ("old", true));
        assert_eq!(inner.requests().len(), 1);
    }
}
