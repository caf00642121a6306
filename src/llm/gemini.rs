//! Google Gemini's native API (`gemini:MODEL`): `models/{model}:generateContent` and
//! `:streamGenerateContent?alt=sse`, the key in the `x-goog-api-key` header (never the URL).
//!
//! Reference: https://ai.google.dev/api/generate-content (`contents[].parts[].text`, roles
//! `user`/`model`, `systemInstruction`, `generationConfig` with `temperature`,
//! `maxOutputTokens`, `seed`, `stopSequences`; answers of `candidates[].content.parts`,
//! `finishReason`, `usageMetadata.promptTokenCount` / `candidatesTokenCount`), and
//! https://ai.google.dev/gemini-api/docs/structured-output (`responseMimeType:
//! "application/json"` with `responseJsonSchema`).

use super::failure::classify_status;
use super::http::{HttpClient, Streamed};
use super::openai::{estimate, f32_exact};
use super::price::Price;
use super::ratelimit::RateLimiter;
use super::retry::{RetryPolicy, with_retries};
use super::secret::{Secret, scrub};
use super::{Llm, LlmError, Request, Response, Role, TokenSink, Usage};
use crate::text::excerpt;
use async_trait::async_trait;
use reqwest::header::{HeaderMap, HeaderValue};
use serde_json::{Map, Value, json};
use std::sync::Arc;

pub const DEFAULT_BASE_URL: &str = "https://generativelanguage.googleapis.com/v1beta";

#[derive(Debug)]
pub struct GeminiBackend {
    name: String,
    model: String,
    /// Up to the API version, e.g. `https://generativelanguage.googleapis.com/v1beta`.
    base_url: String,
    key: Secret,
    price: Option<Price>,
    http: HttpClient,
    retry: RetryPolicy,
    limiter: Arc<RateLimiter>,
}

impl GeminiBackend {
    pub fn new(
        model: &str,
        base_url: &str,
        key: Secret,
        http: HttpClient,
        retry: RetryPolicy,
        limiter: Arc<RateLimiter>,
    ) -> Self {
        GeminiBackend {
            name: format!("gemini:{model}"),
            model: model.to_string(),
            base_url: base_url.trim_end_matches('/').to_string(),
            key,
            price: super::price::price_of(model),
            http,
            retry,
            limiter,
        }
    }

    /// The JSON body of one request.
    pub fn body(&self, request: &Request, with_schema: bool) -> Value {
        let system: Vec<&str> = request
            .messages
            .iter()
            .filter(|m| m.role == Role::System)
            .map(|m| m.content.as_str())
            .collect();
        let contents: Vec<Value> = request
            .messages
            .iter()
            .filter(|m| m.role != Role::System)
            .map(|m| {
                let role = if m.role == Role::Assistant {
                    "model"
                } else {
                    "user"
                };
                json!({"role": role, "parts": [{"text": m.content}]})
            })
            .collect();
        let mut b = Map::new();
        b.insert("contents".into(), Value::Array(contents));
        if !system.is_empty() {
            b.insert(
                "systemInstruction".into(),
                json!({"parts": [{"text": system.join("\n\n")}]}),
            );
        }
        let mut g = Map::new();
        if let Some(t) = request.temperature {
            g.insert("temperature".into(), json!(f32_exact(t)));
        }
        if let Some(n) = request.max_tokens {
            g.insert("maxOutputTokens".into(), json!(n));
        }
        if let Some(s) = request.seed {
            // Gemini's seed is an int32: keep the low 31 bits so any u64 maps to a valid one.
            g.insert("seed".into(), json!(s & 0x7fff_ffff));
        }
        if !request.stop.is_empty() {
            g.insert("stopSequences".into(), json!(request.stop));
        }
        if let (Some(schema), true) = (&request.schema, with_schema) {
            g.insert("responseMimeType".into(), json!("application/json"));
            g.insert("responseJsonSchema".into(), schema.clone());
        }
        if !g.is_empty() {
            b.insert("generationConfig".into(), Value::Object(g));
        }
        Value::Object(b)
    }

    fn headers(&self) -> Result<HeaderMap, LlmError> {
        let mut v = HeaderValue::from_str(self.key.expose()).map_err(|_| {
            LlmError::Config(
                "GEMINI_API_KEY has characters an HTTP header cannot carry".to_string(),
            )
        })?;
        v.set_sensitive(true);
        let mut h = HeaderMap::new();
        h.insert("x-goog-api-key", v);
        Ok(h)
    }

    async fn attempt(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
        with_schema: bool,
    ) -> Result<Response, LlmError> {
        let key = Some(&self.key);
        let body = self.body(request, with_schema);
        let headers = self.headers()?;
        let Some(sink) = sink else {
            let url = format!("{}/models/{}:generateContent", self.base_url, self.model);
            let v = self
                .http
                .post_json(&self.name, &url, headers, &body, key)
                .await?;
            let mut acc = Acc::default();
            acc.take(&self.name, &v, None, key)?;
            return acc.finish(&self.name, false);
        };
        let url = format!(
            "{}/models/{}:streamGenerateContent?alt=sse",
            self.base_url, self.model
        );
        let mut acc = Acc::default();
        let name = &self.name;
        let outcome = self
            .http
            .post_sse(name, &url, headers, &body, key, |data| {
                let v: Value = serde_json::from_str(data).map_err(|e| LlmError::Unparseable {
                    backend: name.clone(),
                    detail: format!(
                        "a stream chunk is not JSON ({e}): {:?}",
                        scrub(&excerpt(data, 120), key)
                    ),
                })?;
                acc.take(name, &v, Some(sink), key)?;
                Ok(false)
            })
            .await?;
        if let Streamed::Whole(v) = outcome {
            // A JSON array of chunks (the non-SSE form of streamGenerateContent) or one answer.
            let chunks = match v {
                Value::Array(a) => a,
                one => vec![one],
            };
            for c in &chunks {
                acc.take(name, c, Some(sink), key)?;
            }
        }
        acc.finish(name, true)
    }
}

