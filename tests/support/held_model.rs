//! A model server on loopback (the OpenAI chat wire format) that holds every request until
//! the test lets it go: for budgets and signals that must act while a model call is in flight.

use axum::Router;
use axum::extract::State;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::Semaphore;

struct Shared {
    arrived: Mutex<usize>,
    changed: Condvar,
    release: Semaphore,
    answer: String,
}

/// Answers each request with `answer`, once the test has released it.
pub struct HeldModel {
    /// The `--model` spec that reaches this server.
    pub spec: String,
    shared: Arc<Shared>,
}

impl HeldModel {
    /// Starts the server on its own thread and runtime (the tests drive the binary with
    /// blocking calls).
    pub fn start(answer: &str) -> HeldModel {
        let shared = Arc::new(Shared {
            arrived: Mutex::new(0),
            changed: Condvar::new(),
            release: Semaphore::new(0),
            answer: answer.to_string(),
        });
        let (tx, rx) = std::sync::mpsc::channel();
        let state = shared.clone();
        std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .expect("a runtime for the test server");
            rt.block_on(async move {
                let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
                    .await
                    .expect("a loopback port");
                let addr = listener.local_addr().expect("its address");
                tx.send(addr).expect("the test waits for the address");
                let app = Router::new().fallback(respond).with_state(state);
                axum::serve(listener, app)
                    .await
                    .expect("the test server runs");
            });
        });
        let addr = rx.recv().expect("the server starts");
        HeldModel {
            spec: format!("openai-compat:http://{addr}/v1#held"),
            shared,
        }
    }

    /// Requests that have arrived so far (answered or not).
    pub fn arrived(&self) -> usize {
        *self
            .shared
            .arrived
            .lock()
            .unwrap_or_else(|e| e.into_inner())
    }

    /// Waits until `n` requests have arrived; panics with a note after a minute.
    pub fn wait_for(&self, n: usize) {
        let deadline = Instant::now() + Duration::from_secs(60);
        let mut got = self
            .shared
            .arrived
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        while *got < n {
            let left = deadline.saturating_duration_since(Instant::now());
            assert!(
                !left.is_zero(),
                "{} of {n} requests arrived in a minute",
                *got
            );
            got = self
                .shared
                .changed
                .wait_timeout(got, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }

    /// Lets `n` more requests be answered.
    pub fn release(&self, n: usize) {
        self.shared.release.add_permits(n);
    }
}

async fn respond(State(s): State<Arc<Shared>>) -> axum::response::Response {
    {
        let mut n = s.arrived.lock().unwrap_or_else(|e| e.into_inner());
        *n += 1;
        s.changed.notify_all();
    }
    if let Ok(permit) = s.release.acquire().await {
        permit.forget();
    }
    let body = serde_json::json!({
        "id": "held-1", "object": "chat.completion",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": s.answer}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 10, "completion_tokens": 5, "total_tokens": 15}
    });
    axum::response::Response::builder()
        .status(200)
        .header("content-type", "application/json")
        .body(axum::body::Body::from(body.to_string()))
        .unwrap_or_default()
}
