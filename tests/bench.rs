//! The evaluator end to end: batch runs over all eleven configurations checked against the
//! store and the report, shards that merge back into the whole, Ctrl-C once and twice (the
//! pool's channel, and real SIGINTs to a `bench` process whose model calls are held), and a
//! `bench` process killed with SIGKILL that resumes without losing or repeating an episode.

#[path = "support/held_model.rs"]
mod held_model;

use infoseeker::agent::{AgentConfig, AgentKind};
use infoseeker::bench::exec::{EpisodeSetup, episode_spec};
use infoseeker::bench::matrix::{EpisodeKey, GenerationKey, Matrix, prompts_hash};
use infoseeker::bench::pool::EpisodeFuture;
use infoseeker::bench::report::{build, load};
use infoseeker::bench::{BenchOptions, BenchOutcome, Executor, run_bench};
use infoseeker::env::{Env, SUITE, TaskId};
use infoseeker::prompt::PromptSet;
use infoseeker::store::migrate;
use infoseeker::store::results::{EpisodeRecord, FINISHED, RunInfo, load_episodes};
use infoseeker::trace::{self, Event};
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use tokio::sync::{Semaphore, mpsc, watch};

const BIN: &str = env!("CARGO_BIN_EXE_infoseeker");
/// A script that parses in some family and fails or wanders in the others.
const SCRIPT: &str = "Check; look; check inventory; Check A; up; left";

fn matrix(agent: AgentKind, config: AgentConfig, instances: Vec<usize>) -> Matrix {
    Matrix {
        suite: SUITE.to_string(),
        tasks: TaskId::ALL.to_vec(),
        instances,
        agents: vec![(agent, config)],
        models: Vec::new(),
        repeats: 1,
        base_seed: None,
        max_steps: 100,
        max_attempts: 20,
        wall_clock_ms: None,
        generation: GenerationKey::default(),
        prompts: prompts_hash(&PromptSet::builtin()),
    }
}

fn run_info() -> RunInfo {
    RunInfo {
        created: "test".into(),
        command_line: "tests/bench.rs".into(),
        suite: SUITE.into(),
        program_version: env!("CARGO_PKG_VERSION").into(),
        shard: None,
    }
}

fn options(traces: Option<PathBuf>, concurrency: usize) -> BenchOptions {
    BenchOptions {
        concurrency,
        traces,
        progress: false,
        run: run_info(),
    }
}

/// The standard executor, except that the scripted agent plays the solver's solution on even
/// instances (so the store holds successes with a known step count) and its script on odd ones.
fn oracle_executor(observer: bool) -> Executor {
    let setup = Arc::new(EpisodeSetup {
        models: BTreeMap::new(),
        prompts: PromptSet::builtin(),
        observer,
    });
    Arc::new(
        move |key: EpisodeKey, trace: Option<PathBuf>| -> EpisodeFuture {
            let mut spec = episode_spec(&setup, &key, trace);
            if key.agent == AgentKind::Scripted && key.instance.is_multiple_of(2) {
                spec.config.script = Env::open(key.task, key.instance)
                    .unwrap()
                    .solve()
                    .expect("certified instances are solvable");
            }
            Box::pin(infoseeker::agent::run_episode(spec))
        },
    )
}

fn no_interrupts() -> watch::Receiver<u32> {
    let (tx, rx) = watch::channel(0);
    // Keep the sender alive for the whole test so the pool keeps listening.
    std::mem::forget(tx);
    rx
}

fn rows(db: &Path) -> Vec<EpisodeRecord> {
    load_episodes(&migrate::open_read_only(db).unwrap()).unwrap()
}

