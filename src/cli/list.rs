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
            for name in crate::env::bridge::registry::names() {
                match crate::env::bridge::registry::tasks_of(&name) {
                    Some(Ok(tasks)) => {
                        for t in tasks {
                            println!("{}", t.id());
                        }
                    }
                    Some(Err(e)) => eprintln!("{e}"),
                    None => {}
                }
            }
        }
        Listing::Agents => {
            for a in crate::agent::AgentKind::ALL {
                println!("{:<15} {}", a.as_str(), a.describe());
            }
        }
        Listing::Models => return super::list_models::run(args.check),
    }
    Ok(ExitCode::SUCCESS)
}
