//! The store's opening and migrations on damaged files: a real store with rows, its bytes
//! flipped, cut short or padded with garbage, files of older and unknown schema versions, and
//! random bytes. Opening must succeed or fail with an error, and a file that fails to open
//! keeps its bytes.

use crate::harness::fuzz;
use infoseeker::store::migrate::{open, open_read_only, schema_version};
use proptest::prelude::*;
use std::path::Path;

/// A store at the current schema with a run and an episode row, as bytes.
fn real_store(dir: &Path) -> Vec<u8> {
    let path = dir.join("real.sqlite");
    {
        let conn = open(&path).unwrap();
        conn.execute_batch(
            "INSERT INTO runs (created, command_line, suite, program_version)
                 VALUES ('2026-12-17T00:00:00Z', 'bench', 'paper', '0.1.0');
             INSERT INTO episodes (episode_key, run_id, suite, task, instance, agent,
                 agent_config, model, repeat, max_steps, max_attempts, generation, prompts,
                 status, success, steps, finished_at)
                 VALUES ('k', 1, 'paper', 'arm/basic', 0, 'react', '{}', 'local', 0, 100, 20,
                 '{}', 'abc', 'finished', 1, 7, '2026-12-17T00:00:01Z');",
        )
        .unwrap();
        // Checkpoint the WAL into the main file, so its bytes are the whole store.
        conn.pragma_update(None, "journal_mode", "DELETE").unwrap();
    }
    std::fs::read(&path).unwrap()
}

#[derive(Clone, Debug)]
enum Damage {
    /// Byte `at` (taken in the first 100 bytes, the header, half of the time) becomes `to`.
    Flip(usize, bool, u8),
    Truncate(usize),
    Append(Vec<u8>),
    /// `PRAGMA user_version` (bytes 60..64 of the header) set to this.
    Version(u32),
    /// Random bytes instead of the file.
    Random(Vec<u8>),
}

fn damage() -> impl Strategy<Value = Vec<Damage>> {
    let version = proptest::prop_oneof![0..schema_version() + 3, any::<u32>(),];
    let d = proptest::prop_oneof![
        4 => (any::<usize>(), any::<bool>(), any::<u8>()).prop_map(|(a, h, b)| Damage::Flip(a, h, b)),
        2 => any::<usize>().prop_map(Damage::Truncate),
        1 => proptest::collection::vec(any::<u8>(), 1..600).prop_map(Damage::Append),
        2 => version.prop_map(Damage::Version),
        1 => proptest::collection::vec(any::<u8>(), 0..2000).prop_map(Damage::Random),
    ];
    proptest::collection::vec(d, 1..4)
}

fn damaged(real: &[u8], damage: &[Damage]) -> Vec<u8> {
    let mut b = real.to_vec();
    for d in damage {
        match d {
            Damage::Flip(at, header, to) if !b.is_empty() => {
                let span = if *header { b.len().min(100) } else { b.len() };
                let i = at % span;
                b[i] = *to;
            }
            Damage::Truncate(at) => b.truncate(at % (b.len() + 1)),
            Damage::Append(more) => b.extend_from_slice(more),
            Damage::Version(v) if b.len() >= 64 => b[60..64].copy_from_slice(&v.to_be_bytes()),
            Damage::Random(r) => b = r.clone(),
            _ => {}
        }
    }
    b
}

#[test]
fn damaged_store_files_open_or_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let real = real_store(dir.path());
    let path = dir.path().join("case.sqlite");
    fuzz("store/damaged", 0.02, damage(), |d| {
        let bytes = damaged(&real, d);
        for extra in ["-wal", "-shm", "-journal"] {
            let _ = std::fs::remove_file(dir.path().join(format!("case.sqlite{extra}")));
        }
        std::fs::write(&path, &bytes).unwrap();
        let read = open_read_only(&path).map(drop);
        let written = open(&path);
        match &written {
            Ok(conn) => {
                let v: u32 = conn
                    .pragma_query_value(None, "user_version", |r| r.get(0))
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(v, schema_version());
            }
            Err(_) => {
                drop(written);
                let after = std::fs::read(&path).unwrap();
                let first_change = after.iter().zip(&bytes).position(|(a, b)| a != b);
                prop_assert!(
                    after == bytes,
                    "a store that failed to open was changed: {} bytes, now {}, first change at {:?}",
                    bytes.len(),
                    after.len(),
                    first_change
                );
            }
        }
        let _ = read;
        Ok(())
    });
}

/// The real store as version 1 wrote it: without the columns later versions added
/// (`success_phase` in version 2, `player` in version 3).
fn version_1_store(dir: &Path, real: &[u8]) -> Vec<u8> {
    let path = dir.join("v1.sqlite");
    std::fs::write(&path, real).unwrap();
    {
        let conn = rusqlite::Connection::open(&path).unwrap();
        conn.execute_batch(
            "ALTER TABLE episodes DROP COLUMN success_phase;
             ALTER TABLE episodes DROP COLUMN player;
             PRAGMA user_version = 1;",
        )
        .unwrap();
    }
    std::fs::read(&path).unwrap()
}

#[test]
fn stores_of_every_schema_version() {
    // A file of version 1 migrates and keeps its rows; the current version opens; a newer one
    // is refused both ways; a version that lies about an older schema ends either way, but
    // never in a panic.
    let dir = tempfile::tempdir().unwrap();
    let real = real_store(dir.path());
    let v1 = version_1_store(dir.path(), &real);
    let path = dir.path().join("version.sqlite");
    let known = schema_version();
    fuzz(
        "store/versions",
        0.01,
        (0..known + 5, any::<bool>()),
        |&(v, genuine)| {
            for extra in ["-wal", "-shm"] {
                let _ = std::fs::remove_file(dir.path().join(format!("version.sqlite{extra}")));
            }
            if genuine {
                std::fs::write(&path, &v1).unwrap();
                let conn = open(&path).map_err(|e| TestCaseError::fail(e.to_string()))?;
                let rows: i64 = conn
                    .query_row(
                        "SELECT count(*) FROM episodes WHERE success_phase = 'task'",
                        [],
                        |r| r.get(0),
                    )
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(rows, 1);
                return Ok(());
            }
            let mut bytes = real.clone();
            bytes[60..64].copy_from_slice(&v.to_be_bytes());
            std::fs::write(&path, &bytes).unwrap();
            let newer = v > known;
            prop_assert_eq!(open_read_only(&path).is_err(), newer);
            let opened = open(&path);
            if v >= known {
                prop_assert_eq!(
                    opened.is_err(),
                    newer,
                    "version {}: {:?}",
                    v,
                    opened.as_ref().err()
                );
            }
            Ok(())
        },
    );
}
