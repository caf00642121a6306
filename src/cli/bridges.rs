//! Registers the user's bridges before a command runs: `--bridges FILE`, or `bridges.toml` in
//! the configuration directory when it exists.

use crate::env::bridge::registry;
use std::path::{Path, PathBuf};

/// The bridge file used without `--bridges`.
pub fn default_file() -> Option<PathBuf> {
    crate::paths::config_dir().map(|d| d.join("bridges.toml"))
}

pub fn register(file: Option<&Path>) -> anyhow::Result<()> {
    let path = match file {
        Some(p) => p.to_path_buf(),
        None => match default_file() {
            Some(p) if p.exists() => p,
            _ => return Ok(()),
        },
    };
    registry::install(registry::read(&path)?);
    Ok(())
}
