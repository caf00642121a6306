//! `CachedLlm`: any backend behind the SQLite response cache, so reruns are free and exact.
//! A call of an episode is found again only as the same call of the same episode (the request's
//! scope is part of the key); a lone request by its content. A cache that fails is reported as
//! a warning on the answer, never as a failed call.

use super::{Llm, LlmError, Request, Response, TokenSink};
use crate::store::cache::{CacheError, CacheMode, Entry, ResponseCache};
use async_trait::async_trait;
use serde_json::Value;
use sha2::{Digest, Sha256};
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

/// The stored answer to `request` sent to `backend`, marked `cached`.
fn lookup(
    cache: &ResponseCache,
    backend: &str,
    request: &Request,
) -> Result<Option<Response>, CacheError> {
    let key = cache_key(backend, request);
    let Some(text) = cache.get(&key, request.scope.is_none())? else {
        return Ok(None);
    };
    let mut r: Response = serde_json::from_str(&text).map_err(|e| CacheError::Corrupt {
        path: cache.path().to_path_buf(),
        key,
        detail: e.to_string(),
    })?;
    r.cached = true;
    Ok(Some(r))
}

/// Stores the answer to `request` sent to `backend`, under the call it belongs to.
fn store(
    cache: &ResponseCache,
    backend: &str,
    request: &Request,
    response: &Response,
) -> Result<(), CacheError> {
    let key = cache_key(backend, request);
    let stored = Response {
        cached: false,
        ..response.clone()
    };
    let corrupt = |e: serde_json::Error| CacheError::Corrupt {
        path: cache.path().to_path_buf(),
        key: key.clone(),
        detail: e.to_string(),
    };
    let request_json = serde_json::to_string(request).map_err(corrupt)?;
    let response_json = serde_json::to_string(&stored).map_err(corrupt)?;
    cache.put(&Entry {
        key: &key,
        backend,
        call: request
            .scope
            .as_ref()
            .map(|s| (s.episode.as_str(), s.index)),
        request: &request_json,
        response: &response_json,
    })
}

/// The cache key: hex SHA-256 of the backend spec (which names provider, endpoint and model),
/// the canonical JSON of the request (every message and option) and, for a call of an episode,
/// the episode's identity and the call's index. A request without a scope has the key earlier
/// versions gave every request.
pub fn cache_key(backend: &str, request: &Request) -> String {
    let value = serde_json::to_value(request).unwrap_or(Value::Null);
    let mut h = Sha256::new();
    h.update(backend.as_bytes());
    h.update(b"\n");
    h.update(canonical_json(&value).as_bytes());
    if let Some(scope) = &request.scope {
        // Canonical JSON holds no raw line break, so these fields cannot run into it.
        h.update(b"\nepisode\n");
        h.update(scope.episode.as_bytes());
        h.update(b"\ncall\n");
        h.update(scope.index.to_string().as_bytes());
    }
    hex::encode(h.finalize())
}

/// JSON with object keys sorted at every level and no whitespace, so equal values always
/// give equal text whatever the map order.
pub fn canonical_json(v: &Value) -> String {
    let mut out = String::new();
    write_canonical(v, &mut out);
    out
}

fn write_canonical(v: &Value, out: &mut String) {
    match v {
        Value::Object(m) => {
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String((*k).clone()).to_string());
                out.push(':');
                write_canonical(&m[k.as_str()], out);
            }
            out.push('}');
        }
        Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_canonical(x, out);
            }
            out.push(']');
        }
        other => out.push_str(&other.to_string()),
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
            match tokio::task::spawn_blocking(move || lookup(&cache, &b, &req)).await {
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
                tokio::task::spawn_blocking(move || store(&cache, &backend, &req, &resp)).await;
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

    fn scoped(text: &str, episode: &str, index: u32) -> Request {
        Request {
            scope: Some(crate::llm::CallScope {
                episode: episode.into(),
                index,
            }),
            ..Request::user(text)
        }
    }

    #[test]
    fn keys_follow_every_option_and_the_scope_and_ignore_map_order() {
        use serde_json::json;
        let a = Request::user("q");
        let b = Request {
            temperature: Some(0.0),
            ..Request::user("q")
        };
        assert_ne!(cache_key("m", &a), cache_key("m", &b));
        assert_ne!(cache_key("m", &a), cache_key("n", &a));
        assert_eq!(cache_key("m", &a), cache_key("m", &a.clone()));
        // A lone request keeps the key of earlier versions: backend, line break, request.
        let old = hex::encode(Sha256::digest(
            b"m\n{\"messages\":[{\"content\":\"q\",\"role\":\"user\"}]}",
        ));
        assert_eq!(cache_key("m", &a), old);
        // The scope is part of the key: episode and index each.
        let keys = [
            cache_key("m", &a),
            cache_key("m", &scoped("q", "e1", 0)),
            cache_key("m", &scoped("q", "e1", 1)),
            cache_key("m", &scoped("q", "e2", 0)),
        ];
        let distinct: std::collections::HashSet<&String> = keys.iter().collect();
        assert_eq!(distinct.len(), 4, "{keys:?}");
        assert_eq!(keys[1], cache_key("m", &scoped("q", "e1", 0)));
        assert_eq!(
            canonical_json(&json!({"b": 1, "a": {"d": [1, {"z": 0, "y": 1}], "c": null}})),
            r#"{"a":{"c":null,"d":[1,{"y":1,"z":0}]},"b":1}"#
        );
    }

    #[test]
    fn a_stored_answer_comes_back_marked_cached_under_its_call_only() {
        let dir = tempfile::tempdir().unwrap();
        let cache = ResponseCache::open(&dir.path().join("c.sqlite")).unwrap();
        let req = scoped("q", "e", 3);
        let answer = Response {
            text: "a".into(),
            ..Response::default()
        };
        assert_eq!(lookup(&cache, "m", &req).unwrap(), None);
        store(&cache, "m", &req, &answer).unwrap();
        let got = lookup(&cache, "m", &req).unwrap().unwrap();
        assert_eq!((got.text.as_str(), got.cached), ("a", true));
        assert_eq!(lookup(&cache, "m", &req.unscoped()).unwrap(), None);
        assert_eq!(lookup(&cache, "m", &scoped("q", "e", 4)).unwrap(), None);
    }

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
            let key = cache_key("scripted", &Request::user("same"));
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
