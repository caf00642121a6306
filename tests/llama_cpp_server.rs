//! Against the real llama-cpp-python server (`llama-cpp-python[server]`, a Python package
//! that builds llama.cpp): its refusal of the `json_schema` form answered with the
//! `json_object` form, that form chosen explicitly, and token counts of its streams.
//!
//! Runs where `INFOSEEKER_LLAMA_PYTHON` names a Python with `llama_cpp.server` importable and
//! the embedded model's GGUF file is there (`INFOSEEKER_MODEL` or the cache directory).
//! Elsewhere, CI included (CI does not build llama.cpp), it is skipped with a printed reason.

use infoseeker::llm::local::default_model_path;
use infoseeker::llm::retry::RetryPolicy;
use infoseeker::llm::{BackendOptions, Request, from_spec};
use serde_json::{Value, json};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const PYTHON_ENV: &str = "INFOSEEKER_LLAMA_PYTHON";

/// The server process, killed when the test ends however it ends.
struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn skip(why: &str) {
    eprintln!("SKIPPED llama_cpp_server: {why}");
}

/// The Python and the model, or why the test cannot run here.
fn prerequisites() -> Result<(String, std::path::PathBuf, String), String> {
    let python = std::env::var(PYTHON_ENV)
        .ok()
        .filter(|p| !p.trim().is_empty())
        .ok_or_else(|| {
            format!(
                "set {PYTHON_ENV} to a Python with llama-cpp-python[server] installed to run it"
            )
        })?;
    let out = Command::new(&python)
        .args([
            "-c",
            "import llama_cpp, llama_cpp.server.app; print(llama_cpp.__version__)",
        ])
        .output()
        .map_err(|e| format!("{PYTHON_ENV}={python} does not run: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "{python} cannot import llama_cpp.server: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let version = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let model = default_model_path()
        .ok()
        .filter(|p| p.is_file())
        .ok_or("the GGUF model is not installed (infoseeker model fetch, or INFOSEEKER_MODEL)")?;
    Ok((python, model, version))
}

fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

async fn start(python: &str, model: &std::path::Path) -> (Server, String) {
    let port = free_port();
    let child = Command::new(python)
        .args(["-m", "llama_cpp.server", "--host", "127.0.0.1"])
        .args(["--port", &port.to_string(), "--n_ctx", "2048", "--model"])
        .arg(model)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the server starts");
    let server = Server(child);
    let base = format!("http://127.0.0.1:{port}/v1");
    let deadline = Instant::now() + Duration::from_secs(180);
    let client = reqwest::Client::new();
    loop {
        if let Ok(r) = client.get(format!("{base}/models")).send().await
            && r.status().is_success()
        {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the server did not come up in 180 s"
        );
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    (server, base)
}

fn request(schema: bool) -> Request {
    Request {
        temperature: Some(0.0),
        max_tokens: Some(48),
        seed: Some(1),
        schema: schema.then(|| {
            json!({"type": "object", "properties": {"action": {"type": "string",
                "enum": ["Check", "Help", "Move 1.0 0.0"]}}, "required": ["action"]})
        }),
        ..Request::user("You control a robot arm. Answer with the next action as JSON.")
    }
}

fn opts() -> BackendOptions {
    BackendOptions {
        timeout: Duration::from_secs(120),
        retry: RetryPolicy {
            max_retries: 1,
            ..RetryPolicy::default()
        },
        ..BackendOptions::default()
    }
}

/// The answer must follow the schema: a JSON object whose action is one of the enum.
fn follows_schema(text: &str) {
    let v: Value = serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {text:?}"));
    let action = v["action"].as_str().unwrap_or_else(|| panic!("{text:?}"));
    assert!(
        ["Check", "Help", "Move 1.0 0.0"].contains(&action),
        "{text:?}"
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn the_real_llama_cpp_python_server() {
    let (python, model, version) = match prerequisites() {
        Ok(p) => p,
        Err(why) => return skip(&why),
    };
    println!("llama-cpp-python {version}, model {}", model.display());
    let (_server, base) = start(&python, &model).await;

    // The default form: refused with HTTP 500, asked again at once as json_object.
    let llm = from_spec(&format!("openai-compat:{base}#smol"), &opts()).unwrap();
    let first = llm.complete(&request(true), None).await.unwrap();
    println!(
        "default form, first call: {:?}, retries {}, warnings {:?}",
        first.text, first.retries, first.warnings
    );
    follows_schema(&first.text);
    assert!(
        first.warnings.iter().any(|w| w.contains("json_object")),
        "{:?}",
        first.warnings
    );
    let second = llm.complete(&request(true), None).await.unwrap();
    println!(
        "default form, second call: {:?}, retries {}, warnings {:?}",
        second.text, second.retries, second.warnings
    );
    follows_schema(&second.text);
    assert!(second.warnings.is_empty() && second.retries == 0);

    // The json_object form chosen from the start.
    let llm = from_spec(
        &format!("openai-compat:{base}#smol?schema=json_object"),
        &opts(),
    )
    .unwrap();
    let r = llm.complete(&request(true), None).await.unwrap();
    println!(
        "?schema=json_object: {:?}, warnings {:?}",
        r.text, r.warnings
    );
    follows_schema(&r.text);
    assert!(r.warnings.is_empty() && r.retries == 0);

    // Usage: reported for a whole answer; for a stream, reported if the server honours
    // stream_options, else estimated and marked so, never a bare 0.
    let whole = llm.complete(&request(false), None).await.unwrap();
    println!("non-streamed usage: {:?}", whole.usage);
    assert!(!whole.usage.estimated && whole.usage.tokens_in > 0 && whole.usage.tokens_out > 0);
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
    let streamed = llm.complete(&request(false), Some(&tx)).await.unwrap();
    drop(tx);
    let mut pieces = 0;
    while rx.recv().await.is_some() {
        pieces += 1;
    }
    println!(
        "streamed usage: {:?} ({pieces} pieces; the server {} stream_options)",
        streamed.usage,
        if streamed.usage.estimated {
            "ignores"
        } else {
            "honours"
        }
    );
    assert!(streamed.usage.tokens_in > 0 && streamed.usage.tokens_out > 0);
}
