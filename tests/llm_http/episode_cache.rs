//! The response cache against a counting loopback server: the calls of one episode are kept
//! apart, a rerun replays the episode without a request, another instance or repeat misses,
//! and a fork with an edited prompt asks the model again.

use super::server::{Server, ok_json, serve};
use super::{bounded, completion, opts};
use infoseeker::agent::{AgentKind, EpisodeResult, EpisodeSpec, run_episode};
use infoseeker::env::{Env, TaskId};
use infoseeker::llm::cached::CachedLlm;
use infoseeker::llm::{Llm, from_spec};
use infoseeker::store::cache::{CacheMode, ResponseCache};
use infoseeker::trace::Event;
use serde_json::{Value, json};
use std::path::Path;
use std::sync::Arc;

/// A model that always plans one action that fails and changes nothing: every attempt after
/// the first sends the same prompt.
const PICK_UP: &str = r#"{"Reasoning": "The ball must be carried.", "Solution Plan": ["pick up"]}"#;

async fn pick_up_server() -> Server {
    serve(|_, _| ok_json(completion(PICK_UP))).await
}

fn spec_of(s: &Server) -> String {
    format!("openai-compat:{}/v1#m", s.base)
}

/// `infoseeker run --json` of vanilla on nav/basic with five attempts: every event line and
/// the summary line.
async fn run_vanilla(s: &Server, cache: &Path, instance: usize) -> (Vec<Value>, Value) {
    let out = tokio::process::Command::new(env!("CARGO_BIN_EXE_infoseeker"))
        .args(["run", "--task", "nav/basic", "--agent", "vanilla", "--json"])
        .args(["--instance", &instance.to_string(), "--max-attempts", "5"])
        .args(["--model", &spec_of(s), "--cache-db"])
        .arg(cache)
        .output();
    let out = bounded(out).await.unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut lines: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    let summary = lines.pop().expect("a summary line");
    (lines, summary)
}

/// An event without what may differ between a live run and its replay: times and `cached`.
fn steady(mut e: Value) -> Value {
    if let Some(o) = e.as_object_mut() {
        o.remove("started_at");
        if let Some(r) = o.get_mut("response").and_then(Value::as_object_mut) {
            r.remove("latency_ms");
            r.remove("cached");
        }
    }
    e
}

#[tokio::test]
async fn repeated_prompts_of_one_episode_all_reach_the_model_and_a_rerun_sends_none() {
    let s = pick_up_server().await;
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache.sqlite");
    let (events, summary) = run_vanilla(&s, &cache, 0).await;
    assert_eq!(summary["llm_calls"], 5, "{summary}");
    assert_eq!(summary["attempts"], 5);
    assert_eq!(summary["success"], false);
    assert_eq!(summary["success_phase"], Value::Null);
    let hits = s.hits();
    assert_eq!(hits.len(), 5, "every call reached the server");
    // Attempts 2 to 5 sent the very same prompt: the cache did not merge them.
    let prompt = |i: usize| hits[i].body["messages"].clone();
    assert!((2..5).all(|i| prompt(i) == prompt(1)));
    let llm = |evs: &[Value]| -> Vec<Value> {
        evs.iter()
            .filter(|e| e["type"] == "llm")
            .map(|e| e["response"]["cached"].clone())
            .collect()
    };
    assert_eq!(llm(&events), vec![json!(false); 5]);

    // The same command again: the episode is replayed from the cache, nothing is sent.
    let (again, summary_again) = run_vanilla(&s, &cache, 0).await;
    assert_eq!(s.hits().len(), 5, "the rerun sent a request");
    assert_eq!(llm(&again), vec![json!(true); 5]);
    for k in [
        "success",
        "steps",
        "attempts",
        "llm_calls",
        "tokens_in",
        "tokens_out",
        "stop",
        "success_phase",
        "failure",
    ] {
        assert_eq!(summary_again[k], summary[k], "{k}");
    }
    let steady_all = |evs: Vec<Value>| evs.into_iter().map(steady).collect::<Vec<_>>();
    assert_eq!(steady_all(again), steady_all(events));

    // Another instance is another episode: all of its calls miss.
    let (_, other) = run_vanilla(&s, &cache, 1).await;
    assert_eq!(
        s.hits().len() as u64,
        5 + other["llm_calls"].as_u64().unwrap()
    );
}

