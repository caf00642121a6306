//! SmolLM2's transformer (the llama architecture) over candle tensors: weights from the GGUF,
//! a preallocated KV cache that keeps the longest shared prefix between calls, one forward pass.
//!
//! Speed: candle 0.11 has no SIMD kernel for Q4_1, so the weights are re-encoded at load time —
//! to Q8_0 for decoding one token at a time (matrix-vector products, memory bound) and to f32
//! for reading prompts (matrix-matrix products through gemm, compute bound).

use candle_core::quantized::gguf_file::Content;
use candle_core::quantized::{GgmlDType, QMatMul, QTensor};
use candle_core::{DType, Device, Module, Tensor};
use std::io::{Read, Seek};

type Result<T> = candle_core::Result<T>;

/// How the weights used for one-token steps are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecodeWeights {
    /// As in the file (Q4_1: no SIMD path in candle, slow).
    AsStored,
    /// Re-encoded to Q8_0 (candle's AVX2 kernel).
    Q8,
    /// Dequantised to f32.
    F32,
}

/// Choices made when loading the weights; the defaults are the fastest measured on x86-64.
#[derive(Clone, Copy, Debug)]
pub struct LoadOptions {
    pub decode: DecodeWeights,
    /// Keep f32 copies of the weights for prompts of more than one token.
    pub f32_prefill: bool,
    /// Positions the KV cache holds (prompt plus answer).
    pub max_context: usize,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            decode: DecodeWeights::Q8,
            f32_prefill: true,
            max_context: 4096,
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
                .ok_or_else(|| candle_core::Error::Msg(format!("metadata `{k}` is missing")))
        };
        let arch = get("general.architecture")?.to_string()?.clone();
        if arch != "llama" {
            candle_core::bail!("architecture `{arch}` is not supported (llama only)");
        }
        let u = |k: &str| -> Result<usize> { Ok(get(k)?.to_u32()? as usize) };
        let n_embd = u("llama.embedding_length")?;
        let n_head = u("llama.attention.head_count")?;
        let tokens = get("tokenizer.ggml.tokens")?.to_vec()?.len();
        Ok(Config {
            n_layer: u("llama.block_count")?,
            n_embd,
            n_head,
            n_kv_head: u("llama.attention.head_count_kv")?,
            head_dim: n_embd / n_head,
            rms_eps: get("llama.attention.layer_norm_rms_epsilon")?.to_f32()?,
            rope_base: get("llama.rope.freq_base")
                .and_then(|v| v.to_f32())
                .unwrap_or(10_000.0),
            context_length: u("llama.context_length").unwrap_or(2048),
            vocab_size: tokens,
        })
    }
}

/// A weight matrix `[out, in]` with the forms needed for one-token steps and for prompts.
struct Linear {
    decode: QMatMul,
    prefill: Option<Tensor>,
}

impl Linear {
    /// Builds from one or more stored matrices stacked along the output dimension (fused
    /// q/k/v or gate/up: one product instead of several).
    fn new(parts: Vec<QTensor>, opts: &LoadOptions, dev: &Device) -> Result<Self> {
        let keep_stored = parts.len() == 1 && opts.decode == DecodeWeights::AsStored;
        let f32s = parts
            .iter()
            .map(|q| q.dequantize(dev))
            .collect::<Result<Vec<_>>>()?;
        let full = if f32s.len() == 1 {
            f32s[0].clone()
        } else {
            Tensor::cat(&f32s, 0)?
        };
        let decode = match (opts.decode, keep_stored) {
            (_, true) => {
                let mut parts = parts;
                // keep_stored implies exactly one part.
                match parts.pop() {
                    Some(q) => QMatMul::from_qtensor(q)?,
                    None => candle_core::bail!("no weight given"),
                }
            }
            (DecodeWeights::F32, _) => QMatMul::Tensor(full.clone()),
            (DecodeWeights::Q8 | DecodeWeights::AsStored, _) => {
                QMatMul::from_qtensor(QTensor::quantize(&full, GgmlDType::Q8_0)?)?
            }
        };
        Ok(Linear {
            decode,
            prefill: opts.f32_prefill.then_some(full),
        })
    }

