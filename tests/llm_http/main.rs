//! The HTTP backends against real servers on loopback: an axum server speaking the OpenAI and
//! Gemini wire formats (JSON and SSE), and raw TCP servers that misbehave (truncated bodies,
//! connections dropped without an answer). Every failure must end in recovery or the right
//! typed error within a bounded time.

mod episode_cache;
mod llama_cpp_python;
mod server;

use infoseeker::llm::cached::CachedLlm;
use infoseeker::llm::ratelimit::Limits;
use infoseeker::llm::retry::RetryPolicy;
use infoseeker::llm::secret::Secret;
use infoseeker::llm::{BackendOptions, Llm, LlmError, Message, Request, Response, from_spec};
use infoseeker::store::cache::{CacheMode, ResponseCache};
use infoseeker::trace::{Event, Header, Phase, TraceWriter};
use serde_json::{Value, json};
use server::{Hit, Reply, ok_json, raw_server, serve};
use std::future::Future;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};
use tokio::io::AsyncReadExt;
use tokio::net::TcpListener;

// ---------------------------------------------------------------- helpers

fn opts() -> BackendOptions {
    BackendOptions {
        connect_timeout: Duration::from_secs(1),
        timeout: Duration::from_secs(3),
        retry: RetryPolicy {
            max_retries: 2,
            backoff_base: Duration::from_millis(10),
            backoff_max: Duration::from_millis(40),
            max_retry_after: Duration::from_secs(5),
        },
        ..BackendOptions::default()
    }
}

fn compat(base: &str, o: &BackendOptions) -> Arc<dyn Llm> {
    from_spec(&format!("openai-compat:{base}/v1#test-model"), o).unwrap()
}

/// Fails the test if `f` takes longer than 15 s: every scenario must end in bounded time.
async fn bounded<T>(f: impl Future<Output = T>) -> T {
    tokio::time::timeout(Duration::from_secs(15), f)
        .await
        .expect("the call did not end within 15 s")
}

fn completion(text: &str) -> Value {
    json!({
        "id": "chatcmpl-1", "object": "chat.completion",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 11, "completion_tokens": 2, "total_tokens": 13}
    })
}

fn sse(events: &[Value], done: bool) -> Vec<Vec<u8>> {
    let mut text: String = events.iter().map(|e| format!("data: {e}\n\n")).collect();
    if done {
        text.push_str("data: [DONE]\n\n");
    }
    // Pieces of 7 bytes, so events (and characters) arrive split across reads.
    text.into_bytes().chunks(7).map(<[u8]>::to_vec).collect()
}

fn chunk(delta: &str, finish: Option<&str>) -> Value {
    json!({"object": "chat.completion.chunk", "choices": [{"index": 0, "delta": {"content": delta}, "finish_reason": finish}]})
}

async fn collect_stream(
    llm: &Arc<dyn Llm>,
    req: &Request,
) -> (Result<Response, LlmError>, Vec<String>) {
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
    let r = bounded(llm.complete(req, Some(&tx))).await;
    drop(tx);
    let mut deltas = Vec::new();
    while let Some(d) = rx.recv().await {
        deltas.push(d);
    }
    (r, deltas)
}

// ---------------------------------------------------------------- OpenAI format

#[tokio::test]
async fn openai_answer_carries_key_options_usage_and_cost() {
    let s = serve(|_, _| ok_json(completion("Move 2.0 0.0"))).await;
    let o = BackendOptions {
        openai_key: Some(Secret::new("sk-test-wire-0123456789")),
        openai_base_url: Some(format!("{}/v1", s.base)),
        ..opts()
    };
    let llm = from_spec("openai:gpt-4o", &o).unwrap();
    let req = Request {
        messages: vec![Message::system("rules"), Message::user("go")],
        temperature: Some(0.0),
        max_tokens: Some(64),
        seed: Some(5),
        stop: vec!["\n\n".into()],
        schema: None,
        scope: None,
    };
    let r = bounded(llm.complete(&req, None)).await.unwrap();
    assert_eq!(r.text, "Move 2.0 0.0");
    assert_eq!((r.usage.tokens_in, r.usage.tokens_out), (11, 2));
    assert_eq!(r.finish_reason.as_deref(), Some("stop"));
    assert_eq!(r.retries, 0);
    let cost = r.cost_usd.unwrap();
    assert!((cost - (11.0 * 2.5 + 2.0 * 10.0) / 1e6).abs() < 1e-12);
    let hit = &s.hits()[0];
    assert_eq!(hit.uri, "/v1/chat/completions");
    assert_eq!(
        hit.headers["authorization"],
        "Bearer sk-test-wire-0123456789"
    );
    assert_eq!(hit.body["model"], "gpt-4o");
    assert_eq!(
        hit.body["messages"][0],
        json!({"role": "system", "content": "rules"})
    );
    assert_eq!(hit.body["max_completion_tokens"], 64);
    assert_eq!(
        (hit.body["temperature"].clone(), hit.body["seed"].clone()),
        (json!(0.0), json!(5))
    );
    assert_eq!(hit.body["stop"], json!(["\n\n"]));
    assert!(hit.body.get("stream").is_none());
}

