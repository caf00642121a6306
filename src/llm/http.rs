//! The HTTP client every backend shares: connect and read timeouts, JSON requests, and SSE
//! streams handed over event by event.

use super::LlmError;
use super::failure::{classify_status, from_reqwest, retry_after_header};
use super::secret::{Secret, scrub};
use super::sse::SseDecoder;
use crate::text::excerpt;
use futures::StreamExt;
use reqwest::header::{CONTENT_TYPE, HeaderMap};
use serde_json::Value;
use std::time::Duration;

/// The reqwest client of one backend and the per-attempt timeout.
#[derive(Clone, Debug)]
pub struct HttpClient {
    client: reqwest::Client,
    /// Longest wait for a whole answer (non-streaming) or between two pieces of a stream.
    pub timeout: Duration,
}

/// The outcome of a streaming request: the stream was consumed, or the server answered with a
/// plain JSON body instead (some servers ignore `stream: true`).
#[derive(Debug)]
pub enum Streamed {
    Events,
    Whole(Value),
}

impl HttpClient {
    pub fn new(connect_timeout: Duration, timeout: Duration) -> Result<Self, LlmError> {
        let client = reqwest::Client::builder()
            .connect_timeout(connect_timeout)
            .read_timeout(timeout)
            .user_agent(concat!("infoseeker/", env!("CARGO_PKG_VERSION")))
            .build()
            .map_err(|e| LlmError::Config(format!("cannot build the HTTP client: {e}")))?;
        Ok(HttpClient { client, timeout })
    }

    /// POSTs `body` and returns the parsed JSON answer. `headers` carry the key (marked
    /// sensitive); `key` is scrubbed from every error text.
    pub async fn post_json(
        &self,
        backend: &str,
        url: &str,
        headers: HeaderMap,
        body: &Value,
        key: Option<&Secret>,
    ) -> Result<Value, LlmError> {
        let call = async {
            let resp = self
                .client
                .post(url)
                .headers(headers)
                .json(body)
                .send()
                .await
                .map_err(|e| from_reqwest(backend, e, self.timeout, key))?;
            let status = resp.status().as_u16();
            let retry_after = retry_after_header(resp.headers());
            let bytes = resp
                .bytes()
                .await
                .map_err(|e| from_reqwest(backend, e, self.timeout, key))?;
            if !(200..300).contains(&status) {
                let text = String::from_utf8_lossy(&bytes);
                return Err(classify_status(
                    backend,
                    status,
                    retry_after,
                    &scrub(&text, key),
                ));
            }
            parse_body(backend, &bytes, key)
        };
        tokio::time::timeout(self.timeout, call)
            .await
            .map_err(|_| LlmError::Timeout {
                backend: backend.to_string(),
                after: self.timeout,
            })?
    }

    /// POSTs `body` and hands the `data:` payload of each Server-Sent Event to `on_data`, which
    /// returns `true` when the answer is complete. Each wait for the next piece is bounded by
    /// the timeout.
    pub async fn post_sse(
        &self,
        backend: &str,
        url: &str,
        headers: HeaderMap,
        body: &Value,
        key: Option<&Secret>,
        mut on_data: impl FnMut(&str) -> Result<bool, LlmError>,
    ) -> Result<Streamed, LlmError> {
        let timeout = |_| LlmError::Timeout {
            backend: backend.to_string(),
            after: self.timeout,
        };
        let send = self.client.post(url).headers(headers).json(body).send();
        let resp = tokio::time::timeout(self.timeout, send)
            .await
            .map_err(timeout)?
            .map_err(|e| from_reqwest(backend, e, self.timeout, key))?;
        let status = resp.status().as_u16();
        let is_json = resp
            .headers()
            .get(CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| v.starts_with("application/json"));
        if !(200..300).contains(&status) || is_json {
            let retry_after = retry_after_header(resp.headers());
            let bytes = tokio::time::timeout(self.timeout, resp.bytes())
                .await
                .map_err(timeout)?
                .map_err(|e| from_reqwest(backend, e, self.timeout, key))?;
            if !(200..300).contains(&status) {
                let text = String::from_utf8_lossy(&bytes);
                return Err(classify_status(
                    backend,
                    status,
                    retry_after,
                    &scrub(&text, key),
                ));
            }
            return parse_body(backend, &bytes, key).map(Streamed::Whole);
        }
        let mut stream = resp.bytes_stream();
        let mut decoder = SseDecoder::default();
        loop {
            let piece = tokio::time::timeout(self.timeout, stream.next())
                .await
                .map_err(timeout)?;
            let ended = piece.is_none();
            let payloads = match piece {
                None => decoder.finish(),
                Some(Ok(bytes)) => decoder.push(&bytes),
                Some(Err(e)) => return Err(from_reqwest(backend, e, self.timeout, key)),
            };
            for data in payloads {
                if on_data(&data)? {
                    return Ok(Streamed::Events);
                }
            }
            if ended {
                return Ok(Streamed::Events);
            }
        }
    }

    /// GETs a JSON document (used for Ollama's model list), with `timeout` for the whole call.
    pub async fn get_json(
        &self,
        backend: &str,
        url: &str,
        timeout: Duration,
    ) -> Result<Value, LlmError> {
        let call = async {
            let resp = self
                .client
                .get(url)
                .send()
                .await
                .map_err(|e| from_reqwest(backend, e, timeout, None))?;
            let status = resp.status().as_u16();
            let bytes = resp
                .bytes()
                .await
                .map_err(|e| from_reqwest(backend, e, timeout, None))?;
            if !(200..300).contains(&status) {
                let text = String::from_utf8_lossy(&bytes);
                return Err(classify_status(backend, status, None, &text));
            }
            parse_body(backend, &bytes, None)
        };
        tokio::time::timeout(timeout, call)
            .await
            .map_err(|_| LlmError::Timeout {
                backend: backend.to_string(),
                after: timeout,
            })?
    }
}

fn parse_body(backend: &str, bytes: &[u8], key: Option<&Secret>) -> Result<Value, LlmError> {
    serde_json::from_slice(bytes).map_err(|e| LlmError::Unparseable {
        backend: backend.to_string(),
        detail: format!(
            "not JSON ({e}); the body begins {:?}",
            scrub(&excerpt(&String::from_utf8_lossy(bytes), 120), key)
        ),
    })
}
