//! The models a classroom server shares among its sessions: one copy of the embedded model,
//! whose concurrent calls are decoded together (a short call that starts while a long one
//! decodes ends first), one call at a time to a provider over HTTP (a real server on loopback
//! counts the calls in flight), and over SSH a session that answers its keys while another
//! session's model call runs.
//!
//! The embedded model's tests need the model file (`INFOSEEKER_MODEL` or the cache
//! directory), the SSH test also ssh and tmux: without them each test fails under `CI=true`
//! and is skipped, saying why, elsewhere.

#[path = "support/prereq.rs"]
mod prereq;

#[path = "support/classroom.rs"]
mod classroom;

use infoseeker::llm::local::default_model_path;
use infoseeker::llm::{Message, Request};
use infoseeker::serve::engine::SharedModels;
use serde_json::json;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

fn model_missing() -> Option<String> {
    match default_model_path() {
        Ok(p) if p.is_file() => None,
        _ => Some(
            "the embedded model is not installed (run `infoseeker model fetch`, or set \
             INFOSEEKER_MODEL to the GGUF file)"
                .to_string(),
        ),
    }
}

/// What happened, in order, across both calls.
type Log = Arc<Mutex<Vec<&'static str>>>;

fn note(log: &Log, what: &'static str) {
    log.lock().unwrap().push(what);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn sessions_share_one_embedded_model_and_its_calls_run_together() {
    if !prereq::available(model_missing()) {
        return;
    }
    let models = Arc::new(SharedModels::new(vec!["local".to_string()]));
    let (a, b) = {
        let m = models.clone();
        tokio::task::spawn_blocking(move || {
            let a = m.get("local").unwrap().unwrap();
            let b = m.get("local").unwrap().unwrap();
            (a, b)
        })
        .await
        .unwrap()
    };
    assert!(Arc::ptr_eq(&a, &b), "every session gets the same model");

    // A long answer: the schema keeps the model writing for at least 240 characters.
    let long = Request {
        messages: vec![Message::user("Describe a kitchen in detail.")],
        temperature: Some(0.0),
        max_tokens: Some(400),
        schema: Some(json!({
            "type": "object",
            "properties": {"text": {"type": "string", "minLength": 240, "maxLength": 400}},
            "required": ["text"],
            "additionalProperties": false
        })),
        ..Default::default()
    };
    let short = Request {
        messages: vec![Message::user("Say hello.")],
        temperature: Some(0.0),
        max_tokens: Some(6),
        ..Default::default()
    };
    let log: Log = Arc::new(Mutex::new(Vec::new()));
    let (tx, mut first_tokens) = tokio::sync::mpsc::unbounded_channel::<String>();
    let long_call = {
        let (a, log) = (a.clone(), log.clone());
        tokio::spawn(async move {
            let r = a.complete(&long, Some(&tx)).await;
            note(&log, "long done");
            r
        })
    };
    // The short call is asked for only once the long one is decoding.
    first_tokens.recv().await.expect("the long call streams");
    note(&log, "long decoding");
    let short_answer = b.complete(&short, None).await.expect("the short call runs");
    note(&log, "short done");
    let long_answer = long_call.await.unwrap().expect("the long call runs");
    assert!(long_answer.usage.tokens_out > short_answer.usage.tokens_out);
    assert_eq!(
        *log.lock().unwrap(),
        ["long decoding", "short done", "long done"],
        "the short call waited for the long one to end"
    );
}

/// A provider on loopback that answers each call after a pause, counting calls in flight.
async fn provider(in_flight: Arc<AtomicUsize>, peak: Arc<AtomicUsize>) -> String {
    use axum::routing::post;
    let app = axum::Router::new().route(
        "/v1/chat/completions",
        post(move || {
            let (in_flight, peak) = (in_flight.clone(), peak.clone());
            async move {
                let now = in_flight.fetch_add(1, Ordering::SeqCst) + 1;
                peak.fetch_max(now, Ordering::SeqCst);
                // Long enough for a second call to arrive if nothing holds it back.
                tokio::time::sleep(std::time::Duration::from_millis(300)).await;
                in_flight.fetch_sub(1, Ordering::SeqCst);
                axum::Json(json!({
                    "choices": [{"message": {"role": "assistant", "content": "ok"},
                                 "finish_reason": "stop"}],
                    "usage": {"prompt_tokens": 3, "completion_tokens": 1}
                }))
            }
        }),
    );
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    tokio::spawn(async move { axum::serve(listener, app).await });
    base
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_provider_gets_one_call_at_a_time() {
    let (in_flight, peak) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let base = provider(in_flight, peak.clone()).await;
    let spec = format!("openai-compat:{base}/v1#m");
    let models = Arc::new(SharedModels::new(vec![spec.clone()]));
    let llm = {
        let m = models.clone();
        tokio::task::spawn_blocking(move || m.get(&spec).unwrap().unwrap())
            .await
            .unwrap()
    };
    // Four sessions ask at once; without the queue all four would be in flight together.
    let calls: Vec<_> = (0..4)
        .map(|i| {
            let llm = llm.clone();
            tokio::spawn(async move {
                llm.complete(&Request::user(format!("call {i}")), None)
                    .await
            })
        })
        .collect();
    for c in calls {
        assert_eq!(c.await.unwrap().expect("answered").text, "ok");
    }
    assert_eq!(
        peak.load(Ordering::SeqCst),
        1,
        "one call in flight at a time"
    );
}

/// The model call a screen's status line shows in flight: its phase and seconds so far.
fn in_flight(screen: &str) -> Option<(String, f64)> {
    let re = regex::Regex::new(r"(seek|extract|plan|react|code|probe) (\d+\.\d)s").unwrap();
    let c = re.captures_iter(screen).last()?;
    Some((c[1].to_string(), c[2].parse().ok()?))
}

#[test]
fn a_session_answers_its_keys_while_another_sessions_model_call_runs() {
    let missing = classroom::tools_missing().or_else(model_missing);
    if !prereq::available(missing) {
        return;
    }
    let home = classroom::Home::new();
    let _server = home.serve(&["--models", "local"]);
    let t = classroom::Tmux::start("engine");
    t.window("a");
    t.window("b");
    t.run(
        "a",
        &home.ssh_line("play --task nav/basic --agent react --model local"),
    );
    t.run("b", &home.ssh_line("play --task arm/basic"));
    t.wait_for("a", &["nav/basic #0", "│react│"]);
    t.wait_for("b", &["arm/basic #0", "│bayes│"]);
    // Session a runs its episode: one model call after another.
    t.keys("a", &["r"]);
    let mut answered_during_a_call = false;
    let mut seen = Vec::new();
    for round in 0..6 {
        let before = classroom::wait("a model call in session a", || {
            let s = t.screen("a");
            match in_flight(&s) {
                Some(call) => Ok((call, classroom::trajectory(&s))),
                None => Err(s),
            }
        });
        // Session b opens or closes its help: its screen answers the key.
        t.keys("b", &["?"]);
        if round % 2 == 0 {
            t.wait_for("b", &["Keys (? closes)"]);
        } else {
            classroom::wait("b's help to close", || {
                let s = t.screen("b");
                if s.contains("Keys (? closes)") {
                    Err(s)
                } else {
                    Ok(())
                }
            });
        }
        let s = t.screen("a");
        let after = in_flight(&s).map(|call| (call, classroom::trajectory(&s)));
        seen.push(format!("{before:?} -> {after:?}"));
        // The same call, still in flight: same phase, same trajectory, more time.
        if let Some(((phase, secs), traj)) = &after
            && *phase == before.0.0
            && *traj == before.1
            && *secs >= before.0.1
        {
            answered_during_a_call = true;
            break;
        }
    }
    assert!(
        answered_during_a_call,
        "session b never answered a key while session a's call ran: {seen:#?}"
    );
    // Ctrl-C ends a session whatever covers its panes.
    t.keys("a", &["C-c"]);
    t.wait_for("a", &["exit=0"]);
    t.keys("b", &["C-c"]);
    t.wait_for("b", &["exit=0"]);
}
