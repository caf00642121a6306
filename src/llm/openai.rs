//! The OpenAI chat-completions wire format, for `openai:`, `openai-compat:` and `ollama:`:
//! request bodies (with each server's structured-output dialect), lenient parsing of answers
//! and of SSE streams.
//!
//! Reference: https://platform.openai.com/docs/api-reference/chat/create (request fields,
//! `response_format: {type: "json_schema", json_schema: {name, schema, strict}}`,
//! `stream_options: {include_usage: true}`) and
//! https://platform.openai.com/docs/api-reference/chat-streaming (chunks of `choices[].delta`,
//! a last chunk with empty `choices` and `usage`, then `data: [DONE]`).

use super::failure::classify_status;
use super::http::{HttpClient, Streamed};
use super::price::Price;
use super::ratelimit::{RateLimiter, estimate_tokens};
use super::retry::{RetryPolicy, with_retries};
use super::secret::{Secret, scrub};
use super::{Llm, LlmError, Request, Response, Role, TokenSink, Usage};
use crate::text::excerpt;
use async_trait::async_trait;
use reqwest::header::{AUTHORIZATION, HeaderMap, HeaderValue};
use serde_json::{Map, Value, json};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// How a server wants a JSON schema for structured output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SchemaDialect {
    /// OpenAI's nested `response_format.json_schema` (OpenAI, vLLM, LM Studio, OpenRouter,
    /// and Ollama's /v1 endpoint, which turns it into its native `format` — see
    /// `openai/openai.go` in ollama/ollama: `case "json_schema": format =
    /// r.ResponseFormat.JsonSchema.Schema`).
    OpenAi,
    /// llama.cpp's llama-server: a top-level `json_schema` field (tools/server/README.md,
    /// "POST /completion" options, also read by its /v1/chat/completions).
    Llama,
    /// llama-cpp-python's server: `response_format: {type: "json_object", schema}` (its
    /// `ChatCompletionRequestResponseFormat` allows only `text` and `json_object`, the latter
    /// with an optional schema turned into a grammar).
    JsonObject,
    /// Do not send schemas to this server.
    None,
}

impl SchemaDialect {
    /// The names `?schema=` takes, one per dialect.
    pub const NAMES: &[&str] = &["openai", "llama", "json_object", "none"];

    pub fn parse(s: &str) -> Result<Self, LlmError> {
        match s {
            "openai" => Ok(SchemaDialect::OpenAi),
            "llama" | "llama-server" | "llamacpp" => Ok(SchemaDialect::Llama),
            "json_object" | "json-object" | "llama-cpp-python" => Ok(SchemaDialect::JsonObject),
            "none" | "off" => Ok(SchemaDialect::None),
            other => Err(LlmError::Config(format!(
                "unknown schema dialect '{other}' (use schema={})",
                Self::NAMES.join(", schema=")
            ))),
        }
    }
}

/// What distinguishes one OpenAI-style server from another.
#[derive(Clone, Debug)]
pub struct OpenAiConfig {
    /// The spec, e.g. `openai:gpt-4o` (no key in it).
    pub name: String,
    /// Up to and including `/v1`, e.g. `https://api.openai.com/v1`.
    pub base_url: String,
    pub model: String,
    pub key: Option<Secret>,
    pub dialect: SchemaDialect,
    /// OpenAI itself wants `max_completion_tokens` (`max_tokens` is deprecated and refused by
    /// its reasoning models); compatible servers know `max_tokens`.
    pub max_tokens_field: &'static str,
    pub price: Option<Price>,
}

/// A chat-completions backend.
#[derive(Debug)]
pub struct OpenAiBackend {
    config: OpenAiConfig,
    url: String,
    http: HttpClient,
    retry: RetryPolicy,
    limiter: Arc<RateLimiter>,
    /// Set once the server has refused the `json_schema` form for `json_object`.
    json_object_learned: AtomicBool,
}

