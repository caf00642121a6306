//! The model-response cache: one self-contained SQLite table `llm_responses`, in WAL mode, safe
//! for many tasks and processes. A call of an episode is keyed by the backend, the request, the
//! episode and the call's index in it; a lone request (`ask`) by the backend and request alone.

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
    /// Responses found in the table of earlier versions ([`LEGACY_TABLE`]) when the file was
    /// opened.
    legacy: u64,
}

const SCHEMA: &str = "CREATE TABLE IF NOT EXISTS llm_responses (
    key TEXT PRIMARY KEY,
    backend TEXT NOT NULL,
    episode TEXT,
    call_index INTEGER,
    request TEXT NOT NULL,
    response TEXT NOT NULL,
    created_unix INTEGER NOT NULL
)";

/// The table of earlier versions, whose entries are keyed by the backend and the request
/// alone. It is never written; its entries still answer lone requests (their keys are the same)
/// and never an episode's calls, which they cannot tell apart.
pub const LEGACY_TABLE: &str = "llm_cache";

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
        let legacy = legacy_rows(&conn).map_err(err)?;
        Ok(ResponseCache {
            path: path.to_path_buf(),
            conn: Mutex::new(conn),
            legacy,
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

    /// The stored response to `request` sent to `backend`, marked `cached`. A scoped request
    /// (a call of an episode) is found only under its own episode and index.
    pub fn get(&self, backend: &str, request: &Request) -> Result<Option<Response>, CacheError> {
        let key = cache_key(backend, request);
        let mut text = self.lookup("llm_responses", &key)?;
        if text.is_none() && request.scope.is_none() && self.legacy > 0 {
            text = self.lookup(LEGACY_TABLE, &key)?;
        }
        let Some(text) = text else { return Ok(None) };
        let mut r: Response = serde_json::from_str(&text).map_err(|e| CacheError::Corrupt {
            path: self.path.clone(),
            key: key.clone(),
            detail: e.to_string(),
        })?;
        r.cached = true;
        Ok(Some(r))
    }

    fn lookup(&self, table: &str, key: &str) -> Result<Option<String>, CacheError> {
        self.conn()?
            .query_row(
                &format!("SELECT response FROM {table} WHERE key = ?1"),
                [key],
                |row| row.get(0),
            )
            .optional()
            .map_err(|e| self.err(e))
    }

    /// Stores (or replaces) the response to `request` sent to `backend`.
    pub fn put(
        &self,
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
            path: self.path.clone(),
            key: key.clone(),
            detail: e.to_string(),
        };
        let request_json = serde_json::to_string(request).map_err(corrupt)?;
        let response_json = serde_json::to_string(&stored).map_err(corrupt)?;
        let now = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs() as i64);
        let (episode, index) = match &request.scope {
            Some(s) => (Some(s.episode.as_str()), Some(i64::from(s.index))),
            None => (None, None),
        };
        self.conn()?
            .execute(
                "INSERT OR REPLACE INTO llm_responses
                    (key, backend, episode, call_index, request, response, created_unix)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![
                    key,
                    backend,
                    episode,
                    index,
                    request_json,
                    response_json,
                    now
                ],
            )
            .map_err(|e| self.err(e))?;
        Ok(())
    }

    /// How many responses are stored (not counting those of earlier versions).
    pub fn len(&self) -> Result<u64, CacheError> {
        self.conn()?
            .query_row("SELECT COUNT(*) FROM llm_responses", [], |row| {
                row.get::<_, i64>(0)
            })
            .map(|n| n as u64)
            .map_err(|e| self.err(e))
    }

    pub fn is_empty(&self) -> Result<bool, CacheError> {
        self.len().map(|n| n == 0)
    }

    /// How many responses of earlier versions the file held when it was opened.
    pub fn legacy_len(&self) -> u64 {
        self.legacy
    }

    /// What a person should know about this file: that it holds responses of an earlier
    /// version, what becomes of them, and how to remove them.
    pub fn notice(&self) -> Option<String> {
        (self.legacy > 0).then(|| {
            format!(
                "the response cache {path} holds {n} responses stored by an earlier version \
                 (table {LEGACY_TABLE}), keyed by the request alone; cached answers now belong to \
                 one call of one episode, so episodes do not use them and ask the model again \
                 (lone requests such as `infoseeker ask` still do). To remove them: sqlite3 \
                 {path} 'DROP TABLE {LEGACY_TABLE}'",
                path = self.path.display(),
                n = self.legacy,
            )
        })
    }
}

