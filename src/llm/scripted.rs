//! A model that answers from a fixed list, in order: for tests, demos and the `scripted:` spec.

use super::{Llm, LlmError, Request, Response, TokenSink, Usage};
use async_trait::async_trait;
use std::sync::Mutex;

/// Answers the n-th request with the n-th text; an error once the list is used up.
#[derive(Debug)]
pub struct ScriptedLlm {
    answers: Vec<Result<String, LlmError>>,
    next: Mutex<usize>,
    /// Every request received, for assertions.
    seen: Mutex<Vec<Request>>,
}

impl ScriptedLlm {
    pub fn new<S: Into<String>>(answers: impl IntoIterator<Item = S>) -> Self {
        Self::with_results(answers.into_iter().map(|a| Ok(a.into())))
    }

    /// Answers that may include errors, to exercise failure paths.
    pub fn with_results(answers: impl IntoIterator<Item = Result<String, LlmError>>) -> Self {
        ScriptedLlm {
            answers: answers.into_iter().collect(),
            next: Mutex::new(0),
            seen: Mutex::new(Vec::new()),
        }
    }

    /// The requests received so far.
    pub fn requests(&self) -> Vec<Request> {
        self.seen.lock().map(|s| s.clone()).unwrap_or_default()
    }
}

#[async_trait]
impl Llm for ScriptedLlm {
    fn name(&self) -> String {
        "scripted".to_string()
    }

    async fn complete(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError> {
        if let Ok(mut seen) = self.seen.lock() {
            seen.push(request.clone());
        }
        let i = {
            let mut next = self.next.lock().map_err(|_| LlmError::Cancelled)?;
            let i = *next;
            *next += 1;
            i
        };
        let answer = self.answers.get(i).cloned().unwrap_or_else(|| {
            Err(LlmError::Config(format!(
                "the scripted model has only {} answers; request {} has none",
                self.answers.len(),
                i + 1
            )))
        })?;
        if let Some(sink) = sink {
            for chunk in answer.split_inclusive(' ') {
                let _ = sink.send(chunk.to_string());
            }
        }
        let words = |s: &str| s.split_whitespace().count() as u64;
        Ok(Response {
            usage: Usage {
                tokens_in: request.messages.iter().map(|m| words(&m.content)).sum(),
                tokens_out: words(&answer),
                estimated: false,
            },
            text: answer,
            finish_reason: Some("stop".to_string()),
            latency_ms: 0,
            cached: false,
            retries: 0,
            cost_usd: None,
            warnings: Vec::new(),
        })
    }
}