impl OpenAiBackend {
    pub fn new(
        config: OpenAiConfig,
        http: HttpClient,
        retry: RetryPolicy,
        limiter: Arc<RateLimiter>,
    ) -> Self {
        let url = format!("{}/chat/completions", config.base_url.trim_end_matches('/'));
        OpenAiBackend {
            config,
            url,
            http,
            retry,
            limiter,
            json_object_learned: AtomicBool::new(false),
        }
    }

    /// The JSON body of one request, with the schema (if the request has one) in `dialect`'s
    /// form.
    pub fn body(&self, request: &Request, stream: bool, dialect: SchemaDialect) -> Value {
        let mut b = Map::new();
        b.insert("model".into(), json!(self.config.model));
        let messages: Vec<Value> = request
            .messages
            .iter()
            .map(|m| {
                let role = match m.role {
                    Role::System => "system",
                    Role::User => "user",
                    Role::Assistant => "assistant",
                };
                json!({"role": role, "content": m.content})
            })
            .collect();
        b.insert("messages".into(), Value::Array(messages));
        if let Some(t) = request.temperature {
            b.insert("temperature".into(), json!(f32_exact(t)));
        }
        if let Some(n) = request.max_tokens {
            b.insert(self.config.max_tokens_field.into(), json!(n));
        }
        if let Some(s) = request.seed {
            b.insert("seed".into(), json!(s));
        }
        if !request.stop.is_empty() {
            b.insert("stop".into(), json!(request.stop));
        }
        if stream {
            b.insert("stream".into(), json!(true));
            b.insert("stream_options".into(), json!({"include_usage": true}));
        }
        if let Some(schema) = &request.schema {
            match dialect {
                SchemaDialect::OpenAi => {
                    b.insert(
                        "response_format".into(),
                        json!({
                            "type": "json_schema",
                            "json_schema": {"name": "answer", "schema": schema, "strict": true}
                        }),
                    );
                }
                SchemaDialect::Llama => {
                    b.insert("json_schema".into(), schema.clone());
                }
                SchemaDialect::JsonObject => {
                    b.insert(
                        "response_format".into(),
                        json!({"type": "json_object", "schema": schema}),
                    );
                }
                SchemaDialect::None => {}
            }
        }
        Value::Object(b)
    }

    fn headers(&self) -> Result<HeaderMap, LlmError> {
        let mut h = HeaderMap::new();
        if let Some(k) = &self.config.key {
            let mut v = HeaderValue::from_str(&format!("Bearer {}", k.expose())).map_err(|_| {
                LlmError::Config(format!(
                    "the API key for {} has characters an HTTP header cannot carry",
                    self.config.name
                ))
            })?;
            v.set_sensitive(true);
            h.insert(AUTHORIZATION, v);
        }
        Ok(h)
    }

    async fn attempt(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
        dialect: SchemaDialect,
    ) -> Result<Response, LlmError> {
        let name = &self.config.name;
        let key = self.config.key.as_ref();
        let headers = self.headers()?;
        let Some(sink) = sink else {
            let body = self.body(request, false, dialect);
            let v = self
                .http
                .post_json(name, &self.url, headers, &body, key)
                .await?;
            return parse_completion(name, &v, key);
        };
        let body = self.body(request, true, dialect);
        let mut acc = StreamAcc::default();
        let outcome = self
            .http
            .post_sse(name, &self.url, headers, &body, key, |data| {
                acc.take(name, data, sink, key)
            })
            .await?;
        match outcome {
            Streamed::Whole(v) => {
                let r = parse_completion(name, &v, key)?;
                let _ = sink.send(r.text.clone());
                Ok(r)
            }
            Streamed::Events => acc.finish(name, request),
        }
    }

