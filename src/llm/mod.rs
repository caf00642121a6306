//! The model interface every agent calls through its Ctx, its request/response types and typed
//! errors, and the choice of backend from a `--model` spec.
//!
//! Backends live in their own files; `scripted` answers from a list, for tests and demos.

pub mod cached;
pub mod defaults;
pub mod failure;
pub mod gemini;
pub mod http;
pub mod local;
pub mod openai;
pub mod options;
pub mod price;
pub mod ratelimit;
pub mod replay;
pub mod retry;
pub mod scripted;
pub mod secret;
pub mod spec;
pub mod sse;

pub use spec::{BackendOptions, from_spec};

use async_trait::async_trait;
use serde::{Deserialize, Serialize};
use std::time::Duration;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    System,
    User,
    Assistant,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Message {
    pub role: Role,
    pub content: String,
}

impl Message {
    pub fn user(content: impl Into<String>) -> Self {
        Message {
            role: Role::User,
            content: content.into(),
        }
    }
    pub fn system(content: impl Into<String>) -> Self {
        Message {
            role: Role::System,
            content: content.into(),
        }
    }
    pub fn assistant(content: impl Into<String>) -> Self {
        Message {
            role: Role::Assistant,
            content: content.into(),
        }
    }
}

/// Which call of which episode a request is: the Ctx attaches it to every request it sends, so
/// that the response cache keeps apart identical prompts of one episode and those of different
/// episodes. It is never sent to a model nor recorded.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct CallScope {
    /// The episode's identity (suite, task, instance, agent and its switches, model, seed,
    /// repeat), as canonical text.
    pub episode: String,
    /// The call's 0-based position among the episode's model calls.
    pub index: u32,
}

/// One model request: messages and every generation option. Its canonical JSON is what the
/// cache key hashes and what `replay:` compares; the scope travels beside it, unserialised.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Request {
    pub messages: Vec<Message>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_tokens: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stop: Vec<String>,
    /// A JSON schema the answer must follow, where the backend supports structured output.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schema: Option<serde_json::Value>,
    /// The episode call this request is, when it comes from an episode (`None`: a lone request
    /// such as `infoseeker ask`, cached by its content alone).
    #[serde(skip)]
    pub scope: Option<CallScope>,
}

/// Two requests are equal when they send the same thing: the scope is not compared.
impl PartialEq for Request {
    fn eq(&self, other: &Self) -> bool {
        // Destructured without `..`, so that a new field must be decided on here.
        let Request {
            messages,
            temperature,
            max_tokens,
            seed,
            stop,
            schema,
            scope: _,
        } = self;
        *messages == other.messages
            && *temperature == other.temperature
            && *max_tokens == other.max_tokens
            && *seed == other.seed
            && *stop == other.stop
            && *schema == other.schema
    }
}

impl Request {
    /// A request of one user message with default options.
    pub fn user(text: impl Into<String>) -> Self {
        Request {
            messages: vec![Message::user(text)],
            ..Request::default()
        }
    }

    /// The same request without its scope: what is sent and recorded.
    pub fn unscoped(&self) -> Request {
        Request {
            scope: None,
            ..self.clone()
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Usage {
    pub tokens_in: u64,
    pub tokens_out: u64,
    /// The server reported no usage, so the counts are this program's estimate (the prompt's
    /// length, the streamed pieces), not the server's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub estimated: bool,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Response {
    pub text: String,
    pub usage: Usage,
    /// As the server said it (`stop`, `length`, `STOP`, ...); unknown values are kept.
    #[serde(default)]
    pub finish_reason: Option<String>,
    pub latency_ms: u64,
    /// Answered from the response cache.
    #[serde(default)]
    pub cached: bool,
    /// Attempts beyond the first that the backend needed.
    #[serde(default)]
    pub retries: u32,
    /// Price in US dollars where known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost_usd: Option<f64>,
    /// What went less than right but still produced an answer (e.g. a schema the server could
    /// not handle, so the answer was requested without it).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// Failures a user can act on. Messages never contain a key.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum LlmError {
    #[error("authentication failed for {backend}: {detail} (check the API key in the environment)")]
    Auth { backend: String, detail: String },
    #[error("rate limited by {backend}; retry after {}s", retry_after.map_or(0, |d| d.as_secs()))]
    RateLimited {
        backend: String,
        retry_after: Option<Duration>,
    },
    #[error("quota exhausted at {backend}: {detail} (this does not recover by waiting)")]
    QuotaExhausted { backend: String, detail: String },
    #[error("{backend} did not answer within {}s", after.as_secs_f32())]
    Timeout { backend: String, after: Duration },
    #[error("the connection to {backend} closed before a complete answer: {detail}")]
    ConnectionClosed { backend: String, detail: String },
    #[error("cannot connect to {backend}: {detail} (is the server running and the URL right?)")]
    Unreachable { backend: String, detail: String },
    #[error("{backend} answered HTTP {status}: {detail}")]
    Server {
        backend: String,
        status: u16,
        detail: String,
    },
    #[error("could not understand {backend}'s answer: {detail}")]
    Unparseable { backend: String, detail: String },
    #[error("the request is longer than {backend}'s context window: {detail}")]
    ContextTooLong { backend: String, detail: String },
    #[error("model configuration: {0}")]
    Config(String),
    #[error("replay diverged from the recording: {0}")]
    ReplayDiverged(String),
    /// A replayed call whose recording holds an error instead of a response.
    #[error("the recorded model call failed: {0}")]
    Replayed(String),
    #[error("the model call was cancelled")]
    Cancelled,
}

impl LlmError {
    /// Whether waiting and trying again may help.
    pub fn is_transient(&self) -> bool {
        matches!(
            self,
            LlmError::RateLimited { .. }
                | LlmError::Timeout { .. }
                | LlmError::ConnectionClosed { .. }
                | LlmError::Unreachable { .. }
                | LlmError::Server {
                    status: 408 | 500..=599,
                    ..
                }
        )
    }
}

/// Receives text deltas as a streaming backend produces them (the playground shows them live).
pub type TokenSink = tokio::sync::mpsc::UnboundedSender<String>;

/// A chat model. Dropping the future cancels the call.
#[async_trait]
pub trait Llm: Send + Sync {
    /// The spec this backend was built from, e.g. `openai:gpt-4o` (never contains a key).
    fn name(&self) -> String;
    /// One request. When `sink` is given and the backend streams, deltas are sent to it as they
    /// arrive; the returned response always holds the whole text.
    async fn complete(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError>;
}
