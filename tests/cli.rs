//! The binary end to end, as a user runs it: `run --json` and its summary line, `--trace`
//! then `--model replay:FILE` for every model-driven agent, `--prompts DIR` and prompt
//! validation, the wall-clock budget against a model call in flight, and every `list` output
//! row by row. Every run has a private home, so no cache, key or config of the machine leaks in.

#[path = "support/held_model.rs"]
mod held_model;
#[path = "support/prereq.rs"]
mod prereq;
#[path = "support/scripts.rs"]
mod scripts;

use held_model::HeldModel;
use infoseeker::agent::AgentKind;
use infoseeker::env::TaskId;
use infoseeker::prompt::{BUILTIN, PromptError, PromptSet, placeholders};
use infoseeker::trace::{Event, Marks, Phase, StopReason, headline};
use regex::Regex;
use scripts::{VARIANTS, Variant, inputs, solution};
use serde_json::{Value, json};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_infoseeker");

/// The binary with `home` as its home, config, cache and data directories, and none of the
/// machine's keys, endpoints or model path.
fn cmd(home: &Path) -> Command {
    let mut c = Command::new(BIN);
    c.env("HOME", home)
        .env("XDG_CONFIG_HOME", home.join("config"))
        .env("XDG_CACHE_HOME", home.join("cache"))
        .env("XDG_DATA_HOME", home.join("data"));
    for var in [
        "OPENAI_API_KEY",
        "OPENAI_COMPAT_API_KEY",
        "GEMINI_API_KEY",
        "OPENAI_BASE_URL",
        "GEMINI_BASE_URL",
        "OLLAMA_HOST",
        "INFOSEEKER_MODEL",
        "NO_COLOR",
    ] {
        c.env_remove(var);
    }
    c.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn run_ok(c: &mut Command) -> String {
    let out = c.output().expect("the binary runs");
    assert!(
        out.status.success(),
        "{:?} failed:\n{}",
        c,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

/// The embedded model's installed file, or `None` after the prerequisite check said why it is
/// missing (under CI a missing file fails the test there).
fn installed_model() -> Option<PathBuf> {
    let real = infoseeker::llm::local::default_model_path()
        .ok()
        .filter(|p| p.is_file());
    let missing = real
        .is_none()
        .then(|| "the embedded model is not installed (run `infoseeker model fetch`)".to_string());
    if prereq::available(missing) {
        real
    } else {
        None
    }
}

fn write_answers(dir: &Path, name: &str, answers: &[String]) -> PathBuf {
    let p = dir.join(format!("{name}.json"));
    std::fs::write(&p, serde_json::to_string(answers).expect("json")).expect("write answers");
    p
}

/// `run` of a variant on `task` with a `--model`, writing its trace to `trace`.
fn run_cmd(home: &Path, v: &Variant, task: TaskId, model: &str, trace: &Path) -> Command {
    let mut c = cmd(home);
    c.args(["run", "--task", task.as_str(), "--instance", "0"])
        .args(["--agent", v.agent.as_str()])
        .args(v.switches)
        .args(["--model", model, "--json", "--trace"])
        .arg(trace);
    c
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(str::to_string)
        .collect()
}

fn parse(line: &str) -> Value {
    serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"))
}

/// The keys of the summary line, as the README lists them.
const SUMMARY_KEYS: [&str; 13] = [
    "success",
    "steps",
    "attempts",
    "llm_calls",
    "tokens_in",
    "tokens_out",
    "tokens_estimated",
    "wall_ms",
    "stop",
    "cost_usd",
    "success_phase",
    "bits_per_step",
    "failure",
];

/// What the summary line must say, counted from the trace's events.
fn check_summary(summary: &Value, events: &[Event], who: &str) {
    let keys: BTreeSet<&str> = summary
        .as_object()
        .expect("an object")
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(keys, SUMMARY_KEYS.into_iter().collect(), "{who}: {summary}");
    let count = |f: &dyn Fn(&Event) -> bool| events.iter().filter(|e| f(e)).count() as u64;
    let steps = count(&|e| matches!(e, Event::Action { .. }));
    assert_eq!(summary["steps"], json!(steps), "{who}");
    assert_eq!(
        summary["attempts"],
        json!(count(&|e| matches!(e, Event::Attempt { .. }))),
        "{who}"
    );
    assert_eq!(
        summary["llm_calls"],
        json!(count(&|e| matches!(e, Event::Llm { .. }))),
        "{who}"
    );
    let tokens = |out: bool| -> u64 {
        events
            .iter()
            .filter_map(|e| match e {
                Event::Llm {
                    response: Some(r), ..
                } => Some(if out {
                    r.usage.tokens_out
                } else {
                    r.usage.tokens_in
                }),
                _ => None,
            })
            .sum()
    };
    assert_eq!(summary["tokens_in"], json!(tokens(false)), "{who}");
    assert_eq!(summary["tokens_out"], json!(tokens(true)), "{who}");
    let estimated = events
        .iter()
        .any(|e| matches!(e, Event::Llm { response: Some(r), .. } if r.usage.estimated));
    assert_eq!(summary["tokens_estimated"], json!(estimated), "{who}");
    let bits: f64 = events
        .iter()
        .filter_map(|e| match e {
            Event::Belief { bits_learned, .. } => Some(*bits_learned),
            _ => None,
        })
        .sum();
    let per_step = summary["bits_per_step"].as_f64().expect("the observer ran");
    assert!(
        (per_step - bits / steps.max(1) as f64).abs() < 1e-9,
        "{who}: {per_step} against {bits} bits over {steps} steps"
    );
    assert!(summary["wall_ms"].is_u64(), "{who}");
    // Where the goal was reached: the phase of the action that reached it.
    let winner = events.iter().find_map(|e| match e {
        Event::Action {
            phase,
            goal_reached: true,
            ..
        } => Some(*phase),
        _ => None,
    });
    let phase = winner.map(|p| if p == Phase::Seek { "seek" } else { "task" });
    assert_eq!(summary["success_phase"], json!(phase), "{who}");
    assert_eq!(
        summary["cost_usd"],
        Value::Null,
        "{who}: no price for scripted"
    );
    // The trace's own summary says the same.
    let Some(Event::Summary(s)) = events.last() else {
        panic!("{who}: the trace ends with its summary")
    };
    assert_eq!(summary["success"], json!(s.success), "{who}");
    assert_eq!(summary["stop"], json!(s.stop), "{who}");
    assert_eq!(summary["wall_ms"], json!(s.wall_ms), "{who}");
    assert_eq!(summary["failure"], json!(s.failure), "{who}");
}

#[test]
fn run_json_prints_every_trace_event_then_a_summary_line_of_the_episode() {
    let home = tempfile::tempdir().expect("tempdir");
    let task = TaskId::ArmPerturbed;
    let v = VARIANTS[0];
    assert_eq!(v.agent, AgentKind::Infoseeker);
    let answers = write_answers(home.path(), "a", &inputs(&v, task));
    let trace = home.path().join("t.jsonl");
    let model = format!("scripted:{}", answers.display());
    let stdout = run_ok(&mut run_cmd(home.path(), &v, task, &model, &trace));
    let printed: Vec<&str> = stdout.lines().collect();
    let recorded = lines(&trace);
    // Every event as recorded, byte for byte, then the summary line instead of the trace's.
    assert_eq!(printed.len(), recorded.len());
    assert_eq!(
        printed[..printed.len() - 1],
        recorded[..recorded.len() - 1]
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>()[..]
    );
    let events = infoseeker::trace::read(&trace).expect("the trace reads back");
    let summary = parse(printed[printed.len() - 1]);
    check_summary(&summary, &events, "infoseeker");
    // The scripted episode, counted by hand: attempt 1 seeks (a probe and an invalid
    // action) and plans one invalid action; attempt 2 seeks the same way and plans the
    // solution. Three calls (seek, extract, plan) per attempt.
    let plan = solution(task, 0);
    assert_eq!(summary["success"], json!(true));
    assert_eq!(summary["stop"], json!("success"));
    assert_eq!(summary["steps"], json!(5 + plan.len()));
    assert_eq!(summary["attempts"], json!(2));
    assert_eq!(summary["llm_calls"], json!(6));
    assert_eq!(summary["success_phase"], json!("task"));
    assert_eq!(summary["failure"], Value::Null);
    // The arm's offset was learned on the way: some bits per step.
    assert!(summary["bits_per_step"].as_f64() > Some(0.0), "{summary}");
}

#[test]
fn run_json_names_the_failure_information_seeking_or_downstream() {
    let home = tempfile::tempdir().expect("tempdir");
    let task = TaskId::ArmPerturbed;
    // Scripted agents that stop short of the goal: one only checks (the offset stays
    // unknown); one plays the reference agent's probes (after which it knows the offset)
    // and stops before its plan.
    let mut spec = infoseeker::agent::EpisodeSpec::new(task, 0, AgentKind::Bayes);
    spec.observer = infoseeker::bayes::observer::for_task(task, 0);
    let bayes = tokio::runtime::Runtime::new()
        .expect("runtime")
        .block_on(infoseeker::agent::run_episode(spec))
        .expect("bayes runs");
    let probes: Vec<String> = bayes
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Action {
                phase: Phase::Probe,
                action,
                ..
            } => Some(action.clone()),
            _ => None,
        })
        .collect();
    assert!(!probes.is_empty());
    for (script, failure, certain) in [
        ("Check; Check".to_string(), "information-seeking", false),
        (probes.join("; "), "downstream", true),
    ] {
        let trace = home.path().join("f.jsonl");
        let mut c = cmd(home.path());
        c.args(["run", "--task", task.as_str(), "--agent", "scripted"])
            .args(["--script", &script, "--json", "--trace"])
            .arg(&trace);
        let stdout = run_ok(&mut c);
        let summary = parse(stdout.lines().last().expect("a summary line"));
        let events = infoseeker::trace::read(&trace).expect("the trace reads back");
        check_summary(&summary, &events, &script);
        assert_eq!(summary["success"], json!(false), "{script}");
        assert_eq!(summary["stop"], json!("agent_ended"), "{script}");
        assert_eq!(summary["llm_calls"], json!(0), "{script}");
        assert_eq!(summary["failure"], json!(failure), "{script}: {summary}");
        assert_eq!(summary["success_phase"], Value::Null, "{script}");
        // The observer's last word agrees: one hypothesis left exactly when it is downstream.
        let left = events.iter().rev().find_map(|e| match e {
            Event::Belief { hypotheses, .. } => Some(*hypotheses),
            _ => None,
        });
        assert_eq!(left == Some(1), certain, "{script}: {left:?}");
    }
}

/// A trace line with its times masked: the header's `started_at` and the summary's
/// `wall_ms`. Nothing else is touched (a replayed call keeps its recorded `latency_ms`).
fn mask_times(line: &str) -> String {
    let started = Regex::new(r#""started_at":"[^"]*""#).expect("regex");
    let wall = Regex::new(r#""wall_ms":\d+"#).expect("regex");
    let line = started.replace(line, r#""started_at":"<time>""#);
    wall.replace(&line, r#""wall_ms":<ms>"#).into_owned()
}

#[test]
fn every_model_driven_agent_replays_its_recorded_trace_byte_for_byte() {
    let home = tempfile::tempdir().expect("tempdir");
    let mut replayed = 0;
    for task in [TaskId::ArmPerturbed, TaskId::PaintWronglabel] {
        for (i, v) in VARIANTS
            .iter()
            .enumerate()
            .filter(|(_, v)| v.agent.needs_model())
        {
            let who = format!("{} on {task}", v.name());
            let answers = write_answers(home.path(), &format!("a{i}"), &inputs(v, task));
            let rec = home.path().join(format!("rec{i}.jsonl"));
            let rep = home.path().join(format!("rep{i}.jsonl"));
            let model = format!("scripted:{}", answers.display());
            let out_rec = run_ok(&mut run_cmd(home.path(), v, task, &model, &rec));
            let replay = format!("replay:{}", rec.display());
            let out_rep = run_ok(&mut run_cmd(home.path(), v, task, &replay, &rep));
            let (a, b) = (lines(&rec), lines(&rep));
            assert_eq!(a.len(), b.len(), "{who}");
            // The header names where the answers came from; everything else is the same.
            let (ha, hb) = (parse(&a[0]), parse(&b[0]));
            assert_eq!(ha["model"], json!("scripted"), "{who}");
            assert_eq!(hb["model"], json!(replay), "{who}");
            assert_eq!(ha["agent_config"], json!(v.config().as_map()), "{who}");
            let unnamed = |l: &str, name: &str| l.replacen(name, "<model>", 1);
            assert_eq!(
                mask_times(&unnamed(&a[0], r#""model":"scripted""#)),
                mask_times(&unnamed(&b[0], &format!(r#""model":"{replay}""#))),
                "{who}: header"
            );
            for (n, (x, y)) in a.iter().zip(&b).enumerate().skip(1) {
                assert_eq!(mask_times(x), mask_times(y), "{who}: line {}", n + 1);
            }
            // What `--json` printed is the same too, line for line.
            let (pa, pb): (Vec<&str>, Vec<&str>) =
                (out_rec.lines().collect(), out_rep.lines().collect());
            assert_eq!(pa.len(), pb.len(), "{who}");
            for (x, y) in pa.iter().zip(&pb).skip(1) {
                assert_eq!(mask_times(x), mask_times(y), "{who}");
            }
            let summary = parse(pb[pb.len() - 1]);
            assert_eq!(summary["success"], json!(true), "{who}: {summary}");
            replayed += 1;
        }
    }
    assert_eq!(
        replayed,
        2 * 12,
        "every model-driven variant on two families"
    );
}

#[test]
fn a_replay_whose_prompts_changed_stops_at_the_first_call_that_differs() {
    let home = tempfile::tempdir().expect("tempdir");
    let task = TaskId::NavPerturbed;
    let v = VARIANTS
        .iter()
        .find(|v| v.agent == AgentKind::Vanilla)
        .expect("vanilla");
    let answers = write_answers(home.path(), "a", &inputs(v, task));
    let rec = home.path().join("rec.jsonl");
    run_ok(&mut run_cmd(
        home.path(),
        v,
        task,
        &format!("scripted:{}", answers.display()),
        &rec,
    ));
    let dir = override_dir(home.path(), "vanilla/plan", "REPLAY-MUST-NOTICE-THIS");
    let rep = home.path().join("rep.jsonl");
    let mut c = run_cmd(
        home.path(),
        v,
        task,
        &format!("replay:{}", rec.display()),
        &rep,
    );
    let stdout = run_ok(c.arg("--prompts").arg(&dir));
    let summary = parse(stdout.lines().last().expect("a summary"));
    assert_eq!(summary["stop"], json!("model_error"), "{summary}");
    let events = infoseeker::trace::read(&rep).expect("trace");
    let error = events
        .iter()
        .find_map(|e| match e {
            Event::Llm { error: Some(e), .. } => Some(e.clone()),
            _ => None,
        })
        .expect("the call is recorded with its error");
    assert!(error.contains("model call 1"), "{error}");
    assert!(error.contains("REPLAY-MUST-NOTICE-THIS"), "{error}");
}

/// A `--prompts` directory overriding one template: its shipped text with `marker` first.
fn override_dir(home: &Path, template: &str, marker: &str) -> PathBuf {
    let dir = home.join(format!("prompts-{marker}"));
    let file = dir.join(format!("{template}.txt"));
    std::fs::create_dir_all(file.parent().expect("a parent")).expect("mkdir");
    let shipped = PromptSet::builtin()
        .text(template)
        .expect("a shipped prompt")
        .to_string();
    std::fs::write(&file, format!("{marker}\n{shipped}")).expect("write the override");
    dir
}

#[test]
fn prompts_dir_overrides_one_prompt_and_the_request_carries_it() {
    let home = tempfile::tempdir().expect("tempdir");
    let task = TaskId::StackSinglePerturbed;
    let v = VARIANTS
        .iter()
        .find(|v| v.agent == AgentKind::Infoseeker && v.switches.is_empty())
        .expect("infoseeker");
    let answers = write_answers(home.path(), "a", &inputs(v, task));
    let model = format!("scripted:{}", answers.display());
    let marker = "OVERRIDE-7f3a: keep the answer short.";
    let dir = override_dir(home.path(), "infoseeker/extract", marker);
    let (plain, edited) = (home.path().join("p.jsonl"), home.path().join("e.jsonl"));
    run_ok(&mut run_cmd(home.path(), v, task, &model, &plain));
    run_ok(
        run_cmd(home.path(), v, task, &model, &edited)
            .arg("--prompts")
            .arg(&dir),
    );
    let calls = |p: &Path| -> Vec<(String, String)> {
        infoseeker::trace::read(p)
            .expect("trace")
            .into_iter()
            .filter_map(|e| match e {
                Event::Llm {
                    template, request, ..
                } => Some((template, request.messages[0].content.clone())),
                _ => None,
            })
            .collect()
    };
    let (before, after) = (calls(&plain), calls(&edited));
    assert_eq!(before.len(), after.len());
    for ((t, a), (_, b)) in before.iter().zip(&after) {
        if t == "infoseeker/extract" {
            // The request sent is the override's text, rendered: the marker, then the rest.
            assert!(b.starts_with(&format!("{marker}\n")), "{b}");
            assert_eq!(&b[marker.len() + 1..], a.as_str());
        } else {
            assert_eq!(a, b, "{t} is not overridden");
        }
    }
    assert!(before.iter().any(|(t, _)| t == "infoseeker/extract"));
    // The header's hashes change for that prompt only.
    let hashes = |p: &Path| match infoseeker::trace::read(p).expect("trace").remove(0) {
        Event::Header(h) => h.prompt_hashes,
        _ => panic!("no header"),
    };
    let (h0, h1) = (hashes(&plain), hashes(&edited));
    let changed: Vec<&String> = h0.keys().filter(|k| h0[*k] != h1[*k]).collect();
    assert_eq!(changed, ["infoseeker/extract"]);
}

#[test]
fn a_prompt_missing_or_adding_a_placeholder_is_refused_naming_file_and_placeholder() {
    let home = tempfile::tempdir().expect("tempdir");
    // Every template, through the library: each required placeholder left out, and an
    // unknown one added, is refused with the override's path and the placeholder's name.
    let mut tried = 0;
    for spec in BUILTIN {
        let dir = home.path().join("each").join(spec.name.replace('/', "-"));
        let file = dir.join(format!("{}.txt", spec.name));
        std::fs::create_dir_all(file.parent().expect("parent")).expect("mkdir");
        for p in spec.required {
            let text = spec.text.replace(&format!("{{{p}}}"), "");
            assert!(!placeholders(&text).contains(&p.to_string()));
            std::fs::write(&file, text).expect("write");
            let e = PromptSet::builtin().overlay_dir(&dir).expect_err("refused");
            assert_eq!(
                e,
                PromptError::Missing {
                    file: file.display().to_string(),
                    placeholder: p.to_string()
                },
                "{}",
                spec.name
            );
            assert!(e.to_string().contains(&format!("{{{p}}}")), "{e}");
            tried += 1;
        }
        std::fs::write(&file, format!("{}\n{{not_a_placeholder}}", spec.text)).expect("write");
        let e = PromptSet::builtin().overlay_dir(&dir).expect_err("refused");
        let msg = e.to_string();
        assert!(
            matches!(&e, PromptError::Unknown { file: f, placeholder, .. }
                if *f == file.display().to_string() && placeholder == "not_a_placeholder"),
            "{msg}"
        );
        assert!(msg.contains(&file.display().to_string()) && msg.contains("{not_a_placeholder}"));
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
    assert!(tried >= 10, "{tried} required placeholders tried");

    // Through the binary: `run --prompts DIR` stops before the episode with both names.
    let spec = BUILTIN
        .iter()
        .find(|s| s.name == "vanilla/plan")
        .expect("vanilla's prompt");
    let missing = spec.required[0];
    for (text, placeholder) in [
        (spec.text.replace(&format!("{{{missing}}}"), ""), missing),
        (format!("{}{{bogus_name}}", spec.text), "bogus_name"),
    ] {
        let dir = home.path().join("bin");
        let file = dir.join("vanilla/plan.txt");
        std::fs::create_dir_all(file.parent().expect("parent")).expect("mkdir");
        std::fs::write(&file, text).expect("write");
        let out: Output = cmd(home.path())
            .args(["run", "--task", "nav/basic", "--agent", "vanilla"])
            .args(["--model", "scripted:/nonexistent.json", "--prompts"])
            .arg(&dir)
            .output()
            .expect("runs");
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&file.display().to_string())
                && err.contains(&format!("{{{placeholder}}}")),
            "{err}"
        );
    }
}

#[test]
fn the_wall_clock_budget_ends_the_episode_during_a_model_call() {
    let home = tempfile::tempdir().expect("tempdir");
    // The server holds every answer until the test ends: only the budget can end the call.
    let held = HeldModel::start(r#"{"Reasoning": "r", "Solution Plan": ["Check"]}"#);
    let trace = home.path().join("w.jsonl");
    let started = Instant::now();
    let mut child = cmd(home.path())
        .args(["run", "--task", "arm/basic", "--agent", "vanilla"])
        .args(["--model", &held.spec, "--cache", "off", "--retries", "0"])
        .args(["--wall-clock", "1", "--json", "--trace"])
        .arg(&trace)
        .spawn()
        .expect("runs");
    held.wait_for(1);
    // Bounded, not timed: a run still going after a minute is a hang.
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("the episode did not end while its model call was held");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let out = child.wait_with_output().expect("output");
    assert!(status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(held.arrived(), 1, "one call, never answered");
    let stdout = String::from_utf8(out.stdout).expect("utf-8");
    let summary = parse(stdout.lines().last().expect("a summary"));
    assert_eq!(summary["stop"], json!("wall_clock"), "{summary}");
    assert_eq!(summary["success"], json!(false));
    assert_eq!(summary["llm_calls"], json!(1));
    assert!(summary["wall_ms"].as_u64() >= Some(1000), "{summary}");
    let events = infoseeker::trace::read(&trace).expect("trace");
    let Some(Event::Summary(s)) = events.last() else {
        panic!("no summary in the trace")
    };
    assert_eq!(s.stop, StopReason::WallClock);
    assert!(
        events.iter().any(
            |e| matches!(e, Event::Llm { response: None, error: Some(m), .. }
            if m.contains("wall-clock"))
        ),
        "the cut call is recorded with its reason"
    );
}

// ---------------------------------------------------------------- list

#[test]
fn list_tasks_prints_the_eleven_configurations_in_order() {
    let home = tempfile::tempdir().expect("tempdir");
    let stdout = run_ok(cmd(home.path()).args(["list", "tasks"]));
    let want: Vec<&str> = vec![
        "arm/basic",
        "arm/perturbed",
        "paint/basic",
        "paint/contaminated",
        "paint/wronglabel",
        "nav/basic",
        "nav/perturbed",
        "stack-single/basic",
        "stack-single/perturbed",
        "stack-multiple/basic",
        "stack-multiple/perturbed",
    ];
    assert_eq!(stdout.lines().collect::<Vec<_>>(), want);
    assert_eq!(
        want,
        TaskId::ALL.map(|t| t.as_str()),
        "the README's table order"
    );
}

#[test]
fn list_agents_prints_each_agent_with_what_it_does() {
    let home = tempfile::tempdir().expect("tempdir");
    let stdout = run_ok(cmd(home.path()).args(["list", "agents"]));
    let rows: Vec<&str> = stdout.lines().collect();
    let names = [
        "infoseeker",
        "react",
        "adaplanner",
        "llm3-backtrack",
        "llm3-scratch",
        "vanilla",
        "icl",
        "bayes",
        "human",
        "scripted",
    ];
    assert_eq!(rows.len(), names.len());
    for (row, name) in rows.iter().zip(names) {
        let agent: AgentKind = name.parse().expect("an agent");
        assert_eq!(*row, format!("{name:<15} {}", agent.describe()));
        assert!(agent.describe().len() > 10, "{name} says what it does");
    }
}

/// A provider on loopback for `list models --check`: OpenAI chat completions, Gemini's
/// generateContent (answered 401) and Ollama's model list, recording every request.
struct Providers {
    url: String,
    hits: std::sync::Arc<std::sync::Mutex<Vec<(String, axum::http::HeaderMap, Value)>>>,
}

fn providers() -> Providers {
    use axum::extract::State;
    type Hits = std::sync::Arc<std::sync::Mutex<Vec<(String, axum::http::HeaderMap, Value)>>>;
    async fn answer(
        State(hits): State<Hits>,
        req: axum::extract::Request,
    ) -> axum::response::Response {
        let (parts, body) = req.into_parts();
        let bytes = axum::body::to_bytes(body, usize::MAX)
            .await
            .unwrap_or_default();
        let path = parts.uri.path().to_string();
        let body_json = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
        hits.lock().unwrap_or_else(|e| e.into_inner()).push((
            path.clone(),
            parts.headers,
            body_json,
        ));
        let (status, v) = if path == "/api/tags" {
            (
                200,
                json!({"models": [{"name": "qwen2.5:7b"}, {"name": "llama3.2:1b"}]}),
            )
        } else if path.contains("generateContent") {
            (
                401,
                json!({"error": {"code": 401, "message": "API key not valid", "status": "UNAUTHENTICATED"}}),
            )
        } else {
            (
                200,
                json!({"id": "c", "object": "chat.completion",
                "choices": [{"index": 0, "message": {"role": "assistant", "content": "OK"}, "finish_reason": "stop"}],
                "usage": {"prompt_tokens": 7, "completion_tokens": 1, "total_tokens": 8}}),
            )
        };
        axum::response::Response::builder()
            .status(status)
            .header("content-type", "application/json")
            .body(axum::body::Body::from(v.to_string()))
            .unwrap_or_default()
    }
    let hits: Hits = Default::default();
    let state = hits.clone();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("runtime");
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
                .await
                .expect("port");
            tx.send(listener.local_addr().expect("addr")).expect("send");
            let app = axum::Router::new().fallback(answer).with_state(state);
            axum::serve(listener, app).await.expect("serve");
        });
    });
    Providers {
        url: format!("http://{}", rx.recv().expect("address")),
        hits,
    }
}

/// Compares printed rows with wanted ones, where `{ms}` in a wanted row stands for a number.
fn assert_rows(stdout: &str, want: &[String]) {
    let got: Vec<&str> = stdout.lines().collect();
    assert_eq!(got.len(), want.len(), "{stdout}");
    for (g, w) in got.iter().zip(want) {
        let pattern = format!("^{}$", regex::escape(w).replace(r"\{ms\}", r"\d+"));
        assert!(
            Regex::new(&pattern).expect("regex").is_match(g),
            "row\n  {g}\nis not\n  {w}"
        );
    }
}

fn row(spec: &str, status: &str) -> String {
    format!("{spec:<36} {status}")
}

const COMPAT_ROW: &str = "any OpenAI-compatible server (vLLM, llama-server, LM Studio, OpenRouter)";

#[test]
fn list_models_says_what_is_configured_row_by_row() {
    let home = tempfile::tempdir().expect("tempdir");
    let model = home
        .path()
        .join("cache/infoseeker/models/SmolLM2-135M-Instruct.Q4_1.gguf");
    // Nothing configured, no Ollama on the port, no model fetched.
    let stdout = run_ok(
        cmd(home.path())
            .args(["list", "models"])
            .env("OLLAMA_HOST", "127.0.0.1:9"),
    );
    let local = format!(
        "the embedded model SmolLM2-135M-Instruct: not fetched (expected at {}, 93.8 MiB); get it with `infoseeker model fetch`",
        model.display()
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 5, "{stdout}");
    assert_eq!(
        lines[0],
        row("openai:gpt-4o", "not configured: set OPENAI_API_KEY")
    );
    assert_eq!(
        lines[1],
        row(
            "gemini:gemini-2.0-flash",
            "not configured: set GEMINI_API_KEY"
        )
    );
    assert!(
        lines[2].starts_with(&row(
            "ollama:MODEL",
            "no Ollama answering at http://127.0.0.1:9 ("
        )),
        "{}",
        lines[2]
    );
    assert_eq!(lines[3], row("local", &local));
    assert_eq!(lines[4], row("openai-compat:URL#MODEL", COMPAT_ROW));
}

#[test]
fn list_models_check_sends_each_configured_backend_one_request_and_never_shows_a_key() {
    let home = tempfile::tempdir().expect("tempdir");
    let p = providers();
    let (openai_key, gemini_key) = ("sk-test-OPENAI-9d2c", "gm-test-GEMINI-41ab");
    let missing = home.path().join("nowhere/model.gguf");
    let out = cmd(home.path())
        .args(["list", "models", "--check"])
        .env("OPENAI_API_KEY", openai_key)
        .env("OPENAI_BASE_URL", format!("{}/v1", p.url))
        .env("GEMINI_API_KEY", gemini_key)
        .env("GEMINI_BASE_URL", format!("{}/v1beta", p.url))
        .env("OLLAMA_HOST", &p.url)
        .env("INFOSEEKER_MODEL", &missing)
        .output()
        .expect("runs");
    assert!(out.status.success());
    let stdout = String::from_utf8(out.stdout).expect("utf-8");
    let ok = row("", "ok, answered in {ms} ms");
    let want = vec![
        row("openai:gpt-4o", "OPENAI_API_KEY is set"),
        ok.clone(),
        row("gemini:gemini-2.0-flash", "GEMINI_API_KEY is set"),
        row(
            "",
            "error: authentication failed for gemini:gemini-2.0-flash: API key not valid \
             (check the API key in the environment)",
        ),
        row(
            "ollama:qwen2.5:7b",
            &format!("served by Ollama at {}", p.url),
        ),
        ok.clone(),
        row(
            "ollama:llama3.2:1b",
            &format!("served by Ollama at {}", p.url),
        ),
        ok,
        row(
            "local",
            &format!(
                "the embedded model SmolLM2-135M-Instruct: not fetched (expected at {}, 93.8 MiB); get it with `infoseeker model fetch --to {}`",
                missing.display(),
                missing.display()
            ),
        ),
        row("openai-compat:URL#MODEL", COMPAT_ROW),
    ];
    assert_rows(&stdout, &want);
    let everything = format!("{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(!everything.contains(openai_key) && !everything.contains(gemini_key));
    // One request each: the tag list, then a one-token completion per usable backend.
    let hits = p.hits.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let paths: Vec<&str> = hits.iter().map(|(p, _, _)| p.as_str()).collect();
    assert_eq!(
        paths.iter().filter(|p| **p == "/api/tags").count(),
        1,
        "{paths:?}"
    );
    assert_eq!(
        paths
            .iter()
            .filter(|p| p.contains("generateContent"))
            .count(),
        1
    );
    let chats: Vec<&Value> = hits
        .iter()
        .filter(|(p, _, _)| p == "/v1/chat/completions")
        .map(|(_, _, b)| b)
        .collect();
    let models: BTreeSet<&str> = chats.iter().filter_map(|b| b["model"].as_str()).collect();
    assert_eq!(
        models,
        BTreeSet::from(["gpt-4o", "qwen2.5:7b", "llama3.2:1b"])
    );
    for b in &chats {
        let n = b.get("max_tokens").or(b.get("max_completion_tokens"));
        assert_eq!(n, Some(&json!(1)), "{b}");
    }
}

#[test]
fn list_models_check_says_whether_the_embedded_model_is_fetched_and_its_hash_checks() {
    let home = tempfile::tempdir().expect("tempdir");
    let list = |model: &Path| {
        run_ok(
            cmd(home.path())
                .args(["list", "models", "--check"])
                .env("OLLAMA_HOST", "127.0.0.1:9")
                .env("INFOSEEKER_MODEL", model),
        )
    };
    let local_rows = |stdout: &str| -> Vec<String> {
        let mut rows = stdout.lines().skip_while(|l| !l.starts_with("local "));
        let first = rows.next().expect("a local row").to_string();
        let mut out = vec![first];
        out.extend(rows.take_while(|l| l.starts_with(' ')).map(str::to_string));
        out
    };
    // A file of the right size but other bytes: fetched, its hash does not check, no request.
    let fake = home.path().join("fake.gguf");
    std::fs::write(&fake, vec![7u8; 1 << 20]).expect("write");
    let rows = local_rows(&list(&fake));
    assert_eq!(rows.len(), 1, "{rows:?}");
    let want = format!(
        "the embedded model SmolLM2-135M-Instruct: fetched at {} (1.0 MiB), but its SHA-256 does not check (",
        fake.display()
    );
    assert!(rows[0].starts_with(&row("local", &want)), "{}", rows[0]);
    assert!(
        rows[0].ends_with(&format!(
            "); replace it with `infoseeker model fetch --to {}`",
            fake.display()
        )),
        "{}",
        rows[0]
    );
    // Without --check the file is not hashed.
    let plain = run_ok(
        cmd(home.path())
            .args(["list", "models"])
            .env("OLLAMA_HOST", "127.0.0.1:9")
            .env("INFOSEEKER_MODEL", &fake),
    );
    assert_eq!(
        local_rows(&plain),
        [row(
            "local",
            &format!(
                "the embedded model SmolLM2-135M-Instruct: fetched at {} (1.0 MiB); --check verifies its SHA-256",
                fake.display()
            )
        )]
    );
    // The real file: fetched, its hash checks, and it answers.
    let Some(real) = installed_model() else {
        return;
    };
    let rows = local_rows(&list(&real));
    assert_eq!(
        rows[0],
        row(
            "local",
            &format!(
                "the embedded model SmolLM2-135M-Instruct: fetched at {} (93.8 MiB), SHA-256 checks",
                real.display()
            )
        )
    );
    assert_rows(&rows[1..].join("\n"), &[row("", "ok, answered in {ms} ms")]);
}

// ---------------------------------------------------------------- themes

#[test]
fn theme_files_that_cannot_be_used_are_refused_naming_the_file_and_the_fault() {
    let home = tempfile::tempdir().expect("tempdir");
    let at = |name: &str| home.path().join(name);
    std::fs::create_dir_all(at("a-directory.toml")).expect("mkdir");
    std::fs::write(at("latin1.toml"), b"[colors]\ntitle = \"caf\xe9\"\n").expect("write");
    std::fs::write(at("broken.toml"), "[colors\ntitle = 1\n").expect("write");
    std::fs::write(at("typo.toml"), "[colors]\ntitel = \"red\"\n").expect("write");
    std::fs::write(at("colour.toml"), "[colors]\ntitle = \"reddish\"\n").expect("write");
    // A theme in the user's folder is found by its name, and its faults name its file.
    let folder = at("config/infoseeker/themes");
    std::fs::create_dir_all(&folder).expect("mkdir");
    std::fs::write(folder.join("classroom.toml"), "[colors]\naccent = [1, 2]\n").expect("write");
    let path = |n: &str| at(n).display().to_string();
    let user = folder.join("classroom.toml").display().to_string();
    let cases: Vec<(String, Vec<String>)> = vec![
        (
            path("missing.toml"),
            vec![format!("cannot read theme {}", path("missing.toml"))],
        ),
        (
            path("a-directory.toml"),
            vec![format!("cannot read theme {}", path("a-directory.toml"))],
        ),
        (
            path("latin1.toml"),
            vec![
                format!("cannot read theme {}", path("latin1.toml")),
                "UTF-8".into(),
            ],
        ),
        (
            path("broken.toml"),
            vec![format!("theme {}: ", path("broken.toml"))],
        ),
        (
            path("typo.toml"),
            vec![format!(
                "theme {}: unknown meaning 'titel'",
                path("typo.toml")
            )],
        ),
        (
            path("colour.toml"),
            vec![format!(
                "theme {}: 'reddish' is not a colour",
                path("colour.toml")
            )],
        ),
        ("nosuch".into(), vec!["no theme named 'nosuch'".into()]),
        ("classroom".into(), vec![format!("theme {user}: ")]),
    ];
    for (theme, want) in cases {
        let out = cmd(home.path())
            .args([
                "play", "--agent", "scripted", "--script", "Check", "--theme", &theme,
            ])
            .output()
            .expect("runs");
        assert!(!out.status.success(), "{theme} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        for w in &want {
            assert!(err.contains(w.as_str()), "{theme}: {err:?} lacks {w:?}");
        }
        // Refused before the terminal is touched.
        assert!(out.stdout.is_empty(), "{theme}: {:?}", out.stdout);
    }
}

// ---------------------------------------------------------------- more of the README's `run`

#[test]
fn run_prints_a_readable_transcript_of_every_step_and_where_the_trace_is() {
    let home = tempfile::tempdir().expect("tempdir");
    let task = TaskId::NavPerturbed;
    let v = VARIANTS[0];
    let answers = write_answers(home.path(), "a", &inputs(&v, task));
    let trace = home.path().join("t.jsonl");
    let mut c = cmd(home.path());
    c.args(["run", "--task", task.as_str(), "--agent", "infoseeker"])
        .arg("--model")
        .arg(format!("scripted:{}", answers.display()))
        .arg("--trace")
        .arg(&trace);
    let stdout = run_ok(&mut c);
    let lines: Vec<&str> = stdout.lines().collect();
    let events = infoseeker::trace::read(&trace).expect("trace");
    assert_eq!(
        lines[0],
        "start nav/perturbed #0 · agent infoseeker · model scripted · suite v1"
    );
    // Every attempt and every step, in order, each the trace event's own headline (its
    // answer on the same line), so the transcript and the playground say the same thing.
    let mut at = 0;
    let mut steps = 0;
    for e in &events {
        if !matches!(e, Event::Attempt { .. } | Event::Action { .. }) {
            continue;
        }
        let want = headline(e, Marks::UNICODE);
        if let Event::Action { ok, action, .. } = e {
            steps += 1;
            assert!(
                want.starts_with(if *ok { "✓ " } else { "✗ " }) && want.contains(action.as_str()),
                "{want}"
            );
        }
        let found = lines[at..]
            .iter()
            .position(|l| *l == want)
            .unwrap_or_else(|| panic!("no line {want:?} after line {at} of\n{stdout}"));
        at += found + 1;
    }
    assert!(steps > 0, "the episode took no step:\n{stdout}");
    let end = lines
        .iter()
        .rfind(|l| l.starts_with("Success after"))
        .expect("the verdict");
    let s = match events.last() {
        Some(Event::Summary(s)) => s,
        _ => panic!("no summary"),
    };
    assert!(
        end.starts_with(&format!(
            "Success after {} steps, {} attempts, {} model calls ({} tokens in, {} out)",
            s.steps, s.attempts, s.llm_calls, s.tokens_in, s.tokens_out
        )),
        "{end}"
    );
    assert_eq!(
        lines.last().copied(),
        Some(format!("Trace: {}", trace.display()).as_str())
    );
}

#[test]
fn budgets_default_to_100_steps_and_20_attempts_and_the_flags_set_them() {
    let home = tempfile::tempdir().expect("tempdir");
    let task = TaskId::ArmPerturbed;
    let header = |trace: &Path| match infoseeker::trace::read(trace).expect("trace").remove(0) {
        Event::Header(h) => h,
        _ => panic!("no header"),
    };
    let summary_of = |stdout: &str| parse(stdout.lines().last().expect("a summary"));
    // The scripted agent that never reaches the goal: 30 checks.
    let script = vec!["Check"; 30].join("; ");
    let scripted = |extra: &[&str], trace: &Path| {
        let mut c = cmd(home.path());
        c.args([
            "run",
            "--task",
            task.as_str(),
            "--agent",
            "scripted",
            "--json",
        ])
        .args(["--script", &script])
        .args(extra)
        .arg("--trace")
        .arg(trace);
        run_ok(&mut c)
    };
    let t = home.path().join("default.jsonl");
    let s = summary_of(&scripted(&[], &t));
    let h = header(&t);
    assert_eq!(
        (h.max_steps, h.max_attempts, h.wall_clock_ms),
        (100, 20, None)
    );
    assert_eq!(
        (s["steps"].clone(), s["stop"].clone()),
        (json!(30), json!("agent_ended"))
    );
    // K_max over the episode.
    let t = home.path().join("k.jsonl");
    let s = summary_of(&scripted(&["--max-steps", "7", "--wall-clock", "30"], &t));
    let h = header(&t);
    assert_eq!((h.max_steps, h.wall_clock_ms), (7, Some(30_000)));
    assert_eq!(
        (s["steps"].clone(), s["stop"].clone()),
        (json!(7), json!("step_budget"))
    );
    // N_max: vanilla's plans never reach the goal; it stops after two attempts.
    let v = VARIANTS
        .iter()
        .find(|v| v.agent == AgentKind::Vanilla)
        .expect("vanilla");
    let failing = vec![inputs(v, task)[0].clone(); 5];
    let answers = write_answers(home.path(), "v", &failing);
    let t = home.path().join("n.jsonl");
    let mut c = run_cmd(
        home.path(),
        v,
        task,
        &format!("scripted:{}", answers.display()),
        &t,
    );
    let s = summary_of(&run_ok(c.args(["--max-attempts", "2"])));
    assert_eq!(
        (s["attempts"].clone(), s["stop"].clone()),
        (json!(2), json!("attempt_budget"))
    );
    assert_eq!(header(&t).max_attempts, 2);
    // A budget that is no budget is refused.
    for bad in ["0", "-1", "nan"] {
        let out = cmd(home.path())
            .args([
                "run",
                "--task",
                "arm/basic",
                "--agent",
                "scripted",
                "--script",
                "Check",
            ])
            .arg(format!("--wall-clock={bad}"))
            .output()
            .expect("runs");
        assert!(!out.status.success(), "--wall-clock {bad}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("--wall-clock must be a positive number"),
            "--wall-clock {bad}"
        );
    }
}

#[test]
fn the_human_agent_takes_its_actions_from_stdin() {
    let home = tempfile::tempdir().expect("tempdir");
    let task = TaskId::NavBasic;
    let mut typed = vec!["think: which way?".to_string()];
    typed.extend(solution(task, 0));
    let mut child = cmd(home.path())
        .args(["run", "--task", task.as_str(), "--agent", "human", "--json"])
        .stdin(Stdio::piped())
        .spawn()
        .expect("runs");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().expect("stdin");
        stdin
            .write_all(format!("{}\n", typed.join("\n")).as_bytes())
            .expect("typed");
    }
    let out = child.wait_with_output().expect("ends");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).expect("utf-8");
    let summary = parse(stdout.lines().last().expect("a summary"));
    assert_eq!(summary["success"], json!(true), "{summary}");
    assert_eq!(
        summary["steps"],
        json!(typed.len() - 1),
        "the thought is not a step"
    );
    assert_eq!(summary["llm_calls"], json!(0));
}

#[test]
fn without_a_model_run_and_bench_use_the_embedded_one_and_need_no_key() {
    let home = tempfile::tempdir().expect("tempdir");
    // The embedded model's file is missing here (and nothing is fetched when
    // INFOSEEKER_MODEL names it): the error shows that `local` was chosen, not a hosted model.
    let missing = home.path().join("no-model.gguf");
    let db = home.path().join("b.db");
    let db = db.to_str().expect("a utf-8 path");
    for args in [
        vec!["run", "--task", "arm/basic", "--agent", "vanilla"],
        vec![
            "bench",
            "--tasks",
            "arm/basic",
            "--agents",
            "vanilla",
            "--instances",
            "0",
            "--db",
            db,
        ],
    ] {
        let out = cmd(home.path())
            .args(&args)
            .env("INFOSEEKER_MODEL", &missing)
            .env("OPENAI_API_KEY", "sk-never-used")
            .output()
            .expect("runs");
        assert!(!out.status.success(), "{}", args[0]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!(
                "the model file {} does not exist",
                missing.display()
            )),
            "{}: {err}",
            args[0]
        );
        assert!(!err.to_lowercase().contains("openai"), "{err}");
    }
}

#[test]
fn responses_are_cached_so_a_rerun_is_free_and_exact() {
    let home = tempfile::tempdir().expect("tempdir");
    let held = HeldModel::start(r#"{"Reasoning": "look", "Solution Plan": ["Check"]}"#);
    held.release(1000);
    let db = home.path().join("cache.sqlite");
    let run = |cache: &str, trace: &Path| {
        let mut c = cmd(home.path());
        c.args(["run", "--task", "arm/basic", "--agent", "vanilla", "--json"])
            .args([
                "--model",
                &held.spec,
                "--max-attempts",
                "3",
                "--cache",
                cache,
            ])
            .arg("--cache-db")
            .arg(&db)
            .arg("--trace")
            .arg(trace);
        run_ok(&mut c)
    };
    let (first, second, third) = (
        home.path().join("1.jsonl"),
        home.path().join("2.jsonl"),
        home.path().join("3.jsonl"),
    );
    run("rw", &first);
    assert_eq!(held.arrived(), 3, "three plans asked for");
    run("rw", &second);
    assert_eq!(held.arrived(), 3, "the rerun asked the model nothing");
    let calls = |p: &Path| -> Vec<(String, bool)> {
        infoseeker::trace::read(p)
            .expect("trace")
            .into_iter()
            .filter_map(|e| match e {
                Event::Llm {
                    response: Some(r), ..
                } => Some((r.text, r.cached)),
                _ => None,
            })
            .collect()
    };
    let (a, b) = (calls(&first), calls(&second));
    assert_eq!(a.len(), 3);
    assert!(a.iter().all(|(_, cached)| !cached) && b.iter().all(|(_, cached)| *cached));
    assert_eq!(
        a.iter().map(|(t, _)| t).collect::<Vec<_>>(),
        b.iter().map(|(t, _)| t).collect::<Vec<_>>()
    );
    // `--cache off` goes to the model again.
    run("off", &third);
    assert_eq!(held.arrived(), 6);
}

#[test]
fn model_fetch_from_a_file_checks_its_sha256_before_installing_it() {
    let home = tempfile::tempdir().expect("tempdir");
    let wrong = home.path().join("wrong.gguf");
    std::fs::write(&wrong, b"GGUF but not the model").expect("write");
    let dest = home.path().join("models/model.gguf");
    let out = cmd(home.path())
        .args(["model", "fetch", "--from"])
        .arg(&wrong)
        .arg("--to")
        .arg(&dest)
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("SHA-256") && err.contains(infoseeker::llm::local::fetch::MODEL_SHA256),
        "{err}"
    );
    assert!(!dest.exists(), "a wrong file is never installed");
    // The real file installs, and a second fetch keeps it.
    let Some(real) = installed_model() else {
        return;
    };
    for _ in 0..2 {
        let stdout = run_ok(
            cmd(home.path())
                .args(["model", "fetch", "--from"])
                .arg(&real)
                .arg("--to")
                .arg(&dest),
        );
        assert_eq!(stdout.trim(), dest.display().to_string());
    }
    assert_eq!(
        std::fs::metadata(&dest).expect("installed").len(),
        infoseeker::llm::local::fetch::MODEL_BYTES
    );
}

#[test]
fn reference_prints_the_readmes_table_with_a_row_per_configuration() {
    let home = tempfile::tempdir().expect("tempdir");
    let stdout = run_ok(cmd(home.path()).args([
        "reference",
        "--tasks",
        "arm/perturbed,nav/basic",
        "--instances",
        "0-1",
    ]));
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines[0],
        "| configuration | solved | bayes steps | optimal steps (known dynamics) | cost of not knowing | prior bits | bits learned |"
    );
    assert!(lines[1].starts_with("|---|"), "{stdout}");
    let rows: Vec<&str> = lines[2..]
        .iter()
        .copied()
        .filter(|l| l.starts_with('|'))
        .collect();
    assert_eq!(rows.len(), 2, "{stdout}");
    for (row, task, prior) in [
        (rows[0], "arm/perturbed", "6.92"),
        (rows[1], "nav/basic", "3.00"),
    ] {
        let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
        assert_eq!(cells[0], format!("`{task}`"), "{row}");
        assert_eq!(cells[1], "2/2", "{row}");
        assert_eq!(cells[5], prior, "{row}");
    }
}

/// Terminal control sequences in an action (a model's text is such an action) reach neither
/// `run`'s transcript nor `env`'s answers: an OSC 52 clipboard write and a colour change are
/// dropped before the text is printed.
#[test]
fn control_sequences_in_actions_never_reach_the_terminal() {
    let home = tempfile::tempdir().expect("tempdir");
    let hostile = "\u{1b}]52;c;aGVsbG8=\u{7}";
    let mut c = cmd(home.path());
    c.args([
        "run",
        "--task",
        "arm/basic",
        "--agent",
        "scripted",
        "--script",
    ])
    .arg(format!("Move 2.0 0.0; {hostile}; Check"));
    let stdout = run_ok(&mut c);
    assert!(stdout.contains("Invalid action"), "{stdout}");
    assert!(
        !stdout.contains('\u{1b}') && !stdout.contains('\u{7}'),
        "{stdout:?}"
    );

    let mut env = cmd(home.path());
    env.args(["env", "arm/perturbed", "--instance", "0"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = env.spawn().expect("env starts");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().expect("stdin");
        writeln!(stdin, "\u{1b}[31mMove 1 1{hostile}").expect("write");
    }
    let out = child.wait_with_output().expect("env ends");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("Invalid action"), "{stdout}");
    assert!(
        !stdout.contains('\u{1b}') && !stdout.contains('\u{7}'),
        "{stdout:?}"
    );
}

/// The playground's options are taken at the top level too: the task is parsed (and an
/// unknown one named) instead of the option being refused as an unexpected argument.
#[test]
fn the_playgrounds_options_are_taken_without_the_play_subcommand() {
    let home = tempfile::tempdir().expect("tempdir");
    let out = cmd(home.path())
        .args(["--task", "nosuch/task"])
        .stdin(Stdio::null())
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("unknown task 'nosuch/task'"), "{stderr}");
    assert!(!stderr.contains("unexpected argument"), "{stderr}");
}
