//! The `scripted` agent: plays a fixed list of actions (tests and demos).

use super::AgentConfig;
use super::ctx::{Ctx, OnFailure, Stop};
use crate::trace::Phase;

pub async fn run(ctx: &mut Ctx, cfg: &AgentConfig) -> Result<(), Stop> {
    ctx.begin_attempt()?;
    ctx.execute(Phase::Manual, &cfg.script, OnFailure::Continue)
        .await?;
    Ok(())
}
