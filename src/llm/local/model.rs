//! SmolLM2's transformer (the llama architecture) on the GGUF's own quantised weights: Q4_1
//! and Q8_0 matrices multiplied by 8-bit activations (AVX2 where the CPU has it), rows shared
//! out over a small thread pool, and a KV cache that keeps the longest shared prefix.
//!
//! Every output value is one block dot product over one token's activations, so a token's
//! logits do not depend on how many tokens were read with it, nor on the number of threads.

use super::quant::f16;
use super::quant::{Kind, QActs, QMatrix, QuantError};
use super::simd::{attend_span, dot_row, dot_rows};
use candle_core::quantized::gguf_file::Content;
use candle_core::quantized::{GgmlDType, QTensor};
use candle_core::{Device, Tensor};
use rayon::prelude::*;
use std::io::{Read, Seek};

/// Why the model cannot be loaded or run.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{0}")]
    File(String),
    #[error("metadata `{0}` is missing or has the wrong type")]
    Metadata(String),
    #[error("architecture `{0}` is not supported (llama only)")]
    Architecture(String),
    #[error("tensor `{name}`: {source}")]
    Tensor { name: String, source: QuantError },
    #[error("tensor `{name}` has shape {got:?}, expected {want:?}")]
    Shape {
        name: String,
        got: Vec<usize>,
        want: Vec<usize>,
    },
    #[error("{need} tokens do not fit the context of {max}")]
    Context { need: usize, max: usize },
    #[error("a forward pass needs at least one token")]
    NoTokens,
    #[error("token {0} is outside the vocabulary")]
    Token(u32),
    #[error("cannot start the model's threads: {0}")]
    Threads(String),
}

type Result<T> = std::result::Result<T, ModelError>;

impl From<candle_core::Error> for ModelError {
    /// The GGUF reader's message without the backtrace candle attaches when `RUST_BACKTRACE`
    /// is set: a bad file is the user's error to read, not a crash.
    fn from(e: candle_core::Error) -> Self {
        let mut e = &e;
        while let candle_core::Error::WithBacktrace { inner, .. } = e {
            e = inner;
        }
        ModelError::File(e.to_string())
    }
}

/// Choices made when loading the weights.
#[derive(Clone, Copy, Debug)]
pub struct LoadOptions {
    /// Positions the KV cache may hold (prompt plus answer), at most the model's own context
    /// (8,192 for SmolLM2; the cache grows only as far as it is used).
    pub max_context: usize,
    /// Threads for matrix products and attention; 0 means one per core.
    pub threads: usize,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            max_context: usize::MAX,
            threads: 0,
        }
    }
}

/// The hyper-parameters read from the GGUF's `llama.*` metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    pub n_layer: usize,
    pub n_embd: usize,
    pub n_head: usize,
    pub n_kv_head: usize,
    pub head_dim: usize,
    pub n_ff: usize,
    pub rms_eps: f32,
    pub rope_base: f32,
    pub context_length: usize,
    pub vocab_size: usize,
}

impl Config {
    fn from_gguf(ct: &Content) -> Result<Self> {
        let get = |k: &str| {
            ct.metadata
                .get(k)
                .ok_or_else(|| ModelError::Metadata(k.into()))
        };
        let arch = get("general.architecture")?
            .to_string()
            .map_err(|_| ModelError::Metadata("general.architecture".into()))?
            .clone();
        if arch != "llama" {
            return Err(ModelError::Architecture(arch));
        }
        let u = |k: &str| -> Result<usize> {
            Ok(get(k)?
                .to_u32()
                .map_err(|_| ModelError::Metadata(k.into()))? as usize)
        };
        let n_embd = u("llama.embedding_length")?;
        let n_head = u("llama.attention.head_count")?.max(1);
        let tokens = get("tokenizer.ggml.tokens")?
            .to_vec()
            .map_err(|_| ModelError::Metadata("tokenizer.ggml.tokens".into()))?
            .len();
        let config = Config {
            n_layer: u("llama.block_count")?,
            n_embd,
            n_head,
            n_kv_head: u("llama.attention.head_count_kv")?.max(1),
            head_dim: n_embd / n_head,
            n_ff: u("llama.feed_forward_length")?,
            rms_eps: get("llama.attention.layer_norm_rms_epsilon")?
                .to_f32()
                .map_err(|_| {
                    ModelError::Metadata("llama.attention.layer_norm_rms_epsilon".into())
                })?,
            rope_base: get("llama.rope.freq_base")
                .and_then(|v| {
                    v.to_f32()
                        .map_err(|_| ModelError::Metadata("llama.rope.freq_base".into()))
                })
                .unwrap_or(10_000.0),
            context_length: u("llama.context_length").unwrap_or(2048),
            vocab_size: tokens,
        };
        if !config.n_head.is_multiple_of(config.n_kv_head) || !config.head_dim.is_multiple_of(2) {
            return Err(ModelError::Metadata("llama.attention.head_count_kv".into()));
        }
        Ok(config)
    }
}