#[derive(Debug, Default)]
struct Acc {
    text: String,
    finish_reason: Option<String>,
    usage: Option<Usage>,
    blocked: Option<String>,
}

impl Acc {
    /// Takes one GenerateContentResponse (a whole answer or one stream chunk).
    fn take(
        &mut self,
        backend: &str,
        v: &Value,
        sink: Option<&TokenSink>,
        key: Option<&Secret>,
    ) -> Result<(), LlmError> {
        if let Some(err) = v.get("error").filter(|e| !e.is_null()) {
            let status = err
                .get("code")
                .and_then(Value::as_u64)
                .and_then(|c| u16::try_from(c).ok())
                .unwrap_or(500);
            return Err(classify_status(
                backend,
                status,
                None,
                &scrub(&v.to_string(), key),
            ));
        }
        if let Some(c) = v["candidates"].as_array().and_then(|c| c.first()) {
            if let Some(parts) = c["content"]["parts"].as_array() {
                for p in parts {
                    // Thought summaries are not part of the answer.
                    if p["thought"].as_bool() == Some(true) {
                        continue;
                    }
                    if let Some(t) = p["text"].as_str().filter(|t| !t.is_empty()) {
                        if let Some(s) = sink {
                            let _ = s.send(t.to_string());
                        }
                        self.text.push_str(t);
                    }
                }
            }
            if let Some(f) = c["finishReason"].as_str() {
                self.finish_reason = Some(f.to_string());
            }
        }
        if let Some(reason) = v["promptFeedback"]["blockReason"].as_str() {
            self.blocked = Some(reason.to_string());
        }
        if let Some(u) = v.get("usageMetadata").filter(|u| u.is_object()) {
            let n = |f: &str| u[f].as_u64().unwrap_or(0);
            // Thinking tokens are billed as output.
            self.usage = Some(Usage {
                tokens_in: n("promptTokenCount"),
                tokens_out: n("candidatesTokenCount") + n("thoughtsTokenCount"),
                estimated: false,
            });
        }
        Ok(())
    }

    fn finish(self, backend: &str, streamed: bool) -> Result<Response, LlmError> {
        let mut warnings = Vec::new();
        if let Some(reason) = &self.blocked {
            warnings.push(format!("Gemini blocked the prompt ({reason})"));
        } else if self.finish_reason.is_none() {
            let detail = if streamed {
                format!(
                    "the stream ended after {} characters without a finish reason",
                    self.text.chars().count()
                )
            } else {
                "the answer has no candidates".to_string()
            };
            return Err(if streamed {
                LlmError::ConnectionClosed {
                    backend: backend.to_string(),
                    detail,
                }
            } else {
                LlmError::Unparseable {
                    backend: backend.to_string(),
                    detail,
                }
            });
        }
        Ok(Response {
            text: self.text,
            usage: self.usage.unwrap_or_default(),
            finish_reason: self.finish_reason.or(self.blocked),
            warnings,
            ..Response::default()
        })
    }
}

#[async_trait]
impl Llm for GeminiBackend {
    fn name(&self) -> String {
        self.name.clone()
    }

    async fn complete(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError> {
        let est = estimate(request);
        let mut r = with_retries(
            &self.retry,
            &self.name,
            request.schema.is_some(),
            |with_schema| {
                self.limiter
                    .limited(est, self.attempt(request, sink, with_schema))
            },
        )
        .await?;
        r.cost_usd = self.price.map(|p| p.cost(r.usage));
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::llm::Message;
    use crate::llm::ratelimit::Limits;
    use std::time::Duration;

    #[test]
    fn body_maps_roles_system_and_schema() {
        let http = HttpClient::new(Duration::from_secs(1), Duration::from_secs(1)).unwrap();
        let g = GeminiBackend::new(
            "gemini-2.0-flash",
            DEFAULT_BASE_URL,
            Secret::new("k"),
            http,
            RetryPolicy::default(),
            Arc::new(RateLimiter::new(Limits::default())),
        );
        let req = Request {
            messages: vec![
                Message::system("be brief"),
                Message::user("hi"),
                Message::assistant("hello"),
            ],
            seed: Some(u64::MAX),
            schema: Some(json!({"type": "string"})),
            ..Request::default()
        };
        let b = g.body(&req, true);
        assert_eq!(b["systemInstruction"]["parts"][0]["text"], "be brief");
        assert_eq!(b["contents"][1]["role"], "model");
        assert_eq!(b["generationConfig"]["seed"], json!(0x7fff_ffffu64));
        assert_eq!(
            b["generationConfig"]["responseMimeType"],
            "application/json"
        );
        assert_eq!(
            b["generationConfig"]["responseJsonSchema"]["type"],
            "string"
        );
        assert!(
            g.body(&req, false)["generationConfig"]
                .get("responseJsonSchema")
                .is_none()
        );
    }
}
