//! From a `--model` spec (`openai:gpt-4o`, `gemini:gemini-2.0-flash`, `ollama:qwen2.5:7b`,
//! `openai-compat:URL#MODEL`, `replay:FILE`, `scripted:FILE`, `local`) to a ready backend,
//! with the options every HTTP backend takes.

use super::gemini::{self, GeminiBackend};
use super::http::HttpClient;
use super::openai::{OpenAiBackend, OpenAiConfig, SchemaDialect};
use super::price::price_of;
use super::ratelimit::{Limits, RateLimiter};
use super::replay::ReplayLlm;
use super::retry::RetryPolicy;
use super::scripted::ScriptedLlm;
use super::secret::Secret;
use super::{Llm, LlmError};
use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock, Weak};
use std::time::Duration;

pub const OPENAI_BASE_URL: &str = "https://api.openai.com/v1";
pub const OLLAMA_HOST: &str = "http://localhost:11434";

/// Everything an HTTP backend needs besides its spec. `Default` reads nothing from the
/// environment; `with_env` fills what is unset from it.
#[derive(Clone, Debug)]
pub struct BackendOptions {
    pub connect_timeout: Duration,
    /// Longest wait for a whole answer, or between two pieces of a stream.
    pub timeout: Duration,
    pub retry: RetryPolicy,
    pub limits: Limits,
    /// `OPENAI_API_KEY`.
    pub openai_key: Option<Secret>,
    /// `OPENAI_COMPAT_API_KEY`, for `openai-compat:`; `openai_key` when unset.
    pub compat_key: Option<Secret>,
    /// `GEMINI_API_KEY`.
    pub gemini_key: Option<Secret>,
    /// `OPENAI_BASE_URL` (a proxy or gateway in front of OpenAI).
    pub openai_base_url: Option<String>,
    /// `GEMINI_BASE_URL`, up to the API version (default
    /// `https://generativelanguage.googleapis.com/v1beta`).
    pub gemini_base_url: Option<String>,
    /// `OLLAMA_HOST` (`host:port` or a URL; default `http://localhost:11434`).
    pub ollama_host: Option<String>,
}

impl Default for BackendOptions {
    fn default() -> Self {
        BackendOptions {
            connect_timeout: Duration::from_secs(10),
            timeout: Duration::from_secs(120),
            retry: RetryPolicy::default(),
            limits: Limits::default(),
            openai_key: None,
            compat_key: None,
            gemini_key: None,
            openai_base_url: None,
            gemini_base_url: None,
            ollama_host: None,
        }
    }
}

impl BackendOptions {
    /// Fills unset keys and endpoints from the environment.
    pub fn with_env(mut self) -> Self {
        let var = |name: &str| {
            std::env::var(name)
                .ok()
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
        };
        self.openai_key = self
            .openai_key
            .or_else(|| Secret::from_env("OPENAI_API_KEY"));
        self.compat_key = self
            .compat_key
            .or_else(|| Secret::from_env("OPENAI_COMPAT_API_KEY"));
        self.gemini_key = self
            .gemini_key
            .or_else(|| Secret::from_env("GEMINI_API_KEY"));
        self.openai_base_url = self.openai_base_url.or_else(|| var("OPENAI_BASE_URL"));
        self.gemini_base_url = self.gemini_base_url.or_else(|| var("GEMINI_BASE_URL"));
        self.ollama_host = self.ollama_host.or_else(|| var("OLLAMA_HOST"));
        self
    }

    /// The Ollama server's root URL.
    pub fn ollama_url(&self) -> String {
        let host = self.ollama_host.as_deref().unwrap_or(OLLAMA_HOST);
        let host = host.trim_end_matches('/');
        let url = if host.contains("://") {
            host.to_string()
        } else {
            format!("http://{host}")
        };
        // Ollama's own client treats a bind-all address as "this machine".
        url.replace("://0.0.0.0", "://127.0.0.1")
    }
}

/// A parsed spec.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ModelSpec {
    OpenAi {
        model: String,
    },
    Compat {
        url: String,
        model: String,
        dialect: SchemaDialect,
    },
    Ollama {
        model: String,
        dialect: SchemaDialect,
    },
    Gemini {
        model: String,
    },
    Replay {
        path: String,
    },
    Scripted {
        path: String,
    },
    Local,
}

const SPEC_HELP: &str = "use openai:MODEL, gemini:MODEL, ollama:MODEL, \
openai-compat:URL#MODEL[?schema=openai|llama|json_object|none], replay:TRACE.jsonl, scripted:ANSWERS.json or local";

/// `model?schema=D` → (`model`, dialect).
fn model_and_dialect(s: &str) -> Result<(String, SchemaDialect), LlmError> {
    let (model, query) = s.split_once('?').unwrap_or((s, ""));
    let mut dialect = SchemaDialect::OpenAi;
    for pair in query.split('&').filter(|p| !p.is_empty()) {
        match pair.split_once('=') {
            Some(("schema", d)) => dialect = SchemaDialect::parse(d)?,
            _ => {
                return Err(LlmError::Config(format!(
                    "unknown model option '{pair}' (the only one is schema={})",
                    SchemaDialect::NAMES.join("|")
                )));
            }
        }
    }
    if model.is_empty() {
        return Err(LlmError::Config(format!(
            "the model name is missing; {SPEC_HELP}"
        )));
    }
    Ok((model.to_string(), dialect))
}

