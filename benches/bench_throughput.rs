//! Throughput of the evaluator's pool against a model with a fixed 200 ms latency: episodes
//! per second at concurrency C, compared with the ideal C ÷ (model time per episode).
//!
//! `cargo bench --bench bench_throughput [-- --concurrency 32 --episodes 352 --latency-ms 200
//! --in-process]`: by default the model is a loopback OpenAI-compatible HTTP server (axum)
//! reached through the real `openai-compat:` backend; `--in-process` sleeps inside the process.

use async_trait::async_trait;
use infoseeker::agent::{AgentConfig, AgentKind};
use infoseeker::bench::exec::{EpisodeSetup, standard};
use infoseeker::bench::matrix::{GenerationKey, Matrix, prompts_hash};
use infoseeker::bench::{BenchOptions, run_bench};
use infoseeker::env::{SUITE, TaskId};
use infoseeker::llm::{Llm, LlmError, Request, Response, TokenSink, Usage};
use infoseeker::prompt::PromptSet;
use infoseeker::store::migrate;
use infoseeker::store::results::RunInfo;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A model that answers every request after a fixed delay with a one-action plan that never
/// reaches the goal, so each episode makes exactly `max_attempts` calls.
struct FixedLatency {
    latency: Duration,
}

#[async_trait]
impl Llm for FixedLatency {
    fn name(&self) -> String {
        "loopback".to_string()
    }
    async fn complete(&self, _r: &Request, _s: Option<&TokenSink>) -> Result<Response, LlmError> {
        tokio::time::sleep(self.latency).await;
        Ok(Response {
            text: r#"{"Reasoning": "probe", "Solution Plan": ["Check"]}"#.to_string(),
            usage: Usage {
                tokens_in: 400,
                tokens_out: 20,
                estimated: false,
            },
            finish_reason: Some("stop".to_string()),
            latency_ms: self.latency.as_millis() as u64,
            cached: false,
            retries: 0,
            cost_usd: None,
            warnings: Vec::new(),
        })
    }
}

fn arg(name: &str, default: u64) -> u64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// An OpenAI-compatible chat server on loopback that answers every completion after
/// `latency` with the same one-action plan. Returns its base URL.
async fn loopback_server(latency: Duration) -> String {
    use axum::routing::post;
    let app = axum::Router::new().route(
        "/v1/chat/completions",
        post(move || async move {
            tokio::time::sleep(latency).await;
            axum::Json(serde_json::json!({
                "id": "chatcmpl-bench", "object": "chat.completion",
                "choices": [{"index": 0, "finish_reason": "stop", "message": {
                    "role": "assistant",
                    "content": r#"{"Reasoning": "probe", "Solution Plan": ["Check"]}"#}}],
                "usage": {"prompt_tokens": 400, "completion_tokens": 20, "total_tokens": 420}
            }))
        }),
    );
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("a loopback port");
    let addr = listener.local_addr().expect("its address");
    tokio::spawn(async move { axum::serve(listener, app).await });
    format!("http://{addr}/v1")
}

fn main() {
    let concurrency = arg("--concurrency", 32) as usize;
    let episodes_wanted = arg("--episodes", 352) as usize;
    let latency = Duration::from_millis(arg("--latency-ms", 200));
    let attempts = arg("--attempts", 5) as u32;
    let runtime = tokio::runtime::Runtime::new().expect("a runtime");
    runtime.block_on(async move {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let db = dir.path().join("bench.db");
        let in_process = std::env::args().any(|a| a == "--in-process");
        let (model, llm): (String, Arc<dyn Llm>) = if in_process {
            ("loopback".to_string(), Arc::new(FixedLatency { latency }))
        } else {
            let base = loopback_server(latency).await;
            let spec = format!("openai-compat:{base}#loopback");
            let opts = infoseeker::llm::options::ModelOptions {
                model: Some(spec.clone()),
                cache: infoseeker::store::cache::CacheMode::Off,
                ..Default::default()
            };
            (spec, opts.build().expect("the openai-compat backend"))
        };
        let matrix = Matrix {
            suite: SUITE.to_string(),
            tasks: TaskId::ALL.to_vec(),
            instances: (0..50).collect(),
            agents: vec![(AgentKind::Vanilla, AgentConfig::default())],
            models: vec![model.clone()],
            repeats: 1,
            base_seed: None,
            max_steps: 100,
            max_attempts: attempts,
            wall_clock_ms: None,
            generation: GenerationKey::default(),
            prompts: prompts_hash(&PromptSet::builtin()),
        };
        let episodes: Vec<_> = matrix.episodes().into_iter().take(episodes_wanted).collect();
        let n = episodes.len();
        let exec = standard(Arc::new(EpisodeSetup {
            models: BTreeMap::from([(model, llm)]),
            prompts: PromptSet::builtin(),
            observer: false,
        }));
        let opts = BenchOptions {
            concurrency,
            traces: Some(dir.path().join("traces")),
            progress: false,
            run: RunInfo {
                created: "bench".into(),
                command_line: "bench_throughput".into(),
                suite: SUITE.into(),
                program_version: env!("CARGO_PKG_VERSION").into(),
                shard: None,
            },
        };
        let (_tx, rx) = tokio::sync::watch::channel(0);
        let conn = migrate::open(&db).expect("the store");
        let start = Instant::now();
        let out = run_bench(conn, episodes, exec, opts, rx).await.expect("the run");
        let elapsed = start.elapsed().as_secs_f64();
        let calls: i64 = migrate::open_read_only(&db)
            .and_then(|c| {
                Ok(c.query_row("SELECT sum(llm_calls) FROM episodes", [], |r| {
                    r.get::<_, i64>(0)
                })?)
            })
            .expect("the call count");
        assert_eq!(out.finished, n, "every episode finished");
        let per_episode = calls as f64 / n as f64 * latency.as_secs_f64();
        let ideal = concurrency as f64 / per_episode;
        let measured = n as f64 / elapsed;
        let ratio = measured / ideal;
        println!(
            "bench_throughput: {n} episodes (vanilla agent, 11 configurations), model {}, concurrency {concurrency}, \
             {:.2} model calls per episode at {} ms = {per_episode:.2} s of model time each",
            if in_process { "in-process sleep" } else { "loopback HTTP (openai-compat)" },
            calls as f64 / n as f64,
            latency.as_millis()
        );
        println!(
            "  {elapsed:.2} s: {measured:.2} episodes/s; ideal {ideal:.2} episodes/s; {:.1}% of ideal — {}",
            ratio * 100.0,
            if ratio >= 0.95 { "PASS (>= 95%)" } else { "BELOW 95%" }
        );
        if ratio < 0.95 {
            std::process::exit(1);
        }
    });
}
