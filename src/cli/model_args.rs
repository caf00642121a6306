//! The model options shared by `run`, `bench`, `play`, `ask` and `list models --check`:
//! `--model`, the cache, rate limits, timeouts and default generation options.

use crate::llm::cached::CachedLlm;
use crate::llm::defaults::{RequestDefaults, WithDefaults};
use crate::llm::ratelimit::Limits;
use crate::llm::{BackendOptions, Llm, from_spec};
use crate::store::cache::{CacheMode, ResponseCache};
use anyhow::Context;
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

fn seconds(s: f64, what: &str) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(s)
        .map_err(|_| anyhow::anyhow!("{what} must be a positive number of seconds"))
}

impl ModelOptions {
    /// Whether plan requests carry a JSON schema.
    pub fn wants_structured(&self) -> bool {
        self.structured || self.spec().is_ok_and(|s| s == "local")
    }

    /// The backend options these flags give, with keys and endpoints from the environment.
    pub fn backend_options(&self) -> anyhow::Result<BackendOptions> {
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
    pub fn cache_path(&self) -> anyhow::Result<PathBuf> {
        if let Some(p) = &self.cache_db {
            return Ok(p.clone());
        }
        let dirs = directories::ProjectDirs::from("", "", "infoseeker")
            .context("no cache directory for this user; give --cache-db FILE")?;
        Ok(dirs.cache_dir().join("responses.sqlite"))
    }

    /// The model spec: `--model`, or the embedded model (`local`), which needs no key and no
    /// network once fetched. Hosted models are never chosen silently: they cost money.
    pub fn spec(&self) -> anyhow::Result<&str> {
        Ok(self.model.as_deref().unwrap_or("local"))
    }

    /// The backend for `--model`, behind the cache (unless `--cache off`, or replay/scripted,
    /// which are exact already) and the default generation options. What a person should know
    /// about the cache file (responses of an earlier version) is printed on stderr.
    pub fn build(&self) -> anyhow::Result<Arc<dyn Llm>> {
        let (llm, notices) = self.build_with_notices()?;
        for n in notices {
            eprintln!("note: {n}");
        }
        Ok(llm)
    }

    /// [`ModelOptions::build`], handing the notices to the caller instead of printing them
    /// (the playground owns the terminal).
    pub fn build_with_notices(&self) -> anyhow::Result<(Arc<dyn Llm>, Vec<String>)> {
        let spec = self.spec()?;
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