fn scripted_config() -> AgentConfig {
    AgentConfig {
        script: SCRIPT.split(';').map(|s| s.trim().to_string()).collect(),
        ..AgentConfig::default()
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn scripted_and_bayes_over_all_eleven_configurations_agree_with_store_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("r.db");
    let traces = dir.path().join("traces");
    let mut episodes = matrix(AgentKind::Scripted, scripted_config(), (0..4).collect()).episodes();
    episodes.extend(matrix(AgentKind::Bayes, AgentConfig::default(), vec![0]).episodes());
    assert_eq!(episodes.len(), 11 * 4 + 11);
    let out = run_bench(
        migrate::open(&db).unwrap(),
        episodes.clone(),
        oracle_executor(true),
        options(Some(traces.clone()), 4),
        no_interrupts(),
    )
    .await
    .unwrap();
    assert_eq!((out.planned, out.finished, out.skipped), (55, 55, 0));
    assert!(out.complete());

    let stored = rows(&db);
    assert_eq!(stored.len(), 55);
    let keys: HashSet<String> = episodes.iter().map(EpisodeKey::id).collect();
    assert_eq!(
        stored
            .iter()
            .map(|r| r.episode_key.clone())
            .collect::<HashSet<_>>(),
        keys
    );
    for r in &stored {
        assert_eq!(r.status, FINISHED);
        let task: TaskId = r.task.parse().unwrap();
        if r.agent == "scripted" {
            let solution = Env::open(task, r.instance as usize)
                .unwrap()
                .solve()
                .unwrap();
            let oracle = r.instance % 2 == 0;
            assert_eq!(r.success, Some(oracle), "{} {}", r.task, r.instance);
            if oracle {
                assert_eq!(r.steps, Some(solution.len() as i64));
                assert_eq!(r.success_step, Some(solution.len() as i64));
                assert_eq!(r.success_attempt, Some(1));
            }
        }
        if r.success == Some(true) {
            assert_eq!(r.success_step, r.steps, "success ends the episode");
            assert!(r.success_attempt.is_some());
        } else {
            assert_eq!((r.success_step, r.success_attempt), (None, None));
        }
        // The trace on disk ends with the same verdict.
        let path = r.trace_path.as_ref().expect("every episode has a trace");
        assert!(path.starts_with(traces.to_str().unwrap()));
        let events = trace::read(Path::new(path)).unwrap();
        let Some(Event::Summary(s)) = events.last() else {
            panic!("trace {path} has no summary")
        };
        assert_eq!(Some(s.success), r.success);
        assert_eq!(Some(i64::from(s.steps)), r.steps);
        match (s.bits_per_step, r.bits_per_step) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9, "{a} vs {b}"),
            (a, b) => assert_eq!(a, b),
        }
    }

    // The report counts exactly what the store holds.
    let report = build(&load(&[&db]).unwrap());
    assert_eq!(report.rows.len(), 2);
    for (key, row) in &report.rows {
        for task in TaskId::ALL {
            let cell = &row.cells[&task];
            let of_cell: Vec<&EpisodeRecord> = stored
                .iter()
                .filter(|r| key.agent.starts_with(&r.agent) && r.task == task.as_str())
                .collect();
            assert_eq!(cell.n, of_cell.len() as u64);
            assert_eq!(
                cell.successes,
                of_cell.iter().filter(|r| r.success == Some(true)).count() as u64
            );
        }
    }
    let md = report.markdown();
    let scripted_line = md
        .lines()
        .find(|l| l.starts_with("| scripted"))
        .expect("a scripted row");
    // Two of four instances solved in every configuration: 50% with Wilson [15%, 85%].
    assert_eq!(
        scripted_line.matches("50 [15–85] n=4").count(),
        11,
        "{scripted_line}"
    );
    assert!(
        scripted_line.ends_with("50 [36–64] n=44 |"),
        "{scripted_line}"
    );
    assert!(md.lines().any(|l| l.starts_with("| bayes | none |")));
    // The steps curve of the scripted row reaches exactly one half at the longest solution.
    let scripted = report
        .rows
        .iter()
        .find(|(k, _)| k.agent.starts_with("scripted"))
        .unwrap()
        .1;
    let curve = scripted.success_vs_steps();
    assert_eq!(curve.first(), Some(&(0.0, 0.0)));
    assert_eq!(curve.last(), Some(&(100.0, 0.5)));
    assert!(
        curve.windows(2).all(|w| w[0].1 <= w[1].1),
        "a cumulative curve"
    );

    // Rerunning the same list runs nothing and changes nothing.
    let again = run_bench(
        migrate::open(&db).unwrap(),
        episodes,
        oracle_executor(true),
        options(Some(traces), 4),
        no_interrupts(),
    )
    .await
    .unwrap();
    assert_eq!((again.skipped, again.finished), (55, 0));
    assert_eq!(rows(&db), stored);
}

