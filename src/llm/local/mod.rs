//! The `local` backend: SmolLM2-135M-Instruct run in-process from its GGUF file, with the
//! model's chat template, the caches of recent calls reused by prompts that start the same way,
//! concurrent calls decoded together, seeded sampling and schema-constrained decoding (the
//! default whenever a request carries a schema).

mod batch;
pub mod chat_template;
pub mod constrain;
pub mod fetch;
pub mod kept;
pub mod model;
pub mod quant;
pub mod sampler;
pub mod simd;
pub mod tokenizer;

pub use fetch::{FetchError, default_model_path, ensure_model};
pub use model::LoadOptions;

use super::{Llm, LlmError, Request, Response, TokenSink, Usage};
use async_trait::async_trait;
use batch::{Event, Job};
use constrain::Constrainer;
use kept::KeptCaches;
use model::Model;
use sampler::Sampler;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokenizer::GgufTokenizer;

/// The backend name in errors and specs.
const BACKEND: &str = "local";
/// Answer length when a request sets none.
pub const DEFAULT_MAX_TOKENS: u32 = 768;

/// Positions of keys and values kept from finished calls for later prompts, by default
/// (about 23 KB each: 190 MB, four prompts of 2,000 tokens).
pub const DEFAULT_KEPT_POSITIONS: usize = 8_192;

/// How often a waiting caller looks at its cancel flag.
const CANCEL_POLL: Duration = Duration::from_millis(10);

/// The embedded model, loaded once and shared by every call; concurrent calls are decoded
/// together by one thread (see `batch.rs`).
#[derive(Clone)]
pub struct LocalLlm {
    engine: Arc<Engine>,
}

struct Engine {
    path: PathBuf,
    model: Arc<Model>,
    tokenizer: Arc<GgufTokenizer>,
    constrainer: Constrainer,
    /// Where jobs go to the decoding thread; it stops when this is dropped.
    jobs: mpsc::Sender<Job>,
    kept: Arc<Mutex<KeptCaches>>,
}

impl std::fmt::Debug for LocalLlm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LocalLlm")
            .field("path", &self.engine.path)
            .finish()
    }
}

/// One finished generation with its timings, for the backend and the speed benchmark.
#[derive(Clone, Debug, PartialEq)]
pub struct Generation {
    pub text: String,
    /// `stop` (end of turn, a stop string or a complete structured answer) or `length`.
    pub finish_reason: &'static str,
    pub prompt_tokens: usize,
    /// Prompt tokens whose keys and values were already cached from an earlier call.
    pub reused_tokens: usize,
    pub output_tokens: usize,
    /// From the call to the first token's logits (waiting for the decoding thread included).
    pub prompt_ms: f64,
    pub decode_ms: f64,
    /// The most sequences that went through one pass with this one.
    pub peak_batch: usize,
}

/// A generation over token ids, for benchmarks: greedy, `max_tokens` long unless `stop_at_end`
/// and the model ends its turn.
#[derive(Clone, Debug)]
pub struct IdsRequest {
    pub prompt: Vec<u32>,
    pub max_tokens: usize,
    pub stop_at_end: bool,
}

fn config_err(e: impl std::fmt::Display) -> LlmError {
    LlmError::Config(format!("local model: {e}"))
}

impl LocalLlm {
    /// Loads a GGUF file with the default (fastest) weight layout.
    pub fn load(path: &Path) -> Result<Self, LlmError> {
        Self::load_with(path, LoadOptions::default())
    }

    /// Loads a GGUF file and starts its decoding thread, keeping `DEFAULT_KEPT_POSITIONS`.
    pub fn load_with(path: &Path, opts: LoadOptions) -> Result<Self, LlmError> {
        Self::load_keeping(path, opts, DEFAULT_KEPT_POSITIONS)
    }

