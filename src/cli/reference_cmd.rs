//! `infoseeker reference`: the reference agent's table of steps and bits per configuration.

use crate::bayes::figures::{markdown, reference_row};
use crate::env::{INSTANCES, TaskId};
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

/// Parses `all` or `a,b,c` task lists.
pub fn parse_tasks(s: &str) -> anyhow::Result<Vec<TaskId>> {
    if s.trim() == "all" {
        return Ok(TaskId::ALL.to_vec());
    }
    s.split(',').map(|t| Ok(t.parse::<TaskId>()?)).collect()
}

/// Parses `0-49`, `3`, `0,5,9-12`.
pub fn parse_instances(s: &str) -> anyhow::Result<Vec<usize>> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let bad = || format!("bad instance range '{part}' (use e.g. 0-49 or 0,3,7)");
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b): (usize, usize) = (
                    a.trim().parse().with_context(bad)?,
                    b.trim().parse().with_context(bad)?,
                );
                anyhow::ensure!(a <= b, bad());
                out.extend(a..=b);
            }
            None => out.push(part.parse().with_context(bad)?),
        }
    }
    anyhow::ensure!(!out.is_empty(), "no instances given");
    if let Some(i) = out.iter().find(|i| **i >= INSTANCES) {
        anyhow::bail!(
            "instance {i} is out of range: instances are 0 to {}",
            INSTANCES - 1
        );
    }
    Ok(out)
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