/// An executor whose episodes report their start and then wait for a permit before running.
fn gated_executor(gate: Arc<Semaphore>, started: mpsc::UnboundedSender<EpisodeKey>) -> Executor {
    let inner = oracle_executor(false);
    Arc::new(
        move |key: EpisodeKey, trace: Option<PathBuf>| -> EpisodeFuture {
            let (gate, started, inner) = (gate.clone(), started.clone(), inner.clone());
            Box::pin(async move {
                let _ = started.send(key.clone());
                let _permit = gate.acquire_owned().await.expect("the gate stays open");
                inner(key, trace).await
            })
        },
    )
}

async fn wait_started(rx: &mut mpsc::UnboundedReceiver<EpisodeKey>, n: usize) {
    for _ in 0..n {
        rx.recv().await.expect("an episode starts");
    }
}

/// Starts a bench of `episodes` at concurrency 2 whose episodes wait at a closed gate, and
/// returns once two have started: the run, the gate, and the interrupt sender.
async fn start_two_held(
    db: &Path,
    episodes: &[EpisodeKey],
) -> (
    tokio::task::JoinHandle<Result<BenchOutcome, migrate::StoreError>>,
    Arc<Semaphore>,
    watch::Sender<u32>,
) {
    let gate = Arc::new(Semaphore::new(0));
    let (started_tx, mut started) = mpsc::unbounded_channel();
    let (sig, rx) = watch::channel(0u32);
    let run = tokio::spawn(run_bench(
        migrate::open(db).unwrap(),
        episodes.to_vec(),
        gated_executor(gate.clone(), started_tx),
        options(None, 2),
        rx,
    ));
    wait_started(&mut started, 2).await;
    (run, gate, sig)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ctrl_c_once_lets_running_episodes_finish_and_twice_abandons_them() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("r.db");
    let episodes: Vec<EpisodeKey> =
        matrix(AgentKind::Scripted, scripted_config(), (0..5).collect())
            .episodes()
            .into_iter()
            .take(10)
            .collect();

    // One Ctrl-C while two episodes run: they finish, nothing new starts.
    let (run, gate, sig) = start_two_held(&db, &episodes).await;
    sig.send(1).unwrap();
    // The episodes end only after the interrupt, and the pool looks at interrupts first.
    gate.add_permits(2);
    let first: BenchOutcome = run.await.unwrap().unwrap();
    assert_eq!(
        (first.finished, first.not_started, first.abandoned),
        (2, 8, 0)
    );
    assert!(!first.complete());
    assert_eq!(rows(&db).len(), 2);

    // Two Ctrl-Cs while two run: both are abandoned and not stored.
    let (run, _gate, sig) = start_two_held(&db, &episodes).await;
    sig.send(1).unwrap();
    sig.send(2).unwrap();
    let second = run.await.unwrap().unwrap();
    assert_eq!(second.skipped, 2);
    assert_eq!(second.finished, 0);
    assert_eq!(second.abandoned, 2);
    assert_eq!(second.not_started, 6);
    assert_eq!(rows(&db).len(), 2, "abandoned episodes are not stored");

    // A rerun does the rest, each episode once.
    let gate = Arc::new(Semaphore::new(100));
    let (started_tx, _started) = mpsc::unbounded_channel();
    let third = run_bench(
        migrate::open(&db).unwrap(),
        episodes.clone(),
        gated_executor(gate, started_tx),
        options(None, 2),
        no_interrupts(),
    )
    .await
    .unwrap();
    assert_eq!((third.skipped, third.finished), (2, 8));
    let stored = rows(&db);
    let keys: HashSet<String> = stored.iter().map(|r| r.episode_key.clone()).collect();
    assert_eq!(stored.len(), 10);
    assert_eq!(keys, episodes.iter().map(EpisodeKey::id).collect());
}

