//! Runs and episode rows: recording one finished episode in one transaction, the set of
//! finished episode keys (what a rerun skips) and loading rows back for the report.

use super::migrate::StoreError;
use rusqlite::{Connection, OptionalExtension, Row, params};
use std::collections::HashSet;

/// An episode that counts in the results. Other statuses are retried by a rerun.
pub const FINISHED: &str = "finished";
/// The episode stopped because a model call failed after the backend's retries.
pub const MODEL_ERROR: &str = "model_error";
/// The episode could not run (its trace could not be written, ...).
pub const ERROR: &str = "error";

/// One `runs` row: one invocation of `bench`.
#[derive(Clone, Debug, PartialEq)]
pub struct RunInfo {
    pub created: String,
    pub command_line: String,
    pub suite: String,
    pub program_version: String,
    pub shard: Option<String>,
}

/// One `episodes` row. `episode_key` is the hash of every field that defines the episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRecord {
    pub episode_key: String,
    pub run_id: i64,
    pub suite: String,
    pub task: String,
    pub instance: i64,
    pub agent: String,
    /// The agent's switches as JSON (`{}` when none is on).
    pub agent_config: String,
    pub model: String,
    pub repeat: i64,
    pub seed: Option<i64>,
    pub max_steps: i64,
    pub max_attempts: i64,
    pub wall_clock_ms: Option<i64>,
    /// Generation options as JSON.
    pub generation: String,
    /// Hash of the prompt set.
    pub prompts: String,
    pub status: String,
    pub success: Option<bool>,
    pub steps: Option<i64>,
    pub attempts: Option<i64>,
    pub llm_calls: Option<i64>,
    pub tokens_in: Option<i64>,
    pub tokens_out: Option<i64>,
    pub cost_usd: Option<f64>,
    pub wall_ms: Option<i64>,
    pub stop: Option<String>,
    /// The interaction step at which the goal was reached.
    pub success_step: Option<i64>,
    /// The planning attempt in which the goal was reached.
    pub success_attempt: Option<i64>,
    /// Where the goal was reached: `seek` (an information-seeking plan) or `task`; NULL
    /// without success, and for InfoSeeker successes stored before it was recorded.
    pub success_phase: Option<String>,
    pub bits_per_step: Option<f64>,
    pub failure: Option<String>,
    pub error: Option<String>,
    pub trace_path: Option<String>,
    pub finished_at: String,
    /// Who played it by hand (the `human` agent in a `serve` session); `None` otherwise.
    pub player: Option<String>,
}

/// Adds a run and returns its id.
pub fn insert_run(conn: &Connection, run: &RunInfo) -> Result<i64, StoreError> {
    conn.execute(
        "INSERT INTO runs (created, command_line, suite, program_version, shard)
         VALUES (?1, ?2, ?3, ?4, ?5)",
        params![
            run.created,
            run.command_line,
            run.suite,
            run.program_version,
            run.shard
        ],
    )?;
    Ok(conn.last_insert_rowid())
}

/// The keys of the episodes a rerun must skip.
pub fn finished_keys(conn: &Connection) -> Result<HashSet<String>, StoreError> {
    let mut stmt = conn.prepare("SELECT episode_key FROM episodes WHERE status = ?1")?;
    let keys = stmt
        .query_map([FINISHED], |r| r.get::<_, String>(0))?
        .collect::<Result<_, _>>()?;
    Ok(keys)
}

/// Records one episode in its own transaction. A finished row is never replaced (so an
/// episode is never counted twice); a row of another status is replaced by the new attempt.
/// Returns whether the row was written.
pub fn record_episode(conn: &mut Connection, e: &EpisodeRecord) -> Result<bool, StoreError> {
    let tx = conn.transaction()?;
    let existing: Option<String> = tx
        .query_row(
            "SELECT status FROM episodes WHERE episode_key = ?1",
            [&e.episode_key],
            |r| r.get(0),
        )
        .optional()?;
    if existing.as_deref() == Some(FINISHED) {
        return Ok(false);
    }
    tx.execute(
        "INSERT INTO episodes (episode_key, run_id, suite, task, instance, agent, agent_config,
            model, repeat, seed, max_steps, max_attempts, wall_clock_ms, generation, prompts,
            status, success, steps, attempts, llm_calls, tokens_in, tokens_out, cost_usd, wall_ms,
            stop, success_step, success_attempt, bits_per_step, failure, error, trace_path,
            finished_at, success_phase, player)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18,
            ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, ?29, ?30, ?31, ?32, ?33, ?34)
         ON CONFLICT(episode_key) DO UPDATE SET
            run_id = excluded.run_id, status = excluded.status, success = excluded.success,
            steps = excluded.steps, attempts = excluded.attempts, llm_calls = excluded.llm_calls,
            tokens_in = excluded.tokens_in, tokens_out = excluded.tokens_out,
            cost_usd = excluded.cost_usd, wall_ms = excluded.wall_ms, stop = excluded.stop,
            success_step = excluded.success_step, success_attempt = excluded.success_attempt,
            bits_per_step = excluded.bits_per_step, failure = excluded.failure,
            error = excluded.error, trace_path = excluded.trace_path,
            finished_at = excluded.finished_at, success_phase = excluded.success_phase,
            player = excluded.player",
        params![
            e.episode_key,
            e.run_id,
            e.suite,
            e.task,
            e.instance,
            e.agent,
            e.agent_config,
            e.model,
            e.repeat,
            e.seed,
            e.max_steps,
            e.max_attempts,
            e.wall_clock_ms,
            e.generation,
            e.prompts,
            e.status,
            e.success,
            e.steps,
            e.attempts,
            e.llm_calls,
            e.tokens_in,
            e.tokens_out,
            e.cost_usd,
            e.wall_ms,
            e.stop,
            e.success_step,
            e.success_attempt,
            e.bits_per_step,
            e.failure,
            e.error,
            e.trace_path,
            e.finished_at,
            e.success_phase,
            e.player,
        ],
    )?;
    tx.commit()?;
    Ok(true)
}

