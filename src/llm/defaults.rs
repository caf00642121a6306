//! A wrapper that fills the generation options a request leaves unset (temperature, seed, max
//! tokens) from the command line's `--temperature`, `--seed`, `--max-tokens`.

use super::{Llm, LlmError, Request, Response, TokenSink};
use async_trait::async_trait;
use std::sync::Arc;

/// Options applied to every request that does not set them itself.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RequestDefaults {
    pub temperature: Option<f32>,
    pub seed: Option<u64>,
    pub max_tokens: Option<u32>,
}

impl RequestDefaults {
    pub fn is_empty(&self) -> bool {
        *self == RequestDefaults::default()
    }

    /// `request` with the unset options filled in.
    pub fn apply(&self, request: &Request) -> Request {
        let mut r = request.clone();
        r.temperature = r.temperature.or(self.temperature);
        r.seed = r.seed.or(self.seed);
        r.max_tokens = r.max_tokens.or(self.max_tokens);
        r
    }
}

pub struct WithDefaults {
    inner: Arc<dyn Llm>,
    defaults: RequestDefaults,
}

impl WithDefaults {
    pub fn new(inner: Arc<dyn Llm>, defaults: RequestDefaults) -> Self {
        WithDefaults { inner, defaults }
    }
}

#[async_trait]
impl Llm for WithDefaults {
    fn name(&self) -> String {
        self.inner.name()
    }

    async fn complete(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError> {
        self.inner
            .complete(&self.defaults.apply(request), sink)
            .await
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::llm::scripted::ScriptedLlm;

    #[tokio::test]
    async fn unset_options_are_filled_and_set_ones_kept() {
        let inner = Arc::new(ScriptedLlm::new(["a"]));
        let llm = WithDefaults::new(
            inner.clone(),
            RequestDefaults {
                temperature: Some(0.0),
                seed: Some(7),
                max_tokens: None,
            },
        );
        let req = Request {
            seed: Some(1),
            ..Request::user("q")
        };
        llm.complete(&req, None).await.unwrap();
        let seen = &inner.requests()[0];
        assert_eq!(
            (seen.temperature, seen.seed, seen.max_tokens),
            (Some(0.0), Some(1), None)
        );
    }
}