fn bench_cmd(db: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args([
        "bench",
        "--tasks",
        "all",
        "--agents",
        "scripted",
        "--script",
        SCRIPT,
        "--no-observer",
        "--quiet",
        "--db",
    ])
    .arg(db)
    .args(extra)
    .stdin(Stdio::null())
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    c
}

fn report(dbs: &[&Path], format: &str) -> String {
    let mut c = Command::new(BIN);
    c.arg("report");
    for db in dbs {
        c.arg("--db").arg(db);
    }
    let out = c.args(["--format", format]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn keys(db: &Path) -> Vec<String> {
    rows(db).into_iter().map(|r| r.episode_key).collect()
}

#[test]
fn shards_of_a_cli_run_merge_into_the_report_of_the_whole() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.db");
    let s0 = dir.path().join("s0.db");
    let s1 = dir.path().join("s1.db");
    for (db, shard) in [(&whole, None), (&s0, Some("0/2")), (&s1, Some("1/2"))] {
        let mut extra = vec!["--instances", "0-5", "--concurrency", "3"];
        if let Some(s) = shard {
            extra.extend(["--shard", s]);
        }
        let out = bench_cmd(db, &extra).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let (all, k0, k1) = (keys(&whole), keys(&s0), keys(&s1));
    assert_eq!(all.len(), 66);
    let (h0, h1): (HashSet<_>, HashSet<_>) = (k0.iter().collect(), k1.iter().collect());
    assert!(h0.is_disjoint(&h1), "shards are disjoint");
    assert_eq!(k0.len() + k1.len(), all.len());
    assert_eq!(
        h0.union(&h1).cloned().cloned().collect::<HashSet<_>>(),
        all.iter().cloned().collect::<HashSet<_>>()
    );
    // Traces go beside each store.
    assert!(dir.path().join("whole-traces").is_dir());

    let merged = report(&[&s0, &s1], "md");
    assert_eq!(merged, report(&[&whole], "md"));
    assert_eq!(report(&[&s0, &s1], "csv"), report(&[&whole], "csv"));
    assert!(merged.contains("n=6 |"));
    // The same file twice counts once, and says so.
    let twice = report(&[&whole, &whole], "md");
    assert!(twice.contains("66 episodes appeared in more than one file"));
    assert_eq!(
        twice.replace(
            "66 episodes appeared in more than one file and were counted once.\n\n",
            ""
        ),
        report(&[&whole], "md")
    );

    // Rerunning changes nothing; a wall-clock budget is a new setting with its own rows.
    let out = bench_cmd(&whole, &["--instances", "0-5"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("66 already finished, 0 finished now"));
    let out = bench_cmd(&whole, &["--instances", "0-1", "--wall-clock", "30"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let md = report(&[&whole], "md");
    assert!(md.contains("| setting |"));
    assert!(
        md.lines()
            .any(|l| l.contains("| wall clock 30 s |") && l.contains("n=2 |"))
    );
    assert_eq!(keys(&whole).len(), 66 + 22);
}

#[test]
fn a_bench_killed_with_sigkill_resumes_without_losing_or_repeating_an_episode() {
    let dir = tempfile::tempdir().unwrap();
    let killed = dir.path().join("killed.db");
    let clean = dir.path().join("clean.db");
    // 11 configurations × 50 instances × 4 repeats: far more than finish before the kill.
    let args = [
        "--instances",
        "0-49",
        "--repeats",
        "4",
        "--concurrency",
        "2",
    ];
    let total = 11 * 50 * 4;

    let mut child = bench_cmd(&killed, &args).spawn().unwrap();
    let finished_so_far = || -> usize {
        rusqlite::Connection::open(&killed)
            .and_then(|c| {
                c.query_row(
                    "SELECT count(*) FROM episodes WHERE status = 'finished'",
                    [],
                    |r| r.get::<_, i64>(0),
                )
            })
            .map_or(0, |n| n as usize)
    };
    while finished_so_far() < 10 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "bench ended before the kill"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let before = keys(&killed);
    assert!(
        before.len() >= 10 && before.len() < total,
        "killed mid-run: {}",
        before.len()
    );
    assert_eq!(
        before.iter().collect::<HashSet<_>>().len(),
        before.len(),
        "no duplicates"
    );

    // The rerun keeps every stored episode and does the rest.
    let before_rows = rows(&killed);
    let out = bench_cmd(&killed, &args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!(
            "{} already finished, {} finished now",
            before.len(),
            total - before.len()
        )),
        "{stdout}"
    );
    let after = rows(&killed);
    assert_eq!(after.len(), total);
    for r in &before_rows {
        assert!(
            after.contains(r),
            "the stored episode {} is unchanged",
            r.episode_key
        );
    }

    let out = bench_cmd(&clean, &args)
        .arg("--no-traces")
        .output()
        .unwrap();
    assert!(out.status.success());
    let mut a = keys(&killed);
    let mut b = keys(&clean);
    a.sort();
    b.sort();
    assert_eq!(a, b, "the same episodes as an uninterrupted run");
    assert_eq!(report(&[&killed], "md"), report(&[&clean], "md"));
    assert_eq!(report(&[&killed], "csv"), report(&[&clean], "csv"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_model_driven_agent_records_its_calls_and_tokens_under_its_model() {
    use infoseeker::llm::Llm;
    use infoseeker::llm::scripted::ScriptedLlm;
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("r.db");
    let mut m = matrix(AgentKind::Vanilla, AgentConfig::default(), vec![0]);
    m.models = vec!["scripted".into()];
    m.max_attempts = 2;
    let episodes = m.episodes();
    assert!(episodes.iter().all(|k| k.model == "scripted"));
    // Every answer is a one-action plan that does not reach the goal: two calls per episode.
    let answer = r#"{"Reasoning": "probe", "Solution Plan": ["Check"]}"#;
    let llm = Arc::new(ScriptedLlm::new(vec![answer; 2 * episodes.len()]));
    let shared: Arc<dyn Llm> = llm.clone();
    let exec = infoseeker::bench::exec::standard(Arc::new(EpisodeSetup {
        models: BTreeMap::from([("scripted".to_string(), shared)]),
        prompts: PromptSet::builtin(),
        observer: false,
    }));
    let out = run_bench(
        migrate::open(&db).unwrap(),
        episodes.clone(),
        exec,
        options(None, 4),
        no_interrupts(),
    )
    .await
    .unwrap();
    assert_eq!(out.finished, 11);
    assert_eq!(
        llm.requests().len(),
        22,
        "one backend shared by every episode"
    );
    let stored = rows(&db);
    assert!(stored.iter().all(|r| r.llm_calls == Some(2)
        && r.attempts == Some(2)
        && r.stop.as_deref() == Some("attempt_budget")
        && r.success == Some(false)));
    assert_eq!(
        out.tokens_in,
        stored
            .iter()
            .map(|r| r.tokens_in.unwrap() as u64)
            .sum::<u64>()
    );
    let md = build(&load(&[&db]).unwrap()).markdown();
    assert!(md.contains("| vanilla | scripted | N_max 2 |"), "{md}");
    assert!(md.contains("| attempt budget |"));
}

/// A `bench` process over six vanilla episodes, two at a time, against `model`.
struct HeldBench {
    child: std::process::Child,
    stderr: std::sync::mpsc::Receiver<String>,
}

impl HeldBench {
    fn start(db: &Path, model: &str) -> HeldBench {
        let mut child = Command::new(BIN)
            .args(["bench", "--tasks", "arm/basic", "--agents", "vanilla"])
            .args(["--model", model, "--cache", "off", "--retries", "0"])
            .args([
                "--instances",
                "0-5",
                "--concurrency",
                "2",
                "--max-attempts",
                "1",
            ])
            .args(["--no-observer", "--quiet", "--db"])
            .arg(db)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let err = child.stderr.take().unwrap();
        let (tx, stderr) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            use std::io::BufRead;
            for line in std::io::BufReader::new(err).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        HeldBench { child, stderr }
    }

    /// Sends SIGINT to this process, as Ctrl-C in its terminal would.
    fn interrupt(&self) {
        let status = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    }

    /// Waits (bounded) for a line of stderr that starts with `start`.
    fn said(&self, start: &str) -> String {
        loop {
            match self.stderr.recv_timeout(std::time::Duration::from_secs(60)) {
                Ok(line) if line.starts_with(start) => return line,
                Ok(_) => {}
                Err(e) => panic!("bench never said {start:?}: {e}"),
            }
        }
    }

    /// Waits (bounded) for the process to end; its status and stdout.
    fn end(mut self) -> (std::process::ExitStatus, String) {
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
        while self.child.try_wait().unwrap().is_none() {
            if std::time::Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("bench did not end");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let out = self.child.wait_with_output().unwrap();
        (out.status, String::from_utf8(out.stdout).unwrap())
    }
}

/// The files under `dir`, at any depth (none when it does not exist).
fn trace_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files.extend(trace_files(&path));
        } else {
            files.push(path);
        }
    }
    files
}

#[test]
fn sigint_once_lets_running_episodes_finish_and_twice_abandons_them_leaving_nothing_half_written() {
    // Every answer is a one-action plan that does not reach the goal: one call per episode.
    let answer = r#"{"Reasoning": "look first", "Solution Plan": ["Check"]}"#;
    let dir = tempfile::tempdir().unwrap();

    // Once: the two running episodes finish and are stored; the other four never start.
    let model = held_model::HeldModel::start(answer);
    let db = dir.path().join("once.db");
    let bench = HeldBench::start(&db, &model.spec);
    model.wait_for(2);
    bench.interrupt();
    let said = bench.said("Interrupted:");
    assert!(said.contains("waiting for the 2 running"), "{said}");
    model.release(100);
    let (status, stdout) = bench.end();
    assert!(!status.success(), "an interrupted run is not complete");
    assert!(
        stdout.contains("6 episodes planned: 0 already finished, 2 finished now (0 successes), 0 model errors, 0 errors, 0 abandoned, 4 not started"),
        "{stdout}"
    );
    assert_eq!(model.arrived(), 2, "no episode started after the interrupt");
    let stored = rows(&db);
    assert_eq!(stored.len(), 2);
    assert!(stored.iter().all(|r| r.status == FINISHED
        && r.stop.as_deref() == Some("attempt_budget")
        && r.llm_calls == Some(1)));
    let traces = trace_files(&dir.path().join("once-traces"));
    assert_eq!(traces.len(), 2, "{traces:?}");
    for t in &traces {
        assert!(
            matches!(trace::read(t).unwrap().last(), Some(Event::Summary(_))),
            "{} is whole",
            t.display()
        );
    }

    // Twice: the two running episodes are abandoned; no row, no trace, the store intact.
    let model = held_model::HeldModel::start(answer);
    let db = dir.path().join("twice.db");
    let bench = HeldBench::start(&db, &model.spec);
    model.wait_for(2);
    bench.interrupt();
    bench.said("Interrupted:");
    bench.interrupt();
    bench.said("Second interrupt:");
    let (status, stdout) = bench.end();
    assert!(!status.success());
    assert!(
        stdout.contains(
            "0 finished now (0 successes), 0 model errors, 0 errors, 2 abandoned, 4 not started"
        ),
        "{stdout}"
    );
    assert_eq!(rows(&db).len(), 0, "abandoned episodes are not stored");
    let check: String = rusqlite::Connection::open(&db)
        .unwrap()
        .query_row("PRAGMA integrity_check", [], |r| r.get(0))
        .unwrap();
    assert_eq!(check, "ok");
    let traces = trace_files(&dir.path().join("twice-traces"));
    assert!(traces.is_empty(), "half-written traces left: {traces:?}");

    // The same command again runs all six, each once.
    model.release(100);
    let (status, stdout) = HeldBench::start(&db, &model.spec).end();
    assert!(status.success(), "{stdout}");
    assert!(
        stdout.contains("0 already finished, 6 finished now"),
        "{stdout}"
    );
    assert_eq!(rows(&db).len(), 6);
    assert_eq!(model.arrived(), 2 + 6);
}