    /// `x`: `[t, in]` → `[t, out]`, with the prompt weights when reading a prompt.
    fn forward(&self, x: &Tensor, pass: Pass) -> Result<Tensor> {
        match (&self.prefill, pass) {
            (Some(w), Pass::Prompt) => x.matmul(&w.t()?),
            _ => self.decode.forward(x),
        }
    }
}

struct Layer {
    attn_norm: Tensor,
    qkv: Linear,
    out: Linear,
    ffn_norm: Tensor,
    gate_up: Linear,
    down: Linear,
}

/// Prompts are read in chunks of this many tokens at positions that are multiples of it, and
/// only whole chunks are kept for reuse: a matrix product's rounding depends on how many rows
/// it has, so this is what makes an answer independent of what the cache held before.
pub const PROMPT_CHUNK: usize = 64;

/// Which weights a forward pass uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    Prompt,
    Step,
}

/// Keys and values of every position seen so far, per layer: `[1, kv_heads, max, head_dim]`.
pub struct KvCache {
    k: Vec<Tensor>,
    v: Vec<Tensor>,
    /// The tokens whose keys and values are stored, in order.
    tokens: Vec<u32>,
    /// How many leading positions were read as whole prompt chunks (only those are reused).
    from_prompts: usize,
}

impl KvCache {
    /// How many leading tokens of `prompt` are already in the cache.
    pub fn shared_prefix(&self, prompt: &[u32]) -> usize {
        self.tokens[..self.from_prompts]
            .iter()
            .zip(prompt)
            .take_while(|(a, b)| a == b)
            .count()
    }

    /// Forgets every position from `len` on.
    pub fn truncate(&mut self, len: usize) {
        self.tokens.truncate(len);
        self.from_prompts = self.from_prompts.min(len);
    }

    pub fn len(&self) -> usize {
        self.tokens.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tokens.is_empty()
    }
}

/// The loaded network.
pub struct Model {
    pub config: Config,
    embed: Tensor,
    layers: Vec<Layer>,
    norm: Tensor,
    output: Linear,
    cos: Tensor,
    sin: Tensor,
    max_context: usize,
    device: Device,
}

impl Model {
    /// Reads the weights of a parsed GGUF.
    pub fn load<R: Read + Seek>(ct: &Content, reader: &mut R, opts: LoadOptions) -> Result<Self> {
        let dev = Device::Cpu;
        let config = Config::from_gguf(ct)?;
        let mut t = |name: &str| ct.tensor(reader, name, &dev);
        let embed_q = t("token_embd.weight")?;
        let embed = embed_q.dequantize(&dev)?;
        let norm = t("output_norm.weight")?.dequantize(&dev)?;
        let output_q = match t("output.weight") {
            Ok(w) => w,
            // Tied embeddings: the output head is the embedding matrix.
            Err(_) => embed_q,
        };
        // The head only ever sees the last position: one-token form only.
        let output = Linear::new(
            vec![output_q],
            &LoadOptions {
                f32_prefill: false,
                ..opts
            },
            &dev,
        )?;
        let mut layers = Vec::with_capacity(config.n_layer);
        for i in 0..config.n_layer {
            let mut w = |s: &str| t(&format!("blk.{i}.{s}.weight"));
            layers.push(Layer {
                attn_norm: w("attn_norm")?.dequantize(&dev)?,
                qkv: Linear::new(vec![w("attn_q")?, w("attn_k")?, w("attn_v")?], &opts, &dev)?,
                out: Linear::new(vec![w("attn_output")?], &opts, &dev)?,
                ffn_norm: w("ffn_norm")?.dequantize(&dev)?,
                gate_up: Linear::new(vec![w("ffn_gate")?, w("ffn_up")?], &opts, &dev)?,
                down: Linear::new(vec![w("ffn_down")?], &opts, &dev)?,
            });
        }
        let max_context = opts.max_context.min(config.context_length).max(16);
        let (cos, sin) = rope_tables(config.head_dim, config.rope_base, max_context, &dev)?;
        Ok(Model {
            config,
            embed,
            layers,
            norm,
            output,
            cos,
            sin,
            max_context,
            device: dev,
        })
    }