#[tokio::test]
async fn openai_stream_with_usage_in_the_final_chunk() {
    let s = serve(|_, _| {
        let usage = json!({"object": "chat.completion.chunk", "choices": [], "usage": {"prompt_tokens": 9, "completion_tokens": 3}});
        Reply::Sse(sse(
            &[chunk("Mo", None), chunk("ve é", None), chunk(" 1", Some("stop")), usage],
            true,
        ))
    })
    .await;
    let llm = compat(&s.base, &opts());
    let (r, deltas) = collect_stream(&llm, &Request::user("go")).await;
    let r = r.unwrap();
    assert_eq!(r.text, "Move é 1");
    assert_eq!(deltas, ["Mo", "ve é", " 1"]);
    assert_eq!((r.usage.tokens_in, r.usage.tokens_out), (9, 3));
    assert_eq!(r.finish_reason.as_deref(), Some("stop"));
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    let body = &s.hits()[0].body;
    assert_eq!(body["stream"], true);
    assert_eq!(body["stream_options"], json!({"include_usage": true}));
}

#[tokio::test]
async fn openai_stream_without_usage_keeps_unknown_finish_reason() {
    let s = serve(|_, _| {
        Reply::Sse(sse(
            &[chunk("a", None), chunk("b", Some("eos_token"))],
            false,
        ))
    })
    .await;
    let llm = compat(&s.base, &opts());
    let (r, deltas) = collect_stream(&llm, &Request::user("go")).await;
    let r = r.unwrap();
    assert_eq!((r.text.as_str(), deltas.len()), ("ab", 2));
    assert_eq!(r.finish_reason.as_deref(), Some("eos_token"));
    // No usage from the server: the counts are estimated, never a reported 0.
    assert!(r.usage.estimated);
    assert_eq!((r.usage.tokens_in, r.usage.tokens_out), (1, 2));
}

#[tokio::test]
async fn a_stream_cut_short_is_a_closed_connection() {
    let s = serve(|_, _| Reply::Sse(sse(&[chunk("half an ans", None)], false))).await;
    let llm = compat(&s.base, &opts());
    let (r, _) = collect_stream(&llm, &Request::user("go")).await;
    assert!(matches!(r, Err(LlmError::ConnectionClosed { .. })), "{r:?}");
    assert_eq!(s.hits().len(), 3, "the first attempt and two retries");
}

#[tokio::test]
async fn rate_limited_with_retry_after_seconds_waits_then_recovers() {
    let s = serve(|n, _| match n {
        0 => Reply::Json(
            429,
            vec![("retry-after", "1".into())],
            r#"{"error":{"message":"slow down","type":"requests"}}"#.into(),
        ),
        _ => ok_json(completion("ok")),
    })
    .await;
    let r = bounded(compat(&s.base, &opts()).complete(&Request::user("q"), None))
        .await
        .unwrap();
    assert_eq!((r.text.as_str(), r.retries), ("ok", 1));
    let h = s.hits();
    // The retry arrives no sooner than asked: the wait starts after the 429 has left the
    // server, so on one monotonic clock the gap is at least the second asked for. Load can
    // only lengthen it; a retry that ignored the header (10–40 ms backoff) fails it.
    assert!(
        h[1].at - h[0].at >= Duration::from_secs(1),
        "{:?}",
        h[1].at - h[0].at
    );
}

#[tokio::test]
async fn rate_limited_with_retry_after_date_waits_then_recovers() {
    let s = serve(|n, _| match n {
        0 => {
            let at = httpdate::fmt_http_date(SystemTime::now() + Duration::from_millis(2500));
            Reply::Json(429, vec![("retry-after", at)], "{}".into())
        }
        _ => ok_json(completion("ok")),
    })
    .await;
    let r = bounded(compat(&s.base, &opts()).complete(&Request::user("q"), None))
        .await
        .unwrap();
    assert_eq!((r.text.as_str(), r.retries), ("ok", 1));
    let h = s.hits();
    // The date has one-second resolution: now + 2.5 s truncated is at least 1.5 s away on
    // the wall clock. A retry no sooner than 1 s after the first request holds with half a
    // second to spare for the wall clock against the monotonic one; load only lengthens the
    // gap, and a retry that ignored the date (10–40 ms backoff) fails it.
    assert!(
        h[1].at - h[0].at >= Duration::from_secs(1),
        "{:?}",
        h[1].at - h[0].at
    );
}

