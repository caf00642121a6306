//! Bridged environments end to end: a tiny Python bridge driven by every agent with scripted
//! model answers to a success, through each way a bridge can fail (crash, malformed line,
//! timeout, wrong protocol version) to an `env_error` with its stderr tail and no process left
//! behind, the documentation's example bridge, the command line (`--bridges` before or after
//! the subcommand), structured output constrained to a declared action set, and `bench` killed
//! with SIGKILL resuming over a bridged task.

use infoseeker::agent::{AgentConfig, AgentKind, EpisodeResult, EpisodeSpec, run_episode};
use infoseeker::env::TaskId;
use infoseeker::env::bridge::BridgeConfig;
use infoseeker::env::bridge::registry;
use infoseeker::llm::Llm;
use infoseeker::llm::scripted::ScriptedLlm;
use infoseeker::trace::{Event, NoteKind, Phase, StopReason};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

const BIN: &str = env!("CARGO_BIN_EXE_infoseeker");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The interpreter the bridges run under: `INFOSEEKER_PYTHON` (the CI's venv) or `python3`.
fn python() -> String {
    std::env::var("INFOSEEKER_PYTHON").unwrap_or_else(|_| "python3".to_string())
}

fn config(name: &str, script: &Path, args: &[&str], step_timeout: Duration) -> BridgeConfig {
    let mut command = vec![python(), script.display().to_string()];
    command.extend(args.iter().map(|a| a.to_string()));
    BridgeConfig {
        name: name.to_string(),
        command,
        cwd: None,
        step_timeout,
        start_timeout: Duration::from_secs(120),
    }
}

fn tiny_path() -> PathBuf {
    root().join("tests/bridges/tiny.py")
}

/// Every bridge of this test binary, registered once (the registry is the process's).
fn registered() {
    static ONCE: OnceLock<()> = OnceLock::new();
    ONCE.get_or_init(|| {
        let t = tiny_path();
        let s = Duration::from_secs(20);
        registry::install(vec![
            config("tiny", &t, &[], s),
            config("tiny-crash", &t, &["--fail", "crash", "--at", "2"], s),
            config("tiny-malformed", &t, &["--fail", "malformed"], s),
            config(
                "tiny-hang",
                &t,
                &["--fail", "hang"],
                Duration::from_millis(500),
            ),
            config("tiny-version", &t, &["--fail", "version"], s),
            config(
                "tiny-upgraded",
                &t,
                &["--fail", "version", "--started", &started_file()],
                s,
            ),
            config("tiny-refuse", &t, &["--fail", "refuse"], s),
            config("example", &root().join("bridges/example/bridge.py"), &[], s),
            config(
                "tiny-pid",
                &t,
                &["--pid-file", &pid_file().display().to_string()],
                s,
            ),
        ]);
    });
}

fn task(id: &str) -> TaskId {
    registered();
    id.parse().unwrap_or_else(|e| panic!("{id}: {e}"))
}

fn spec(task: TaskId, agent: AgentKind, answers: Vec<String>) -> EpisodeSpec {
    let mut spec = EpisodeSpec::new(task, 0, agent);
    spec.llm = Some(Arc::new(ScriptedLlm::new(answers)) as Arc<dyn Llm>);
    spec
}

async fn run(spec: EpisodeSpec) -> EpisodeResult {
    run_episode(spec).await.expect("the episode runs")
}

fn plan_answer(key: &str, plan: &[&str]) -> String {
    format!(
        "```json\n{}\n```",
        json!({"Reasoning": "walk to the door", key: plan})
    )
}

fn steps(r: &EpisodeResult) -> Vec<(Phase, String)> {
    r.events
        .iter()
        .filter_map(|e| match e {
            Event::Action { phase, action, .. } => Some((*phase, action.clone())),
            _ => None,
        })
        .collect()
}

fn notes(r: &EpisodeResult, kind: NoteKind) -> Vec<String> {
    r.events
        .iter()
        .filter_map(|e| match e {
            Event::Note { kind: k, text, .. } if *k == kind => Some(text.clone()),
            _ => None,
        })
        .collect()
}

/// Instance 0 of the corridor: the door is two steps ahead.
const WALK: [&str; 2] = ["forward", "forward"];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_agent_reaches_the_goal_of_a_bridged_task() {
    let corridor = task("tiny/corridor");
    assert_eq!(corridor.as_str(), "tiny/corridor");
    assert!(!corridor.is_perturbed());
    assert!(task("tiny/corridor-swapped").is_perturbed());
    assert_eq!(corridor.instances(), 50);

    // InfoSeeker: a look, no surprise, the walk.
    let seek =
        json!({"Reasoning": "look first", "Steps": [{"Goal": "see", "Action Plan": ["look"]}]});
    let answers = vec![
        seek.to_string(),
        "- the door is two steps ahead".to_string(),
        plan_answer("Solution Plan", &WALK),
    ];
    let r = run(spec(corridor, AgentKind::Infoseeker, answers)).await;
    assert!(r.summary.success, "infoseeker: {:?}", r.summary);
    assert_eq!(steps(&r)[0], (Phase::Seek, "look".to_string()));
    assert_eq!(r.summary.steps, 3);
    // The bridge's words reached the model: its domain and goal are in the prompts.
    let first = match &r.events[..] {
        [_, rest @ ..] => rest.iter().find_map(|e| match e {
            Event::Llm { request, .. } => Some(request.messages[0].content.clone()),
            _ => None,
        }),
        [] => None,
    }
    .unwrap();
    assert!(first.contains("You stand in a corridor") && first.contains("reach the door"));

    // Vanilla and ICL: one plan each; ICL is shown the bridge's example.
    for (agent, key) in [
        (AgentKind::Vanilla, "Solution Plan"),
        (AgentKind::Icl, "Full Plan"),
    ] {
        let r = run(spec(corridor, agent, vec![plan_answer(key, &WALK)])).await;
        assert!(r.summary.success, "{agent}: {:?}", r.summary);
        if agent == AgentKind::Icl {
            assert_eq!(notes(&r, NoteKind::Info), ["examples: the bridge's own"]);
        }
    }

    // ReAct with the bridge's examples, then zero-shot on the task that has none.
    let answers = vec![
        "think: walk".into(),
        "> forward\n".into(),
        "> forward\n".into(),
    ];
    let r = run(spec(corridor, AgentKind::React, answers)).await;
    assert!(r.summary.success, "react: {:?}", r.summary);
    assert_eq!(notes(&r, NoteKind::Info), ["examples: the bridge's own"]);
    let swapped = task("tiny/corridor-swapped");
    let answers = vec!["> back\n".into(), "> back\n".into()];
    let r = run(spec(swapped, AgentKind::React, answers)).await;
    assert!(r.summary.success, "react zero-shot: {:?}", r.summary);
    assert_eq!(
        notes(&r, NoteKind::Info),
        ["zero-shot: the bridge gives no examples for this task"]
    );

    // LLM3: the first plan walks one step and fails; the bridge is reset to the same instance,
    // so the second plan needs both steps again (without the reset one would do).
    for agent in [AgentKind::Llm3Backtrack, AgentKind::Llm3Scratch] {
        let answers = vec![
            plan_answer("Full Plan", &["forward", "fly"]),
            plan_answer("Full Plan", &WALK),
        ];
        let r = run(spec(corridor, agent, answers)).await;
        assert!(r.summary.success, "{agent}: {:?}", r.summary);
        assert!(
            r.events
                .iter()
                .any(|e| matches!(e, Event::Reset { attempt: 2 }))
        );
        assert_eq!(
            r.summary.steps, 4,
            "{agent}: reset to the start of the same instance"
        );
    }

    // AdaPlanner through the generic act(text) method: a failing first solution, then a fix
    // that resumes at its second step.
    let first = "```python\ndef solution(agent, start_from=1):\n    if start_from <= 1:\n        # [Step 1] look\n        observation = agent.act('look')\n    if start_from <= 2:\n        # [Step 2] a wrong expectation\n        assert False, f'ERROR in [Step 2]: not yet'\n```";
    let second = "def solution(agent, start_from=1):\n    if start_from <= 1:\n        # [Step 1] look\n        observation = agent.act('look')\n    if start_from <= 2:\n        # [Step 2] walk\n        agent.act('forward')\n        agent.act('forward')\n";
    let answers = vec![first.into(), "No".into(), second.into(), "[Step 2]".into()];
    let r = run(spec(corridor, AgentKind::Adaplanner, answers)).await;
    assert!(r.summary.success, "adaplanner: {:?}", r.summary);
    assert_eq!(r.summary.steps, 3);

    // Human: typed lines.
    let (tx, rx) = tokio::sync::mpsc::channel(8);
    for a in WALK {
        tx.send(a.to_string()).await.unwrap();
    }
    let mut s = EpisodeSpec::new(corridor, 0, AgentKind::Human);
    s.human = Some(rx);
    assert!(run(s).await.summary.success, "human");

    // Scripted.
    let mut s = EpisodeSpec::new(corridor, 0, AgentKind::Scripted);
    s.config = AgentConfig {
        script: WALK.map(str::to_string).to_vec(),
        ..AgentConfig::default()
    };
    let r = run(s).await;
    assert!(r.summary.success, "scripted");
    // The playground's record of the bridge: goal, drawing, actions and truth at the start,
    // the drawing after each step.
    let states = notes(&r, NoteKind::EnvState);
    assert_eq!(states.len(), 3, "{states:?}");
    assert!(states[0].contains("\"truth\":\"nothing hidden\"") && states[0].contains("[door]"));
}

/// The schemas of an episode's model calls, in order.
fn schemas(r: &EpisodeResult) -> Vec<serde_json::Value> {
    r.events
        .iter()
        .filter_map(|e| match e {
            Event::Llm { request, .. } => request.schema.clone(),
            _ => None,
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn structured_output_allows_exactly_a_declared_action_set() {
    // The corridor declares its actions: every planned action must be one of them.
    let mut s = spec(
        task("tiny/corridor"),
        AgentKind::Vanilla,
        vec![plan_answer("Solution Plan", &WALK)],
    );
    s.generation.structured = true;
    let r = run(s).await;
    assert!(r.summary.success, "{:?}", r.summary);
    let schema = schemas(&r);
    assert_eq!(
        schema[0]["properties"]["Solution Plan"]["items"]["pattern"],
        "^(forward|back|look)$"
    );
    // The swapped corridor declares none: an action is any one line.
    let mut s = spec(
        task("tiny/corridor-swapped"),
        AgentKind::Infoseeker,
        vec![
            json!({"Reasoning": "r", "Steps": [{"Goal": "g", "Action Plan": ["look"]}]})
                .to_string(),
        ],
    );
    s.generation.structured = true;
    let r = run(s).await;
    let pattern = &schemas(&r)[0]["properties"]["Steps"]["items"]["properties"]["Action Plan"]["items"]
        ["pattern"];
    assert_eq!(pattern, "^[^\\n]{1,200}$");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_reference_agent_refuses_a_bridged_task_plainly() {
    let err = run_episode(EpisodeSpec::new(task("tiny/corridor"), 0, AgentKind::Bayes))
        .await
        .unwrap_err()
        .to_string();
    assert!(err.contains("hypothesis space"), "{err}");
    assert!(infoseeker::bayes::observer::for_task(task("tiny/corridor"), 0).is_none());
}

/// Whether process `pid` still exists (a zombie counts: it was not reaped).
fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// The pid the tiny bridge logs to stderr when it starts.
fn logged_pid(text: &str) -> u32 {
    let at = text
        .find("pid ")
        .expect("the stderr tail has the start line")
        + 4;
    text[at..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|d| d.parse().ok())
        .expect("a pid")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_failure_of_a_bridge_ends_the_episode_as_env_error_with_its_stderr_tail() {
    for (bridge, says, stderr) in [
        (
            "tiny-crash",
            "ended (exit status: 3)",
            "failing on purpose (crash) at step 2",
        ),
        (
            "tiny-malformed",
            "wrote a malformed line",
            "failing on purpose (malformed)",
        ),
        (
            "tiny-hang",
            "gave no answer within 500ms",
            "failing on purpose (hang)",
        ),
        (
            "tiny-upgraded",
            "speaks protocol version 99",
            "tiny bridge started",
        ),
        (
            "tiny-refuse",
            "refused: I refuse",
            "failing on purpose (refuse)",
        ),
    ] {
        let t = task(&format!("{bridge}/corridor"));
        let mut s = EpisodeSpec::new(t, 0, AgentKind::Scripted);
        s.config.script = ["look", "forward", "forward"].map(str::to_string).to_vec();
        let started = std::time::Instant::now();
        let r = run(s).await;
        assert!(
            started.elapsed() < Duration::from_secs(15),
            "{bridge}: no hang"
        );
        assert_eq!(r.summary.stop, StopReason::EnvError, "{bridge}");
        assert!(!r.summary.success);
        let errors = notes(&r, NoteKind::EnvError);
        assert_eq!(errors.len(), 1, "{bridge}: {errors:?}");
        let e = &errors[0];
        assert!(e.contains(says), "{bridge}: {e}");
        assert!(e.contains(stderr), "{bridge}: the stderr tail is kept: {e}");
        assert!(
            !alive(logged_pid(e)),
            "{bridge}: the bridge process is gone"
        );
        assert!(matches!(r.events.last(), Some(Event::Summary(_))));
    }
    // The words a person reads for the new stop reason.
    assert_eq!(StopReason::EnvError.words(), "environment error");
}

/// The marker of the `tiny-upgraded` bridge's first start.
fn started_file() -> String {
    let p = std::env::temp_dir().join(format!("infoseeker-tiny-started-{}", std::process::id()));
    let _ = std::fs::remove_file(&p);
    p.display().to_string()
}

#[test]
fn a_bridge_of_another_protocol_version_is_refused_at_registration() {
    registered();
    let err = "tiny-version/corridor"
        .parse::<TaskId>()
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("speaks protocol version 99; this program speaks 1"),
        "{err}"
    );
    assert!(
        err.contains("tiny bridge started"),
        "the stderr tail: {err}"
    );
    assert!(!alive(logged_pid(&err)), "the refused bridge is gone");
}

/// Where the `tiny-pid` bridge writes its process id.
fn pid_file() -> PathBuf {
    std::env::temp_dir().join(format!("infoseeker-tiny-pid-{}", std::process::id()))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_bridge_process_ends_with_its_episode() {
    let t = task("tiny-pid/corridor");
    for (script, agent) in [
        (&WALK[..], AgentKind::Scripted),
        (&["look"][..], AgentKind::Scripted),
    ] {
        let _ = std::fs::remove_file(pid_file());
        let mut s = EpisodeSpec::new(t, 0, agent);
        s.config.script = script.iter().map(|a| a.to_string()).collect();
        let r = run(s).await;
        assert_eq!(r.summary.success, script.len() == 2);
        let pid: u32 = std::fs::read_to_string(pid_file())
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        assert!(
            !alive(pid),
            "no bridge process outlives its episode ({script:?})"
        );
    }
}

#[test]
fn the_documented_example_bridge_is_the_file_the_tests_run() {
    let doc = std::fs::read_to_string(root().join("docs/bridge.md")).unwrap();
    let file = std::fs::read_to_string(root().join("bridges/example/bridge.py")).unwrap();
    let block = doc
        .split("```python\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("docs/bridge.md shows the example in a python block");
    assert_eq!(
        block, file,
        "docs/bridge.md shows bridges/example/bridge.py as it is"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_documented_example_bridge_plays_to_success() {
    let counter = task("example/counter");
    // Instance 3: the counter must reach 5.
    let mut s = EpisodeSpec::new(counter, 3, AgentKind::Scripted);
    s.config.script = ["check", "add", "add", "add", "add", "add"]
        .map(str::to_string)
        .to_vec();
    let r = run(s).await;
    assert!(r.summary.success, "{:?}", r.summary);
    assert_eq!(r.summary.steps, 6);
}

fn bridges_file(dir: &Path) -> PathBuf {
    let path = dir.join("bridges.toml");
    let text = format!(
        "[[bridge]]\nname = \"tiny\"\ncommand = [{:?}, {:?}]\nstep_timeout = 20\n",
        python(),
        tiny_path().display().to_string()
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn cli(file: &Path, args: &[&str]) -> std::process::Output {
    Command::new(BIN)
        .args(args)
        .arg("--bridges")
        .arg(file)
        .env("XDG_CONFIG_HOME", file.parent().unwrap())
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

#[test]
fn bridged_tasks_on_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let file = bridges_file(dir.path());
    let out = cli(&file, &["list", "tasks"]);
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(
        &rows[11..],
        ["tiny/corridor", "tiny/corridor-swapped"],
        "{text}"
    );

    let out = cli(&file, &["list", "agents"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("built-in tasks only"));

    let out = cli(
        &file,
        &[
            "run",
            "--task",
            "tiny/corridor",
            "--agent",
            "scripted",
            "--script",
            "forward; forward",
        ],
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("Success after 2 steps"),
        "{text}"
    );
    assert!(
        !text.contains("nothing hidden"),
        "the truth is not printed: {text}"
    );

    // ReAct from a file of answers, zero-shot on the swapped corridor.
    let answers = dir.path().join("answers.json");
    std::fs::write(&answers, json!(["> back", "> back"]).to_string()).unwrap();
    let model = format!("scripted:{}", answers.display());
    let out = cli(
        &file,
        &[
            "run",
            "--task",
            "tiny/corridor-swapped",
            "--agent",
            "react",
            "--model",
            &model,
        ],
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("Success after 2 steps") && text.contains("zero-shot"),
        "{text}"
    );

    // Line mode.
    let mut child = Command::new(BIN)
        .args(["env", "tiny/corridor", "--json", "--bridges"])
        .arg(&file)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"forward\nforward\n")
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("\"goal_reached\":true"), "{text}");

    // The reference agent says why it cannot run; unknown names say what exists.
    let out = cli(
        &file,
        &["run", "--task", "tiny/corridor", "--agent", "bayes"],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("hypothesis space"));
    let out = cli(
        &file,
        &[
            "run",
            "--task",
            "tiny/nothing",
            "--agent",
            "scripted",
            "--script",
            "x",
        ],
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("bridge 'tiny' has no task 'nothing'"));
    // A bad bridge file is refused with its reason.
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[[bridge]]\nname = \"x\"\ncommand = \"python3 x.py\"\n",
    )
    .unwrap();
    let out = cli(&bad, &["list", "tasks"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.toml"));
}

/// `--bridges FILE` before the subcommand, as a global option is usually given.
#[test]
fn the_bridge_file_is_taken_before_the_subcommand_too() {
    let dir = tempfile::tempdir().unwrap();
    let file = bridges_file(dir.path());
    let before = |args: &[&str]| {
        Command::new(BIN)
            .arg("--bridges")
            .arg(&file)
            .args(args)
            .env("XDG_CONFIG_HOME", dir.path().join("empty"))
            .stdin(Stdio::null())
            .output()
            .unwrap()
    };
    let out = before(&["list", "tasks"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("tiny/corridor-swapped"),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = before(&[
        "run",
        "--task",
        "tiny/corridor",
        "--agent",
        "scripted",
        "--script",
        "forward; forward",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("Success after 2 steps"),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The playground's own options stay refused before another subcommand, saying where
    // they go.
    let out = Command::new(BIN)
        .args(["--task", "tiny/corridor", "list", "tasks"])
        .arg("--bridges")
        .arg(&file)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("--task is the playground's option") && err.contains("not before `list`"),
        "{err}"
    );
}

#[test]
fn a_bench_over_a_bridged_task_killed_with_sigkill_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let file = bridges_file(dir.path());
    let db = dir.path().join("r.db");
    let args = [
        "bench",
        "--tasks",
        "tiny/corridor,tiny/corridor-swapped",
        "--agents",
        "scripted",
        "--script",
        "look; forward; forward",
        "--instances",
        "0-49",
        "--repeats",
        "2",
        "--concurrency",
        "2",
        "--quiet",
        "--db",
    ];
    let total = 2 * 50 * 2;
    let bench = || {
        let mut c = Command::new(BIN);
        c.args(args).arg(&db).arg("--bridges").arg(&file);
        c.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c
    };
    let finished = || -> usize {
        rusqlite::Connection::open(&db)
            .and_then(|c| {
                c.query_row(
                    "SELECT count(*) FROM episodes WHERE status = 'finished'",
                    [],
                    |r| r.get::<_, i64>(0),
                )
            })
            .map_or(0, |n| n as usize)
    };
    let mut child = bench().spawn().unwrap();
    while finished() < 10 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "bench ended before the kill"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = finished();
    assert!(before >= 10 && before < total, "killed mid-run: {before}");
    let out = bench().output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains(&format!(
            "{before} already finished, {} finished now",
            total - before
        )),
        "{stdout}"
    );
    assert_eq!(finished(), total);
    // Instances 0, 3, 6, ... have a corridor of two: the basic task succeeds there.
    let report = Command::new(BIN)
        .args(["report", "--db"])
        .arg(&db)
        .arg("--bridges")
        .arg(&file)
        .output()
        .unwrap();
    let md = String::from_utf8_lossy(&report.stdout);
    assert!(
        md.contains("tiny/corridor") && md.contains("no hypothesis space"),
        "{md}"
    );
}
