//! HTTP failures turned into typed `LlmError`s: statuses and error bodies of each provider,
//! transport errors (rebuilt without URLs, scrubbed of keys), and `Retry-After`.

use super::LlmError;
use super::secret::{Secret, scrub};
use crate::text::excerpt;
use reqwest::header::{HeaderMap, RETRY_AFTER};
use serde_json::Value;
use std::time::{Duration, SystemTime};

pub(crate) fn retry_after_header(headers: &HeaderMap) -> Option<Duration> {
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
        return seconds(secs);
    }
    let at = httpdate::parse_http_date(value).ok()?;
    Some(at.duration_since(now).unwrap_or(Duration::ZERO))
}

/// A wait a server gave in (possibly fractional) seconds: none for a negative or not-a-number
/// value; one beyond what a `Duration` holds is the longest `Duration` (a wait no retry policy
/// accepts), not a panic.
fn seconds(secs: f64) -> Option<Duration> {
    (secs.is_finite() && secs >= 0.0)
        .then(|| Duration::try_from_secs_f64(secs).unwrap_or(Duration::MAX))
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
        seconds(secs)
    })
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
    fn waits_too_long_for_a_duration_are_the_longest_wait_not_a_panic() {
        // Found by the fuzz harness (tests/fuzz): both panicked in Duration::from_secs_f64.
        let now = SystemTime::UNIX_EPOCH;
        assert_eq!(parse_retry_after("1e300", now), Some(Duration::MAX));
        assert_eq!(parse_retry_after("-1.5", now), None);
        let body = r#"{"error":{"code":429,"details":[{"retryDelay":"5872723390128639e200s"}]}}"#;
        assert_eq!(
            classify_status("g", 429, None, body),
            LlmError::RateLimited {
                backend: "g".into(),
                retry_after: Some(Duration::MAX)
            }
        );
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
}