impl ModelSpec {
    pub fn parse(spec: &str) -> Result<Self, LlmError> {
        let spec = spec.trim();
        if spec == "local" {
            return Ok(ModelSpec::Local);
        }
        let Some((kind, rest)) = spec.split_once(':') else {
            return Err(LlmError::Config(format!(
                "unknown model '{spec}'; {SPEC_HELP}"
            )));
        };
        let nonempty = |what: &str| {
            if rest.is_empty() {
                Err(LlmError::Config(format!("'{kind}:' needs {what}")))
            } else {
                Ok(rest.to_string())
            }
        };
        match kind {
            "openai" => Ok(ModelSpec::OpenAi {
                model: nonempty("a model name")?,
            }),
            "gemini" => Ok(ModelSpec::Gemini {
                model: nonempty("a model name")?,
            }),
            "ollama" => {
                let (model, dialect) = model_and_dialect(rest)?;
                Ok(ModelSpec::Ollama { model, dialect })
            }
            "openai-compat" => {
                let Some((url, model)) = rest.rsplit_once('#') else {
                    return Err(LlmError::Config(format!(
                        "'openai-compat:' needs URL#MODEL, e.g. openai-compat:http://127.0.0.1:8080/v1#qwen (got '{rest}')"
                    )));
                };
                if !(url.starts_with("http://") || url.starts_with("https://")) {
                    return Err(LlmError::Config(format!(
                        "'{url}' is not an http:// or https:// URL"
                    )));
                }
                let (model, dialect) = model_and_dialect(model)?;
                Ok(ModelSpec::Compat {
                    url: url.trim_end_matches('/').to_string(),
                    model,
                    dialect,
                })
            }
            "replay" => Ok(ModelSpec::Replay {
                path: nonempty("a trace file")?,
            }),
            "scripted" => Ok(ModelSpec::Scripted {
                path: nonempty("a JSON file with a list of answers")?,
            }),
            _ => Err(LlmError::Config(format!(
                "unknown model kind '{kind}'; {SPEC_HELP}"
            ))),
        }
    }
}

/// `url` without any `user:password@` part, for names and messages.
fn without_userinfo(url: &str) -> String {
    match url.split_once("://") {
        Some((scheme, rest)) => {
            let host_end = rest.find('/').unwrap_or(rest.len());
            match rest[..host_end].rfind('@') {
                Some(at) => format!("{scheme}://{}", &rest[at + 1..]),
                None => url.to_string(),
            }
        }
        None => url.to_string(),
    }
}

/// One limiter per endpoint and set of limits, shared by every backend built for it in this
/// process (two `from_spec` calls for the same server count against the same budget).
fn shared_limiter(endpoint: &str, limits: Limits) -> Arc<RateLimiter> {
    static LIMITERS: OnceLock<Mutex<HashMap<String, Weak<RateLimiter>>>> = OnceLock::new();
    if limits == Limits::default() {
        return Arc::new(RateLimiter::new(limits));
    }
    let key = format!("{endpoint} {limits:?}");
    let map = LIMITERS.get_or_init(|| Mutex::new(HashMap::new()));
    let Ok(mut map) = map.lock() else {
        return Arc::new(RateLimiter::new(limits));
    };
    if let Some(l) = map.get(&key).and_then(Weak::upgrade) {
        return l;
    }
    let l = Arc::new(RateLimiter::new(limits));
    map.insert(key, Arc::downgrade(&l));
    l
}

fn missing_key(var: &str, spec: &str) -> LlmError {
    LlmError::Config(format!(
        "{spec} needs an API key: set {var} in the environment"
    ))
}