const COLUMNS: &str = "episode_key, run_id, suite, task, instance, agent, agent_config, model,
    repeat, seed, max_steps, max_attempts, wall_clock_ms, generation, prompts, status, success,
    steps, attempts, llm_calls, tokens_in, tokens_out, cost_usd, wall_ms, stop, success_step,
    success_attempt, bits_per_step, failure, error, trace_path, finished_at";

fn from_row(r: &Row<'_>) -> rusqlite::Result<EpisodeRecord> {
    Ok(EpisodeRecord {
        episode_key: r.get(0)?,
        run_id: r.get(1)?,
        suite: r.get(2)?,
        task: r.get(3)?,
        instance: r.get(4)?,
        agent: r.get(5)?,
        agent_config: r.get(6)?,
        model: r.get(7)?,
        repeat: r.get(8)?,
        seed: r.get(9)?,
        max_steps: r.get(10)?,
        max_attempts: r.get(11)?,
        wall_clock_ms: r.get(12)?,
        generation: r.get(13)?,
        prompts: r.get(14)?,
        status: r.get(15)?,
        success: r.get(16)?,
        steps: r.get(17)?,
        attempts: r.get(18)?,
        llm_calls: r.get(19)?,
        tokens_in: r.get(20)?,
        tokens_out: r.get(21)?,
        cost_usd: r.get(22)?,
        wall_ms: r.get(23)?,
        stop: r.get(24)?,
        success_step: r.get(25)?,
        success_attempt: r.get(26)?,
        bits_per_step: r.get(27)?,
        failure: r.get(28)?,
        error: r.get(29)?,
        trace_path: r.get(30)?,
        finished_at: r.get(31)?,
        success_phase: r.get(32)?,
        player: r.get(33)?,
    })
}

