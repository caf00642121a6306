//! The model-response cache: one self-contained SQLite table `llm_cache` keyed by a hash of
//! the backend and the canonical request, in WAL mode, safe for many tasks and processes.

use crate::llm::{Request, Response};
use rusqlite::{Connection, OptionalExtension, params};
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, SystemTime};

/// `--cache off|read|write|rw`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum CacheMode {
    /// Neither look up nor store.
    Off,
    /// Answer from the cache when possible; store nothing new.
    Read,
    /// Always ask the model; store its answers.
    Write,
    /// Look up, and store what was not found.
    #[default]
    #[value(name = "rw")]
    ReadWrite,
}

impl CacheMode {
    pub fn reads(self) -> bool {
        matches!(self, CacheMode::Read | CacheMode::ReadWrite)
    }
    pub fn writes(self) -> bool {
        matches!(self, CacheMode::Write | CacheMode::ReadWrite)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error("response cache {path}: {source}")]
    Sqlite {
        path: PathBuf,
        source: rusqlite::Error,
    },
    #[error("response cache {path}: cannot create its directory: {source}")]
    Dir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("response cache {path}: entry {key} is not a response: {detail}")]
    Corrupt {
        path: PathBuf,
        key: String,
        detail: String,
    },
    #[error("response cache {0}: the connection lock was poisoned by a panic")]
    Poisoned(PathBuf),
}

/// The cache file. One connection behind a mutex serves every task of this process; WAL and
/// a busy timeout let other processes share the file.
#[derive(Debug)]
pub struct ResponseCache {
    path: PathBuf,
    conn: Mutex<Connection>,
}

const SCHEMA: &str = "CREATE TABLE IF NOT EXISTS llm_cache (
    key TEXT PRIMARY KEY,
    backend TEXT NOT NULL,
    request TEXT NOT NULL,
    response TEXT NOT NULL,
    created_unix INTEGER NOT NULL
)";

