//! The embedded model's tokenizer, rebuilt from the GGUF's metadata: GPT-2 byte-level BPE with
//! the `smollm` pre-tokenizer (digits one by one, then the GPT-2 rule, no prefix space).
//!
//! candle's own GGUF tokenizer builder falls back to a byte-level pre-tokenizer *with* a prefix
//! space for `smollm`, which shifts every id of the first word; this module does not use it.

use candle_core::quantized::gguf_file::{Content, Value};
use std::sync::Arc;
use tokenizers::decoders::byte_level::ByteLevel as ByteLevelDecoder;
use tokenizers::models::bpe::BPE;
use tokenizers::pre_tokenizers::byte_level::ByteLevel;
use tokenizers::pre_tokenizers::digits::Digits;
use tokenizers::pre_tokenizers::sequence::Sequence;
use tokenizers::{AddedToken, Tokenizer};
use toktrie::{TokRxInfo, TokTrie, TokenId, TokenizerEnv};

/// GGUF token type of control tokens (`<|im_start|>` and the like).
const CONTROL: i64 = 3;

#[derive(Debug, thiserror::Error)]
pub enum TokenizerError {
    #[error("the model file's tokenizer metadata is unusable: {0}")]
    Metadata(String),
    #[error("tokenizing failed: {0}")]
    Encode(String),
}

/// Text to ids and back, plus the byte spelling of every token (for constrained decoding).
#[derive(Clone)]
pub struct GgufTokenizer {
    inner: Arc<Tokenizer>,
    /// The bytes each token stands for; control tokens are `0xFF` followed by their name, the
    /// convention of toktrie.
    token_bytes: Arc<Vec<Vec<u8>>>,
    pub bos: TokenId,
    pub eos: TokenId,
    /// `<|im_end|>` when the vocabulary has it: the end of a chat turn.
    pub end_of_turn: Option<TokenId>,
    trie: Arc<TokTrie>,
}

impl std::fmt::Debug for GgufTokenizer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GgufTokenizer")
            .field("vocab", &self.token_bytes.len())
            .field("eos", &self.eos)
            .finish()
    }
}

fn meta<'a>(ct: &'a Content, key: &str) -> Result<&'a Value, TokenizerError> {
    ct.metadata
        .get(key)
        .ok_or_else(|| TokenizerError::Metadata(format!("`{key}` is missing")))
}

fn strings(ct: &Content, key: &str) -> Result<Vec<String>, TokenizerError> {
    let bad = |e: candle_core::Error| TokenizerError::Metadata(format!("`{key}`: {e}"));
    meta(ct, key)?
        .to_vec()
        .map_err(bad)?
        .iter()
        .map(|v| v.to_string().cloned().map_err(bad))
        .collect()
}

fn id(ct: &Content, key: &str) -> Result<TokenId, TokenizerError> {
    meta(ct, key)?
        .to_u32()
        .map_err(|e| TokenizerError::Metadata(format!("`{key}`: {e}")))
}

fn int(v: &Value) -> Option<i64> {
    match v {
        Value::I32(x) => Some(i64::from(*x)),
        Value::U32(x) => Some(i64::from(*x)),
        Value::I8(x) => Some(i64::from(*x)),
        Value::U8(x) => Some(i64::from(*x)),
        Value::I16(x) => Some(i64::from(*x)),
        Value::U16(x) => Some(i64::from(*x)),
        Value::I64(x) => Some(*x),
        Value::U64(x) => i64::try_from(*x).ok(),
        _ => None,
    }
}

/// The inverse of GPT-2's byte-to-character table: which byte each printable stand-in means.
fn byte_of_char() -> std::collections::HashMap<char, u8> {
    let mut map = std::collections::HashMap::new();
    let mut extra = 0u32;
    for b in 0..=255u8 {
        let printable = matches!(b, b'!'..=b'~' | 0xA1..=0xAC | 0xAE..=0xFF);
        let c = if printable {
            char::from(b)
        } else {
            extra += 1;
            // 256 + n is always a valid scalar value.
            char::from_u32(255 + extra).unwrap_or(char::REPLACEMENT_CHARACTER)
        };
        map.insert(c, b);
    }
    map
}

