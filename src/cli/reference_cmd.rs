//! `infoseeker reference`: the reference agent's table of steps and bits per configuration.

use crate::bench::matrix::{parse_instances, parse_tasks};
use crate::bench::reference::{markdown, reference_row};
use anyhow::Context;
use clap::Args;
use std::process::ExitCode;

#[derive(Debug, Args)]
pub struct ReferenceArgs {
    /// Tasks: `all` or a comma-separated list.
    #[arg(long, default_value = "all")]
    pub tasks: String,
    /// Instances, e.g. `0-49` or `0,3,7`.
    #[arg(long, default_value = "0-49")]
    pub instances: String,
}

pub fn run(args: ReferenceArgs) -> anyhow::Result<ExitCode> {
    let tasks = parse_tasks(&args.tasks)?;
    let instances = parse_instances(&args.instances)?;
    let rt = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    let mut rows = Vec::new();
    for task in tasks {
        rows.push(rt.block_on(reference_row(task, &instances))?);
    }
    print!("{}", markdown(&rows));
    Ok(ExitCode::SUCCESS)
}
