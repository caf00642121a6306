//! The model options shared by `run`, `bench`, `play`, `ask`, `list models --check` and the
//! playground: `--model`, the cache, rate limits, timeouts and default generation options, and
//! building the backend they describe.

use super::cached::CachedLlm;
use super::defaults::{RequestDefaults, WithDefaults};
use super::ratelimit::Limits;
use super::{BackendOptions, Llm, LlmError, from_spec};
use crate::store::cache::{CacheError, CacheMode, ResponseCache};
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

#[derive(Clone, Debug, Args)]
pub struct ModelOptions {
    /// The model: openai:MODEL, gemini:MODEL, ollama:MODEL, openai-compat:URL#MODEL, local,
    /// replay:TRACE.jsonl or scripted:ANSWERS.json.
    #[arg(long, value_name = "SPEC")]
    pub model: Option<String>,
    /// Response cache: off, read, write or rw.
    #[arg(long, value_enum, default_value_t = CacheMode::ReadWrite, value_name = "MODE")]
    pub cache: CacheMode,
    /// The cache file (default: responses.sqlite in the user's cache directory).
    #[arg(long, value_name = "FILE")]
    pub cache_db: Option<PathBuf>,
    /// Requests per minute allowed to this backend.
    #[arg(long, value_name = "N")]
    pub rpm: Option<u32>,
    /// Tokens per minute allowed to this backend (prompt estimate plus max tokens).
    #[arg(long, value_name = "N")]
    pub tpm: Option<u32>,
    /// Seconds to wait for an answer (for a stream: between two pieces of it).
    #[arg(long, default_value_t = 120.0, value_name = "SECONDS")]
    pub timeout: f64,
    /// Seconds to wait for a connection.
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
    pub connect_timeout: f64,
    /// Retries after transient failures (429, 5xx, timeouts, dropped connections).
    #[arg(long, default_value_t = 4, value_name = "N")]
    pub retries: u32,
    /// Sampling temperature for requests that do not set one.
    #[arg(long)]
    pub temperature: Option<f32>,
    /// Sampling seed for requests that do not set one (where the backend supports it).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Largest answer in tokens, for requests that do not set it.
    #[arg(long, value_name = "N")]
    pub max_tokens: Option<u32>,
    /// Send a JSON schema (with each action's grammar) with plan requests, for backends that
    /// support structured output. Always on for the embedded model.
    #[arg(long)]
    pub structured: bool,
}

impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions {
            model: None,
            cache: CacheMode::ReadWrite,
            cache_db: None,
            rpm: None,
            tpm: None,
            timeout: 120.0,
            connect_timeout: 10.0,
            retries: 4,
            temperature: None,
            seed: None,
            max_tokens: None,
            structured: false,
        }
    }
}

/// Why the options do not describe a usable backend.
#[derive(Debug, thiserror::Error)]
pub enum OptionsError {
    #[error("{0} must be a positive number of seconds")]
    Seconds(&'static str),
    #[error("no cache directory for this user; give --cache-db FILE")]
    NoCacheDir,
    #[error(transparent)]
    Model(#[from] LlmError),
    #[error(transparent)]
    Cache(#[from] CacheError),
}

fn seconds(s: f64, what: &'static str) -> Result<Duration, OptionsError> {
    Duration::try_from_secs_f64(s).map_err(|_| OptionsError::Seconds(what))
}

/// Whether plan requests to this model carry a JSON schema without being asked: the embedded
/// model always gets its actions' grammar, since it is too small to keep a format unaided.
pub fn structured_by_default(spec: &str) -> bool {
    spec.trim() == "local"
}

impl ModelOptions {
    /// Whether plan requests carry a JSON schema.
    pub fn wants_structured(&self) -> bool {
        self.structured || structured_by_default(self.spec())
    }

    /// The backend options these flags give, with keys and endpoints from the environment.
    pub fn backend_options(&self) -> Result<BackendOptions, OptionsError> {
        let mut o = BackendOptions::default().with_env();
        o.timeout = seconds(self.timeout, "--timeout")?;
        o.connect_timeout = seconds(self.connect_timeout, "--connect-timeout")?;
        o.retry.max_retries = self.retries;
        o.limits = Limits {
            requests_per_minute: self.rpm,
            tokens_per_minute: self.tpm,
        };
        Ok(o)
    }

    /// `--cache-db`, or responses.sqlite in the user's cache directory.
    pub fn cache_path(&self) -> Result<PathBuf, OptionsError> {
        match &self.cache_db {
            Some(p) => Ok(p.clone()),
            None => crate::paths::response_cache().ok_or(OptionsError::NoCacheDir),
        }
    }

    /// The model spec: `--model`, or the embedded model (`local`), which needs no key and no
    /// network once fetched. Hosted models are never chosen silently: they cost money.
    pub fn spec(&self) -> &str {
        self.model.as_deref().unwrap_or("local")
    }

    /// The backend for `--model`, behind the cache (unless `--cache off`, or replay/scripted,
    /// which are exact already) and the default generation options. What a person should know
    /// about the cache file (responses of an earlier version) is printed on stderr.
    pub fn build(&self) -> Result<Arc<dyn Llm>, OptionsError> {
        let (llm, notices) = self.build_with_notices()?;
        for n in notices {
            eprintln!("note: {n}");
        }
        Ok(llm)
    }

    /// [`ModelOptions::build`], handing the notices to the caller instead of printing them
    /// (the playground owns the terminal).
    pub fn build_with_notices(&self) -> Result<(Arc<dyn Llm>, Vec<String>), OptionsError> {
        let spec = self.spec();
        let mut llm = from_spec(spec, &self.backend_options()?)?;
        let mut notices = Vec::new();
        let recorded = spec.starts_with("replay:") || spec.starts_with("scripted:");
        if self.cache != CacheMode::Off && !recorded {
            let path = self.cache_path()?;
            let cache = ResponseCache::open(&path)?;
            notices.extend(cache.notice());
            llm = Arc::new(CachedLlm::new(llm, Arc::new(cache), self.cache));
        }
        let defaults = RequestDefaults {
            temperature: self.temperature,
            seed: self.seed,
            max_tokens: self.max_tokens,
        };
        if !defaults.is_empty() {
            llm = Arc::new(WithDefaults::new(llm, defaults));
        }
        Ok((llm, notices))
    }
}
