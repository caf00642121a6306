//! STUB until the models branch lands: model options shared by run, bench and play.

use clap::Args;
use std::sync::Arc;

#[derive(Debug, Clone, Args)]
pub struct ModelOptions {
    /// Model spec.
    #[arg(long)]
    pub model: Option<String>,
    #[arg(long)]
    pub temperature: Option<f32>,
    #[arg(long)]
    pub max_tokens: Option<u32>,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Constrain plans with a JSON schema where the backend supports it.
    #[arg(long)]
    pub structured: bool,
}

impl ModelOptions {
    pub async fn build(&self) -> anyhow::Result<Arc<dyn crate::llm::Llm>> {
        anyhow::bail!("no model backends yet")
    }
}