struct Layer {
    attn_norm: Vec<f32>,
    /// q, k and v stacked: one product instead of three.
    qkv: QMatrix,
    out: QMatrix,
    ffn_norm: Vec<f32>,
    /// gate and up stacked.
    gate_up: QMatrix,
    down: QMatrix,
}

/// Prompts are read in chunks of at most this many tokens; it bounds the scratch memory of
/// one pass.
pub const PROMPT_CHUNK: usize = 64;

/// Attention reads the cache in spans of this many positions (fixed positions `0..SPAN`,
/// `SPAN..2 SPAN`, …), each span one task of the pool; the spans' partial softmax sums are
/// combined in order, so the split depends on positions only, never on the thread count.
pub const SPAN: usize = 256;

/// Keys and values of one sequence, as f16: per layer and key head one contiguous run
/// `[position][head_dim]`, so attention streams each head's keys.
#[derive(Clone)]
pub struct KvCache {
    /// Indexed `layer * n_kv_head + head`.
    k: Vec<Vec<f16>>,
    v: Vec<Vec<f16>>,
    head_dim: usize,
    /// The tokens whose keys and values are stored, in order.
    tokens: Vec<u32>,
}

impl KvCache {
    /// An empty cache for `heads` (layers × key heads) runs of `head_dim` values.
    pub fn new(heads: usize, head_dim: usize) -> Self {
        KvCache {
            k: vec![Vec::new(); heads],
            v: vec![Vec::new(); heads],
            head_dim,
            tokens: Vec::new(),
        }
    }

    /// Appends tokens with zero keys and values (for tests of what holds caches).
    #[cfg(test)]
    pub(crate) fn push_for_tests(&mut self, tokens: &[u32]) {
        self.tokens.extend_from_slice(tokens);
        for kv in self.k.iter_mut().chain(self.v.iter_mut()) {
            kv.resize(self.tokens.len() * self.head_dim, f16::ZERO);
        }
    }

    /// How many leading tokens of `prompt` are already in the cache (any position: a token's
    /// keys and values do not depend on how the tokens before it were read).
    pub fn shared_prefix(&self, prompt: &[u32]) -> usize {
        self.tokens
            .iter()
            .zip(prompt)
            .take_while(|(a, b)| a == b)
            .count()
    }

    /// Forgets every position from `len` on.
    pub fn truncate(&mut self, len: usize) {
        let len = len.min(self.tokens.len());
        self.tokens.truncate(len);
        for kv in self.k.iter_mut().chain(self.v.iter_mut()) {
            kv.truncate(len * self.head_dim);
        }
    }

    /// A copy of the first `len` positions.
    pub fn prefix(&self, len: usize) -> KvCache {
        let len = len.min(self.tokens.len());
        let cut = |runs: &[Vec<f16>]| -> Vec<Vec<f16>> {
            runs.iter()
                .map(|r| r[..len * self.head_dim].to_vec())
                .collect()
        };
        KvCache {
            k: cut(&self.k),
            v: cut(&self.v),
            head_dim: self.head_dim,
            tokens: self.tokens[..len].to_vec(),
        }
    }

    /// The tokens held.
    pub fn tokens(&self) -> &[u32] {
        &self.tokens
    }

