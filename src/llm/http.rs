//! What every HTTP backend shares: the client with its timeouts, the retry loop (exponential
//! backoff with jitter, `Retry-After`, one schema-less retry), HTTP errors turned into typed
//! `LlmError`s, and the Server-Sent Events decoder used for streaming.

use super::secret::{Secret, scrub};
use super::{LlmError, Response};
use futures::StreamExt;
use reqwest::header::{CONTENT_TYPE, HeaderMap, RETRY_AFTER};
use serde_json::Value;
use std::future::Future;
use std::time::{Duration, Instant, SystemTime};

/// When and how often to try again.
#[derive(Clone, Debug, PartialEq)]
pub struct RetryPolicy {
    /// Attempts after the first, for transient failures (429, 5xx, timeouts, dropped
    /// connections).
    pub max_retries: u32,
    /// The first backoff; it doubles with each retry.
    pub backoff_base: Duration,
    /// No backoff is longer than this.
    pub backoff_max: Duration,
    /// A server asking to wait longer than this (by `Retry-After`) gets no retry: the caller
    /// receives `RateLimited` with the wait and decides.
    pub max_retry_after: Duration,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        RetryPolicy {
            max_retries: 4,
            backoff_base: Duration::from_millis(500),
            backoff_max: Duration::from_secs(30),
            max_retry_after: Duration::from_secs(120),
        }
    }
}

impl RetryPolicy {
    /// The wait before retry number `retry` (0-based): "equal jitter", half of the exponential
    /// step fixed and half random, so waits grow and concurrent clients spread out.
    pub fn backoff(&self, retry: u32) -> Duration {
        let step = self
            .backoff_base
            .saturating_mul(2u32.saturating_pow(retry.min(20)))
            .min(self.backoff_max);
        let half = step / 2;
        half + half.mul_f64(jitter_fraction())
    }
}

/// A number in [0, 1) from the clock's nanoseconds mixed by splitmix64: jitter needs spread, not
/// reproducibility, and must not touch the benchmark's seeded RNG.
fn jitter_fraction() -> f64 {
    let nanos = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let mut z = nanos.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Whether a failure of a request carrying a schema may be the schema's fault: a rejection
/// (400/422), a server error or a dropped connection (a llama.cpp build that cannot translate a
/// regex `pattern` aborts and closes the socket).
fn schema_suspect(e: &LlmError) -> bool {
    matches!(
        e,
        LlmError::ConnectionClosed { .. }
            | LlmError::Server {
                status: 400 | 422 | 500..=599,
                ..
            }
    )
}

/// Runs `attempt` until it succeeds or fails for good. `attempt(true)` sends the schema,
/// `attempt(false)` leaves it out. With a schema, the first schema-suspect failure is followed
/// by one immediate attempt without it, and a warning in the response. Sets `retries`,
/// `latency_ms` (of the whole call) and `warnings` of the answer.
pub async fn with_retries<F, Fut>(
    policy: &RetryPolicy,
    backend: &str,
    has_schema: bool,
    mut attempt: F,
) -> Result<Response, LlmError>
where
    F: FnMut(bool) -> Fut,
    Fut: Future<Output = Result<Response, LlmError>>,
{
    let start = Instant::now();
    let mut with_schema = has_schema;
    let mut warnings = Vec::new();
    let mut retries = 0u32;
    let mut transient_retries = 0u32;
    loop {
        match attempt(with_schema).await {
            Ok(mut r) => {
                r.retries = retries;
                r.latency_ms = start.elapsed().as_millis() as u64;
                warnings.append(&mut r.warnings);
                r.warnings = warnings;
                return Ok(r);
            }
            Err(e) if with_schema && schema_suspect(&e) => {
                warnings.push(format!(
                    "{backend} failed on the JSON schema ({e}); asked again without the schema"
                ));
                with_schema = false;
                retries += 1;
            }
            Err(e) => {
                if !e.is_transient() || transient_retries >= policy.max_retries {
                    return Err(e);
                }
                let wait = match &e {
                    LlmError::RateLimited {
                        retry_after: Some(d),
                        ..
                    } => {
                        if *d > policy.max_retry_after {
                            return Err(e);
                        }
                        *d
                    }
                    _ => policy.backoff(transient_retries),
                };
                tokio::time::sleep(wait).await;
                retries += 1;
                transient_retries += 1;
            }
        }
    }
}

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

/// The first `max` characters of `text`, with an ellipsis when cut.
pub fn excerpt(text: &str, max: usize) -> String {
    let mut out: String = text.chars().take(max).collect();
    if text.chars().nth(max).is_some() {
        out.push('…');
    }
    out
}

fn retry_after_header(headers: &HeaderMap) -> Option<Duration> {
    headers
        .get(RETRY_AFTER)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| parse_retry_after(v, SystemTime::now()))
}