    /// As [`LocalLlm::load_with`], keeping at most `kept_positions` positions of finished
    /// calls for later prompts (0 keeps none: every call reads its whole prompt).
    pub fn load_keeping(
        path: &Path,
        opts: LoadOptions,
        kept_positions: usize,
    ) -> Result<Self, LlmError> {
        let open_err = |e: &dyn std::fmt::Display| {
            LlmError::Config(format!(
                "cannot read the model file {}: {e}",
                path.display()
            ))
        };
        let file = std::fs::File::open(path).map_err(|e| open_err(&e))?;
        let mut reader = std::io::BufReader::new(file);
        let content = candle_core::quantized::gguf_file::Content::read(&mut reader)
            .map_err(|e| open_err(&model::ModelError::from(e)))?;
        let tokenizer = GgufTokenizer::from_gguf(&content).map_err(config_err)?;
        let model = Model::load(&content, &mut reader, opts).map_err(|e| open_err(&e))?;
        let constrainer = Constrainer::new(&tokenizer).map_err(config_err)?;
        let (model, tokenizer) = (Arc::new(model), Arc::new(tokenizer));
        let kept = Arc::new(Mutex::new(KeptCaches::new(kept_positions)));
        let (jobs, queue) = mpsc::channel();
        let (m, t, k) = (model.clone(), tokenizer.clone(), kept.clone());
        std::thread::Builder::new()
            .name("local-model-decode".into())
            .spawn(move || batch::run(m, t, k, queue))
            .map_err(|e| config_err(format!("cannot start the decoding thread: {e}")))?;
        Ok(LocalLlm {
            engine: Arc::new(Engine {
                path: path.to_path_buf(),
                model,
                tokenizer,
                constrainer,
                jobs,
                kept,
            }),
        })
    }

    /// Forgets the kept keys and values (the next call reads its whole prompt).
    pub fn clear_cache(&self) {
        if let Ok(mut k) = self.engine.kept.lock() {
            k.clear();
        }
    }

    /// Positions of keys and values kept from finished calls.
    pub fn kept_positions(&self) -> usize {
        self.engine.kept.lock().map_or(0, |k| k.positions())
    }

    pub fn tokenizer(&self) -> &GgufTokenizer {
        &self.engine.tokenizer
    }

    pub fn path(&self) -> &Path {
        &self.engine.path
    }

    /// The next-token logits after `tokens`, read from an empty cache (the shared prompt cache
    /// is left alone): for tests and for looking at what the model would say.
    pub fn logits(&self, tokens: &[u32]) -> Result<Vec<f32>, LlmError> {
        let model = &self.engine.model;
        let mut cache = model.new_cache();
        model
            .read_prompt(tokens, &mut cache)
            .map(|(logits, _)| logits)
            .map_err(config_err)
    }

    /// The most tokens a prompt and its answer may take together.
    pub fn context_window(&self) -> usize {
        self.engine.model.max_context()
    }

    /// Threads the model's products run on.
    pub fn threads(&self) -> usize {
        self.engine.model.threads()
    }

    /// Runs one request to the end on the calling thread. `on_text` receives the answer as it
    /// grows; `cancel` is checked between tokens.
    pub fn generate(
        &self,
        request: &Request,
        on_text: &mut dyn FnMut(&str),
        cancel: &AtomicBool,
    ) -> Result<Generation, LlmError> {
        self.engine.generate(request, on_text, cancel)
    }

    /// Runs a generation over token ids (greedy) to the end on the calling thread.
    pub fn generate_ids(&self, request: &IdsRequest) -> Result<Generation, LlmError> {
        let e = &self.engine;
        e.check_window(request.prompt.len())?;
        let max_tokens = request
            .max_tokens
            .min(e.model.max_context() - request.prompt.len());
        let job = |events, cancel| Job {
            prompt: request.prompt.clone(),
            max_tokens,
            stop_at_end: request.stop_at_end,
            constraint: None,
            sampler: Sampler::new(None, 0),
            stops: Vec::new(),
            cancel,
            events,
            submitted: Instant::now(),
        };
        e.run(job, &mut |_| {}, &AtomicBool::new(false))
    }
}

