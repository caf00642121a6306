//! The human baseline: every episode a person plays by hand in a session and brings to an end
//! is stored as a result with their user name as the player, next to the agents' results.

use crate::agent::AgentKind;
use crate::bench::matrix::{EpisodeKey, GenerationKey, prompts_hash};
use crate::store::migrate::{self, StoreError};
use crate::store::results::{RunInfo, insert_run, record_episode};
use crate::tui::session::FinishedEpisode;
use rusqlite::Connection;
use sha2::{Digest, Sha256};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// The results store of a `serve`, with the run its episodes belong to.
pub struct Baseline {
    conn: Mutex<Connection>,
    run_id: i64,
    /// Tells apart two episodes a player ends within the same second.
    count: AtomicU64,
}

impl std::fmt::Debug for Baseline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Baseline")
            .field("run_id", &self.run_id)
            .finish()
    }
}

impl Baseline {
    /// Opens (creating and migrating) the store and records this server as one run.
    pub fn open(path: &Path, command_line: &str) -> Result<Self, StoreError> {
        let conn = migrate::open(path)?;
        let run_id = insert_run(
            &conn,
            &RunInfo {
                created: crate::agent::runner::now_rfc3339(),
                command_line: command_line.to_string(),
                suite: crate::env::SUITE.to_string(),
                program_version: env!("CARGO_PKG_VERSION").to_string(),
                shard: None,
            },
        )?;
        Ok(Baseline {
            conn: Mutex::new(conn),
            run_id,
            count: AtomicU64::new(0),
        })
    }

    /// Stores `ep` when it was played by hand and ran to a verdict; returns whether a row was
    /// written.
    pub fn record(&self, player: &str, ep: &FinishedEpisode) -> Result<bool, StoreError> {
        if ep.agent != AgentKind::Human {
            return Ok(false);
        }
        let limits = crate::agent::Limits::default();
        let key = EpisodeKey {
            suite: crate::env::SUITE.to_string(),
            task: ep.task,
            instance: ep.instance,
            agent: ep.agent,
            config: ep.config.clone(),
            model: crate::bench::matrix::NO_MODEL.to_string(),
            repeat: 0,
            seed: None,
            max_steps: limits.max_steps,
            max_attempts: limits.max_attempts,
            wall_clock_ms: None,
            generation: GenerationKey::default(),
            prompts: prompts_hash(&crate::prompt::PromptSet::builtin()),
        };
        let Some(mut row) = crate::bench::record::from_result(&key, self.run_id, &ep.result) else {
            return Ok(false);
        };
        // Each game is its own episode: the key adds who played, when, and a counter.
        let n = self.count.fetch_add(1, Ordering::Relaxed);
        let identity = format!(
            "{}|{player}|{}|{}|{n}",
            key.id(),
            row.finished_at,
            self.run_id
        );
        row.episode_key = hex::encode(Sha256::digest(identity.as_bytes()));
        row.player = Some(player.to_string());
        let mut conn = self
            .conn
            .lock()
            .map_err(|_| StoreError::WriterGone("a writer panicked".to_string()))?;
        record_episode(&mut conn, &row)
    }
}