#[tokio::test]
async fn a_retry_after_beyond_the_limit_is_returned_not_waited() {
    let s = serve(|_, _| Reply::Json(429, vec![("retry-after", "3600".into())], "{}".into())).await;
    let e = bounded(compat(&s.base, &opts()).complete(&Request::user("q"), None))
        .await
        .unwrap_err();
    assert_eq!(
        e,
        LlmError::RateLimited {
            backend: format!("openai-compat:{}/v1#test-model", s.base),
            retry_after: Some(Duration::from_secs(3600))
        }
    );
    assert_eq!(s.hits().len(), 1);
}

#[tokio::test]
async fn server_error_then_success_recovers() {
    let s = serve(|n, _| match n {
        0 => Reply::Json(500, vec![], r#"{"error":{"message":"boom"}}"#.into()),
        1 => Reply::Json(503, vec![], "overloaded".into()),
        _ => ok_json(completion("ok")),
    })
    .await;
    let r = bounded(compat(&s.base, &opts()).complete(&Request::user("q"), None))
        .await
        .unwrap();
    assert_eq!((r.text.as_str(), r.retries), ("ok", 2));
}

#[tokio::test]
async fn a_slow_server_times_out() {
    let s = serve(|_, _| {
        Reply::Slow(
            Duration::from_secs(5),
            Box::new(ok_json(completion("late"))),
        )
    })
    .await;
    let o = BackendOptions {
        timeout: Duration::from_millis(300),
        retry: RetryPolicy {
            max_retries: 1,
            ..opts().retry
        },
        ..opts()
    };
    let e = bounded(compat(&s.base, &o).complete(&Request::user("q"), None))
        .await
        .unwrap_err();
    assert!(matches!(e, LlmError::Timeout { .. }), "{e:?}");
    assert_eq!(s.hits().len(), 2);
}

#[tokio::test]
async fn a_stream_that_stalls_times_out() {
    let s = serve(|_, _| Reply::SseStall(sse(&[chunk("thinking", None)], false))).await;
    let o = BackendOptions {
        timeout: Duration::from_millis(300),
        retry: RetryPolicy {
            max_retries: 0,
            ..opts().retry
        },
        ..opts()
    };
    let (r, deltas) = collect_stream(&compat(&s.base, &o), &Request::user("q")).await;
    assert!(matches!(r, Err(LlmError::Timeout { .. })), "{r:?}");
    assert_eq!(deltas, ["thinking"]);
}

#[tokio::test]
async fn a_truncated_body_is_a_closed_connection() {
    let (base, seen) = raw_server(|_| {
        Some(b"HTTP/1.1 200 OK\r\ncontent-type: application/json\r\ncontent-length: 500\r\n\r\n{\"choices\":[{\"mess".to_vec())
    })
    .await;
    let e = bounded(compat(&base, &opts()).complete(&Request::user("q"), None))
        .await
        .unwrap_err();
    assert!(matches!(e, LlmError::ConnectionClosed { .. }), "{e:?}");
    assert_eq!(seen.lock().unwrap().len(), 3);
}

#[tokio::test]
async fn a_non_json_body_is_unparseable_and_not_retried() {
    let s = serve(|_, _| Reply::Json(200, vec![], "<html>gateway</html>".into())).await;
    let e = bounded(compat(&s.base, &opts()).complete(&Request::user("q"), None))
        .await
        .unwrap_err();
    match &e {
        LlmError::Unparseable { detail, .. } => assert!(detail.contains("<html>"), "{detail}"),
        other => panic!("{other:?}"),
    }
    assert_eq!(s.hits().len(), 1);
}

#[tokio::test]
async fn a_connection_closed_without_an_answer_is_retried_then_reported() {
    let (base, seen) = raw_server(|_| None).await;
    let e = bounded(compat(&base, &opts()).complete(&Request::user("q"), None))
        .await
        .unwrap_err();
    assert!(matches!(e, LlmError::ConnectionClosed { .. }), "{e:?}");
    assert_eq!(seen.lock().unwrap().len(), 3);
}

#[tokio::test]
async fn nobody_listening_is_unreachable() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    drop(listener);
    let e = bounded(compat(&base, &opts()).complete(&Request::user("q"), None))
        .await
        .unwrap_err();
    assert!(matches!(e, LlmError::Unreachable { .. }), "{e:?}");
    assert!(e.is_transient());
}