/// Rows in the table of earlier versions, 0 when there is none.
fn legacy_rows(conn: &Connection) -> rusqlite::Result<u64> {
    let exists: bool = conn.query_row(
        "SELECT EXISTS (SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?1)",
        [LEGACY_TABLE],
        |row| row.get(0),
    )?;
    if !exists {
        return Ok(0);
    }
    conn.query_row(&format!("SELECT COUNT(*) FROM {LEGACY_TABLE}"), [], |row| {
        row.get::<_, i64>(0)
    })
    .map(|n| n.max(0) as u64)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::llm::CallScope;
    use serde_json::json;
    use std::sync::Arc;

    fn answer(text: &str) -> Response {
        Response {
            text: text.into(),
            finish_reason: Some("stop".into()),
            ..Response::default()
        }
    }

    fn scoped(text: &str, episode: &str, index: u32) -> Request {
        Request {
            scope: Some(CallScope {
                episode: episode.into(),
                index,
            }),
            ..Request::user(text)
        }
    }

    #[test]
    fn keys_follow_every_option_and_the_scope_and_ignore_map_order() {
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
    fn stored_responses_come_back_marked_cached_under_their_scope_only() {
        let dir = tempfile::tempdir().unwrap();
        let cache = ResponseCache::open(&dir.path().join("sub/cache.sqlite")).unwrap();
        let req = scoped("q", "e", 3);
        assert_eq!(cache.get("m", &req).unwrap(), None);
        cache.put("m", &req, &answer("a")).unwrap();
        let got = cache.get("m", &req).unwrap().unwrap();
        assert!(got.cached);
        assert_eq!(got.text, "a");
        assert_eq!(cache.get("m", &req.unscoped()).unwrap(), None);
        assert_eq!(cache.get("m", &scoped("q", "e", 4)).unwrap(), None);
        // The row says which episode and call it belongs to.
        let conn = cache.conn().unwrap();
        let (episode, index): (String, i64) = conn
            .query_row("SELECT episode, call_index FROM llm_responses", [], |r| {
                Ok((r.get(0)?, r.get(1)?))
            })
            .unwrap();
        assert_eq!((episode.as_str(), index), ("e", 3));
        drop(conn);
        // A second handle on the same file sees it (another process would too).
        let again = ResponseCache::open(cache.path()).unwrap();
        assert_eq!(again.len().unwrap(), 1);
        assert_eq!((again.legacy_len(), again.notice()), (0, None));
    }

    #[test]
    fn a_file_of_an_earlier_version_is_named_and_its_entries_answer_lone_requests_only() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old.sqlite");
        // The table and key of earlier versions, as they wrote them.
        let req = Request::user("q");
        {
            let conn = Connection::open(&path).unwrap();
            conn.execute(
                "CREATE TABLE llm_cache (key TEXT PRIMARY KEY, backend TEXT NOT NULL,
                    request TEXT NOT NULL, response TEXT NOT NULL, created_unix INTEGER NOT NULL)",
                [],
            )
            .unwrap();
            conn.execute(
                "INSERT INTO llm_cache VALUES (?1, 'm', ?2, ?3, 0)",
                params![
                    cache_key("m", &req),
                    serde_json::to_string(&req).unwrap(),
                    serde_json::to_string(&answer("old")).unwrap()
                ],
            )
            .unwrap();
        }
        let cache = ResponseCache::open(&path).unwrap();
        assert_eq!(cache.legacy_len(), 1);
        let notice = cache.notice().unwrap();
        assert!(
            notice.contains("1 responses stored by an earlier version")
                && notice.contains("DROP TABLE llm_cache"),
            "{notice}"
        );
        // A lone request is answered by it; a call of an episode with the same text is not.
        assert_eq!(cache.get("m", &req).unwrap().unwrap().text, "old");
        assert_eq!(cache.get("m", &scoped("q", "e", 0)).unwrap(), None);
        cache
            .put("m", &scoped("q", "e", 0), &answer("new"))
            .unwrap();
        assert_eq!(
            cache.get("m", &scoped("q", "e", 0)).unwrap().unwrap().text,
            "new"
        );
        // The old table is left as it was.
        assert_eq!(cache.len().unwrap(), 1);
        assert_eq!(ResponseCache::open(&path).unwrap().legacy_len(), 1);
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
                        cache
                            .put("m", &req, &answer(&req.messages[0].content))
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
        assert_eq!(caches[1].get("m", &req).unwrap().unwrap().text, "5-7");
    }
}
