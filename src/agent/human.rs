//! The `human` agent: a person types the actions (line mode or the playground's input line).

use super::ctx::{Ctx, Stop};
use crate::env::parse::{self, Meta};
use crate::trace::Phase;

pub async fn run(ctx: &mut Ctx) -> Result<(), Stop> {
    ctx.begin_attempt()?;
    while let Some(line) = ctx.human_line().await? {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        ctx.act(Phase::Manual, line).await?;
        if parse::meta(line) == Some(Meta::End) {
            break;
        }
    }
    Ok(())
}
