//! Where the program keeps its files in the user's directories: one place for every path, so
//! the CLI, the playground and the model fetcher agree (and tests can point them elsewhere with
//! `XDG_CONFIG_HOME`, `XDG_CACHE_HOME` and `XDG_DATA_HOME`).

use std::path::PathBuf;

fn dirs() -> Option<directories::ProjectDirs> {
    directories::ProjectDirs::from("", "", "infoseeker")
}

/// The user's configuration directory (`~/.config/infoseeker` on Linux).
pub fn config_dir() -> Option<PathBuf> {
    dirs().map(|d| d.config_dir().to_path_buf())
}

/// The user's cache directory (`~/.cache/infoseeker`).
pub fn cache_dir() -> Option<PathBuf> {
    dirs().map(|d| d.cache_dir().to_path_buf())
}

/// The user's data directory (`~/.local/share/infoseeker`).
pub fn data_dir() -> Option<PathBuf> {
    dirs().map(|d| d.data_dir().to_path_buf())
}

/// Saved prompt overrides, in the `<agent>/<name>.txt` layout of the repository's `prompts/`.
pub fn prompt_overrides() -> Option<PathBuf> {
    config_dir().map(|d| d.join("prompts"))
}

/// The user's own playground themes, `<name>.toml`.
pub fn user_themes() -> Option<PathBuf> {
    config_dir().map(|d| d.join("themes"))
}

/// The playground's recorded episodes.
pub fn traces() -> Option<PathBuf> {
    data_dir().map(|d| d.join("traces"))
}

/// The model-response cache.
pub fn response_cache() -> Option<PathBuf> {
    cache_dir().map(|d| d.join("responses.sqlite"))
}

/// Downloaded model files.
pub fn models() -> Option<PathBuf> {
    cache_dir().map(|d| d.join("models"))
}