    pub fn len(&self) -> usize {
        self.tokens.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tokens.is_empty()
    }

    /// Bytes of keys and values one position takes.
    pub fn bytes_per_position(&self) -> usize {
        2 * self.k.len() * self.head_dim * std::mem::size_of::<f16>()
    }
}

/// Tokens to feed after a cache's content in one pass; `logits` asks for the next-token logits
/// after the last of them (a prompt chunk that is not the last needs none).
pub struct Segment<'a> {
    pub cache: &'a mut KvCache,
    pub tokens: &'a [u32],
    pub logits: bool,
}

/// The loaded network.
pub struct Model {
    pub config: Config,
    embed: QMatrix,
    /// The output head; `None` when it is the embedding matrix (tied, as in SmolLM2).
    output: Option<QMatrix>,
    layers: Vec<Layer>,
    norm: Vec<f32>,
    /// Rotary tables `[position][head_dim / 2]`.
    cos: Vec<f32>,
    sin: Vec<f32>,
    max_context: usize,
    pool: rayon::ThreadPool,
}

/// A tensor's values as f32 (norm weights).
fn floats(t: &QTensor) -> Result<Vec<f32>> {
    Ok(t.dequantize(&Device::Cpu)?
        .flatten_all()?
        .to_vec1::<f32>()?)
}

/// A weight matrix `[rows, cols]` in a form the kernels take: Q4_1 and Q8_0 as stored, any
/// other type re-encoded to Q8_0.
fn matrix(t: QTensor, name: &str, rows: usize, cols: usize) -> Result<QMatrix> {
    let dims = t.shape().dims().to_vec();
    if dims != [rows, cols] {
        return Err(ModelError::Shape {
            name: name.into(),
            got: dims,
            want: vec![rows, cols],
        });
    }
    let (kind, t) = match t.dtype() {
        GgmlDType::Q4_1 => (Kind::Q4_1, t),
        GgmlDType::Q8_0 => (Kind::Q8_0, t),
        _ => {
            let f: Tensor = t.dequantize(&Device::Cpu)?;
            (Kind::Q8_0, QTensor::quantize(&f, GgmlDType::Q8_0)?)
        }
    };
    let bytes = t.data()?;
    QMatrix::from_file_bytes(kind, rows, cols, &bytes).map_err(|source| ModelError::Tensor {
        name: name.into(),
        source,
    })
}