#[tokio::test]
async fn insufficient_quota_is_permanent() {
    let s = serve(|_, _| {
        Reply::Json(
            429,
            vec![("retry-after", "1".into())],
            r#"{"error":{"message":"You exceeded your current quota.","type":"insufficient_quota","code":"insufficient_quota"}}"#.into(),
        )
    })
    .await;
    let e = bounded(compat(&s.base, &opts()).complete(&Request::user("q"), None))
        .await
        .unwrap_err();
    assert!(matches!(e, LlmError::QuotaExhausted { .. }), "{e:?}");
    assert!(!e.is_transient());
    assert_eq!(s.hits().len(), 1);
}

#[tokio::test]
async fn unauthorized_and_context_overflow_are_typed_and_final() {
    let s = serve(|_, hit| {
        if hit.body["messages"][0]["content"] == "long" {
            Reply::Json(400, vec![], r#"{"error":{"code":400,"message":"the request exceeds the available context size, try increasing it","type":"exceed_context_size_error"}}"#.into())
        } else {
            Reply::Json(401, vec![], r#"{"error":{"message":"Invalid API Key","type":"authentication_error"}}"#.into())
        }
    })
    .await;
    let llm = compat(&s.base, &opts());
    let e = bounded(llm.complete(&Request::user("q"), None))
        .await
        .unwrap_err();
    assert!(
        matches!(&e, LlmError::Auth { detail, .. } if detail == "Invalid API Key"),
        "{e:?}"
    );
    let e = bounded(llm.complete(&Request::user("long"), None))
        .await
        .unwrap_err();
    assert!(matches!(e, LlmError::ContextTooLong { .. }), "{e:?}");
    assert_eq!(s.hits().len(), 2);
}

#[tokio::test]
async fn the_rate_limiter_spaces_requests_on_the_servers_clock() {
    let s = serve(|_, _| ok_json(completion("ok"))).await;
    let o = BackendOptions {
        limits: Limits {
            requests_per_minute: Some(600),
            tokens_per_minute: None,
        },
        ..opts()
    };
    let llm = compat(&s.base, &o);
    let before = Instant::now();
    let calls: Vec<_> = (0..5)
        .map(|i| {
            let llm = llm.clone();
            tokio::spawn(async move { llm.complete(&Request::user(format!("q{i}")), None).await })
        })
        .collect();
    for c in calls {
        bounded(c).await.unwrap().unwrap();
    }
    let mut at: Vec<Instant> = s.hits().iter().map(|h| h.at).collect();
    at.sort();
    assert_eq!(at.len(), 5);
    // 600/min is one start per 100 ms: the i-th request cannot start, so cannot arrive,
    // before i × 100 ms after the first could. Gaps between two arrivals are not compared:
    // on a loaded machine one request may be delivered late and the next on time.
    for (i, t) in at.iter().enumerate() {
        let earliest = Duration::from_millis(100) * i as u32;
        assert!(
            *t - before >= earliest,
            "request {} arrived {:?} after the start",
            i + 1,
            *t - before
        );
    }
}

// ---------------------------------------------------------------- structured output

fn schema() -> Value {
    json!({"type": "object", "properties": {"action": {"type": "string", "pattern": "^Move -?[0-9.]+ -?[0-9.]+$"}}, "required": ["action"]})
}

#[tokio::test]
async fn each_dialect_sends_the_schema_where_its_server_reads_it() {
    let s = serve(|_, hit| {
        if hit.uri.contains("generateContent") {
            ok_json(json!({"candidates": [{"content": {"parts": [{"text": "{}"}], "role": "model"}, "finishReason": "STOP"}]}))
        } else {
            ok_json(completion("{}"))
        }
    })
    .await;
    let req = Request {
        schema: Some(schema()),
        ..Request::user("q")
    };
    let o = BackendOptions {
        ollama_host: Some(s.base.clone()),
        gemini_key: Some(Secret::new("gemini-test-key-123")),
        gemini_base_url: Some(format!("{}/v1beta", s.base)),
        ..opts()
    };
    for spec in [
        format!("openai-compat:{}/v1#m", s.base),
        format!("openai-compat:{}/v1#m?schema=llama", s.base),
        format!("openai-compat:{}/v1#m?schema=none", s.base),
        "ollama:qwen2.5:7b".to_string(),
        "gemini:gemini-2.0-flash".to_string(),
    ] {
        let r = bounded(from_spec(&spec, &o).unwrap().complete(&req, None))
            .await
            .unwrap();
        assert_eq!(r.text, "{}", "{spec}");
    }
    let h = s.hits();
    let nested = &h[0].body["response_format"];
    assert_eq!(nested["type"], "json_schema");
    assert_eq!(nested["json_schema"]["schema"], schema());
    assert_eq!(nested["json_schema"]["strict"], true);
    assert!(nested["json_schema"]["name"].is_string());
    assert_eq!(h[1].body["json_schema"], schema());
    assert!(h[1].body.get("response_format").is_none());
    assert!(h[2].body.get("response_format").is_none() && h[2].body.get("json_schema").is_none());
    assert_eq!(h[3].uri, "/v1/chat/completions");
    assert_eq!(h[3].body["model"], "qwen2.5:7b");
    assert_eq!(
        h[3].body["response_format"]["json_schema"]["schema"],
        schema()
    );
    assert_eq!(h[4].uri, "/v1beta/models/gemini-2.0-flash:generateContent");
    let g = &h[4].body["generationConfig"];
    assert_eq!(g["responseMimeType"], "application/json");
    assert_eq!(g["responseJsonSchema"], schema());
}

#[tokio::test]
async fn a_server_that_crashes_on_the_schema_gets_one_retry_without_it() {
    // Like a llama.cpp build that aborts on a regex `pattern` it cannot turn into a grammar.
    let (base, seen) = raw_server(|body| {
        if body.contains("\"pattern\"") {
            return None;
        }
        let answer = completion("Move 1 0").to_string();
        Some(
            format!(
                "HTTP/1.1 200 OK\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{answer}",
                answer.len()
            )
            .into_bytes(),
        )
    })
    .await;
    let llm = from_spec(&format!("openai-compat:{base}/v1#m?schema=llama"), &opts()).unwrap();
    let req = Request {
        schema: Some(schema()),
        ..Request::user("q")
    };
    let r = bounded(llm.complete(&req, None)).await.unwrap();
    assert_eq!((r.text.as_str(), r.retries), ("Move 1 0", 1));
    assert_eq!(r.warnings.len(), 1);
    assert!(r.warnings[0].contains("schema"), "{}", r.warnings[0]);
    let bodies = seen.lock().unwrap().clone();
    assert_eq!(bodies.len(), 2);
    assert!(bodies[0].contains("json_schema") && !bodies[1].contains("json_schema"));
}

// ---------------------------------------------------------------- Gemini format

#[tokio::test]
async fn gemini_answers_plain_and_streamed_with_the_key_in_a_header() {
    let s = serve(|_, hit| {
        let part = |t: &str, finish: Option<&str>, usage: bool| {
            let mut v = json!({"candidates": [{"content": {"parts": [{"text": t}], "role": "model"}, "index": 0}]});
            if let Some(f) = finish {
                v["candidates"][0]["finishReason"] = json!(f);
            }
            if usage {
                v["usageMetadata"] = json!({"promptTokenCount": 7, "candidatesTokenCount": 4, "totalTokenCount": 11});
            }
            v
        };
        if hit.uri.contains("streamGenerateContent") {
            Reply::Sse(sse(&[part("Che", None, false), part("ck", Some("STOP"), true)], false))
        } else {
            ok_json(part("Check", Some("STOP"), true))
        }
    })
    .await;
    let key = "AIza-test-header-only-987654";
    let o = BackendOptions {
        gemini_key: Some(Secret::new(key)),
        gemini_base_url: Some(format!("{}/v1beta", s.base)),
        ..opts()
    };
    let llm = from_spec("gemini:gemini-2.0-flash", &o).unwrap();
    let req = Request {
        messages: vec![Message::system("rules"), Message::user("go")],
        max_tokens: Some(8),
        ..Request::default()
    };
    let r = bounded(llm.complete(&req, None)).await.unwrap();
    assert_eq!(
        (r.text.as_str(), r.finish_reason.as_deref()),
        ("Check", Some("STOP"))
    );
    assert_eq!((r.usage.tokens_in, r.usage.tokens_out), (7, 4));
    assert!((r.cost_usd.unwrap() - (7.0 * 0.10 + 4.0 * 0.40) / 1e6).abs() < 1e-12);
    let (r, deltas) = collect_stream(&llm, &req).await;
    let r = r.unwrap();
    assert_eq!(
        (r.text.as_str(), deltas),
        ("Check", vec!["Che".to_string(), "ck".into()])
    );
    assert_eq!(r.usage.tokens_out, 4);
    let h = s.hits();
    assert_eq!(
        h[1].uri,
        "/v1beta/models/gemini-2.0-flash:streamGenerateContent?alt=sse"
    );
    for hit in &h {
        assert_eq!(hit.headers["x-goog-api-key"], key);
        assert!(!hit.uri.contains(key), "the key must not be in the URL");
        assert_eq!(hit.body["systemInstruction"]["parts"][0]["text"], "rules");
        assert_eq!(hit.body["contents"][0]["role"], "user");
        assert_eq!(hit.body["generationConfig"]["maxOutputTokens"], 8);
    }
}

#[tokio::test]
async fn gemini_rate_limit_uses_its_retry_delay() {
    let s = serve(|n, _| match n {
        0 => Reply::Json(429, vec![], json!({"error": {"code": 429, "status": "RESOURCE_EXHAUSTED", "message": "Resource has been exhausted",
            "details": [{"@type": "type.googleapis.com/google.rpc.RetryInfo", "retryDelay": "0.3s"}]}}).to_string()),
        _ => ok_json(json!({"candidates": [{"content": {"parts": [{"text": "ok"}]}, "finishReason": "STOP"}]})),
    })
    .await;
    let o = BackendOptions {
        gemini_key: Some(Secret::new("gemini-test-key-123")),
        gemini_base_url: Some(format!("{}/v1beta", s.base)),
        ..opts()
    };
    let r = bounded(
        from_spec("gemini:gemini-2.0-flash", &o)
            .unwrap()
            .complete(&Request::user("q"), None),
    )
    .await
    .unwrap();
    assert_eq!((r.text.as_str(), r.retries), ("ok", 1));
    let h = s.hits();
    // The wait starts after the 429 left the server: at least the 0.3 s it asked for.
    assert!(
        h[1].at - h[0].at >= Duration::from_millis(300),
        "{:?}",
        h[1].at - h[0].at
    );
}

// ---------------------------------------------------------------- cache and replay

#[tokio::test]
async fn the_cache_answers_repeats_without_the_network_under_concurrency() {
    let s = serve(|_, hit| {
        ok_json(completion(&format!(
            "re: {}",
            hit.body["messages"][0]["content"].as_str().unwrap()
        )))
    })
    .await;
    let dir = tempfile::tempdir().unwrap();
    let cache = Arc::new(ResponseCache::open(&dir.path().join("cache.sqlite")).unwrap());
    let llm: Arc<dyn Llm> = Arc::new(CachedLlm::new(
        compat(&s.base, &opts()),
        cache.clone(),
        CacheMode::ReadWrite,
    ));
    let tasks: Vec<_> = (0..8)
        .map(|i| {
            let llm = llm.clone();
            tokio::spawn(async move { llm.complete(&Request::user(format!("q{i}")), None).await })
        })
        .collect();
    for t in tasks {
        assert!(!bounded(t).await.unwrap().unwrap().cached);
    }
    assert_eq!(cache.len().unwrap(), 8);
    let again = bounded(llm.complete(&Request::user("q3"), None))
        .await
        .unwrap();
    assert_eq!((again.text.as_str(), again.cached), ("re: q3", true));
    assert_eq!(s.hits().len(), 8);
}

fn header() -> Header {
    Header {
        suite: "v1".into(),
        task: "arm/basic".into(),
        instance: 0,
        agent: "infoseeker".into(),
        agent_config: Default::default(),
        model: "openai:gpt-4o".into(),
        prompt_hashes: Default::default(),
        program_version: "test".into(),
        max_steps: 100,
        max_attempts: 20,
        wall_clock_ms: None,
        seed: None,
        repeat: 0,
        started_at: String::new(),
    }
}

fn llm_event(request: Request, response: Option<Response>, error: Option<String>) -> Event {
    Event::Llm {
        phase: Phase::Seek,
        attempt: 1,
        template: "seek".into(),
        request,
        response,
        error,
    }
}

#[tokio::test]
async fn replay_answers_in_order_and_names_the_first_difference() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.jsonl");
    let mut w = TraceWriter::create(&path).unwrap();
    w.write(&Event::Header(header())).unwrap();
    let answer = |t: &str| Response {
        text: t.into(),
        ..Response::default()
    };
    w.write(&llm_event(
        Request::user("first question"),
        Some(answer("one")),
        None,
    ))
    .unwrap();
    w.write(&Event::Attempt { n: 2 }).unwrap();
    w.write(&llm_event(
        Request::user("second question"),
        Some(answer("two")),
        None,
    ))
    .unwrap();
    w.write(&llm_event(
        Request::user("third"),
        None,
        Some("timed out".into()),
    ))
    .unwrap();
    drop(w);
    let spec = format!("replay:{}", path.display());
    let llm = from_spec(&spec, &opts()).unwrap();
    assert_eq!(
        llm.complete(&Request::user("first question"), None)
            .await
            .unwrap()
            .text,
        "one"
    );
    assert_eq!(
        llm.complete(&Request::user("second question"), None)
            .await
            .unwrap()
            .text,
        "two"
    );
    let e = llm
        .complete(&Request::user("third"), None)
        .await
        .unwrap_err();
    assert_eq!(e, LlmError::Replayed("timed out".into()));
    let e = llm
        .complete(&Request::user("fourth"), None)
        .await
        .unwrap_err();
    assert!(
        e.to_string().contains("model call 4 was not recorded"),
        "{e}"
    );

    let llm = from_spec(&spec, &opts()).unwrap();
    llm.complete(&Request::user("first question"), None)
        .await
        .unwrap();
    let e = llm
        .complete(&Request::user("second answer"), None)
        .await
        .unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, LlmError::ReplayDiverged(_)));
    assert!(
        text.contains("model call 2") && text.contains("message 1"),
        "{text}"
    );
    assert!(
        text.contains("«second question»") && text.contains("«second answer»"),
        "{text}"
    );
}

