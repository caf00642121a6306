//! `infoseeker list models [--check]`: which backends are configured and reachable (keys are
//! reported present or absent, never shown), and whether the embedded model is fetched;
//! `--check` verifies its file and sends each usable backend a one-token request.

use crate::llm::http::HttpClient;
use crate::llm::local::fetch;
use crate::llm::{BackendOptions, LlmError, Request, from_spec};
use anyhow::Context;
use std::process::ExitCode;
use std::time::{Duration, Instant};

struct Row {
    spec: String,
    status: String,
    /// Whether `--check` should send it a request.
    usable: bool,
}

/// The models of the Ollama at `url`, or why there are none.
async fn ollama_models(url: &str) -> Result<Vec<String>, String> {
    let http = HttpClient::new(Duration::from_millis(800), Duration::from_millis(1500))
        .map_err(|e| e.to_string())?;
    let tags = http
        .get_json(
            "ollama",
            &format!("{url}/api/tags"),
            Duration::from_millis(1500),
        )
        .await
        .map_err(|e| match e {
            LlmError::Unreachable { detail, .. } => detail,
            other => other.to_string(),
        })?;
    Ok(tags["models"]
        .as_array()
        .map(|ms| {
            ms.iter()
                .filter_map(|m| m["name"].as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default())
}

async fn rows(opts: &BackendOptions, check: bool) -> Vec<Row> {
    let mut rows = Vec::new();
    let keyed = |spec: &str, var: &str, present: bool| Row {
        spec: spec.to_string(),
        status: if present {
            format!("{var} is set")
        } else {
            format!("not configured: set {var}")
        },
        usable: present,
    };
    rows.push(keyed(
        "openai:gpt-4o",
        "OPENAI_API_KEY",
        opts.openai_key.is_some(),
    ));
    rows.push(keyed(
        "gemini:gemini-2.0-flash",
        "GEMINI_API_KEY",
        opts.gemini_key.is_some(),
    ));
    let url = opts.ollama_url();
    match ollama_models(&url).await {
        Ok(models) if models.is_empty() => rows.push(Row {
            spec: "ollama:MODEL".into(),
            status: format!("Ollama answers at {url} but has no models (ollama pull MODEL)"),
            usable: false,
        }),
        Ok(models) => rows.extend(models.into_iter().map(|m| Row {
            spec: format!("ollama:{m}"),
            status: format!("served by Ollama at {url}"),
            usable: true,
        })),
        Err(e) => rows.push(Row {
            spec: "ollama:MODEL".into(),
            status: format!("no Ollama answering at {url} ({e})"),
            usable: false,
        }),
    }
    rows.push(local_row(check));
    rows.push(Row {
        spec: "openai-compat:URL#MODEL".into(),
        status: "any OpenAI-compatible server (vLLM, llama-server, LM Studio, OpenRouter)".into(),
        usable: false,
    });
    rows
}

/// The embedded model: whether its file is fetched, where, its size, how to fetch it, and
/// (with `check`) whether its SHA-256 is the expected one; only a checked file is sent a
/// request, so listing never starts a download.
fn local_row(check: bool) -> Row {
    let row = |status: String, usable: bool| Row {
        spec: "local".into(),
        status,
        usable,
    };
    let name = "the embedded model SmolLM2-135M-Instruct";
    let path = match fetch::default_model_path() {
        Ok(p) => p,
        Err(e) => return row(format!("{name}: {e}"), false),
    };
    // `model fetch` installs into the cache directory; a file named by INFOSEEKER_MODEL
    // elsewhere is fetched with `--to`.
    let fetch_cmd = if fetch::cache_path().is_ok_and(|c| c == path) {
        "`infoseeker model fetch`".to_string()
    } else {
        format!("`infoseeker model fetch --to {}`", path.display())
    };
    let size = match std::fs::metadata(&path) {
        Ok(m) if m.is_file() => m.len(),
        _ => {
            return row(
                format!(
                    "{name}: not fetched (expected at {}, {}); get it with {fetch_cmd}",
                    path.display(),
                    fetch::human_size(fetch::MODEL_BYTES)
                ),
                false,
            );
        }
    };
    let fetched = format!(
        "{name}: fetched at {} ({})",
        path.display(),
        fetch::human_size(size)
    );
    if !check {
        return row(format!("{fetched}; --check verifies its SHA-256"), false);
    }
    match fetch::sha256_file(&path) {
        Ok(h) if h == fetch::MODEL_SHA256 => row(format!("{fetched}, SHA-256 checks"), true),
        Ok(h) => row(
            format!(
                "{fetched}, but its SHA-256 does not check ({}…, expected {}…); replace it with {fetch_cmd}",
                h.get(..12).unwrap_or(&h),
                fetch::MODEL_SHA256.get(..12).unwrap_or(fetch::MODEL_SHA256)
            ),
            false,
        ),
        Err(e) => row(format!("{fetched}, but it cannot be read: {e}"), false),
    }
}

/// A one-token request to `spec`: latency or the error, in words.
async fn check(spec: &str, opts: &BackendOptions) -> String {
    let llm = match from_spec(spec, opts) {
        Ok(l) => l,
        Err(e) => return format!("error: {e}"),
    };
    let req = Request {
        max_tokens: Some(1),
        ..Request::user("Reply with the single word OK.")
    };
    let start = Instant::now();
    match llm.complete(&req, None).await {
        Ok(r) => format!(
            "ok, answered in {} ms",
            start.elapsed().as_millis().max(u128::from(r.latency_ms))
        ),
        Err(e) => format!("error: {e}"),
    }
}

pub fn run(do_check: bool) -> anyhow::Result<ExitCode> {
    let mut opts = BackendOptions::default().with_env();
    opts.timeout = Duration::from_secs(30);
    opts.retry.max_retries = 0;
    let rt = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    rt.block_on(async {
        for row in rows(&opts, do_check).await {
            // Model names and errors come from servers: made inert.
            let say = |s: &str| crate::text::sanitize(s).replace('\n', " ");
            println!("{:<36} {}", say(&row.spec), say(&row.status));
            if do_check && row.usable {
                println!("{:<36} {}", "", say(&check(&row.spec, &opts).await));
            }
        }
    });
    Ok(ExitCode::SUCCESS)
}
