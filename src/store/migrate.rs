//! Opening the store file (WAL, durable commits) and its schema migrations, counted by
//! `PRAGMA user_version`: migration n brings the file from version n to n + 1.

use rusqlite::Connection;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("cannot open the store {path}: {source}")]
    Open {
        path: PathBuf,
        source: rusqlite::Error,
    },
    #[error("the store {path} has schema version {found}, newer than this program's {known}")]
    TooNew {
        path: PathBuf,
        found: u32,
        known: u32,
    },
    #[error("store: {0}")]
    Sql(#[from] rusqlite::Error),
    #[error("store: {0}")]
    Json(#[from] serde_json::Error),
    #[error("the store's writer has stopped: {0}")]
    WriterGone(String),
}

/// The success phase of a row stored before it was recorded, as an SQL expression over the row:
/// `task` where nothing else was possible (a success of an agent without information-seeking
/// plans: every agent but InfoSeeker, and InfoSeeker with `no_seek`), else NULL (an earlier
/// InfoSeeker success: only its trace tells).
macro_rules! derived_success_phase {
    () => {
        "CASE WHEN success = 1
            AND (agent <> 'infoseeker'
                 OR CASE WHEN json_valid(agent_config)
                         THEN json_extract(agent_config, '$.no_seek') END = 1)
         THEN 'task' END"
    };
}

/// [`derived_success_phase!`] for readers of files not yet migrated.
pub const DERIVED_SUCCESS_PHASE: &str = derived_success_phase!();

/// Every migration of the file, in order. Never edit one that has shipped: append.
const MIGRATIONS: &[&str] = &[
    // 0 -> 1: runs and episodes.
    "CREATE TABLE IF NOT EXISTS runs (
        id INTEGER PRIMARY KEY,
        created TEXT NOT NULL,
        command_line TEXT NOT NULL,
        suite TEXT NOT NULL,
        program_version TEXT NOT NULL,
        shard TEXT
    );
    CREATE TABLE IF NOT EXISTS episodes (
        id INTEGER PRIMARY KEY,
        episode_key TEXT NOT NULL UNIQUE,
        run_id INTEGER NOT NULL REFERENCES runs(id),
        suite TEXT NOT NULL,
        task TEXT NOT NULL,
        instance INTEGER NOT NULL,
        agent TEXT NOT NULL,
        agent_config TEXT NOT NULL,
        model TEXT NOT NULL,
        repeat INTEGER NOT NULL,
        seed INTEGER,
        max_steps INTEGER NOT NULL,
        max_attempts INTEGER NOT NULL,
        wall_clock_ms INTEGER,
        generation TEXT NOT NULL,
        prompts TEXT NOT NULL,
        status TEXT NOT NULL,
        success INTEGER,
        steps INTEGER,
        attempts INTEGER,
        llm_calls INTEGER,
        tokens_in INTEGER,
        tokens_out INTEGER,
        cost_usd REAL,
        wall_ms INTEGER,
        stop TEXT,
        success_step INTEGER,
        success_attempt INTEGER,
        bits_per_step REAL,
        failure TEXT,
        error TEXT,
        trace_path TEXT,
        finished_at TEXT NOT NULL
    );
    CREATE INDEX IF NOT EXISTS episodes_by_cell ON episodes(agent, model, task);",
    // 1 -> 2: where the goal was reached (`seek` or `task`; NULL without success), derived
    // for the rows already there.
    concat!(
        "ALTER TABLE episodes ADD COLUMN success_phase TEXT;
        UPDATE episodes SET success_phase = ",
        derived_success_phase!(),
        ";"
    ),
    // 2 -> 3: who played an episode by hand (the SSH user name of a `serve` session); NULL
    // for every agent's episode.
    "ALTER TABLE episodes ADD COLUMN player TEXT;",
];

/// The schema version this program writes.
pub fn schema_version() -> u32 {
    MIGRATIONS.len() as u32
}