// ---------------------------------------------------------------- keys never leak

#[tokio::test]
async fn a_planted_key_appears_in_no_file_error_or_debug_output() {
    const KEY: &str = "sk-test-PLANTED-5f9c2e71d04b";
    // A server that echoes the key it received, as some providers do in their 401 text.
    let s = serve(|n, hit| {
        let auth = hit
            .headers
            .get("authorization")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string();
        match n {
            0 => Reply::Json(
                401,
                vec![],
                json!({"error": {"message": format!("Incorrect API key provided: {auth}")}})
                    .to_string(),
            ),
            1 => Reply::Json(200, vec![], format!("not json, your key was {auth}")),
            2 => Reply::Json(
                400,
                vec![],
                json!({"error": {"message": format!("bad schema; key {auth}")}}).to_string(),
            ),
            _ => ok_json(completion("fine")),
        }
    })
    .await;
    let dir = tempfile::tempdir().unwrap();
    let o = BackendOptions {
        openai_key: Some(Secret::new(KEY)),
        openai_base_url: Some(format!("{}/v1", s.base)),
        ..opts()
    };
    let cache = Arc::new(ResponseCache::open(&dir.path().join("cache.sqlite")).unwrap());
    let llm: Arc<dyn Llm> = Arc::new(CachedLlm::new(
        from_spec("openai:gpt-4o", &o).unwrap(),
        cache,
        CacheMode::ReadWrite,
    ));
    let mut texts = vec![format!("{o:?}"), llm.name()];
    let mut w = TraceWriter::create(&dir.path().join("trace.jsonl")).unwrap();
    w.write(&Event::Header(header())).unwrap();
    let with_schema = Request {
        schema: Some(schema()),
        ..Request::user("third")
    };
    for req in [Request::user("first"), Request::user("second"), with_schema] {
        match bounded(llm.complete(&req, None)).await {
            Ok(r) => {
                texts.push(format!("{r:?}"));
                texts.extend(r.warnings.clone());
                w.write(&llm_event(req, Some(r), None)).unwrap();
            }
            Err(e) => {
                texts.push(e.to_string());
                texts.push(format!("{e:?}"));
                w.write(&llm_event(req, None, Some(e.to_string()))).unwrap();
            }
        }
    }
    drop(w);
    // The key did reach the server, in the header and only there.
    let h = s.hits();
    assert_eq!(
        h.len(),
        4,
        "401, non-JSON, schema rejected then answered without it"
    );
    assert!(
        h.iter()
            .all(|x| x.headers["authorization"] == format!("Bearer {KEY}"))
    );
    assert!(
        texts
            .iter()
            .any(|t| t.contains("Incorrect API key provided: Bearer <redacted>"))
    );
    for t in &texts {
        assert!(!t.contains(KEY), "leaked in: {t}");
    }
    let mut files = 0;
    for entry in std::fs::read_dir(dir.path()).unwrap() {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        files += 1;
        assert!(
            !bytes.windows(KEY.len()).any(|w| w == KEY.as_bytes()),
            "the key is in {}",
            path.display()
        );
    }
    assert!(files >= 2, "the cache and the trace were written");
}