/// `Retry-After` in either form of RFC 9110 §10.2.3: delay-seconds, or an HTTP-date (a date in
/// the past means no wait).
pub fn parse_retry_after(value: &str, now: SystemTime) -> Option<Duration> {
    let value = value.trim();
    if let Ok(secs) = value.parse::<u64>() {
        return Some(Duration::from_secs(secs));
    }
    if let Ok(secs) = value.parse::<f64>() {
        return (secs.is_finite() && secs >= 0.0).then(|| Duration::from_secs_f64(secs));
    }
    let at = httpdate::parse_http_date(value).ok()?;
    Some(at.duration_since(now).unwrap_or(Duration::ZERO))
}

/// Turns a transport error into a typed error. The text is rebuilt from the error chain
/// without the URL (reqwest puts the URL in its message) and scrubbed of the key.
pub fn from_reqwest(
    backend: &str,
    e: reqwest::Error,
    timeout: Duration,
    key: Option<&Secret>,
) -> LlmError {
    let backend = backend.to_string();
    if e.is_timeout() {
        return LlmError::Timeout {
            backend,
            after: timeout,
        };
    }
    let connect = e.is_connect();
    let e = e.without_url();
    let mut detail = e.to_string();
    let mut innermost = detail.clone();
    let mut source = std::error::Error::source(&e);
    while let Some(s) = source {
        innermost = s.to_string();
        detail.push_str(": ");
        detail.push_str(&innermost);
        source = s.source();
    }
    if connect {
        // The innermost cause says it best ("Connection refused", "dns error: ...").
        return LlmError::Unreachable {
            backend,
            detail: scrub(&innermost, key),
        };
    }
    LlmError::ConnectionClosed {
        backend,
        detail: scrub(&detail, key),
    }
}

/// The error of a non-2xx answer, from its status and body (OpenAI's `{"error": {"message",
/// "type", "code"}}`, Gemini's `{"error": {"code", "message", "status", "details"}}`, Ollama's
/// `{"error": "..."}`, or plain text). `body` must already be scrubbed.
pub fn classify_status(
    backend: &str,
    status: u16,
    retry_after: Option<Duration>,
    body: &str,
) -> LlmError {
    let json: Option<Value> = serde_json::from_str(body).ok();
    let err = json.as_ref().and_then(|j| j.get("error"));
    let message = err
        .and_then(|e| e.get("message").and_then(Value::as_str).or(e.as_str()))
        .map(str::to_string)
        .unwrap_or_else(|| body.trim().to_string());
    let code = |field: &str| {
        err.and_then(|e| e.get(field))
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string()
    };
    let (kind, code_field, gstatus) = (code("type"), code("code"), code("status"));
    let detail = excerpt(&message, 300);
    let backend = backend.to_string();
    let lower = body.to_lowercase();
    match status {
        401 | 403 => LlmError::Auth { backend, detail },
        429 => {
            // OpenAI: `insufficient_quota` (billing) does not pass by waiting; Gemini names a
            // per-day quota in its QuotaFailure details.
            if kind == "insufficient_quota"
                || code_field == "insufficient_quota"
                || lower.contains("perday")
            {
                LlmError::QuotaExhausted { backend, detail }
            } else {
                LlmError::RateLimited {
                    backend,
                    retry_after: retry_after.or_else(|| gemini_retry_delay(err)),
                }
            }
        }
        400 | 413 | 422
            if code_field == "context_length_exceeded"
                || kind == "exceed_context_size_error"
                || CONTEXT_HINTS.iter().any(|h| lower.contains(h)) =>
        {
            LlmError::ContextTooLong { backend, detail }
        }
        _ => {
            let detail = if gstatus.is_empty() {
                detail
            } else {
                format!("{gstatus}: {detail}")
            };
            LlmError::Server {
                backend,
                status,
                detail,
            }
        }
    }
}

