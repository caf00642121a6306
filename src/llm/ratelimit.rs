//! Client-side rate limits of one backend: requests per minute (evenly spaced starts) and
//! tokens per minute (a bucket refilled continuously), shared through `Arc` by every caller.

use super::{LlmError, Response};
use std::time::Duration;
use tokio::sync::Mutex;
use tokio::time::Instant;

/// Limits of a backend; `None` means unlimited.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Limits {
    pub requests_per_minute: Option<u32>,
    pub tokens_per_minute: Option<u32>,
}

#[derive(Debug)]
struct State {
    /// The earliest instant the next request may start.
    next_start: Option<Instant>,
    /// Tokens available now (may go negative after a response used more than estimated).
    tokens: f64,
    refilled_at: Instant,
}

/// Waits callers out so that starts are at least `60 s / rpm` apart and tokens spent stay
/// within `tpm` per minute. Holding the lock while waiting keeps the order of arrival.
#[derive(Debug)]
pub struct RateLimiter {
    limits: Limits,
    state: Mutex<State>,
}

impl RateLimiter {
    pub fn new(limits: Limits) -> Self {
        RateLimiter {
            limits,
            state: Mutex::new(State {
                next_start: None,
                tokens: limits.tokens_per_minute.map_or(0.0, f64::from),
                refilled_at: Instant::now(),
            }),
        }
    }

    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// The spacing between request starts, if requests are limited.
    pub fn interval(&self) -> Option<Duration> {
        self.limits
            .requests_per_minute
            .filter(|&r| r > 0)
            .map(|r| Duration::from_secs(60) / r)
    }

    /// Waits until a request estimated at `tokens` may start, and books it.
    pub async fn acquire(&self, tokens: u64) {
        let mut s = self.state.lock().await;
        if let Some(tpm) = self.limits.tokens_per_minute.filter(|&t| t > 0) {
            let capacity = f64::from(tpm);
            // A request bigger than the whole bucket waits for a full bucket, not forever.
            let need = (tokens as f64).min(capacity);
            loop {
                refill(&mut s, capacity);
                if s.tokens >= need {
                    break;
                }
                let per_sec = capacity / 60.0;
                let wait = Duration::from_secs_f64((need - s.tokens) / per_sec);
                tokio::time::sleep(wait).await;
            }
            s.tokens -= need;
        }
        if let Some(interval) = self.interval() {
            let now = Instant::now();
            if let Some(at) = s.next_start.filter(|&at| at > now) {
                tokio::time::sleep_until(at).await;
            }
            s.next_start = Some(Instant::now().max(s.next_start.unwrap_or(now)) + interval);
        }
    }

    /// Corrects the token account once the real usage of a request is known.
    pub async fn settle(&self, estimated: u64, actual: u64) {
        if let Some(tpm) = self.limits.tokens_per_minute.filter(|&t| t > 0) {
            let mut s = self.state.lock().await;
            let booked = (estimated as f64).min(f64::from(tpm));
            s.tokens += booked - actual as f64;
        }
    }

    /// Runs one request under the limits: books `estimated` tokens, waits its turn, then
    /// settles the account with the usage the answer reports (the estimate on an error).
    pub async fn limited<Fut>(&self, estimated: u64, request: Fut) -> Result<Response, LlmError>
    where
        Fut: Future<Output = Result<Response, LlmError>>,
    {
        self.acquire(estimated).await;
        let r = request.await;
        let used = r
            .as_ref()
            .map_or(estimated, |r| r.usage.tokens_in + r.usage.tokens_out);
        self.settle(estimated, used).await;
        r
    }
}

fn refill(s: &mut State, capacity: f64) {
    let now = Instant::now();
    let elapsed = now.duration_since(s.refilled_at).as_secs_f64();
    s.tokens = (s.tokens + elapsed * capacity / 60.0).min(capacity);
    s.refilled_at = now;
}

/// A rough token count of a text (about four characters a token), for booking before the
/// server reports the real usage.
pub fn estimate_tokens(text_chars: usize) -> u64 {
    (text_chars as u64).div_ceil(4)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[tokio::test(start_paused = true)]
    async fn request_starts_are_spaced_by_the_interval() {
        let rl = Arc::new(RateLimiter::new(Limits {
            requests_per_minute: Some(120),
            tokens_per_minute: None,
        }));
        let t0 = Instant::now();
        let mut tasks = Vec::new();
        for _ in 0..4 {
            let rl = rl.clone();
            tasks.push(tokio::spawn(async move {
                rl.acquire(1).await;
                Instant::now()
            }));
        }
        let mut starts = Vec::new();
        for t in tasks {
            starts.push(t.await.unwrap());
        }
        starts.sort();
        assert_eq!(starts[0], t0);
        for w in starts.windows(2) {
            assert!(w[1] - w[0] >= Duration::from_millis(500));
        }
    }

    #[tokio::test(start_paused = true)]
    async fn tokens_per_minute_hold_back_a_request_until_refilled() {
        let rl = RateLimiter::new(Limits {
            requests_per_minute: None,
            tokens_per_minute: Some(600),
        });
        let t0 = Instant::now();
        rl.acquire(600).await;
        assert_eq!(Instant::now(), t0);
        // 300 tokens refill at 10 per second: 30 s.
        rl.acquire(300).await;
        assert!(Instant::now() - t0 >= Duration::from_secs(30));
        // Using fewer tokens than booked gives them back.
        rl.settle(300, 0).await;
        let t1 = Instant::now();
        rl.acquire(300).await;
        assert_eq!(Instant::now(), t1);
    }
}
