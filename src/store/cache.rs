//! The model-response cache's file: one self-contained SQLite table `llm_responses`, in WAL
//! mode, safe for many tasks and processes. It stores what the model layer hands it (a key,
//! the request and response as JSON, the call's episode and index); the model layer decides
//! what the key is made of.

use rusqlite::{Connection, OptionalExtension, params};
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

/// One stored answer.
#[derive(Clone, Copy, Debug)]
pub struct Entry<'a> {
    pub key: &'a str,
    pub backend: &'a str,
    /// The episode and the call's index in it, for a call of an episode.
    pub call: Option<(&'a str, u32)>,
    /// The request and the response, as JSON.
    pub request: &'a str,
    pub response: &'a str,
}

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

    /// The stored response (its JSON) under `key`. A lone request (one that belongs to no
    /// episode) may also be answered from the table of earlier versions, whose keys are the
    /// same for it.
    pub fn get(&self, key: &str, lone: bool) -> Result<Option<String>, CacheError> {
        let text = self.lookup("llm_responses", key)?;
        if text.is_none() && lone && self.legacy > 0 {
            return self.lookup(LEGACY_TABLE, key);
        }
        Ok(text)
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

    /// Stores (or replaces) one entry.
    pub fn put(&self, entry: &Entry<'_>) -> Result<(), CacheError> {
        let now = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs() as i64);
        let (episode, index) = match entry.call {
            Some((episode, index)) => (Some(episode), Some(i64::from(index))),
            None => (None, None),
        };
        self.conn()?
            .execute(
                "INSERT OR REPLACE INTO llm_responses
                    (key, backend, episode, call_index, request, response, created_unix)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![
                    entry.key,
                    entry.backend,
                    episode,
                    index,
                    entry.request,
                    entry.response,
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    fn entry<'a>(key: &'a str, call: Option<(&'a str, u32)>, response: &'a str) -> Entry<'a> {
        Entry {
            key,
            backend: "m",
            call,
            request: "{}",
            response,
        }
    }

    #[test]
    fn entries_come_back_by_key_with_their_episode_and_call() {
        let dir = tempfile::tempdir().unwrap();
        let cache = ResponseCache::open(&dir.path().join("sub/cache.sqlite")).unwrap();
        assert_eq!(cache.get("k", false).unwrap(), None);
        cache.put(&entry("k", Some(("e", 3)), "\"a\"")).unwrap();
        assert_eq!(cache.get("k", false).unwrap().as_deref(), Some("\"a\""));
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
    fn the_table_of_earlier_versions_answers_lone_requests_only_and_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old.sqlite");
        {
            let conn = Connection::open(&path).unwrap();
            conn.execute_batch(
                "CREATE TABLE llm_cache (key TEXT PRIMARY KEY, backend TEXT NOT NULL,
                    request TEXT NOT NULL, response TEXT NOT NULL, created_unix INTEGER NOT NULL);
                 INSERT INTO llm_cache VALUES ('k', 'm', '{}', '\"old\"', 0);",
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
        assert_eq!(cache.get("k", true).unwrap().as_deref(), Some("\"old\""));
        assert_eq!(cache.get("k", false).unwrap(), None);
        cache.put(&entry("k", Some(("e", 0)), "\"new\"")).unwrap();
        assert_eq!(cache.get("k", false).unwrap().as_deref(), Some("\"new\""));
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
                        let key = format!("{t}-{i}");
                        cache.put(&entry(&key, None, &key)).unwrap();
                    }
                })
            })
            .collect();
        for t in threads {
            t.join().unwrap();
        }
        assert_eq!(caches[0].len().unwrap(), 200);
        assert_eq!(caches[1].get("5-7", true).unwrap().as_deref(), Some("5-7"));
    }
}
