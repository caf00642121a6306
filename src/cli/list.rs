//! `infoseeker list tasks|agents|models`.

use super::ListArgs;
use crate::env::TaskId;
use std::process::ExitCode;

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Listing {
    Tasks,
    Agents,
    Models,
}

pub fn run(args: ListArgs) -> anyhow::Result<ExitCode> {
    match args.what {
        Listing::Tasks => {
            for t in TaskId::ALL {
                println!("{t}");
            }
        }
        Listing::Models => return super::list_models::run(args.check),
        Listing::Agents => {
            anyhow::bail!("listing {:?} is not available yet", args.what)
        }
    }
    Ok(ExitCode::SUCCESS)
}