    /// One attempt in the dialect this server takes now. A server that refuses OpenAI's
    /// `json_schema` form as llama-cpp-python does is asked again at once in the `json_object`
    /// form, and every later call of this backend uses that form; the first such answer
    /// carries a warning that says so.
    async fn attempt_in_dialect(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
        with_schema: bool,
    ) -> Result<Response, LlmError> {
        let dialect = match (with_schema, self.config.dialect) {
            (false, _) => SchemaDialect::None,
            (true, SchemaDialect::OpenAi) if self.json_object_learned.load(Ordering::Relaxed) => {
                SchemaDialect::JsonObject
            }
            (true, d) => d,
        };
        let est = estimate(request);
        let first = self
            .limiter
            .limited(est, self.attempt(request, sink, dialect))
            .await;
        match first {
            Err(e) if dialect == SchemaDialect::OpenAi && refuses_json_schema(&e) => {
                let mut r = self
                    .limiter
                    .limited(est, self.attempt(request, sink, SchemaDialect::JsonObject))
                    .await?;
                if !self.json_object_learned.swap(true, Ordering::Relaxed) {
                    r.warnings.push(format!(
                        "{} accepts response_format only as text or json_object; the schema \
                         is sent as {{\"type\": \"json_object\", \"schema\": ...}} from now on \
                         (use ?schema=json_object to ask so from the start)",
                        self.config.name
                    ));
                }
                r.retries += 1;
                Ok(r)
            }
            other => other,
        }
    }
}

/// Whether `e` is llama-cpp-python's refusal of `response_format.type = "json_schema"`: its
/// request model allows only `text` and `json_object`, and its route handler answers the
/// validation error with HTTP 500 and `{"error": {"message": "1 validation error: {'type':
/// 'literal_error', 'loc': ('body', 'response_format', 'type'), 'msg': "Input should be
/// 'text' or 'json_object'", ...}", "type": "internal_server_error"}}`.
pub fn refuses_json_schema(e: &LlmError) -> bool {
    matches!(
        e,
        LlmError::Server { status: 500, detail, .. }
            if detail.contains("response_format") && detail.contains("'text' or 'json_object'")
    )
}

/// `t` as the f64 whose shortest text is the same as `t`'s (0.7f32 → 0.7, not
/// 0.699999988079071).
pub(crate) fn f32_exact(t: f32) -> f64 {
    t.to_string().parse().unwrap_or(f64::from(t))
}

/// Tokens to book with the rate limiter before the server reports usage.
pub(crate) fn estimate(request: &Request) -> u64 {
    let chars: usize = request.messages.iter().map(|m| m.content.len()).sum();
    estimate_tokens(chars) + u64::from(request.max_tokens.unwrap_or(0))
}

#[async_trait]
impl Llm for OpenAiBackend {
    fn name(&self) -> String {
        self.config.name.clone()
    }