impl Model {
    /// Reads the weights of a parsed GGUF.
    pub fn load<R: Read + Seek>(ct: &Content, reader: &mut R, opts: LoadOptions) -> Result<Self> {
        let dev = Device::Cpu;
        let c = Config::from_gguf(ct)?;
        let mut t = |name: &str| ct.tensor(reader, name, &dev);
        let (e, hd) = (c.n_embd, c.head_dim);
        let kv = c.n_kv_head * hd;
        let embed = matrix(t("token_embd.weight")?, "token_embd", c.vocab_size, e)?;
        let norm = floats(&t("output_norm.weight")?)?;
        let output = match t("output.weight") {
            Ok(w) => Some(matrix(w, "output", c.vocab_size, e)?),
            // Tied embeddings: the output head is the embedding matrix.
            Err(_) => None,
        };
        let mut layers = Vec::with_capacity(c.n_layer);
        for i in 0..c.n_layer {
            let name = |s: &str| format!("blk.{i}.{s}.weight");
            let mut w = |s: &str, rows: usize, cols: usize| {
                let n = name(s);
                matrix(t(&n)?, &n, rows, cols)
            };
            let stacked = |parts: Vec<QMatrix>, s: &str| {
                QMatrix::stack(parts).map_err(|source| ModelError::Tensor {
                    name: name(s),
                    source,
                })
            };
            let qkv = vec![
                w("attn_q", c.n_head * hd, e)?,
                w("attn_k", kv, e)?,
                w("attn_v", kv, e)?,
            ];
            let gate_up = vec![w("ffn_gate", c.n_ff, e)?, w("ffn_up", c.n_ff, e)?];
            let out = w("attn_output", e, c.n_head * hd)?;
            let down = w("ffn_down", e, c.n_ff)?;
            layers.push(Layer {
                attn_norm: floats(&t(&name("attn_norm"))?)?,
                qkv: stacked(qkv, "attn_qkv")?,
                out,
                ffn_norm: floats(&t(&name("ffn_norm"))?)?,
                gate_up: stacked(gate_up, "ffn_gate_up")?,
                down,
            });
        }
        let max_context = opts.max_context.min(c.context_length).max(16);
        let (cos, sin) = rope_tables(hd, c.rope_base, max_context);
        let threads = match opts.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("local-model-{i}"))
            .build()
            .map_err(|e| ModelError::Threads(e.to_string()))?;
        Ok(Model {
            config: c,
            embed,
            output,
            layers,
            norm,
            cos,
            sin,
            max_context,
            pool,
        })
    }

    /// Positions a cache holds.
    pub fn max_context(&self) -> usize {
        self.max_context
    }

    /// Threads the products run on.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// An empty cache.
    pub fn new_cache(&self) -> KvCache {
        let c = &self.config;
        KvCache::new(c.n_layer * c.n_kv_head, c.head_dim)
    }

    /// Reads a whole prompt, reusing the cached positions it starts with; returns the logits
    /// for the next token and how many prompt tokens came from the cache.
    pub fn read_prompt(&self, prompt: &[u32], cache: &mut KvCache) -> Result<(Vec<f32>, usize)> {
        if prompt.is_empty() {
            return Err(ModelError::NoTokens);
        }
        // At least one token is read, for fresh logits.
        let reused = cache.shared_prefix(prompt).min(prompt.len() - 1);
        cache.truncate(reused);
        let mut logits = Vec::new();
        let chunks = prompt[reused..].chunks(PROMPT_CHUNK);
        let last = chunks.len() - 1;
        for (i, chunk) in chunks.enumerate() {
            let mut seg = [Segment {
                cache: &mut *cache,
                tokens: chunk,
                logits: i == last,
            }];
            match self.forward_batch(&mut seg) {
                Ok(mut out) => logits = out.pop().unwrap_or_default(),
                Err(e) => {
                    cache.truncate(0);
                    return Err(e);
                }
            }
        }
        Ok((logits, reused))
    }

    /// Feeds `tokens` after the cache's content; returns the logits for the next token.
    pub fn forward(&self, tokens: &[u32], cache: &mut KvCache) -> Result<Vec<f32>> {
        let mut seg = [Segment {
            cache,
            tokens,
            logits: true,
        }];
        Ok(self.forward_batch(&mut seg)?.pop().unwrap_or_default())
    }

    /// Feeds each segment's tokens after its own cache, all in one pass over the weights;
    /// returns, per segment in order, the next-token logits (empty where none were asked for).
    /// Every value is computed as if the segment were alone.
    pub fn forward_batch(&self, segs: &mut [Segment<'_>]) -> Result<Vec<Vec<f32>>> {
        for s in segs.iter() {
            let (pos, t) = (s.cache.len(), s.tokens.len());
            if t == 0 {
                return Err(ModelError::NoTokens);
            }
            if pos + t > self.max_context {
                return Err(ModelError::Context {
                    need: pos + t,
                    max: self.max_context,
                });
            }
            if let Some(&bad) = s.tokens.iter().find(|&&id| id as usize >= self.embed.rows) {
                return Err(ModelError::Token(bad));
            }
        }
        if segs.is_empty() {
            return Err(ModelError::NoTokens);
        }
        let logits = self.pool.install(|| self.pass(segs));
        for s in segs.iter_mut() {
            s.cache.tokens.extend_from_slice(s.tokens);
        }
        Ok(logits)
    }

    /// One pass over every segment's tokens; appends their keys and values to the caches.
    fn pass(&self, segs: &mut [Segment<'_>]) -> Vec<Vec<f32>> {
        let c = &self.config;
        let (e, hd) = (c.n_embd, c.head_dim);
        let (nh, nkv) = (c.n_head, c.n_kv_head);
        let (qw, kvw) = (nh * hd, nkv * hd);
        // Per row: its segment and position.
        let rows: Vec<(usize, usize)> = segs
            .iter()
            .enumerate()
            .flat_map(|(si, s)| {
                let pos = s.cache.len();
                (0..s.tokens.len()).map(move |j| (si, pos + j))
            })
            .collect();
        let t = rows.len();
        let mut x = vec![0f32; t * e];
        let ids = segs.iter().flat_map(|s| s.tokens.iter());
        for (row, &id) in x.chunks_exact_mut(e).zip(ids) {
            self.embed.dequantize_row(id as usize, row);
        }
        let mut h = vec![0f32; t * e];
        let mut acts = QActs::default();
        let mut qkv = Vec::new();
        let mut y = vec![0f32; t * qw];
        let mut proj = Vec::new();
        let mut ff = vec![0f32; t * c.n_ff];
        for (li, layer) in self.layers.iter().enumerate() {
            rms_norm(&x, &layer.attn_norm, c.rms_eps, &mut h);
            acts.quantize(&h, t, e);
            matmul(&layer.qkv, &acts, &mut qkv);
            for (row, &(si, p)) in qkv.chunks_exact_mut(qw + 2 * kvw).zip(&rows) {
                let (cos, sin) = self.rope_at(p);
                let (q, kv) = row.split_at_mut(qw);
                q.chunks_exact_mut(hd).for_each(|v| rope(v, cos, sin));
                let (k, v) = kv.split_at_mut(kvw);
                k.chunks_exact_mut(hd).for_each(|v| rope(v, cos, sin));
                let cache = &mut *segs[si].cache;
                for g in 0..nkv {
                    let at = li * nkv + g;
                    let (kg, vg) = (&k[g * hd..(g + 1) * hd], &v[g * hd..(g + 1) * hd]);
                    cache.k[at].extend(kg.iter().map(|&f| f16::from_f32(f)));
                    cache.v[at].extend(vg.iter().map(|&f| f16::from_f32(f)));
                }
            }
            let caches: Vec<&KvCache> = segs.iter().map(|s| &*s.cache).collect();
            attention(&qkv, &caches, &rows, li, c, &mut y);
            acts.quantize(&y, t, qw);
            matmul(&layer.out, &acts, &mut proj);
            add(&mut x, &proj);
            rms_norm(&x, &layer.ffn_norm, c.rms_eps, &mut h);
            acts.quantize(&h, t, e);
            matmul(&layer.gate_up, &acts, &mut proj);
            for (gu, out) in proj
                .chunks_exact(2 * c.n_ff)
                .zip(ff.chunks_exact_mut(c.n_ff))
            {
                let (g, u) = gu.split_at(c.n_ff);
                for ((o, &g), &u) in out.iter_mut().zip(g).zip(u) {
                    *o = g / (1.0 + (-g).exp()) * u;
                }
            }
            acts.quantize(&ff, t, c.n_ff);
            matmul(&layer.down, &acts, &mut proj);
            add(&mut x, &proj);
        }
        // The last row of each segment that asks for logits, all through the head at once.
        let mut wanted = Vec::new();
        let mut end = 0;
        for (si, s) in segs.iter().enumerate() {
            end += s.tokens.len();
            if s.logits {
                wanted.push((si, end - 1));
            }
        }
        let mut out = vec![Vec::new(); segs.len()];
        if wanted.is_empty() {
            return out;
        }
        let mut last = vec![0f32; wanted.len() * e];
        for (o, &(_, r)) in last.chunks_exact_mut(e).zip(&wanted) {
            rms_norm(&x[r * e..(r + 1) * e], &self.norm, c.rms_eps, o);
        }
        acts.quantize(&last, wanted.len(), e);
        let mut logits = Vec::new();
        let head = self.output.as_ref().unwrap_or(&self.embed);
        matmul(head, &acts, &mut logits);
        for (row, &(si, _)) in logits.chunks_exact(head.rows).zip(&wanted) {
            out[si] = row.to_vec();
        }
        out
    }

    fn rope_at(&self, p: usize) -> (&[f32], &[f32]) {
        let half = self.config.head_dim / 2;
        (
            &self.cos[p * half..(p + 1) * half],
            &self.sin[p * half..(p + 1) * half],
        )
    }
}

/// Rows of output handled by one task of the pool, at least.
const MIN_ROWS_PER_TASK: usize = 16;

/// `out[t][rows] = a[t] · w[rows]`: the weight rows are shared out over the pool, and each
/// task multiplies its rows with every activation row while they are in cache.
fn matmul(w: &QMatrix, a: &QActs, out: &mut Vec<f32>) {
    debug_assert_eq!(w.cols, a.cols);
    let (rows, t) = (w.rows, a.rows);
    let per_task = rows
        .div_ceil(rayon::current_num_threads() * 4)
        .max(MIN_ROWS_PER_TASK);
    out.clear();
    out.resize(rows * t, 0.0);
    if t == 1 {
        out.par_chunks_mut(per_task)
            .enumerate()
            .for_each(|(task, o)| {
                for (i, y) in o.iter_mut().enumerate() {
                    *y = dot_row(w, task * per_task + i, a, 0);
                }
            });
        return;
    }
    let mut by_row = vec![0f32; rows * t];
    by_row
        .par_chunks_mut(per_task * t)
        .enumerate()
        .for_each(|(task, o)| {
            for (i, ys) in o.chunks_exact_mut(t).enumerate() {
                dot_rows(w, task * per_task + i, a, ys);
            }
        });
    for (r, ys) in by_row.chunks_exact(t).enumerate() {
        for (j, &y) in ys.iter().enumerate() {
            out[j * rows + r] = y;
        }
    }
}

/// Causal grouped-query attention of every row's queries (in `qkv`, row `r` at position
/// `rows[r].1` of segment `rows[r].0`) over its own cache's keys and values of positions
/// `0..=` its own, in layer `li`. One task per (row, key head, span of positions); the spans'
/// partial sums are combined in order of position.
fn attention(
    qkv: &[f32],
    caches: &[&KvCache],
    rows: &[(usize, usize)],
    li: usize,
    c: &Config,
    y: &mut [f32],
) {
    let (nh, nkv, hd) = (c.n_head, c.n_kv_head, c.head_dim);
    let row_width = nh * hd + 2 * nkv * hd;
    let rep = nh / nkv;
    let scale = 1.0 / (hd as f32).sqrt();
    // (row, key head, first position, positions)
    let mut tasks = Vec::new();
    for (r, &(_, p)) in rows.iter().enumerate() {
        for g in 0..nkv {
            for from in (0..=p).step_by(SPAN) {
                tasks.push((r, g, from, SPAN.min(p + 1 - from)));
            }
        }
    }
    let part = rep * (hd + 2);
    let mut parts = vec![0f32; tasks.len() * part];
    parts
        .par_chunks_mut(part)
        .zip(tasks.par_iter())
        .for_each_init(
            Vec::new,
            |scores: &mut Vec<f32>, (out, &(r, g, from, n))| {
                let cache = caches[rows[r].0];
                let qs = &qkv[r * row_width + g * rep * hd..][..rep * hd];
                let at = li * nkv + g;
                let keys = &cache.k[at][from * hd..(from + n) * hd];
                let values = &cache.v[at][from * hd..(from + n) * hd];
                attend_span((qs, hd), (keys, values), scale, scores, out);
            },
        );
    // Combine each (row, key head)'s spans: rescale to the largest maximum, sum, normalise.
    let mut i = 0;
    while i < tasks.len() {
        let (r, g, _, _) = tasks[i];
        let mut j = i;
        while j < tasks.len() && tasks[j].0 == r && tasks[j].1 == g {
            j += 1;
        }
        let out = &mut y[r * nh * hd + g * rep * hd..][..rep * hd];
        for (h, o) in out.chunks_exact_mut(hd).enumerate() {
            let span = |k: usize| &parts[k * part + h * (hd + 2)..][..hd + 2];
            let max = (i..j).map(|k| span(k)[0]).fold(f32::NEG_INFINITY, f32::max);
            o.fill(0.0);
            let mut total = 0.0;
            for k in i..j {
                let s = span(k);
                let w = (s[0] - max).exp();
                total += w * s[1];
                for (o, &v) in o.iter_mut().zip(&s[2..]) {
                    *o += w * v;
                }
            }
            let inv = 1.0 / total;
            o.iter_mut().for_each(|v| *v *= inv);
        }
        i = j;
    }
}

fn add(x: &mut [f32], y: &[f32]) {
    x.iter_mut().zip(y).for_each(|(a, b)| *a += b);
}

/// Root-mean-square normalisation of each row of `x`, times the weight `w`.
fn rms_norm(x: &[f32], w: &[f32], eps: f32, out: &mut [f32]) {
    let n = w.len();
    for (row, o) in x.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
        let ms = row.iter().map(|v| v * v).sum::<f32>() / n as f32;
        let inv = 1.0 / (ms + eps).sqrt();
        for ((o, &v), &g) in o.iter_mut().zip(row).zip(w) {
            *o = v * inv * g;
        }
    }
}