/// The backend for `spec`.
pub fn from_spec(spec: &str, opts: &BackendOptions) -> Result<Arc<dyn Llm>, LlmError> {
    let http = || HttpClient::new(opts.connect_timeout, opts.timeout);
    let openai_style = |config: OpenAiConfig| -> Result<Arc<dyn Llm>, LlmError> {
        let limiter = shared_limiter(&config.base_url, opts.limits);
        Ok(Arc::new(OpenAiBackend::new(
            config,
            http()?,
            opts.retry.clone(),
            limiter,
        )))
    };
    match ModelSpec::parse(spec)? {
        ModelSpec::OpenAi { model } => {
            let key = opts
                .openai_key
                .clone()
                .ok_or_else(|| missing_key("OPENAI_API_KEY", spec))?;
            openai_style(OpenAiConfig {
                name: format!("openai:{model}"),
                base_url: opts
                    .openai_base_url
                    .clone()
                    .unwrap_or_else(|| OPENAI_BASE_URL.to_string()),
                price: price_of(&model),
                model,
                key: Some(key),
                dialect: SchemaDialect::OpenAi,
                max_tokens_field: "max_completion_tokens",
            })
        }
        ModelSpec::Compat {
            url,
            model,
            dialect,
        } => openai_style(OpenAiConfig {
            name: format!("openai-compat:{}#{model}", without_userinfo(&url)),
            base_url: url,
            model,
            key: opts.compat_key.clone().or_else(|| opts.openai_key.clone()),
            dialect,
            max_tokens_field: "max_tokens",
            price: None,
        }),
        ModelSpec::Ollama { model, dialect } => openai_style(OpenAiConfig {
            name: format!("ollama:{model}"),
            base_url: format!("{}/v1", opts.ollama_url()),
            model,
            key: None,
            dialect,
            max_tokens_field: "max_tokens",
            price: None,
        }),
        ModelSpec::Gemini { model } => {
            let key = opts
                .gemini_key
                .clone()
                .ok_or_else(|| missing_key("GEMINI_API_KEY", spec))?;
            let base = opts
                .gemini_base_url
                .clone()
                .unwrap_or_else(|| gemini::DEFAULT_BASE_URL.to_string());
            let limiter = shared_limiter(&base, opts.limits);
            Ok(Arc::new(GeminiBackend::new(
                &model,
                &base,
                key,
                http()?,
                opts.retry.clone(),
                limiter,
            )))
        }
        ModelSpec::Replay { path } => Ok(Arc::new(ReplayLlm::open(Path::new(&path))?)),
        ModelSpec::Scripted { path } => {
            let text = std::fs::read_to_string(&path)
                .map_err(|e| LlmError::Config(format!("cannot read {path}: {e}")))?;
            let answers: Vec<String> = serde_json::from_str(&text).map_err(|e| {
                LlmError::Config(format!(
                    "{path} must hold a JSON array of answer strings: {e}"
                ))
            })?;
            Ok(Arc::new(ScriptedLlm::new(answers)))
        }
        ModelSpec::Local => Ok(Arc::new(super::local::shared()?)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_into_their_parts() {
        assert_eq!(
            ModelSpec::parse("ollama:qwen2.5:7b").unwrap(),
            ModelSpec::Ollama {
                model: "qwen2.5:7b".into(),
                dialect: SchemaDialect::OpenAi
            }
        );
        assert_eq!(
            ModelSpec::parse("openai-compat:http://127.0.0.1:8080/v1/#qwen?schema=llama").unwrap(),
            ModelSpec::Compat {
                url: "http://127.0.0.1:8080/v1".into(),
                model: "qwen".into(),
                dialect: SchemaDialect::Llama
            }
        );
        assert_eq!(ModelSpec::parse("local").unwrap(), ModelSpec::Local);
        for bad in [
            "gpt-4o",
            "openai:",
            "openai-compat:http://x/v1",
            "openai-compat:ftp://x#m",
            "openai-compat:http://x#m?schema=xml",
            "claude:opus",
        ] {
            assert!(
                matches!(ModelSpec::parse(bad), Err(LlmError::Config(_))),
                "{bad}"
            );
        }
    }

    #[test]
    fn keys_are_required_where_the_provider_needs_one() {
        let opts = BackendOptions::default();
        let e = from_spec("openai:gpt-4o", &opts).err().unwrap();
        assert!(e.to_string().contains("OPENAI_API_KEY"), "{e}");
        let e = from_spec("gemini:gemini-2.0-flash", &opts).err().unwrap();
        assert!(e.to_string().contains("GEMINI_API_KEY"), "{e}");
        assert!(from_spec("openai-compat:http://127.0.0.1:1/v1#m", &opts).is_ok());
    }

    #[tokio::test]
    async fn scripted_specs_read_a_json_list_of_answers() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("answers.json");
        std::fs::write(&path, r#"["Move 2.0 0.0", "Check"]"#).unwrap();
        let llm = from_spec(
            &format!("scripted:{}", path.display()),
            &BackendOptions::default(),
        )
        .unwrap();
        let q = crate::llm::Request::user("q");
        assert_eq!(llm.complete(&q, None).await.unwrap().text, "Move 2.0 0.0");
        assert_eq!(llm.complete(&q, None).await.unwrap().text, "Check");
        std::fs::write(&path, r#"{"not": "a list"}"#).unwrap();
        let e = from_spec(
            &format!("scripted:{}", path.display()),
            &BackendOptions::default(),
        )
        .err()
        .unwrap();
        assert!(e.to_string().contains("JSON array"), "{e}");
    }

    #[test]
    fn names_never_carry_credentials() {
        let l = from_spec(
            "openai-compat:http://user:pw@127.0.0.1:1/v1#m",
            &BackendOptions::default(),
        )
        .unwrap();
        assert_eq!(l.name(), "openai-compat:http://127.0.0.1:1/v1#m");
    }

    #[test]
    fn ollama_host_forms() {
        let with = |h: &str| BackendOptions {
            ollama_host: Some(h.into()),
            ..BackendOptions::default()
        };
        assert_eq!(BackendOptions::default().ollama_url(), OLLAMA_HOST);
        assert_eq!(with("0.0.0.0:11434").ollama_url(), "http://127.0.0.1:11434");
        assert_eq!(with("https://o.example/").ollama_url(), "https://o.example");
    }
}
