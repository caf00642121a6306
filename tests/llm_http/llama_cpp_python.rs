//! llama-cpp-python's OpenAI-compatible server as it answers on the wire: the HTTP 500 with
//! which it refuses `response_format.type = "json_schema"`, its `json_object`-with-schema
//! form, and streams that carry no usage.

use super::server::{Reply, ok_json, serve};
use super::{bounded, collect_stream, completion, opts, schema};
use infoseeker::llm::{Request, from_spec};
use serde_json::{Value, json};

/// The body llama-cpp-python 0.3.36 (FastAPI 0.168) answers a `json_schema` response_format
/// with, as captured from the real server: `RouteErrorHandler` in llama_cpp/server/errors.py
/// wraps FastAPI's validation error of `ChatCompletionRequestResponseFormat`, whose `type` is
/// `Literal["text", "json_object"]`, in an HTTP 500.
const REFUSAL: &str = r#"{"error":{"message":"1 validation error:\n  {'type': 'literal_error', 'loc': ('body', 'response_format', 'type'), 'msg': \"Input should be 'text' or 'json_object'\", 'input': 'json_schema', 'ctx': {'expected': \"'text' or 'json_object'\"}}\n\n  File \"/work/venv-llama/lib/python3.11/site-packages/llama_cpp/server/app.py\", line 376, in create_chat_completion\n    POST /v1/chat/completions","type":"internal_server_error","param":null,"code":null}}"#;