// ---------------------------------------------------------------- the `ask` command

#[tokio::test]
async fn ask_talks_to_any_openai_compatible_server_on_loopback() {
    let s = serve(|_, _| ok_json(completion("pong"))).await;
    let exe = env!("CARGO_BIN_EXE_infoseeker");
    let spec = format!("openai-compat:{}/v1#m", s.base);
    let out = tokio::process::Command::new(exe)
        .args(["ask", "--model", &spec, "--cache", "off", "--json", "ping"])
        .output();
    let out = bounded(out).await.unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["text"], "pong");
    assert_eq!(v["usage"], json!({"tokens_in": 11, "tokens_out": 2}));
    assert_eq!(
        (v["cached"].clone(), v["retries"].clone()),
        (json!(false), json!(0))
    );
    assert_eq!(v["finish_reason"], "stop");
    assert!(v["latency_ms"].is_u64());
    assert_eq!(s.hits()[0].body["messages"][0]["content"], "ping");
}

#[tokio::test]
async fn ask_streams_the_answer_to_stdout() {
    let s = serve(|_, hit| {
        if hit.body["stream"] == true {
            Reply::Sse(sse(&[chunk("po", None), chunk("ng", Some("stop"))], true))
        } else {
            ok_json(completion("not streamed"))
        }
    })
    .await;
    let spec = format!("openai-compat:{}/v1#m", s.base);
    let out = tokio::process::Command::new(env!("CARGO_BIN_EXE_infoseeker"))
        .args(["ask", "--model", &spec, "--cache", "off", "ping"])
        .output();
    let out = bounded(out).await.unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&out.stdout), "pong\n");
}

