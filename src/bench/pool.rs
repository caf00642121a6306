//! The concurrent pool of a batch run: skips finished episodes, runs at most C at once, sends
//! each verdict to the store's writer, shows progress, and stops on Ctrl-C (once: start no
//! more; twice: abandon the running ones, which are not stored, leave no trace and run again on
//! a rerun).

use super::matrix::EpisodeKey;
use super::record;
use crate::agent::EpisodeResult;
use crate::agent::runner::RunError;
use crate::store::migrate::StoreError;
use crate::store::results::{RunInfo, finished_keys, insert_run};
use crate::store::writer::StoreWriter;
use indicatif::{ProgressBar, ProgressStyle};
use rusqlite::Connection;
use std::future::Future;
use std::path::PathBuf;
use std::pin::Pin;
use std::sync::Arc;
use tokio::sync::watch;
use tokio::task::JoinSet;

/// One episode's run, boxed so the pool can hold any way of running it.
pub type EpisodeFuture = Pin<Box<dyn Future<Output = Result<EpisodeResult, RunError>> + Send>>;
/// Runs the episode of a key, writing its trace to the path when one is given.
pub type Executor = Arc<dyn Fn(EpisodeKey, Option<PathBuf>) -> EpisodeFuture + Send + Sync>;

/// How a batch runs.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Episodes running at once (at least 1).
    pub concurrency: usize,
    /// Directory for the episodes' traces; none: no traces.
    pub traces: Option<PathBuf>,
    /// Draw a progress bar on stderr (indicatif hides it when stderr is not a terminal).
    pub progress: bool,
    pub run: RunInfo,
}

/// What a batch did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BenchOutcome {
    pub run_id: i64,
    /// Episodes in the (sharded) list.
    pub planned: usize,
    /// Already finished in the store before this run.
    pub skipped: usize,
    /// Finished and stored by this run.
    pub finished: usize,
    pub successes: usize,
    /// Stored as model errors (retried by a rerun).
    pub model_errors: usize,
    /// Could not run (retried by a rerun).
    pub errors: usize,
    /// Running when the second Ctrl-C came; not stored.
    pub abandoned: usize,
    /// Never started because of a Ctrl-C.
    pub not_started: usize,
    pub tokens_in: u64,
    pub tokens_out: u64,
    pub cost_usd: f64,
}

impl BenchOutcome {
    /// Whether every planned episode is now finished in the store.
    pub fn complete(&self) -> bool {
        self.skipped + self.finished == self.planned
    }
}

fn panic_text(e: tokio::task::JoinError) -> String {
    match e.try_into_panic() {
        Ok(p) => p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string()),
        Err(e) => e.to_string(),
    }
}

/// A line above the bar, or on stderr when there is no bar (indicatif drops it then).
fn say(pb: &ProgressBar, line: impl AsRef<str>) {
    if pb.is_hidden() {
        eprintln!("{}", line.as_ref());
    } else {
        pb.println(line);
    }
}

fn progress_bar(len: usize, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} {elapsed_precise} [{wide_bar}] {pos}/{len} · eta {eta} · {msg}",
    ) {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.enable_steady_tick(std::time::Duration::from_millis(250));
    pb
}