/// Rotates the pairs `(v[2i], v[2i + 1])` of one head (the interleaved llama convention of
/// GGUF files).
fn rope(v: &mut [f32], cos: &[f32], sin: &[f32]) {
    for ((pair, &c), &s) in v.chunks_exact_mut(2).zip(cos).zip(sin) {
        let (a, b) = (pair[0], pair[1]);
        pair[0] = a * c - b * s;
        pair[1] = a * s + b * c;
    }
}

/// Rotary tables `[max][head_dim / 2]`.
fn rope_tables(head_dim: usize, base: f32, max: usize) -> (Vec<f32>, Vec<f32>) {
    let inv: Vec<f32> = (0..head_dim)
        .step_by(2)
        .map(|i| 1.0 / base.powf(i as f32 / head_dim as f32))
        .collect();
    let mut cos = Vec::with_capacity(max * inv.len());
    let mut sin = Vec::with_capacity(max * inv.len());
    for p in 0..max {
        for &f in &inv {
            let a = p as f32 * f;
            cos.push(a.cos());
            sin.push(a.sin());
        }
    }
    (cos, sin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rope_tables_start_at_identity() {
        let (cos, sin) = rope_tables(4, 10_000.0, 3);
        assert_eq!(&cos[..2], &[1.0, 1.0]);
        assert_eq!(&sin[..2], &[0.0, 0.0]);
        assert!((sin[2] - 1f32.sin()).abs() < 1e-6);
        assert!((cos[3] - (0.01f32).cos()).abs() < 1e-6);
    }

    #[test]
    fn softmax_and_norm_behave() {
        let mut s = vec![1.0, 1.0, f32::NEG_INFINITY];
        super::super::simd::softmax(&mut s);
        assert_eq!(s, vec![0.5, 0.5, 0.0]);
        let mut out = vec![0.0; 2];
        rms_norm(&[3.0, 4.0], &[1.0, 2.0], 0.0, &mut out);
        let inv = 1.0 / 12.5f32.sqrt();
        assert!((out[0] - 3.0 * inv).abs() < 1e-6 && (out[1] - 8.0 * inv).abs() < 1e-6);
    }

    #[test]
    fn matmul_is_the_same_for_one_row_or_many_and_on_any_pool() {
        let (rows, cols, t) = (70, 64, 3);
        let x: Vec<f32> = (0..rows * cols)
            .map(|i| ((i * 7919) % 61) as f32 / 30.0 - 1.0)
            .collect();
        let w = QMatrix::quantize_q4_1(rows, cols, &x).expect("quantize");
        let v: Vec<f32> = (0..t * cols)
            .map(|i| ((i * 104_729) % 37) as f32 / 18.0 - 1.0)
            .collect();
        let mut all = QActs::default();
        all.quantize(&v, t, cols);
        let run = |threads: usize, a: &QActs| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let mut out = Vec::new();
            pool.install(|| matmul(&w, a, &mut out));
            out
        };
        let many = run(2, &all);
        assert_eq!(many, run(1, &all));
        for j in 0..t {
            let mut one = QActs::default();
            one.quantize(&v[j * cols..(j + 1) * cols], 1, cols);
            assert_eq!(
                run(3, &one),
                many[j * rows..(j + 1) * rows].to_vec(),
                "row {j}"
            );
        }
    }
}