/// Answers like llama-cpp-python: refuses `json_schema`, follows `json_object` with a schema.
fn like_llama_cpp_python(body: &Value) -> Reply {
    match body["response_format"]["type"].as_str() {
        Some("json_schema") => Reply::Json(500, vec![], REFUSAL.to_string()),
        Some("json_object") if body["response_format"]["schema"].is_object() => {
            ok_json(completion(r#"{"action": "Move 1 0"}"#))
        }
        _ => ok_json(completion("free text")),
    }
}

fn with_schema(text: &str) -> Request {
    Request {
        schema: Some(schema()),
        ..Request::user(text)
    }
}

#[tokio::test]
async fn the_default_form_refused_so_is_asked_again_as_json_object_and_says_so_once() {
    let s = serve(|_, hit| like_llama_cpp_python(&hit.body)).await;
    let llm = from_spec(&format!("openai-compat:{}/v1#m", s.base), &opts()).unwrap();
    let first = bounded(llm.complete(&with_schema("a"), None))
        .await
        .unwrap();
    assert_eq!(first.text, r#"{"action": "Move 1 0"}"#);
    assert_eq!(first.retries, 1);
    assert_eq!(first.warnings.len(), 1, "{:?}", first.warnings);
    assert!(
        first.warnings[0].contains("json_object"),
        "{}",
        first.warnings[0]
    );
    let second = bounded(llm.complete(&with_schema("b"), None))
        .await
        .unwrap();
    assert_eq!(second.text, first.text);
    assert!(second.warnings.is_empty(), "{:?}", second.warnings);
    assert_eq!(second.retries, 0);
    let forms: Vec<Value> = s
        .hits()
        .iter()
        .map(|h| h.body["response_format"]["type"].clone())
        .collect();
    // Refused once, then the json_object form only: no second refusal, no schema given up.
    assert_eq!(
        forms,
        [
            json!("json_schema"),
            json!("json_object"),
            json!("json_object")
        ]
    );
    for h in &s.hits()[1..] {
        assert_eq!(h.body["response_format"]["schema"], schema());
    }
}

#[tokio::test]
async fn the_json_object_form_can_be_chosen_from_the_start() {
    let s = serve(|_, hit| like_llama_cpp_python(&hit.body)).await;
    let llm = from_spec(
        &format!("openai-compat:{}/v1#m?schema=json_object", s.base),
        &opts(),
    )
    .unwrap();
    let r = bounded(llm.complete(&with_schema("a"), None))
        .await
        .unwrap();
    assert_eq!(
        (r.text.as_str(), r.retries),
        (r#"{"action": "Move 1 0"}"#, 0)
    );
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    let h = s.hits();
    assert_eq!(h.len(), 1);
    assert_eq!(
        h[0].body["response_format"],
        json!({"type": "json_object", "schema": schema()})
    );
}

#[tokio::test]
async fn another_server_error_on_the_schema_still_gives_the_schema_up() {
    // Not the refusal above: the json_object form is no remedy, the schema-less retry is.
    let s = serve(|_, hit| {
        if hit.body.get("response_format").is_some() {
            Reply::Json(
                500,
                vec![],
                r#"{"error":{"message":"grammar failed"}}"#.into(),
            )
        } else {
            ok_json(completion("plain"))
        }
    })
    .await;
    let llm = from_spec(&format!("openai-compat:{}/v1#m", s.base), &opts()).unwrap();
    let r = bounded(llm.complete(&with_schema("a"), None))
        .await
        .unwrap();
    assert_eq!(r.text, "plain");
    let forms: Vec<Value> = s
        .hits()
        .iter()
        .map(|h| h.body["response_format"]["type"].clone())
        .collect();
    assert_eq!(forms, [json!("json_schema"), Value::Null]);
    assert!(
        r.warnings[0].contains("without the schema"),
        "{:?}",
        r.warnings
    );
}

/// A stream as llama-cpp-python 0.3.36 sends it (captured): a role chunk, one
/// chunk per token, an empty delta with the finish reason, `[DONE]`, and no usage anywhere,
/// though the request asked for it with `stream_options`.
fn llama_stream(pieces: &[&str]) -> Vec<Vec<u8>> {
    let chunk = |delta: Value, finish: Value| {
        json!({"id": "chatcmpl-x", "object": "chat.completion.chunk", "created": 1, "model": "m",
               "choices": [{"index": 0, "delta": delta, "logprobs": null, "finish_reason": finish}]})
    };
    let mut events = vec![chunk(json!({"role": "assistant"}), Value::Null)];
    events.extend(
        pieces
            .iter()
            .map(|p| chunk(json!({"content": p}), Value::Null)),
    );
    events.push(chunk(json!({}), json!("stop")));
    let mut text: String = events.iter().map(|e| format!("data: {e}\n\n")).collect();
    text.push_str("data: [DONE]\n\n");
    text.into_bytes().chunks(5).map(<[u8]>::to_vec).collect()
}

#[tokio::test]
async fn a_stream_without_usage_is_counted_and_marked_estimated() {
    let s = serve(|_, hit| {
        assert_eq!(hit.body["stream_options"]["include_usage"], true);
        Reply::Sse(llama_stream(&["Move", " 1", ".0", " 0", ".0"]))
    })
    .await;
    let llm = from_spec(&format!("openai-compat:{}/v1#m", s.base), &opts()).unwrap();
    let prompt = "Where should the arm go next? Answer with one action.";
    let (r, deltas) = collect_stream(&llm, &Request::user(prompt)).await;
    let r = r.unwrap();
    assert_eq!((r.text.as_str(), deltas.len()), ("Move 1.0 0.0", 5));
    assert!(r.usage.estimated);
    assert_eq!(r.usage.tokens_out, 5);
    assert_eq!(r.usage.tokens_in, prompt.len().div_ceil(4) as u64);
}

#[tokio::test]
async fn run_marks_estimated_counts_in_its_summary_and_json() {
    // `run` streams its model calls to the transcript, so a server without stream usage
    // leaves only estimates: the summary must say so instead of printing 0 as a count.
    let s = serve(|_, _| Reply::Sse(llama_stream(&["Check"]))).await;
    let model = format!("openai-compat:{}/v1#m", s.base);
    for json_out in [false, true] {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_infoseeker"));
        cmd.args([
            "run",
            "--task",
            "arm/basic",
            "--agent",
            "react",
            "--model",
            &model,
        ])
        .args(["--max-steps", "2"]);
        if json_out {
            cmd.arg("--json");
        }
        let out = tokio::task::spawn_blocking(move || cmd.output())
            .await
            .unwrap()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        if json_out {
            let last: Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
            assert_eq!(last["tokens_estimated"], true, "{last}");
            assert!(last["tokens_in"].as_u64().unwrap() > 0, "{last}");
            assert!(last["tokens_out"].as_u64().unwrap() > 0, "{last}");
        } else {
            assert!(stdout.contains("estimated"), "{stdout}");
            assert!(stdout.contains("(~"), "{stdout}");
        }
    }
}