/// Phrases servers use for a prompt beyond the context window (OpenAI, vLLM, llama-server,
/// Gemini).
const CONTEXT_HINTS: &[&str] = &[
    "context_length_exceeded",
    "maximum context length",
    "context length",
    "context size",
    "context window",
    "input token count",
    "too many tokens",
];

/// Gemini's `RetryInfo` detail: `{"@type": "type.googleapis.com/google.rpc.RetryInfo",
/// "retryDelay": "37s"}` (https://cloud.google.com/apis/design/errors#error_details).
fn gemini_retry_delay(err: Option<&Value>) -> Option<Duration> {
    let details = err?.get("details")?.as_array()?;
    details.iter().find_map(|d| {
        let delay = d.get("retryDelay")?.as_str()?;
        let secs: f64 = delay.strip_suffix('s')?.parse().ok()?;
        (secs.is_finite() && secs >= 0.0).then(|| Duration::from_secs_f64(secs))
    })
}

/// Splits a Server-Sent Events byte stream into the data of each event (WHATWG HTML §9.2:
/// events end at a blank line; `data:` lines of one event are joined by newlines; comments
/// start with `:`). Bytes are kept until an event is complete, so a UTF-8 character split
/// across network reads is decoded whole.
#[derive(Debug, Default)]
pub struct SseDecoder {
    buf: Vec<u8>,
}

impl SseDecoder {
    /// The data of every event completed by `bytes`.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<String> {
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        while let Some((end, sep)) = find_event_end(&self.buf) {
            let event: Vec<u8> = self.buf.drain(..end + sep).collect();
            if let Some(data) = event_data(&event[..end]) {
                out.push(data);
            }
        }
        out
    }

    /// The data of a last event that the stream ended without a blank line after.
    pub fn finish(&mut self) -> Vec<String> {
        let rest = std::mem::take(&mut self.buf);
        event_data(&rest).into_iter().collect()
    }
}

/// Where the first complete event ends and how long its separator is.
fn find_event_end(buf: &[u8]) -> Option<(usize, usize)> {
    (0..buf.len()).find_map(|i| {
        let rest = &buf[i..];
        if rest.starts_with(b"\r\n\r\n") {
            Some((i, 4))
        } else if rest.starts_with(b"\n\n") || rest.starts_with(b"\r\r") {
            Some((i, 2))
        } else {
            None
        }
    })
}

