//! You in place of the model: each request is shown in the playground and the line you type
//! becomes the model's answer.

use super::event::AppEvent;
use crate::llm::{Llm, LlmError, Request, Response, TokenSink, Usage};
use async_trait::async_trait;
use tokio::sync::Mutex;
use tokio::sync::mpsc::{Receiver, UnboundedSender};

pub struct HumanLlm {
    run: u64,
    ui: UnboundedSender<AppEvent>,
    answers: Mutex<Receiver<String>>,
}

impl HumanLlm {
    pub fn new(run: u64, ui: UnboundedSender<AppEvent>, answers: Receiver<String>) -> Self {
        HumanLlm {
            run,
            ui,
            answers: Mutex::new(answers),
        }
    }
}

#[async_trait]
impl Llm for HumanLlm {
    fn name(&self) -> String {
        "human".to_string()
    }

    async fn complete(
        &self,
        request: &Request,
        _sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError> {
        let prompt = request
            .messages
            .iter()
            .map(|m| m.content.as_str())
            .collect::<Vec<_>>()
            .join("\n\n");
        let started = std::time::Instant::now();
        self.ui
            .send(AppEvent::AskHuman {
                run: self.run,
                prompt,
            })
            .map_err(|_| LlmError::Cancelled)?;
        let text = self
            .answers
            .lock()
            .await
            .recv()
            .await
            .ok_or(LlmError::Cancelled)?;
        let words = |s: &str| s.split_whitespace().count() as u64;
        Ok(Response {
            usage: Usage {
                tokens_in: request.messages.iter().map(|m| words(&m.content)).sum(),
                tokens_out: words(&text),
                estimated: false,
            },
            text,
            finish_reason: Some("stop".to_string()),
            latency_ms: started.elapsed().as_millis() as u64,
            cached: false,
            retries: 0,
            cost_usd: None,
            warnings: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn the_typed_line_is_the_answer() {
        let (ui_tx, mut ui_rx) = tokio::sync::mpsc::unbounded_channel();
        let (ans_tx, ans_rx) = tokio::sync::mpsc::channel(4);
        let llm = HumanLlm::new(7, ui_tx, ans_rx);
        let call =
            tokio::spawn(async move { llm.complete(&Request::user("plan please"), None).await });
        match ui_rx.recv().await {
            Some(AppEvent::AskHuman { run, prompt }) => {
                assert_eq!(run, 7);
                assert_eq!(prompt, "plan please");
            }
            other => panic!("expected a question, got {other:?}"),
        }
        ans_tx
            .send("{\"Plan\": []}".to_string())
            .await
            .unwrap_or_else(|e| panic!("{e}"));
        let r = call
            .await
            .unwrap_or_else(|e| panic!("{e}"))
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.text, "{\"Plan\": []}");
    }
}
