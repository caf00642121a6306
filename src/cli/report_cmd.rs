//! `infoseeker report`: the tables and curves of one or more store files (shards merge).

use crate::bench::report::{build_by, load};
use crate::bench::svg;
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Markdown tables and text charts.
    Md,
    /// Table 1 as CSV (rates, Wilson bounds, n, mean steps to success per configuration).
    Csv,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Store files; give several (`--db a.db --db b.db`) to merge shards or runs.
    #[arg(long, required = true)]
    pub db: Vec<PathBuf>,
    #[arg(long, value_enum, default_value_t = Format::Md)]
    pub format: Format,
    /// Also write the success curves as SVG files into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Split the `human` row into one row per player (episodes played over `serve`).
    #[arg(long)]
    pub by_player: bool,
}

pub fn run(args: ReportArgs) -> anyhow::Result<ExitCode> {
    for p in &args.db {
        anyhow::ensure!(p.exists(), "no store file at {}", p.display());
    }
    let report = build_by(&load(&args.db)?, args.by_player);
    match args.format {
        // Agent, model and task names come from the store's file: made inert like any outside
        // text.
        Format::Md => print!("{}", crate::text::sanitize(&report.markdown())),
        Format::Csv => print!("{}", crate::text::sanitize(&report.csv())),
    }
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir)?;
        let steps = dir.join("success_vs_steps.svg");
        let attempts = dir.join("success_vs_attempts.svg");
        svg::write(
            &steps,
            "Success versus interaction steps",
            "interaction steps",
            &report.steps_series(),
        )?;
        svg::write(
            &attempts,
            "Success versus planning attempts",
            "planning attempts",
            &report.attempts_series(),
        )?;
        eprintln!("Wrote {} and {}", steps.display(), attempts.display());
    }
    Ok(ExitCode::SUCCESS)
}
