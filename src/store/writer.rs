//! The store's one writer: a task that owns the connection and commits each finished episode
//! in its own transaction, fed by a channel from the episodes that run concurrently.

use super::migrate::StoreError;
use super::results::{EpisodeRecord, record_episode};
use rusqlite::Connection;
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

/// Handle on the writer task. Dropping every sender ends the task after the queued rows.
pub struct StoreWriter {
    tx: mpsc::Sender<EpisodeRecord>,
    task: JoinHandle<Result<u64, StoreError>>,
}

impl StoreWriter {
    /// Moves `conn` to a blocking task that writes rows as they arrive.
    pub fn spawn(mut conn: Connection) -> Self {
        let (tx, mut rx) = mpsc::channel::<EpisodeRecord>(256);
        let task = tokio::task::spawn_blocking(move || {
            let mut written = 0u64;
            while let Some(row) = rx.blocking_recv() {
                if record_episode(&mut conn, &row)? {
                    written += 1;
                }
            }
            Ok(written)
        });
        StoreWriter { tx, task }
    }

    /// Queues a row; fails when the writer has stopped on an error.
    pub async fn send(&self, row: EpisodeRecord) -> Result<(), StoreError> {
        if self.tx.send(row).await.is_ok() {
            return Ok(());
        }
        Err(StoreError::WriterGone(
            "the writer stopped; its error follows when it is closed".to_string(),
        ))
    }

    /// Waits until every queued row is committed; returns how many rows were written.
    pub async fn close(self) -> Result<u64, StoreError> {
        drop(self.tx);
        self.task
            .await
            .map_err(|e| StoreError::WriterGone(e.to_string()))?
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::migrate;
    use crate::store::results::tests::{open_with_run, record};
    use crate::store::results::{FINISHED, load_episodes};

    #[tokio::test]
    async fn rows_sent_from_many_tasks_are_all_committed_once() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.db");
        let conn = open_with_run(&path);
        let writer = std::sync::Arc::new(StoreWriter::spawn(conn));
        let mut set = tokio::task::JoinSet::new();
        for i in 0..40 {
            let w = writer.clone();
            // Every row twice: the second must not count.
            set.spawn(async move {
                w.send(record(&format!("k{}", i % 20), FINISHED, i % 3 == 0))
                    .await
            });
        }
        while let Some(r) = set.join_next().await {
            r.unwrap().unwrap();
        }
        let writer = std::sync::Arc::try_unwrap(writer).ok().unwrap();
        assert_eq!(writer.close().await.unwrap(), 20);
        let rows = load_episodes(&migrate::open_read_only(&path).unwrap()).unwrap();
        assert_eq!(rows.len(), 20);
    }
}
