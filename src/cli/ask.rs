//! `infoseeker ask --model M [--schema FILE] [--json] TEXT`: one model request, the quickest
//! way to check that a backend answers.

use crate::llm::Request;
use crate::llm::options::ModelOptions;
use anyhow::Context;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Args)]
pub struct AskArgs {
    #[command(flatten)]
    pub model: ModelOptions,
    /// A JSON schema the answer must follow (structured output, where the backend has it).
    #[arg(long, value_name = "FILE")]
    pub schema: Option<PathBuf>,
    /// Print one JSON object: text, usage, latency, finish reason, retries, cached, cost.
    #[arg(long)]
    pub json: bool,
    /// The prompt, sent as one user message.
    #[arg(required = true)]
    pub text: Vec<String>,
}

pub fn run(args: AskArgs) -> anyhow::Result<ExitCode> {
    let schema = match &args.schema {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read the schema {}", p.display()))?;
            Some(
                serde_json::from_str::<serde_json::Value>(&text)
                    .with_context(|| format!("{} is not JSON", p.display()))?,
            )
        }
        None => None,
    };
    let request = Request {
        schema,
        ..Request::user(args.text.join(" "))
    };
    let llm = args.model.build()?;
    let rt = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    let response = rt.block_on(async {
        if args.json {
            return llm.complete(&request, None).await;
        }
        // Print the answer as it arrives.
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<String>();
        let printer = tokio::spawn(async move {
            let mut out = std::io::stdout();
            while let Some(delta) = rx.recv().await {
                // Each piece is made inert on its own: a sequence split across pieces loses its
                // control characters either way.
                let _ = out.write_all(crate::text::sanitize(&delta).as_bytes());
                let _ = out.flush();
            }
        });
        let r = llm.complete(&request, Some(&tx)).await;
        drop(tx);
        let _ = printer.await;
        r
    })?;
    if args.json {
        let out = serde_json::json!({
            "model": llm.name(),
            "text": response.text,
            "usage": response.usage,
            "latency_ms": response.latency_ms,
            "finish_reason": response.finish_reason,
            "retries": response.retries,
            "cached": response.cached,
            "cost_usd": response.cost_usd,
            "warnings": response.warnings,
        });
        println!("{out}");
    } else {
        println!();
        for w in &response.warnings {
            eprintln!("warning: {}", crate::text::sanitize(w));
        }
    }
    Ok(ExitCode::SUCCESS)
}
