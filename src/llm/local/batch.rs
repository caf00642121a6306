//! The decoding loop every call of the embedded model goes through: one thread owns the
//! running sequences, reads new prompts a chunk at a time (starting from the longest cached
//! prefix) and advances every decoding sequence by one token per pass over the weights; a new
//! sequence joins between passes.

use super::constrain::{Next, TokenConstraint};
use super::kept::KeptCaches;
use super::model::{KvCache, Model, PROMPT_CHUNK, Segment};
use super::sampler::Sampler;
use super::tokenizer::GgufTokenizer;
use super::{Generation, TextOut, config_err};
use crate::llm::LlmError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Instant;

/// One call's answer to produce.
pub(super) struct Job {
    pub prompt: Vec<u32>,
    pub max_tokens: usize,
    /// Whether the end-of-turn token ends the answer (benchmarks decode a fixed count).
    pub stop_at_end: bool,
    pub constraint: Option<TokenConstraint>,
    pub sampler: Sampler,
    pub stops: Vec<String>,
    pub cancel: Arc<AtomicBool>,
    pub events: mpsc::Sender<Event>,
    pub submitted: Instant,
}

/// What the loop sends back to the caller of a job.
pub(super) enum Event {
    Text(String),
    Done(Result<Generation, LlmError>),
}

/// A job in progress.
struct Seq {
    job: Job,
    cache: KvCache,
    /// Prompt tokens in the cache so far (the reused ones included).
    read: usize,
    reused: usize,
    /// Logits to sample the next token from, when the last pass produced them.
    logits: Option<Vec<f32>>,
    /// The token to feed in the next pass.
    feed: [u32; 1],
    pending: bool,
    produced: usize,
    out: TextOut,
    prompt_ms: f64,
    decode_started: Option<Instant>,
    peak_batch: usize,
}