/// Every episode row, in key order (stable across files and reruns). A file opened read-only
/// before its migration to schema version 2 gives each row the success phase the migration
/// would derive; before version 3, no row has a player.
pub fn load_episodes(conn: &Connection) -> Result<Vec<EpisodeRecord>, StoreError> {
    let has_phase: bool = conn.query_row(
        "SELECT EXISTS (SELECT 1 FROM pragma_table_info('episodes') WHERE name = 'success_phase')",
        [],
        |r| r.get(0),
    )?;
    let phase = if has_phase {
        "success_phase"
    } else {
        super::migrate::DERIVED_SUCCESS_PHASE
    };
    let has_player: bool = conn.query_row(
        "SELECT EXISTS (SELECT 1 FROM pragma_table_info('episodes') WHERE name = 'player')",
        [],
        |r| r.get(0),
    )?;
    let player = if has_player { "player" } else { "NULL" };
    let mut stmt = conn.prepare(&format!(
        "SELECT {COLUMNS}, {phase}, {player} FROM episodes ORDER BY episode_key"
    ))?;
    let rows = stmt.query_map([], from_row)?.collect::<Result<_, _>>()?;
    Ok(rows)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::store::migrate;

    /// A finished row with plausible values.
    pub(crate) fn record(key: &str, status: &str, success: bool) -> EpisodeRecord {
        EpisodeRecord {
            episode_key: key.to_string(),
            run_id: 1,
            suite: "v1".to_string(),
            task: "arm/basic".to_string(),
            instance: 0,
            agent: "scripted".to_string(),
            agent_config: "{}".to_string(),
            model: "none".to_string(),
            repeat: 0,
            seed: None,
            max_steps: 100,
            max_attempts: 20,
            wall_clock_ms: None,
            generation: "{}".to_string(),
            prompts: "p".to_string(),
            status: status.to_string(),
            success: Some(success),
            steps: Some(3),
            attempts: Some(1),
            llm_calls: Some(0),
            tokens_in: Some(0),
            tokens_out: Some(0),
            cost_usd: None,
            wall_ms: Some(5),
            stop: Some(if success { "success" } else { "step_budget" }.to_string()),
            success_step: success.then_some(3),
            success_attempt: success.then_some(1),
            success_phase: success.then(|| "task".to_string()),
            bits_per_step: None,
            failure: None,
            error: None,
            trace_path: None,
            finished_at: "2026-01-01T00:00:00Z".to_string(),
            player: None,
        }
    }

    /// A new store at `path` with one run recorded, for tests here and in `writer.rs`.
    pub(crate) fn open_with_run(path: &std::path::Path) -> Connection {
        let conn = migrate::open(path).unwrap();
        insert_run(
            &conn,
            &RunInfo {
                created: "now".into(),
                command_line: "bench".into(),
                suite: "v1".into(),
                program_version: "0".into(),
                shard: None,
            },
        )
        .unwrap();
        conn
    }

    fn store() -> (tempfile::TempDir, Connection) {
        let dir = tempfile::tempdir().unwrap();
        let conn = open_with_run(&dir.path().join("r.db"));
        (dir, conn)
    }

    #[test]
    fn a_finished_episode_is_never_replaced_or_counted_twice() {
        let (_dir, mut conn) = store();
        assert!(record_episode(&mut conn, &record("k1", FINISHED, true)).unwrap());
        assert!(!record_episode(&mut conn, &record("k1", FINISHED, false)).unwrap());
        let rows = load_episodes(&conn).unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0], record("k1", FINISHED, true));
    }

    #[test]
    fn the_success_phase_round_trips() {
        let (_dir, mut conn) = store();
        let mut seek = record("k1", FINISHED, true);
        seek.success_phase = Some("seek".to_string());
        let failed = record("k2", FINISHED, false);
        assert_eq!(failed.success_phase, None);
        record_episode(&mut conn, &seek).unwrap();
        record_episode(&mut conn, &failed).unwrap();
        let rows = load_episodes(&conn).unwrap();
        assert_eq!(rows, [seek, failed]);
        let raw: Option<String> = conn
            .query_row(
                "SELECT success_phase FROM episodes WHERE episode_key = 'k1'",
                [],
                |r| r.get(0),
            )
            .unwrap();
        assert_eq!(raw.as_deref(), Some("seek"));
    }

    #[test]
    fn the_player_round_trips_and_older_files_have_none() {
        let (dir, mut conn) = store();
        let mut played = record("k1", FINISHED, true);
        played.agent = "human".to_string();
        played.player = Some("alice".to_string());
        record_episode(&mut conn, &played).unwrap();
        assert_eq!(load_episodes(&conn).unwrap(), [played]);
        // A file from before the player column still loads, every player `None`.
        drop(conn);
        let old = dir.path().join("old.db");
        let c = Connection::open(&old).unwrap();
        c.execute_batch(
            "CREATE TABLE episodes (episode_key TEXT, run_id INTEGER, suite TEXT, task TEXT,
             instance INTEGER, agent TEXT, agent_config TEXT, model TEXT, repeat INTEGER,
             seed INTEGER, max_steps INTEGER, max_attempts INTEGER, wall_clock_ms INTEGER,
             generation TEXT, prompts TEXT, status TEXT, success INTEGER, steps INTEGER,
             attempts INTEGER, llm_calls INTEGER, tokens_in INTEGER, tokens_out INTEGER,
             cost_usd REAL, wall_ms INTEGER, stop TEXT, success_step INTEGER,
             success_attempt INTEGER, bits_per_step REAL, failure TEXT, error TEXT,
             trace_path TEXT, finished_at TEXT, success_phase TEXT);
             INSERT INTO episodes VALUES ('k', 1, 'v1', 'nav/basic', 0, 'human', '{}', 'none',
             0, NULL, 100, 20, NULL, '{}', 'p', 'finished', 1, 3, 1, 0, 0, 0, NULL, 5,
             'success', 3, 1, NULL, NULL, NULL, NULL, 'now', 'task');",
        )
        .unwrap();
        let rows = load_episodes(&c).unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].player, None);
    }

    #[test]
    fn a_model_error_is_retried_and_replaced_by_the_finished_rerun() {
        let (_dir, mut conn) = store();
        record_episode(&mut conn, &record("k1", MODEL_ERROR, false)).unwrap();
        record_episode(&mut conn, &record("k2", FINISHED, false)).unwrap();
        assert_eq!(
            finished_keys(&conn).unwrap(),
            HashSet::from(["k2".to_string()])
        );
        assert!(record_episode(&mut conn, &record("k1", FINISHED, true)).unwrap());
        let rows = load_episodes(&conn).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].status, FINISHED);
        assert_eq!(rows[0].success, Some(true));
    }
}