impl Engine {
    fn check_window(&self, prompt: usize) -> Result<(), LlmError> {
        let window = self.model.max_context();
        if prompt == 0 || prompt + 1 >= window {
            return Err(LlmError::ContextTooLong {
                backend: BACKEND.into(),
                detail: format!("{prompt} prompt tokens, window {window}"),
            });
        }
        Ok(())
    }

    fn generate(
        &self,
        request: &Request,
        on_text: &mut dyn FnMut(&str),
        cancel: &AtomicBool,
    ) -> Result<Generation, LlmError> {
        let prompt_text = chat_template::render(&request.messages);
        let prompt = self.tokenizer.encode(&prompt_text).map_err(config_err)?;
        self.check_window(prompt.len())?;
        let max_tokens = (request.max_tokens.unwrap_or(DEFAULT_MAX_TOKENS) as usize)
            .min(self.model.max_context() - prompt.len());
        let constraint = match &request.schema {
            Some(schema) => Some(self.constrainer.start(schema).map_err(config_err)?),
            None => None,
        };
        let seed = request.seed.unwrap_or_else(clock_seed);
        let sampler = Sampler::new(request.temperature, seed);
        let job = |events, cancel| Job {
            prompt,
            max_tokens,
            stop_at_end: true,
            constraint,
            sampler,
            stops: request.stop.clone(),
            cancel,
            events,
            submitted: Instant::now(),
        };
        self.run(job, on_text, cancel)
    }

    /// Queues a job for the decoding thread and relays its text until it is done; `cancel`
    /// is passed on while waiting.
    fn run(
        &self,
        job: impl FnOnce(mpsc::Sender<Event>, Arc<AtomicBool>) -> Job,
        on_text: &mut dyn FnMut(&str),
        cancel: &AtomicBool,
    ) -> Result<Generation, LlmError> {
        if cancel.load(Ordering::Relaxed) {
            return Err(LlmError::Cancelled);
        }
        let stopped = || config_err("the decoding thread has stopped");
        let (events, answers) = mpsc::channel();
        let flag = Arc::new(AtomicBool::new(false));
        self.jobs
            .send(job(events, flag.clone()))
            .map_err(|_| stopped())?;
        loop {
            match answers.recv_timeout(CANCEL_POLL) {
                Ok(Event::Text(t)) => on_text(&t),
                Ok(Event::Done(result)) => return result,
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return Err(stopped()),
            }
            if cancel.load(Ordering::Relaxed) {
                flag.store(true, Ordering::Relaxed);
            }
        }
    }
}

/// A seed for requests that give none: different on every call.
fn clock_seed() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// The answer's text as bytes arrive: emits whole UTF-8 characters, holds back anything that
/// could be the start of a stop string, and cuts the text at the first stop string.
struct TextOut {
    bytes: Vec<u8>,
    emitted: usize,
    stops: Vec<String>,
    hold: usize,
}

impl TextOut {
    fn new(stops: Vec<String>) -> Self {
        let hold = stops.iter().map(|s| s.len()).max().unwrap_or(1).max(1) - 1;
        TextOut {
            bytes: Vec::new(),
            emitted: 0,
            stops,
            hold,
        }
    }

    /// Adds a token's bytes; true when a stop string has appeared (the text is cut before it).
    fn push(&mut self, b: &[u8], on_text: &mut dyn FnMut(&str)) -> bool {
        self.bytes.extend_from_slice(b);
        let hit = self
            .stops
            .iter()
            .filter(|s| !s.is_empty())
            .filter_map(|s| find(&self.bytes, s.as_bytes()))
            .min();
        if let Some(at) = hit {
            self.bytes.truncate(at);
            return true;
        }
        let limit = self.bytes.len().saturating_sub(self.hold);
        self.emit_to(limit, on_text);
        false
    }

    fn emit_to(&mut self, limit: usize, on_text: &mut dyn FnMut(&str)) {
        if limit <= self.emitted {
            return;
        }
        let valid = match std::str::from_utf8(&self.bytes[self.emitted..limit]) {
            Ok(s) => s.len(),
            Err(e) => e.valid_up_to(),
        };
        if valid > 0 {
            let end = self.emitted + valid;
            on_text(&String::from_utf8_lossy(&self.bytes[self.emitted..end]));
            self.emitted = end;
        }
    }

