//! The retry loop of every HTTP backend: exponential backoff with jitter, `Retry-After` (and
//! Gemini's `retryDelay`) honoured, and one schema-less retry when a schema seems to be at fault.

use super::{LlmError, Response};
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
                r.retries += retries;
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

#[cfg(test)]
mod tests {
    use super::*;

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