    async fn complete(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError> {
        let sends_schema = request.schema.is_some() && self.config.dialect != SchemaDialect::None;
        let mut r = with_retries(
            &self.retry,
            &self.config.name,
            sends_schema,
            |with_schema| self.attempt_in_dialect(request, sink, with_schema),
        )
        .await?;
        if request.schema.is_some() && self.config.dialect == SchemaDialect::None {
            r.warnings
                .push("the schema was not sent: this server is configured with schema=none".into());
        }
        r.cost_usd = self.config.price.map(|p| p.cost(r.usage));
        Ok(r)
    }
}

fn number(v: &Value) -> u64 {
    v.as_u64()
        .or_else(|| v.as_f64().map(|f| f as u64))
        .unwrap_or(0)
}

fn usage_of(u: &Value) -> Usage {
    Usage {
        tokens_in: number(&u["prompt_tokens"]),
        tokens_out: number(&u["completion_tokens"]),
        estimated: false,
    }
}

fn finish_of(v: &Value) -> Option<String> {
    match v {
        Value::Null => None,
        Value::String(s) => Some(s.clone()),
        other => Some(other.to_string()),
    }
}

/// Text of a `content` that is a string or a list of `{type: "text", text}` parts.
fn content_text(c: &Value) -> Option<String> {
    match c {
        Value::String(s) => Some(s.clone()),
        Value::Array(parts) => Some(
            parts
                .iter()
                .filter_map(|p| p.get("text").and_then(Value::as_str))
                .collect(),
        ),
        _ => None,
    }
}

/// An `{"error": ...}` object in a 200 answer or a stream chunk.
fn embedded_error(backend: &str, v: &Value, key: Option<&Secret>) -> Option<LlmError> {
    let err = v.get("error").filter(|e| !e.is_null())?;
    let status = err
        .get("code")
        .and_then(Value::as_u64)
        .and_then(|c| u16::try_from(c).ok())
        .filter(|c| (400..600).contains(c))
        .unwrap_or(500);
    Some(classify_status(
        backend,
        status,
        None,
        &scrub(&v.to_string(), key),
    ))
}

/// A whole (non-streamed) chat completion. Missing fields are tolerated; only a missing
/// `choices` is an error.
pub fn parse_completion(
    backend: &str,
    v: &Value,
    key: Option<&Secret>,
) -> Result<Response, LlmError> {
    if let Some(e) = embedded_error(backend, v, key) {
        return Err(e);
    }
    let Some(choice) = v["choices"].as_array().and_then(|c| c.first()) else {
        return Err(LlmError::Unparseable {
            backend: backend.to_string(),
            detail: format!(
                "no choices in the answer: {}",
                scrub(&excerpt(&v.to_string(), 200), key)
            ),
        });
    };
    let message = &choice["message"];
    let mut warnings = Vec::new();
    let text = content_text(&message["content"]).unwrap_or_default();
    if let Some(refusal) = message["refusal"].as_str().filter(|r| !r.is_empty()) {
        warnings.push(format!("the model refused: {}", excerpt(refusal, 200)));
    }
    Ok(Response {
        text,
        usage: usage_of(&v["usage"]),
        finish_reason: finish_of(&choice["finish_reason"]),
        warnings,
        ..Response::default()
    })
}

/// What a stream has delivered so far.
#[derive(Debug, Default)]
struct StreamAcc {
    text: String,
    finish_reason: Option<String>,
    usage: Option<Usage>,
    /// Content pieces received.
    pieces: u64,
    done: bool,
}

impl StreamAcc {
    /// Takes one event's data; `true` once `[DONE]` arrives.
    fn take(
        &mut self,
        backend: &str,
        data: &str,
        sink: &TokenSink,
        key: Option<&Secret>,
    ) -> Result<bool, LlmError> {
        let data = data.trim();
        if data == "[DONE]" {
            self.done = true;
            return Ok(true);
        }
        if data.is_empty() {
            return Ok(false);
        }
        let v: Value = serde_json::from_str(data).map_err(|e| LlmError::Unparseable {
            backend: backend.to_string(),
            detail: format!(
                "a stream chunk is not JSON ({e}): {:?}",
                scrub(&excerpt(data, 120), key)
            ),
        })?;
        if let Some(e) = embedded_error(backend, &v, key) {
            return Err(e);
        }
        if let Some(choices) = v["choices"].as_array() {
            for c in choices {
                if let Some(delta) = content_text(&c["delta"]["content"]).filter(|d| !d.is_empty())
                {
                    let _ = sink.send(delta.clone());
                    self.text.push_str(&delta);
                    self.pieces += 1;
                }
                if let Some(f) = finish_of(&c["finish_reason"]) {
                    self.finish_reason = Some(f);
                }
            }
        }
        if v["usage"].is_object() {
            self.usage = Some(usage_of(&v["usage"]));
        }
        Ok(false)
    }

