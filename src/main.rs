//! The `infoseeker` command: parses the command line and hands each subcommand to `cli`.

use infoseeker::cli::{Cli, run};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match Cli::parse_args(std::env::args_os()) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            // Errors quote outside text (a task name, a model's answer, a file's contents).
            eprintln!("error: {}", infoseeker::text::sanitize(&format!("{e:#}")));
            ExitCode::FAILURE
        }
    }
}