/// Runs the episodes not yet finished in the store behind `conn`. `interrupts` counts the
/// user's Ctrl-Cs (the CLI feeds it from the signal; tests feed it directly).
pub async fn run_bench(
    conn: Connection,
    episodes: Vec<EpisodeKey>,
    exec: Executor,
    opts: BenchOptions,
    mut interrupts: watch::Receiver<u32>,
) -> Result<BenchOutcome, StoreError> {
    let done = finished_keys(&conn)?;
    let run_id = insert_run(&conn, &opts.run)?;
    let mut out = BenchOutcome {
        run_id,
        planned: episodes.len(),
        ..BenchOutcome::default()
    };
    let todo: Vec<EpisodeKey> = episodes
        .into_iter()
        .filter(|k| !done.contains(&k.id()))
        .collect();
    out.skipped = out.planned - todo.len();
    let writer = StoreWriter::spawn(conn);
    let pb = progress_bar(todo.len(), opts.progress);
    if out.skipped > 0 {
        say(
            &pb,
            format!(
                "{} of {} episodes already finished in the store; running the other {}",
                out.skipped,
                out.planned,
                todo.len()
            ),
        );
    }
    let concurrency = opts.concurrency.max(1);
    let mut queue = todo.into_iter();
    let mut running: JoinSet<(EpisodeKey, Result<EpisodeResult, RunError>)> = JoinSet::new();
    let mut keys_running = std::collections::HashMap::new();
    let mut stopping = false;
    let mut signals_open = true;
    let mut write_failed = false;
    loop {
        while !stopping && running.len() < concurrency {
            let Some(key) = queue.next() else { break };
            let trace = opts.traces.as_ref().map(|d| d.join(key.trace_name()));
            let fut = exec(key.clone(), trace);
            let k = key.clone();
            let handle = running.spawn(async move { (k, fut.await) });
            keys_running.insert(handle.id(), key);
        }
        if running.is_empty() {
            break;
        }
        // Interrupts first: an episode that ends after a Ctrl-C never lets another one start.
        tokio::select! {
            biased;
            changed = interrupts.changed(), if signals_open => {
                if changed.is_err() {
                    signals_open = false;
                    continue;
                }
                let n = *interrupts.borrow_and_update();
                if n >= 2 {
                    say(&pb, "Second interrupt: abandoning the running episodes (a rerun runs them again)");
                    stopping = true;
                    running.abort_all();
                } else if n == 1 && !stopping {
                    say(&pb, format!(
                        "Interrupted: starting no new episodes, waiting for the {} running (Ctrl-C again to abandon them)",
                        running.len()
                    ));
                    stopping = true;
                }
            }
            joined = running.join_next_with_id() => {
                let Some(joined) = joined else { continue };
                let row = match joined {
                    Ok((id, (key, Ok(result)))) => {
                        keys_running.remove(&id);
                        let s = &result.summary;
                        out.tokens_in += s.tokens_in;
                        out.tokens_out += s.tokens_out;
                        out.cost_usd += s.cost_usd.unwrap_or(0.0);
                        match record::from_result(&key, run_id, &result) {
                            Some(row) => {
                                if row.status == crate::store::results::FINISHED {
                                    out.finished += 1;
                                    out.successes += usize::from(s.success);
                                } else {
                                    out.model_errors += 1;
                                }
                                Some(row)
                            }
                            None => {
                                out.abandoned += 1;
                                None
                            }
                        }
                    }
                    Ok((id, (key, Err(e)))) => {
                        keys_running.remove(&id);
                        out.errors += 1;
                        say(&pb, format!("{} instance {} ({}): {e}", key.task, key.instance, key.agent));
                        Some(record::from_error(&key, run_id, &e))
                    }
                    Err(e) if e.is_cancelled() => {
                        // An abandoned episode leaves nothing behind: no row, and not the
                        // half-written trace (a rerun writes it whole).
                        if let (Some(key), Some(dir)) = (keys_running.remove(&e.id()), &opts.traces) {
                            let _ = std::fs::remove_file(dir.join(key.trace_name()));
                        }
                        out.abandoned += 1;
                        None
                    }
                    Err(e) => {
                        let key = keys_running.remove(&e.id());
                        let text = panic_text(e);
                        out.errors += 1;
                        key.map(|key| {
                            say(&pb, format!("{} instance {} ({}) panicked: {text}", key.task, key.instance, key.agent));
                            record::from_error(&key, run_id, &RunError::Replay(format!("the episode panicked: {text}")))
                        })
                    }
                };
                pb.inc(1);
                pb.set_message(format!(
                    "{} ✓ of {} · {} tokens · ${:.2}",
                    out.successes,
                    out.finished,
                    out.tokens_in + out.tokens_out,
                    out.cost_usd
                ));
                if let Some(row) = row
                    && writer.send(row).await.is_err()
                {
                    // The writer's own error is returned by close() below.
                    write_failed = true;
                    stopping = true;
                    running.abort_all();
                }
            }
        }
    }
    out.not_started = queue.count();
    pb.finish_and_clear();
    let written = writer.close().await;
    match written {
        Err(e) => Err(e),
        Ok(_) if write_failed => Err(StoreError::WriterGone(
            "the store's writer stopped before the run ended".to_string(),
        )),
        Ok(_) => Ok(out),
    }
}