fn cached_backend(s: &Server, cache: &Path) -> Arc<dyn Llm> {
    let backend = from_spec(&spec_of(s), &opts()).unwrap();
    let cache = Arc::new(ResponseCache::open(cache).unwrap());
    Arc::new(CachedLlm::new(backend, cache, CacheMode::ReadWrite))
}

async fn episode(spec: EpisodeSpec) -> EpisodeResult {
    bounded(run_episode(spec)).await.expect("the episode runs")
}

#[tokio::test]
async fn another_repeat_of_the_same_episode_misses() {
    let s = pick_up_server().await;
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache.sqlite");
    let llm = cached_backend(&s, &cache);
    let vanilla = |repeat: u32| {
        let mut spec = EpisodeSpec::new(TaskId::NavBasic, 0, AgentKind::Vanilla);
        spec.llm = Some(llm.clone());
        spec.limits.max_attempts = 5;
        spec.repeat = repeat;
        spec
    };
    let first = episode(vanilla(0)).await;
    assert_eq!((first.summary.llm_calls, s.hits().len()), (5, 5));
    // Same seed, same requests, repeat 1: a different episode, asked again in full.
    let second = episode(vanilla(1)).await;
    assert_eq!((second.summary.llm_calls, s.hits().len()), (5, 10));
    // Repeat 0 again: replayed.
    episode(vanilla(0)).await;
    assert_eq!(s.hits().len(), 10);
    // The `run` command's episode is repeat 0 of the same identity: it is replayed too.
    let (_, summary) = run_vanilla(&s, &cache, 0).await;
    assert_eq!(summary["llm_calls"], 5);
    assert_eq!(
        s.hits().len(),
        10,
        "run and the library share the episode identity"
    );
}

#[tokio::test]
async fn a_fork_replays_from_the_cache_unless_the_prompt_was_edited() {
    // One answer that reads as a seeking plan (a harmless check) and as a task plan (the
    // solution), so that InfoSeeker succeeds in one attempt of three calls.
    let task = TaskId::ArmBasic;
    let solution = Env::open(task, 0).unwrap().solve().unwrap();
    let answer = json!({
        "Reasoning": "r",
        "Steps": [{"Goal": "look", "Action Plan": ["Check"]}],
        "Solution Plan": solution,
    })
    .to_string();
    let s = serve(move |_, _| ok_json(completion(&answer))).await;
    let dir = tempfile::tempdir().unwrap();
    let llm = cached_backend(&s, &dir.path().join("cache.sqlite"));
    let infoseeker = || {
        let mut spec = EpisodeSpec::new(task, 0, AgentKind::Infoseeker);
        spec.llm = Some(llm.clone());
        spec
    };
    let original = episode(infoseeker()).await;
    assert!(original.summary.success, "{:?}", original.summary);
    assert_eq!((original.summary.llm_calls, s.hits().len()), (3, 3));
    // Replay everything before the planning call, as the playground's fork does.
    let body: Vec<Event> = original.events[1..].to_vec();
    let upto = body
        .iter()
        .position(|e| matches!(e, Event::Llm { template, .. } if template == "infoseeker/plan"))
        .expect("a planning call");
    let fork = |prompts: infoseeker::prompt::PromptSet| {
        let mut spec = infoseeker();
        spec.prompts = prompts;
        spec.replay = Some((original.events.clone(), upto));
        spec
    };
    // Unedited: the live planning call is the same call of the same episode, from the cache.
    let same = episode(fork(infoseeker::prompt::PromptSet::builtin())).await;
    assert!(same.summary.success);
    assert_eq!(s.hits().len(), 3);
    // Edited: the planning request differs, so it is a miss, not the stale answer.
    let mut edited = infoseeker::prompt::PromptSet::builtin();
    let text = format!(
        "{}\nKeep the plan short.\n",
        edited.text("infoseeker/plan").unwrap()
    );
    edited.set("infoseeker/plan", text).unwrap();
    let forked = episode(fork(edited)).await;
    assert!(forked.summary.success);
    assert_eq!(s.hits().len(), 4, "the edited prompt reached the model");
    let last = &s.hits()[3].body["messages"][0]["content"];
    assert!(last.as_str().unwrap().contains("Keep the plan short."));
    let cached: Vec<bool> = forked
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Llm { response, .. } => response.as_ref().map(|r| r.cached),
            _ => None,
        })
        .collect();
    assert_eq!(
        cached,
        [false, false, false],
        "replayed calls keep their recording"
    );
}