#[tokio::test]
async fn list_models_reports_keys_without_showing_them_and_checks_ollama() {
    const KEY: &str = "sk-test-PLANTED-list-77aa31";
    let s = serve(|_, hit| {
        if hit.uri == "/api/tags" {
            ok_json(json!({"models": [{"name": "qwen2.5:7b", "size": 1}, {"name": "llama3.2:3b"}]}))
        } else {
            ok_json(completion("OK"))
        }
    })
    .await;
    let out = tokio::process::Command::new(env!("CARGO_BIN_EXE_infoseeker"))
        .args(["list", "models", "--check"])
        .env("OLLAMA_HOST", &s.base)
        // The OpenAI key points at the loopback server too, so --check never leaves the machine.
        .env("OPENAI_API_KEY", KEY)
        .env("OPENAI_BASE_URL", format!("{}/v1", s.base))
        .env_remove("GEMINI_API_KEY")
        // No embedded model either: its row is checked in tests/cli.rs.
        .env("INFOSEEKER_MODEL", "/nonexistent/infoseeker-model.gguf")
        .output();
    let out = bounded(out).await.unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!stdout.contains(KEY), "{stdout}");
    assert!(stdout.contains("OPENAI_API_KEY is set"), "{stdout}");
    assert!(
        stdout.contains("not configured: set GEMINI_API_KEY"),
        "{stdout}"
    );
    assert!(
        stdout.contains("ollama:qwen2.5:7b") && stdout.contains("ollama:llama3.2:3b"),
        "{stdout}"
    );
    assert_eq!(stdout.matches("ok, answered in").count(), 3, "{stdout}");
    let checks: Vec<Hit> = s
        .hits()
        .into_iter()
        .filter(|h| h.uri.ends_with("/chat/completions"))
        .collect();
    assert_eq!(checks.len(), 3);
    for h in &checks {
        let n = h
            .body
            .get("max_tokens")
            .or(h.body.get("max_completion_tokens"));
        assert_eq!(n, Some(&json!(1)));
    }
}

#[tokio::test]
async fn dropping_the_call_closes_its_connection() {
    // A server that never answers and reports when the client hangs up.
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    let (got_request, request_seen) = tokio::sync::oneshot::channel::<()>();
    let (hung_up, hang_up_seen) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(async move {
        let (mut sock, _) = listener.accept().await.unwrap();
        let mut buf = [0u8; 4096];
        let _ = sock.read(&mut buf).await.unwrap();
        let _ = got_request.send(());
        // Read until the client closes its side.
        while sock.read(&mut buf).await.map(|n| n > 0).unwrap_or(false) {}
        let _ = hung_up.send(());
    });
    let o = BackendOptions {
        timeout: Duration::from_secs(60),
        ..opts()
    };
    let llm = compat(&base, &o);
    // The backend (and its connection pool) stays alive: only the call is dropped.
    let caller = llm.clone();
    let call = tokio::spawn(async move { caller.complete(&Request::user("q"), None).await });
    bounded(request_seen).await.unwrap();
    call.abort();
    assert!(call.await.unwrap_err().is_cancelled());
    bounded(hang_up_seen)
        .await
        .expect("the server saw the connection close");
    drop(llm);
}