enum Step {
    Continue,
    Finish(&'static str),
    Fail(LlmError),
}

/// Runs until every sender of jobs is gone.
pub(super) fn run(
    model: Arc<Model>,
    tokenizer: Arc<GgufTokenizer>,
    kept: Arc<Mutex<KeptCaches>>,
    jobs: mpsc::Receiver<Job>,
) {
    let mut seqs: Vec<Seq> = Vec::new();
    loop {
        if seqs.is_empty() {
            match jobs.recv() {
                Ok(job) => seqs.push(admit(job, &model, &kept)),
                Err(_) => return,
            }
        }
        while let Ok(job) = jobs.try_recv() {
            seqs.push(admit(job, &model, &kept));
        }
        // Sample where the last pass left logits; finished sequences leave.
        let mut i = 0;
        while i < seqs.len() {
            let s = &mut seqs[i];
            let step = if s.job.cancel.load(Ordering::Relaxed) {
                Step::Fail(LlmError::Cancelled)
            } else if let Some(logits) = s.logits.take() {
                sample(s, &logits, &tokenizer)
            } else {
                Step::Continue
            };
            match step {
                Step::Continue => i += 1,
                Step::Finish(reason) => finish(seqs.remove(i), Ok(reason), &kept),
                Step::Fail(e) => finish(seqs.remove(i), Err(e), &kept),
            }
        }
        if seqs.is_empty() {
            continue;
        }
        // One pass: every decoding sequence's next token, and the next prompt chunk of the
        // first sequence still reading its prompt.
        let reader = seqs.iter().position(|s| s.read < s.job.prompt.len());
        let mut owners = Vec::new();
        let mut segs = Vec::new();
        for (i, s) in seqs.iter_mut().enumerate() {
            if s.pending {
                owners.push(i);
                segs.push(Segment {
                    cache: &mut s.cache,
                    tokens: &s.feed,
                    logits: true,
                });
            } else if Some(i) == reader {
                let end = (s.read + PROMPT_CHUNK).min(s.job.prompt.len());
                owners.push(i);
                segs.push(Segment {
                    cache: &mut s.cache,
                    tokens: &s.job.prompt[s.read..end],
                    logits: end == s.job.prompt.len(),
                });
            }
        }
        if segs.is_empty() {
            continue;
        }
        let batch = segs.len();
        let result = model.forward_batch(&mut segs);
        drop(segs);
        match result {
            Ok(logits) => {
                for (i, l) in owners.into_iter().zip(logits) {
                    let s = &mut seqs[i];
                    s.peak_batch = s.peak_batch.max(batch);
                    if s.pending {
                        s.pending = false;
                        s.logits = Some(l);
                    } else {
                        s.read = s.cache.len();
                        if s.read == s.job.prompt.len() {
                            s.logits = Some(l);
                            s.prompt_ms = s.job.submitted.elapsed().as_secs_f64() * 1e3;
                            s.decode_started = Some(Instant::now());
                        }
                    }
                }
            }
            Err(e) => {
                // Only a broken invariant gets here (requests are checked before they are
                // queued): the sequences of this pass fail, their caches are dropped.
                for &i in owners.iter().rev() {
                    let mut s = seqs.remove(i);
                    s.cache.truncate(0);
                    finish(s, Err(config_err(&e)), &kept);
                }
            }
        }
    }
}

/// Starts a job from the kept cache that shares most of its prompt (at least one prompt token
/// is always read, for fresh logits).
fn admit(job: Job, model: &Model, kept: &Mutex<KeptCaches>) -> Seq {
    let limit = job.prompt.len().saturating_sub(1);
    let found = kept
        .lock()
        .ok()
        .and_then(|mut k| k.take(&job.prompt, limit));
    let (cache, reused) = found.unwrap_or_else(|| (model.new_cache(), 0));
    let out = TextOut::new(job.stops.clone());
    Seq {
        job,
        cache,
        read: reused,
        reused,
        logits: None,
        feed: [0],
        pending: false,
        produced: 0,
        out,
        prompt_ms: 0.0,
        decode_started: None,
        peak_batch: 0,
    }
}

/// Picks the sequence's next token from `logits` and streams its text.
fn sample(s: &mut Seq, logits: &[f32], tokenizer: &GgufTokenizer) -> Step {
    if s.produced >= s.job.max_tokens {
        return Step::Finish("length");
    }
    let allowed = match s.job.constraint.as_mut() {
        None => None,
        Some(c) => match c.allowed_next() {
            Ok(Next::Done) => return Step::Finish("stop"),
            Ok(Next::Tokens(mask)) => Some(mask),
            Err(e) => return Step::Fail(config_err(e)),
        },
    };
    let Some(token) = s.job.sampler.sample(logits, allowed.as_ref()) else {
        return Step::Finish("stop");
    };
    s.produced += 1;
    let complete = match s.job.constraint.as_mut() {
        Some(c) => match c.accept(token) {
            Ok(done) => done,
            Err(e) => return Step::Fail(config_err(e)),
        },
        None => false,
    };
    let ends_turn = token == tokenizer.eos || Some(token) == tokenizer.end_of_turn;
    if s.job.stop_at_end && ends_turn {
        return Step::Finish("stop");
    }
    let (events, cancel) = (&s.job.events, &s.job.cancel);
    let mut send = |t: &str| {
        if events.send(Event::Text(t.to_string())).is_err() {
            // The caller is gone: nobody wants the rest.
            cancel.store(true, Ordering::Relaxed);
        }
    };
    if s.out.push(tokenizer.token_bytes(token), &mut send) || complete {
        return Step::Finish("stop");
    }
    if s.produced >= s.job.max_tokens {
        return Step::Finish("length");
    }
    s.feed = [token];
    s.pending = true;
    Step::Continue
}

/// Sends the job's result and keeps its cache for later prompts.
fn finish(s: Seq, result: Result<&'static str, LlmError>, kept: &Mutex<KeptCaches>) {
    let Seq {
        job,
        cache,
        reused,
        produced,
        out,
        prompt_ms,
        decode_started,
        peak_batch,
        ..
    } = s;
    let events = &job.events;
    let result = result.map(|finish_reason| {
        let text = out.finish(&mut |t: &str| {
            // A caller that is gone has nothing left to receive.
            let _ = events.send(Event::Text(t.to_string()));
        });
        Generation {
            text,
            finish_reason,
            prompt_tokens: job.prompt.len(),
            reused_tokens: reused,
            output_tokens: produced,
            prompt_ms,
            decode_ms: decode_started.map_or(0.0, |t| t.elapsed().as_secs_f64() * 1e3),
            peak_batch,
        }
    });
    // Kept before the answer goes out: a caller's next call finds it.
    if let Ok(mut k) = kept.lock() {
        k.put(cache);
    }
    // A caller that is gone has nothing left to receive.
    let _ = events.send(Event::Done(result));
}