    /// Positions a cache holds.
    pub fn max_context(&self) -> usize {
        self.max_context
    }

    /// An empty cache sized for [`Model::max_context`].
    pub fn new_cache(&self) -> Result<KvCache> {
        let c = &self.config;
        let shape = (1, c.n_kv_head, self.max_context, c.head_dim);
        let mut k = Vec::with_capacity(c.n_layer);
        let mut v = Vec::with_capacity(c.n_layer);
        for _ in 0..c.n_layer {
            k.push(Tensor::zeros(shape, DType::F32, &self.device)?);
            v.push(Tensor::zeros(shape, DType::F32, &self.device)?);
        }
        Ok(KvCache {
            k,
            v,
            tokens: Vec::new(),
            from_prompts: 0,
        })
    }

    /// Reads a whole prompt, reusing the cached whole chunks it starts with; returns the logits
    /// for the next token and how many prompt tokens came from the cache.
    pub fn read_prompt(&self, prompt: &[u32], cache: &mut KvCache) -> Result<(Vec<f32>, usize)> {
        if prompt.is_empty() {
            candle_core::bail!("an empty prompt");
        }
        // At least one token is read, for fresh logits.
        let shared = cache.shared_prefix(prompt).min(prompt.len() - 1);
        let reused = shared / PROMPT_CHUNK * PROMPT_CHUNK;
        cache.truncate(reused);
        let mut logits = Vec::new();
        for chunk in prompt[reused..].chunks(PROMPT_CHUNK) {
            logits = self
                .forward(chunk, cache, Pass::Prompt)
                .inspect_err(|_| cache.truncate(0))?;
        }
        Ok((logits, reused))
    }

    /// Feeds `tokens` after the cache's content; returns the logits for the next token.
    pub fn forward(&self, tokens: &[u32], cache: &mut KvCache, pass: Pass) -> Result<Vec<f32>> {
        let pos = cache.len();
        let t = tokens.len();
        if t == 0 {
            candle_core::bail!("forward needs at least one token");
        }
        if pos + t > self.max_context {
            candle_core::bail!(
                "{} tokens do not fit the context of {}",
                pos + t,
                self.max_context
            );
        }
        let c = &self.config;
        let ids = Tensor::new(tokens, &self.device)?;
        let mut x = self.embed.index_select(&ids, 0)?;
        let mask = if t > 1 {
            Some(causal_mask(t, pos, &self.device)?)
        } else {
            None
        };
        let cos = self.cos.narrow(0, pos, t)?;
        let sin = self.sin.narrow(0, pos, t)?;
        let (nh, nkv, hd) = (c.n_head, c.n_kv_head, c.head_dim);
        let rep = nh / nkv;
        let scale = 1.0 / (hd as f64).sqrt();
        for (li, layer) in self.layers.iter().enumerate() {
            let h = candle_nn::ops::rms_norm(&x, &layer.attn_norm, c.rms_eps)?;
            let qkv = layer.qkv.forward(&h, pass)?;
            let heads = |from: usize, n: usize| -> Result<Tensor> {
                qkv.narrow(1, from * hd, n * hd)?
                    .reshape((t, n, hd))?
                    .transpose(0, 1)?
                    .unsqueeze(0)?
                    .contiguous()
            };
            let q = candle_nn::rotary_emb::rope_i(&heads(0, nh)?, &cos, &sin)?;
            let k = candle_nn::rotary_emb::rope_i(&heads(nh, nkv)?, &cos, &sin)?;
            let v = heads(nh + nkv, nkv)?;
            cache.k[li].slice_set(&k, 2, pos)?;
            cache.v[li].slice_set(&v, 2, pos)?;
            let keys = cache.k[li].narrow(2, 0, pos + t)?;
            let values = cache.v[li].narrow(2, 0, pos + t)?;
            // Grouped-query attention: the `rep` query heads of one key head share a product.
            let q = q.reshape((1, nkv, rep * t, hd))?;
            let mut att = (q.matmul(&keys.t()?)? * scale)?;
            if let Some(m) = &mask {
                att = att
                    .reshape((1, nkv, rep, t, pos + t))?
                    .broadcast_add(m)?
                    .reshape((1, nkv, rep * t, pos + t))?;
            }
            let att = candle_nn::ops::softmax_last_dim(&att)?;
            let y = att
                .matmul(&values)?
                .reshape((nh, t, hd))?
                .transpose(0, 1)?
                .reshape((t, nh * hd))?;
            x = (layer.out.forward(&y, pass)? + &x)?;
            let h = candle_nn::ops::rms_norm(&x, &layer.ffn_norm, c.rms_eps)?;
            let gu = layer.gate_up.forward(&h, pass)?;
            let ff = gu.dim(1)? / 2;
            let act = (candle_nn::ops::silu(&gu.narrow(1, 0, ff)?)? * gu.narrow(1, ff, ff)?)?;
            x = (layer.down.forward(&act, pass)? + &x)?;
        }
        cache.tokens.extend_from_slice(tokens);
        if pass == Pass::Prompt && cache.from_prompts == pos && pos.is_multiple_of(PROMPT_CHUNK) {
            cache.from_prompts = cache.tokens.len() / PROMPT_CHUNK * PROMPT_CHUNK;
        }
        let last = x.narrow(0, t - 1, 1)?;
        let last = candle_nn::ops::rms_norm(&last, &self.norm, c.rms_eps)?;
        self.output
            .forward(&last, Pass::Step)?
            .squeeze(0)?
            .to_vec1::<f32>()
    }
}