fn event_data(event: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(event);
    let mut data: Option<String> = None;
    for line in text.lines() {
        let line = line.trim_end_matches('\r');
        if let Some(v) = line.strip_prefix("data:") {
            let v = v.strip_prefix(' ').unwrap_or(v);
            match &mut data {
                Some(d) => {
                    d.push('\n');
                    d.push_str(v);
                }
                None => data = Some(v.to_string()),
            }
        }
    }
    data
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retry_after_in_both_forms() {
        let now = SystemTime::UNIX_EPOCH + Duration::from_secs(1_700_000_000);
        assert_eq!(parse_retry_after("7", now), Some(Duration::from_secs(7)));
        let later = httpdate::fmt_http_date(now + Duration::from_secs(30));
        assert_eq!(
            parse_retry_after(&later, now),
            Some(Duration::from_secs(30))
        );
        let earlier = httpdate::fmt_http_date(now - Duration::from_secs(30));
        assert_eq!(parse_retry_after(&earlier, now), Some(Duration::ZERO));
        assert_eq!(parse_retry_after("soon", now), None);
    }

    #[test]
    fn sse_events_split_anywhere_are_reassembled() {
        let stream =
            "data: {\"a\":\"é\"}\n\n: comment\n\ndata: line1\ndata: line2\r\n\r\ndata: [DONE]\n\n";
        let bytes = stream.as_bytes();
        for cut in 1..bytes.len() {
            let mut d = SseDecoder::default();
            let mut got = d.push(&bytes[..cut]);
            got.extend(d.push(&bytes[cut..]));
            got.extend(d.finish());
            assert_eq!(
                got,
                ["{\"a\":\"é\"}", "line1\nline2", "[DONE]"],
                "cut at {cut}"
            );
        }
    }

    #[test]
    fn statuses_become_actionable_errors() {
        let quota = r#"{"error":{"message":"You exceeded your current quota","type":"insufficient_quota","code":"insufficient_quota"}}"#;
        assert!(matches!(
            classify_status("b", 429, None, quota),
            LlmError::QuotaExhausted { .. }
        ));
        let limited = classify_status("b", 429, Some(Duration::from_secs(3)), "{}");
        assert_eq!(
            limited,
            LlmError::RateLimited {
                backend: "b".into(),
                retry_after: Some(Duration::from_secs(3))
            }
        );
        let gemini = r#"{"error":{"code":429,"status":"RESOURCE_EXHAUSTED","message":"slow down","details":[{"@type":"type.googleapis.com/google.rpc.RetryInfo","retryDelay":"12s"}]}}"#;
        assert_eq!(
            classify_status("g", 429, None, gemini),
            LlmError::RateLimited {
                backend: "g".into(),
                retry_after: Some(Duration::from_secs(12))
            }
        );
        let ctx = r#"{"error":{"message":"This model's maximum context length is 8192 tokens","code":"context_length_exceeded"}}"#;
        assert!(matches!(
            classify_status("b", 400, None, ctx),
            LlmError::ContextTooLong { .. }
        ));
        assert!(matches!(
            classify_status("b", 401, None, "nope"),
            LlmError::Auth { .. }
        ));
        assert_eq!(
            classify_status("b", 404, None, r#"{"error":"model 'x' not found"}"#),
            LlmError::Server {
                backend: "b".into(),
                status: 404,
                detail: "model 'x' not found".into()
            }
        );
    }

    #[test]
    fn backoff_grows_and_stays_capped() {
        let p = RetryPolicy {
            backoff_base: Duration::from_millis(100),
            backoff_max: Duration::from_millis(1000),
            ..RetryPolicy::default()
        };
        for retry in 0..10 {
            let step = Duration::from_millis(100 * 2u64.pow(retry)).min(p.backoff_max);
            let b = p.backoff(retry);
            assert!(b >= step / 2 && b <= step, "retry {retry}: {b:?}");
        }
    }

    #[tokio::test(start_paused = true)]
    async fn schema_failure_gets_one_retry_without_it() {
        let seen = std::sync::Mutex::new(Vec::new());
        let r = with_retries(&RetryPolicy::default(), "b", true, |with_schema| {
            seen.lock().unwrap().push(with_schema);
            async move {
                if with_schema {
                    Err(LlmError::ConnectionClosed {
                        backend: "b".into(),
                        detail: "reset".into(),
                    })
                } else {
                    Ok(Response::default())
                }
            }
        })
        .await
        .unwrap();
        assert_eq!(*seen.lock().unwrap(), [true, false]);
        assert_eq!(r.retries, 1);
        assert_eq!(r.warnings.len(), 1);
        assert!(r.warnings[0].contains("schema"));
    }

    #[tokio::test(start_paused = true)]
    async fn permanent_errors_are_not_retried_and_transient_ones_stop() {
        let calls = std::sync::atomic::AtomicU32::new(0);
        let quota = || LlmError::QuotaExhausted {
            backend: "b".into(),
            detail: "x".into(),
        };
        let e = with_retries(&RetryPolicy::default(), "b", false, |_| {
            calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            async { Err::<Response, _>(quota()) }
        })
        .await
        .unwrap_err();
        assert_eq!(e, quota());
        assert_eq!(calls.load(std::sync::atomic::Ordering::SeqCst), 1);

        calls.store(0, std::sync::atomic::Ordering::SeqCst);
        let p = RetryPolicy {
            max_retries: 2,
            ..RetryPolicy::default()
        };
        let e = with_retries(&p, "b", false, |_| {
            calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            async {
                Err::<Response, _>(LlmError::Server {
                    backend: "b".into(),
                    status: 503,
                    detail: "busy".into(),
                })
            }
        })
        .await
        .unwrap_err();
        assert!(matches!(e, LlmError::Server { status: 503, .. }));
        assert_eq!(calls.load(std::sync::atomic::Ordering::SeqCst), 3);
    }
}