/// Opens (creating if needed) the store at `path` for writing, migrated to the current schema.
pub fn open(path: &Path) -> Result<Connection, StoreError> {
    let err = |source| StoreError::Open {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        let _ = std::fs::create_dir_all(dir);
    }
    let conn = Connection::open(path).map_err(err)?;
    conn.busy_timeout(std::time::Duration::from_secs(10))
        .map_err(err)?;
    // The version is read before anything is written, and the migrations run before the
    // switch to WAL, so that a file this program must not change (a newer schema, not a store
    // at all, a schema the migrations do not fit) is refused as it was found.
    too_new(&conn, path)?;
    conn.pragma_update(None, "synchronous", "FULL")
        .map_err(err)?;
    conn.pragma_update(None, "foreign_keys", "ON")
        .map_err(err)?;
    migrate(&conn, path)?;
    // WAL: readers (report, sqlite3, pandas) never block the writer. FULL: a commit survives
    // a power cut as well as a killed process.
    conn.pragma_update(None, "journal_mode", "WAL")
        .map_err(err)?;
    Ok(conn)
}

/// Opens an existing store for reading only (migrations are not applied).
pub fn open_read_only(path: &Path) -> Result<Connection, StoreError> {
    let conn = Connection::open_with_flags(path, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
        .map_err(|source| StoreError::Open {
            path: path.to_path_buf(),
            source,
        })?;
    let found: u32 = conn.pragma_query_value(None, "user_version", |r| r.get(0))?;
    if found > schema_version() {
        return Err(StoreError::TooNew {
            path: path.to_path_buf(),
            found,
            known: schema_version(),
        });
    }
    Ok(conn)
}

/// The file's schema version, refused if it is newer than this program's.
fn too_new(conn: &Connection, path: &Path) -> Result<u32, StoreError> {
    let found: u32 = conn.pragma_query_value(None, "user_version", |r| r.get(0))?;
    let known = schema_version();
    if found > known {
        return Err(StoreError::TooNew {
            path: path.to_path_buf(),
            found,
            known,
        });
    }
    Ok(found)
}

/// Applies the missing migrations and the version bump in one transaction: a file that one of
/// them does not fit keeps the schema and version it had.
fn migrate(conn: &Connection, path: &Path) -> Result<(), StoreError> {
    let found = too_new(conn, path)?;
    let known = schema_version();
    if found == known {
        return Ok(());
    }
    let tx = conn.unchecked_transaction()?;
    for sql in MIGRATIONS.iter().skip(found as usize) {
        tx.execute_batch(sql)?;
    }
    tx.pragma_update(None, "user_version", known)?;
    tx.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_file_is_migrated_to_the_current_version_in_wal_mode() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.db");
        let conn = open(&path).unwrap();
        let v: u32 = conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .unwrap();
        assert_eq!(v, schema_version());
        let mode: String = conn
            .pragma_query_value(None, "journal_mode", |r| r.get(0))
            .unwrap();
        assert_eq!(mode, "wal");
        drop(conn);
        // Reopening applies nothing twice.
        let again = open(&path).unwrap();
        let n: i64 = again
            .query_row("SELECT count(*) FROM episodes", [], |r| r.get(0))
            .unwrap();
        assert_eq!(n, 0);
    }

    #[test]
    fn a_file_the_migrations_do_not_fit_is_refused_unchanged() {
        // Found by the fuzz harness (tests/fuzz/store.rs): a store at the current schema whose
        // version says 0 failed in the second migration after the first had been committed
        // and the file switched to WAL; a newer file was switched to WAL before its refusal.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.db");
        drop(open(&path).unwrap());
        let conn = Connection::open(&path).unwrap();
        conn.pragma_update(None, "journal_mode", "DELETE").unwrap();
        for version in [0, schema_version() + 1] {
            conn.pragma_update(None, "user_version", version).unwrap();
            let before = std::fs::read(&path).unwrap();
            assert!(open(&path).is_err(), "version {version}");
            assert_eq!(std::fs::read(&path).unwrap(), before, "version {version}");
        }
    }

    #[test]
    fn the_response_cache_and_the_results_share_one_file_in_either_order() {
        let dir = tempfile::tempdir().unwrap();
        for (i, cache_first) in [true, false].into_iter().enumerate() {
            let path = dir.path().join(format!("shared{i}.db"));
            if cache_first {
                crate::store::cache::ResponseCache::open(&path).unwrap();
                open(&path).unwrap();
            } else {
                open(&path).unwrap();
                crate::store::cache::ResponseCache::open(&path).unwrap();
            }
            let conn = open(&path).unwrap();
            let tables: Vec<String> = conn
                .prepare("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")
                .unwrap()
                .query_map([], |r| r.get(0))
                .unwrap()
                .collect::<Result<_, _>>()
                .unwrap();
            assert_eq!(tables, ["episodes", "llm_responses", "runs"]);
        }
    }

    #[test]
    fn a_version_one_store_gains_the_success_phase_where_it_can_be_told() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v1.db");
        {
            // A file as version 1 of the schema left it.
            let conn = Connection::open(&path).unwrap();
            conn.execute_batch(MIGRATIONS[0]).unwrap();
            conn.pragma_update(None, "user_version", 1).unwrap();
            conn.execute(
                "INSERT INTO runs (created, command_line, suite, program_version)
                 VALUES ('t', 'bench', 'v1', '0')",
                [],
            )
            .unwrap();
            for (key, agent, config, success) in [
                ("a", "bayes", "{}", 1),
                ("b", "vanilla", r#"{"uncertain_prompt":true}"#, 1),
                ("c", "infoseeker", "{}", 1),
                ("d", "infoseeker", r#"{"no_seek":true}"#, 1),
                ("e", "infoseeker", "{}", 0),
                ("f", "react", "{}", 0),
                ("g", "infoseeker", "not json", 1),
            ] {
                conn.execute(
                    "INSERT INTO episodes (episode_key, run_id, suite, task, instance, agent,
                        agent_config, model, repeat, max_steps, max_attempts, generation, prompts,
                        status, success, finished_at)
                     VALUES (?1, 1, 'v1', 'arm/basic', 0, ?2, ?3, 'm', 0, 100, 20, '{}', 'p',
                        'finished', ?4, 't')",
                    rusqlite::params![key, agent, config, success],
                )
                .unwrap();
            }
        }
        // Read-only, as `report` reads it, the file is not migrated: the values are derived.
        let v1_before_migration: Vec<(String, Option<String>)> = {
            let conn = open_read_only(&path).unwrap();
            crate::store::results::load_episodes(&conn)
                .unwrap()
                .into_iter()
                .map(|r| (r.episode_key, r.success_phase))
                .collect()
        };
        let conn = open(&path).unwrap();
        let v: u32 = conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .unwrap();
        assert_eq!(v, schema_version());
        let phases: Vec<(String, Option<String>)> = conn
            .prepare("SELECT episode_key, success_phase FROM episodes ORDER BY episode_key")
            .unwrap()
            .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        let task = || Some("task".to_string());
        assert_eq!(
            phases,
            [
                ("a".into(), task()),
                ("b".into(), task()),
                ("c".into(), None),
                ("d".into(), task()),
                ("e".into(), None),
                ("f".into(), None),
                ("g".into(), None),
            ]
        );
        // The rows load with the new column.
        let rows = crate::store::results::load_episodes(&conn).unwrap();
        let loaded: Vec<(String, Option<String>)> = rows
            .into_iter()
            .map(|r| (r.episode_key, r.success_phase))
            .collect();
        assert_eq!(loaded, phases);
        assert_eq!(
            v1_before_migration, phases,
            "a reader of the old file sees the same"
        );
    }

    #[test]
    fn a_file_from_a_newer_program_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.db");
        let conn = open(&path).unwrap();
        conn.pragma_update(None, "user_version", schema_version() + 1)
            .unwrap();
        drop(conn);
        assert!(matches!(open(&path), Err(StoreError::TooNew { .. })));
        assert!(matches!(
            open_read_only(&path),
            Err(StoreError::TooNew { .. })
        ));
    }
}