    fn finish(self, backend: &str, request: &Request) -> Result<Response, LlmError> {
        if !self.done && self.finish_reason.is_none() {
            return Err(LlmError::ConnectionClosed {
                backend: backend.to_string(),
                detail: format!(
                    "the stream ended after {} characters without a finish reason or [DONE]",
                    self.text.chars().count()
                ),
            });
        }
        // A server that ignores `stream_options` (llama-cpp-python) sends no usage: the prompt
        // is counted by its length and the answer by its pieces, one token each as such
        // servers stream them, and the counts are marked as estimated.
        let usage = self.usage.unwrap_or(Usage {
            tokens_in: estimate_tokens(request.messages.iter().map(|m| m.content.len()).sum()),
            tokens_out: self.pieces,
            estimated: true,
        });
        Ok(Response {
            text: self.text,
            usage,
            finish_reason: self.finish_reason,
            ..Response::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::llm::ratelimit::Limits;
    use std::time::Duration;

    fn backend(dialect: SchemaDialect) -> OpenAiBackend {
        let http = HttpClient::new(Duration::from_secs(1), Duration::from_secs(1)).unwrap();
        OpenAiBackend::new(
            OpenAiConfig {
                name: "openai-compat:x#m".into(),
                base_url: "http://127.0.0.1:9/v1/".into(),
                model: "m".into(),
                key: None,
                dialect,
                max_tokens_field: "max_tokens",
                price: None,
            },
            http,
            RetryPolicy::default(),
            Arc::new(RateLimiter::new(Limits::default())),
        )
    }

    #[test]
    fn bodies_carry_every_option_and_the_dialects_schema() {
        let schema = json!({"type": "object", "properties": {"a": {"type": "string"}}});
        let req = Request {
            temperature: Some(0.7),
            max_tokens: Some(5),
            seed: Some(3),
            stop: vec!["\n".into()],
            schema: Some(schema.clone()),
            ..Request::user("hi")
        };
        let b = backend(SchemaDialect::OpenAi).body(&req, true, SchemaDialect::OpenAi);
        assert_eq!(b["temperature"], json!(0.7));
        assert_eq!(b["max_tokens"], json!(5));
        assert_eq!(b["stream_options"]["include_usage"], json!(true));
        assert_eq!(b["response_format"]["type"], "json_schema");
        assert_eq!(b["response_format"]["json_schema"]["schema"], schema);
        let b = backend(SchemaDialect::Llama).body(&req, false, SchemaDialect::Llama);
        assert_eq!(b["json_schema"], schema);
        assert!(b.get("response_format").is_none() && b.get("stream").is_none());
        let b = backend(SchemaDialect::JsonObject).body(&req, false, SchemaDialect::JsonObject);
        assert_eq!(
            b["response_format"],
            json!({"type": "json_object", "schema": schema})
        );
        let b = backend(SchemaDialect::OpenAi).body(&req, false, SchemaDialect::None);
        assert!(b.get("response_format").is_none() && b.get("json_schema").is_none());
        assert_eq!(
            backend(SchemaDialect::None).url,
            "http://127.0.0.1:9/v1/chat/completions"
        );
    }

    #[test]
    fn only_llama_cpp_pythons_refusal_calls_for_the_json_object_form() {
        // The body llama-cpp-python's route handler sends for a `json_schema` response_format.
        let body = r#"{"error":{"message":"1 validation error:\n  {'type': 'literal_error', 'loc': ('body', 'response_format', 'type'), 'msg': \"Input should be 'text' or 'json_object'\", 'input': 'json_schema', 'ctx': {'expected': \"'text' or 'json_object'\"}}","type":"internal_server_error","param":null,"code":null}}"#;
        assert!(refuses_json_schema(&classify_status("b", 500, None, body)));
        assert!(!refuses_json_schema(&classify_status("b", 400, None, body)));
        assert!(!refuses_json_schema(&classify_status(
            "b",
            500,
            None,
            r#"{"error":{"message":"out of memory"}}"#
        )));
        for name in SchemaDialect::NAMES {
            assert!(SchemaDialect::parse(name).is_ok(), "{name}");
        }
    }

    #[test]
    fn lenient_parsing_keeps_unknown_finish_reasons() {
        let v = json!({"choices": [{"message": {"content": "ok"}, "finish_reason": "eos_token"}]});
        let r = parse_completion("b", &v, None).unwrap();
        assert_eq!(r.text, "ok");
        assert_eq!(r.finish_reason.as_deref(), Some("eos_token"));
        assert_eq!(r.usage, Usage::default());
        let v = json!({"choices": [{"message": {"content": null}}], "usage": {"prompt_tokens": 3, "completion_tokens": null}});
        let r = parse_completion("b", &v, None).unwrap();
        assert_eq!((r.text.as_str(), r.usage.tokens_in), ("", 3));
        assert!(matches!(
            parse_completion("b", &json!({"object": "x"}), None),
            Err(LlmError::Unparseable { .. })
        ));
    }
}
