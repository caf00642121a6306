//! AdaPlanner: the model writes `solution(agent, start_from=1)` in Python; it runs in the
//! sandbox, each agent method call one action; a failed assertion and the code go back to the
//! model, and the next run resumes at the failed step. (Being built: the sandbox lands first.)

use super::AgentConfig;
use super::ctx::{Ctx, Stop};

pub async fn run(_ctx: &mut Ctx, _cfg: &AgentConfig) -> Result<(), Stop> {
    Err(Stop::Model(crate::llm::LlmError::Config(
        "the adaplanner agent is not built yet".to_string(),
    )))
}