/// Additive mask `[t, pos + t]`: 0 where a query may look, −∞ at later positions.
fn causal_mask(t: usize, pos: usize, dev: &Device) -> Result<Tensor> {
    let total = pos + t;
    let data: Vec<f32> = (0..t)
        .flat_map(|i| (0..total).map(move |j| if j <= pos + i { 0.0 } else { f32::NEG_INFINITY }))
        .collect();
    Tensor::from_vec(data, (t, total), dev)
}

/// Rotary tables `[max, head_dim / 2]` (the interleaved llama convention of GGUF files).
fn rope_tables(head_dim: usize, base: f32, max: usize, dev: &Device) -> Result<(Tensor, Tensor)> {
    let inv: Vec<f32> = (0..head_dim)
        .step_by(2)
        .map(|i| 1.0 / base.powf(i as f32 / head_dim as f32))
        .collect();
    let inv = Tensor::from_vec(inv, (1, head_dim / 2), dev)?;
    let pos = Tensor::arange(0u32, max as u32, dev)?
        .to_dtype(DType::F32)?
        .reshape((max, 1))?;
    let freqs = pos.broadcast_mul(&inv)?;
    Ok((freqs.cos()?, freqs.sin()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_hides_later_positions_only() {
        let m = causal_mask(2, 1, &Device::Cpu).and_then(|m| m.to_vec2::<f32>());
        let m = m.expect("mask");
        assert_eq!(m[0], vec![0.0, 0.0, f32::NEG_INFINITY]);
        assert_eq!(m[1], vec![0.0, 0.0, 0.0]);
    }

    #[test]
    fn rope_tables_start_at_identity() {
        let (cos, sin) = rope_tables(4, 10_000.0, 3, &Device::Cpu).expect("tables");
        let cos = cos.to_vec2::<f32>().expect("cos");
        let sin = sin.to_vec2::<f32>().expect("sin");
        assert_eq!(cos[0], vec![1.0, 1.0]);
        assert_eq!(sin[0], vec![0.0, 0.0]);
        assert!((sin[1][0] - 1f32.sin()).abs() < 1e-6);
    }
}