impl GgufTokenizer {
    /// Builds the tokenizer from a GGUF's `tokenizer.ggml.*` metadata.
    pub fn from_gguf(ct: &Content) -> Result<Self, TokenizerError> {
        let kind = meta(ct, "tokenizer.ggml.model")?
            .to_string()
            .map_err(|e| TokenizerError::Metadata(e.to_string()))?;
        if kind != "gpt2" {
            return Err(TokenizerError::Metadata(format!(
                "tokenizer model `{kind}` is not supported (only gpt2-style BPE)"
            )));
        }
        let pre = meta(ct, "tokenizer.ggml.pre")
            .ok()
            .and_then(|v| v.to_string().ok().cloned())
            .unwrap_or_default();
        if !matches!(pre.as_str(), "smollm" | "gpt2" | "") {
            return Err(TokenizerError::Metadata(format!(
                "pre-tokenizer `{pre}` is not supported (smollm or gpt2)"
            )));
        }
        let tokens = strings(ct, "tokenizer.ggml.tokens")?;
        let merges = strings(ct, "tokenizer.ggml.merges")?
            .into_iter()
            .map(|m| {
                m.split_once(' ')
                    .map(|(a, b)| (a.to_string(), b.to_string()))
                    .ok_or_else(|| TokenizerError::Metadata(format!("bad merge `{m}`")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let types: Vec<i64> = meta(ct, "tokenizer.ggml.token_type")?
            .to_vec()
            .map_err(|e| TokenizerError::Metadata(e.to_string()))?
            .iter()
            .map(|v| int(v).unwrap_or(1))
            .collect();
        let vocab: tokenizers::models::bpe::Vocab = tokens
            .iter()
            .enumerate()
            .map(|(i, t)| (t.clone(), i as u32))
            .collect();
        let bpe = BPE::builder()
            .vocab_and_merges(vocab, merges)
            .build()
            .map_err(|e| TokenizerError::Metadata(e.to_string()))?;
        let mut tk = Tokenizer::new(bpe);
        let mut steps = Vec::new();
        if pre == "smollm" {
            steps.push(Digits::new(true).into());
        }
        // No prefix space, trim offsets, the GPT-2 regex.
        steps.push(ByteLevel::new(false, true, true).into());
        tk.with_pre_tokenizer(Some(Sequence::new(steps)));
        tk.with_decoder(Some(ByteLevelDecoder::default()));
        let specials: Vec<AddedToken> = tokens
            .iter()
            .zip(&types)
            .filter(|(_, ty)| **ty == CONTROL)
            .map(|(t, _)| AddedToken::from(t.clone(), true))
            .collect();
        tk.add_special_tokens(specials)
            .map_err(|e| TokenizerError::Metadata(e.to_string()))?;

        let chars = byte_of_char();
        let token_bytes: Vec<Vec<u8>> = tokens
            .iter()
            .zip(&types)
            .map(|(t, ty)| {
                if *ty == CONTROL {
                    let mut b = vec![TokTrie::SPECIAL_TOKEN_MARKER];
                    b.extend_from_slice(t.as_bytes());
                    b
                } else {
                    t.chars()
                        .map(|c| chars.get(&c).copied().unwrap_or(b'?'))
                        .collect()
                }
            })
            .collect();
        let eos = id(ct, "tokenizer.ggml.eos_token_id")?;
        let bos = id(ct, "tokenizer.ggml.bos_token_id").unwrap_or(eos);
        let end_of_turn = tokens
            .iter()
            .position(|t| t == "<|im_end|>")
            .map(|i| i as TokenId);
        let info = TokRxInfo {
            vocab_size: token_bytes.len() as u32,
            tok_eos: end_of_turn.unwrap_or(eos),
            tok_bos: Some(bos),
            tok_pad: None,
            tok_unk: None,
            tok_end_of_turn: end_of_turn,
        };
        let trie = TokTrie::from(&info, &token_bytes);
        Ok(GgufTokenizer {
            inner: Arc::new(tk),
            token_bytes: Arc::new(token_bytes),
            bos,
            eos,
            end_of_turn,
            trie: Arc::new(trie),
        })
    }

    /// Token ids of a text; control-token names in it (`<|im_start|>`) become those tokens.
    pub fn encode(&self, text: &str) -> Result<Vec<TokenId>, TokenizerError> {
        self.inner
            .encode(text, false)
            .map(|e| e.get_ids().to_vec())
            .map_err(|e| TokenizerError::Encode(e.to_string()))
    }

    /// The bytes a token stands for (control tokens: empty).
    pub fn token_bytes(&self, id: TokenId) -> &[u8] {
        match self.token_bytes.get(id as usize) {
            Some(b) if b.first() == Some(&TokTrie::SPECIAL_TOKEN_MARKER) => &[],
            Some(b) => b,
            None => &[],
        }
    }

    /// The text of a run of tokens (invalid UTF-8 replaced), without control tokens.
    pub fn decode(&self, ids: &[TokenId]) -> String {
        let bytes: Vec<u8> = ids
            .iter()
            .flat_map(|&t| self.token_bytes(t).iter().copied())
            .collect();
        String::from_utf8_lossy(&bytes).into_owned()
    }

    pub fn vocab_size(&self) -> usize {
        self.token_bytes.len()
    }

    /// Whether a token is a control token (never shown as text).
    pub fn is_control(&self, id: TokenId) -> bool {
        self.token_bytes
            .get(id as usize)
            .is_some_and(|b| b.first() == Some(&TokTrie::SPECIAL_TOKEN_MARKER))
    }
}

impl TokenizerEnv for GgufTokenizer {
    fn tok_trie(&self) -> &TokTrie {
        &self.trie
    }

    fn tokenize_bytes(&self, s: &[u8]) -> Vec<TokenId> {
        // llguidance asks for raw bytes; an invalid UTF-8 tail falls back to the trie's greedy
        // split, which is always a valid (if not canonical) tokenization.
        match std::str::from_utf8(s) {
            Ok(text) => self
                .inner
                .encode(text, false)
                .map(|e| e.get_ids().to_vec())
                .unwrap_or_else(|_| self.trie.greedy_tokenize(s)),
            Err(_) => self.trie.greedy_tokenize(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_table_is_a_bijection() {
        let m = byte_of_char();
        assert_eq!(m.len(), 256);
        let mut seen: Vec<u8> = m.values().copied().collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), 256);
        // The GPT-2 stand-ins for space and newline.
        assert_eq!(m.get(&'\u{120}'), Some(&b' '));
        assert_eq!(m.get(&'\u{10a}'), Some(&b'\n'));
        assert_eq!(m.get(&'a'), Some(&b'a'));
    }
}
