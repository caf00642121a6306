//! The standard way to run a batch episode: the runner of `infoseeker run`, with the models
//! built once per spec and shared by every episode (so a backend's rate limiter is shared).

use super::matrix::EpisodeKey;
use super::pool::Executor;
use crate::agent::ctx::Generation;
use crate::agent::{EpisodeSpec, Limits, run_episode};
use crate::llm::Llm;
use crate::prompt::PromptSet;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

/// What every episode of a batch shares.
pub struct EpisodeSetup {
    /// One backend per `--model` spec, shared by all episodes of that model.
    pub models: BTreeMap<String, Arc<dyn Llm>>,
    pub prompts: PromptSet,
    /// Run the ideal observer beside each agent (bits per step, failure categories). It costs
    /// a belief update per step, which for some families outweighs the agent itself.
    pub observer: bool,
}

/// The spec of the episode `key`, its trace written to `trace`.
pub fn episode_spec(
    setup: &EpisodeSetup,
    key: &EpisodeKey,
    trace: Option<std::path::PathBuf>,
) -> EpisodeSpec {
    let mut spec = EpisodeSpec::new(key.task, key.instance, key.agent);
    spec.config = key.config.clone();
    spec.repeat = key.repeat;
    spec.limits = Limits {
        max_steps: key.max_steps,
        max_attempts: key.max_attempts,
        max_llm_calls: None,
        wall_clock: key.wall_clock_ms.map(Duration::from_millis),
    };
    spec.generation = Generation {
        temperature: key.generation.temperature,
        max_tokens: key.generation.max_tokens,
        seed: key.seed,
        structured: key.generation.structured,
    };
    spec.prompts = setup.prompts.clone();
    spec.trace_path = trace;
    if key.agent.needs_model() {
        spec.llm = setup.models.get(&key.model).cloned();
    }
    if setup.observer {
        spec.observer = crate::bayes::observer::for_task(key.task, key.instance);
    }
    spec
}

/// An executor running each key through [`run_episode`].
pub fn standard(setup: Arc<EpisodeSetup>) -> Executor {
    Arc::new(move |key, trace| {
        let spec = episode_spec(&setup, &key, trace);
        Box::pin(run_episode(spec))
    })
}