    fn finish(mut self, on_text: &mut dyn FnMut(&str)) -> String {
        if self.emitted < self.bytes.len() {
            on_text(&String::from_utf8_lossy(&self.bytes[self.emitted..]));
        }
        self.emitted = self.bytes.len();
        String::from_utf8_lossy(&self.bytes).into_owned()
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// Sets the flag when the call's future is dropped, so the blocking loop stops at the next
/// token.
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

#[async_trait]
impl Llm for LocalLlm {
    fn name(&self) -> String {
        BACKEND.to_string()
    }

    async fn complete(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError> {
        let cancel = Arc::new(AtomicBool::new(false));
        let _guard = CancelOnDrop(cancel.clone());
        let engine = self.engine.clone();
        let request = request.clone();
        let sink = sink.cloned();
        let started = Instant::now();
        let job = tokio::task::spawn_blocking(move || {
            let mut on_text = |s: &str| {
                if let Some(tx) = &sink
                    && tx.send(s.to_string()).is_err()
                {
                    // The receiver is gone: nobody wants the rest.
                    cancel.store(true, Ordering::Relaxed);
                }
            };
            engine.generate(&request, &mut on_text, &cancel)
        });
        let g = job
            .await
            .map_err(|e| config_err(format!("the generation thread failed: {e}")))??;
        Ok(Response {
            text: g.text,
            usage: Usage {
                tokens_in: g.prompt_tokens as u64,
                tokens_out: g.output_tokens as u64,
                estimated: false,
            },
            finish_reason: Some(g.finish_reason.to_string()),
            latency_ms: started.elapsed().as_millis() as u64,
            cached: false,
            retries: 0,
            cost_usd: None,
            warnings: Vec::new(),
        })
    }
}

/// The embedded model at its default path, loaded once per process and shared (loading reads
/// about 100 MB; every backend built from `local` uses the same weights). A missing model is
/// fetched as `infoseeker model fetch` would (quietly: the playground owns the terminal).
pub fn shared() -> Result<LocalLlm, LlmError> {
    use std::sync::{Mutex, OnceLock};
    static LOADED: OnceLock<Mutex<Option<LocalLlm>>> = OnceLock::new();
    let slot = LOADED.get_or_init(|| Mutex::new(None));
    let mut guard = slot
        .lock()
        .map_err(|_| LlmError::Config("the embedded model's loader failed earlier".to_string()))?;
    if let Some(m) = guard.as_ref() {
        return Ok(m.clone());
    }
    let path =
        ensure_model(None, &mut |_: &str| {}).map_err(|e| LlmError::Config(e.to_string()))?;
    let model = LocalLlm::load(&path)?;
    *guard = Some(model.clone());
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(stops: &[&str], pieces: &[&[u8]]) -> (String, Vec<String>, bool) {
        let stops: Vec<String> = stops.iter().map(|s| s.to_string()).collect();
        let mut out = TextOut::new(stops);
        let mut seen = Vec::new();
        let mut stopped = false;
        for p in pieces {
            if out.push(p, &mut |s| seen.push(s.to_string())) {
                stopped = true;
                break;
            }
        }
        let text = out.finish(&mut |s| seen.push(s.to_string()));
        (text, seen, stopped)
    }

    #[test]
    fn streams_whole_characters() {
        let e = "é".as_bytes();
        let (text, seen, stopped) = run(&[], &[b"a", &e[..1], &e[1..], b"b"]);
        assert_eq!(text, "aéb");
        assert_eq!(seen, ["a", "é", "b"]);
        assert!(!stopped);
    }

    #[test]
    fn cuts_at_a_stop_string_never_streamed() {
        let (text, seen, stopped) = run(&["END"], &[b"go ", b"E", b"ND more"]);
        assert_eq!(text, "go ");
        assert_eq!(seen.concat(), "go ");
        assert!(stopped);
    }
}
