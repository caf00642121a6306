//! Test servers on loopback: an axum server speaking the OpenAI and Gemini wire formats (JSON
//! and SSE, recording each request on its own clock), and a raw TCP server that misbehaves.

use axum::Router;
use axum::body::Body;
use axum::extract::State;
use axum::http::HeaderMap;
use futures::StreamExt;
use serde_json::Value;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpListener;

#[derive(Clone, Debug)]
pub struct Hit {
    /// Arrival on the server's clock.
    pub at: Instant,
    /// Path and query.
    pub uri: String,
    pub headers: HeaderMap,
    pub body: Value,
}

pub enum Reply {
    Json(u16, Vec<(&'static str, String)>, String),
    /// An `text/event-stream` body sent in these pieces (split anywhere, even inside a UTF-8
    /// character).
    Sse(Vec<Vec<u8>>),
    Slow(Duration, Box<Reply>),
    /// An event stream that sends these pieces, then stalls without ending.
    SseStall(Vec<Vec<u8>>),
}

pub fn ok_json(v: Value) -> Reply {
    Reply::Json(200, vec![], v.to_string())
}

pub type Handler = Arc<dyn Fn(usize, &Hit) -> Reply + Send + Sync>;

struct AppState {
    hits: Arc<Mutex<Vec<Hit>>>,
    handler: Handler,
}

pub struct Server {
    pub base: String,
    pub hits: Arc<Mutex<Vec<Hit>>>,
}

impl Server {
    pub fn hits(&self) -> Vec<Hit> {
        self.hits.lock().unwrap().clone()
    }
}

async fn respond(
    State(st): State<Arc<AppState>>,
    req: axum::extract::Request,
) -> axum::response::Response {
    let (parts, body) = req.into_parts();
    let at = Instant::now();
    let bytes = axum::body::to_bytes(body, usize::MAX).await.unwrap();
    let hit = Hit {
        at,
        uri: parts.uri.to_string(),
        headers: parts.headers,
        body: serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    };
    let n = {
        let mut hits = st.hits.lock().unwrap();
        hits.push(hit.clone());
        hits.len() - 1
    };
    let mut reply = (st.handler)(n, &hit);
    while let Reply::Slow(d, inner) = reply {
        tokio::time::sleep(d).await;
        reply = *inner;
    }
    let mut b = axum::response::Response::builder();
    match reply {
        Reply::Json(status, headers, body) => {
            b = b.status(status).header("content-type", "application/json");
            for (k, v) in headers {
                b = b.header(k, v);
            }
            b.body(Body::from(body)).unwrap()
        }
        Reply::Sse(pieces) => {
            let stream =
                futures::stream::iter(pieces.into_iter().map(Ok::<_, std::convert::Infallible>));
            b.status(200)
                .header("content-type", "text/event-stream")
                .body(Body::from_stream(stream))
                .unwrap()
        }
        Reply::SseStall(pieces) => {
            let stream =
                futures::stream::iter(pieces.into_iter().map(Ok::<_, std::convert::Infallible>))
                    .chain(futures::stream::pending());
            b.status(200)
                .header("content-type", "text/event-stream")
                .body(Body::from_stream(stream))
                .unwrap()
        }
        Reply::Slow(..) => unreachable!("unwrapped above"),
    }
}

pub async fn serve(handler: impl Fn(usize, &Hit) -> Reply + Send + Sync + 'static) -> Server {
    let hits = Arc::new(Mutex::new(Vec::new()));
    let state = Arc::new(AppState {
        hits: hits.clone(),
        handler: Arc::new(handler),
    });
    let app = Router::new().fallback(respond).with_state(state);
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });
    Server { base, hits }
}

/// A raw TCP server: reads each request whole, then writes what `answer` returns for its body
/// and closes, or closes at once when it returns `None`. Returns the base URL and a counter of
/// requests.
pub async fn raw_server(
    answer: impl Fn(&str) -> Option<Vec<u8>> + Send + Sync + 'static,
) -> (String, Arc<Mutex<Vec<String>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    let bodies = Arc::new(Mutex::new(Vec::new()));
    let answer = Arc::new(answer);
    let seen = bodies.clone();
    tokio::spawn(async move {
        loop {
            let Ok((mut sock, _)) = listener.accept().await else {
                return;
            };
            let (answer, seen) = (answer.clone(), seen.clone());
            tokio::spawn(async move {
                let mut buf = Vec::new();
                let mut chunk = [0u8; 4096];
                let body = loop {
                    let n = sock.read(&mut chunk).await.unwrap_or(0);
                    if n == 0 {
                        return;
                    }
                    buf.extend_from_slice(&chunk[..n]);
                    let text = String::from_utf8_lossy(&buf).to_string();
                    if let Some(end) = text.find("\r\n\r\n") {
                        let len = text[..end]
                            .lines()
                            .find_map(|l| {
                                let (k, v) = l.split_once(':')?;
                                k.eq_ignore_ascii_case("content-length")
                                    .then(|| v.trim().parse::<usize>().ok())?
                            })
                            .unwrap_or(0);
                        if buf.len() >= end + 4 + len {
                            break text[end + 4..].to_string();
                        }
                    }
                };
                seen.lock().unwrap().push(body.clone());
                if let Some(bytes) = answer(&body) {
                    let _ = sock.write_all(&bytes).await;
                    let _ = sock.flush().await;
                }
                // Dropping the socket closes the connection.
            });
        }
    });
    (base, bodies)
}