impl ResponseCache {
    pub fn open(path: &Path) -> Result<Self, CacheError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| CacheError::Dir {
                path: path.to_path_buf(),
                source,
            })?;
        }
        let err = |source| CacheError::Sqlite {
            path: path.to_path_buf(),
            source,
        };
        let conn = Connection::open(path).map_err(err)?;
        conn.busy_timeout(Duration::from_secs(10)).map_err(err)?;
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(err)?;
        conn.pragma_update(None, "synchronous", "NORMAL")
            .map_err(err)?;
        conn.execute(SCHEMA, []).map_err(err)?;
        Ok(ResponseCache {
            path: path.to_path_buf(),
            conn: Mutex::new(conn),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn err(&self, source: rusqlite::Error) -> CacheError {
        CacheError::Sqlite {
            path: self.path.clone(),
            source,
        }
    }

    fn conn(&self) -> Result<std::sync::MutexGuard<'_, Connection>, CacheError> {
        self.conn
            .lock()
            .map_err(|_| CacheError::Poisoned(self.path.clone()))
    }

    /// The stored response for `key`, marked `cached`.
    pub fn get(&self, key: &str) -> Result<Option<Response>, CacheError> {
        let text: Option<String> = self
            .conn()?
            .query_row(
                "SELECT response FROM llm_cache WHERE key = ?1",
                [key],
                |row| row.get(0),
            )
            .optional()
            .map_err(|e| self.err(e))?;
        let Some(text) = text else { return Ok(None) };
        let mut r: Response = serde_json::from_str(&text).map_err(|e| CacheError::Corrupt {
            path: self.path.clone(),
            key: key.to_string(),
            detail: e.to_string(),
        })?;
        r.cached = true;
        Ok(Some(r))
    }

    /// Stores (or replaces) the response for `key`.
    pub fn put(
        &self,
        key: &str,
        backend: &str,
        request: &Request,
        response: &Response,
    ) -> Result<(), CacheError> {
        let stored = Response {
            cached: false,
            ..response.clone()
        };
        let corrupt = |e: serde_json::Error| CacheError::Corrupt {
            path: self.path.clone(),
            key: key.to_string(),
            detail: e.to_string(),
        };
        let request_json = serde_json::to_string(request).map_err(corrupt)?;
        let response_json = serde_json::to_string(&stored).map_err(corrupt)?;
        let now = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs() as i64);
        self.conn()?
            .execute(
                "INSERT OR REPLACE INTO llm_cache (key, backend, request, response, created_unix)
                 VALUES (?1, ?2, ?3, ?4, ?5)",
                params![key, backend, request_json, response_json, now],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    /// How many responses are stored.
    pub fn len(&self) -> Result<u64, CacheError> {
        self.conn()?
            .query_row("SELECT COUNT(*) FROM llm_cache", [], |row| {
                row.get::<_, i64>(0)
            })
            .map(|n| n as u64)
            .map_err(|e| self.err(e))
    }

    pub fn is_empty(&self) -> Result<bool, CacheError> {
        self.len().map(|n| n == 0)
    }
}

/// The cache key: hex SHA-256 of the backend spec (which names provider, endpoint and model)
/// and the canonical JSON of the request (every message and option).
pub fn cache_key(backend: &str, request: &Request) -> String {
    let value = serde_json::to_value(request).unwrap_or(Value::Null);
    let mut h = Sha256::new();
    h.update(backend.as_bytes());
    h.update(b"\n");
    h.update(canonical_json(&value).as_bytes());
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

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;
    use std::sync::Arc;

    fn answer(text: &str) -> Response {
        Response {
            text: text.into(),
            finish_reason: Some("stop".into()),
            ..Response::default()
        }
    }

    #[test]
    fn keys_follow_every_option_and_ignore_map_order() {
        let a = Request::user("q");
        let b = Request {
            temperature: Some(0.0),
            ..Request::user("q")
        };
        assert_ne!(cache_key("m", &a), cache_key("m", &b));
        assert_ne!(cache_key("m", &a), cache_key("n", &a));
        assert_eq!(cache_key("m", &a), cache_key("m", &a.clone()));
        assert_eq!(
            canonical_json(&json!({"b": 1, "a": {"d": [1, {"z": 0, "y": 1}], "c": null}})),
            r#"{"a":{"c":null,"d":[1,{"y":1,"z":0}]},"b":1}"#
        );
    }

    #[test]
    fn stored_responses_come_back_marked_cached() {
        let dir = tempfile::tempdir().unwrap();
        let cache = ResponseCache::open(&dir.path().join("sub/cache.sqlite")).unwrap();
        let req = Request::user("q");
        let key = cache_key("m", &req);
        assert_eq!(cache.get(&key).unwrap(), None);
        cache.put(&key, "m", &req, &answer("a")).unwrap();
        let got = cache.get(&key).unwrap().unwrap();
        assert!(got.cached);
        assert_eq!(got.text, "a");
        // A second handle on the same file sees it (another process would too).
        let again = ResponseCache::open(cache.path()).unwrap();
        assert_eq!(again.len().unwrap(), 1);
    }

    #[test]
    fn concurrent_writers_on_two_connections_lose_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.sqlite");
        let caches = [
            Arc::new(ResponseCache::open(&path).unwrap()),
            Arc::new(ResponseCache::open(&path).unwrap()),
        ];
        let threads: Vec<_> = (0..8)
            .map(|t| {
                let cache = caches[t % 2].clone();
                std::thread::spawn(move || {
                    for i in 0..25 {
                        let req = Request::user(format!("{t}-{i}"));
                        let key = cache_key("m", &req);
                        cache
                            .put(&key, "m", &req, &answer(&req.messages[0].content))
                            .unwrap();
                    }
                })
            })
            .collect();
        for t in threads {
            t.join().unwrap();
        }
        assert_eq!(caches[0].len().unwrap(), 200);
        let req = Request::user("5-7");
        assert_eq!(
            caches[1].get(&cache_key("m", &req)).unwrap().unwrap().text,
            "5-7"
        );
    }
}
