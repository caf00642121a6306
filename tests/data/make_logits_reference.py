"""Writes tests/data/logits_reference.json: next-token logits of SmolLM2-135M-Instruct computed
in plain f32 numpy from the GGUF's dequantised weights, as an independent check of the
embedded model's forward pass (src/llm/local/model.rs quantises activations to 8 bits, so
its logits are close to these, not equal).

Run by hand (never by the tests) with `pip install numpy gguf`:
    python tests/data/make_logits_reference.py PATH/TO/SmolLM2-135M-Instruct.Q4_1.gguf

The token ids are cases of tests/data/tokenizer_reference.json (which the tokenizer test
checks), so the tests feed exactly these ids.
"""
import json
import os
import sys

import numpy as np
from gguf import GGUFReader
from gguf.quants import dequantize

HERE = os.path.dirname(os.path.abspath(__file__))
CASES = [
    "<|im_start|>user\nWhat is 2+2?<|im_end|>\n<|im_start|>assistant\n",
    '{"Reasoning": "x", "Solution Plan": ["Move 1.0 0.0", "Check"]}',
    "Mix red and blue; pour into beaker B3.",
]
TOP = 20


def field(r, key):
    f = r.fields[key]
    return f.parts[f.data[0]][0]


def main(path):
    r = GGUFReader(path)
    tensors = {t.name: t for t in r.tensors}

    def w(name):
        t = tensors[name]
        a = dequantize(t.data, t.tensor_type).astype(np.float32)
        return a.reshape(-1, int(t.shape[0]))

    n_layer = int(field(r, "llama.block_count"))
    n_head = int(field(r, "llama.attention.head_count"))
    n_kv = int(field(r, "llama.attention.head_count_kv"))
    eps = float(field(r, "llama.attention.layer_norm_rms_epsilon"))
    base = float(field(r, "llama.rope.freq_base"))
    emb = w("token_embd.weight")
    e = emb.shape[1]
    hd = e // n_head

    def rms(x, g):
        return x / np.sqrt((x * x).mean(-1, keepdims=True) + eps) * g.reshape(-1)

    def rope(x, n):
        # x: [t, n * hd]; rotates pairs (2i, 2i+1) of each head.
        t = x.shape[0]
        x = x.reshape(t, n, hd // 2, 2)
        inv = 1.0 / base ** (np.arange(0, hd, 2, dtype=np.float32) / hd)
        ang = np.arange(t, dtype=np.float32)[:, None] * inv[None, :]
        c, s = np.cos(ang)[:, None, :], np.sin(ang)[:, None, :]
        a, b = x[..., 0], x[..., 1]
        return np.stack([a * c - b * s, a * s + b * c], -1).reshape(t, n * hd)

    cases = {c["text"]: c["ids"] for c in json.load(open(os.path.join(HERE, "tokenizer_reference.json")))}
    out = []
    for text in CASES:
        ids = cases[text]
        t = len(ids)
        x = emb[ids]
        mask = np.triu(np.full((t, t), -np.inf, dtype=np.float32), 1)
        for i in range(n_layer):
            p = f"blk.{i}."
            h = rms(x, w(p + "attn_norm.weight"))
            q = rope(h @ w(p + "attn_q.weight").T, n_head).reshape(t, n_head, hd)
            k = rope(h @ w(p + "attn_k.weight").T, n_kv).reshape(t, n_kv, hd)
            v = (h @ w(p + "attn_v.weight").T).reshape(t, n_kv, hd)
            rep = n_head // n_kv
            y = np.zeros((t, n_head, hd), dtype=np.float32)
            for hh in range(n_head):
                kv = hh // rep
                att = q[:, hh, :] @ k[:, kv, :].T / np.sqrt(hd) + mask
                att = np.exp(att - att.max(-1, keepdims=True))
                att /= att.sum(-1, keepdims=True)
                y[:, hh, :] = att @ v[:, kv, :]
            x = x + y.reshape(t, e) @ w(p + "attn_output.weight").T
            h = rms(x, w(p + "ffn_norm.weight"))
            g = h @ w(p + "ffn_gate.weight").T
            u = h @ w(p + "ffn_up.weight").T
            x = x + (g / (1 + np.exp(-g)) * u) @ w(p + "ffn_down.weight").T
        logits = rms(x[-1:], w("output_norm.weight")) @ emb.T
        logits = logits.reshape(-1)
        top = np.argsort(-logits)[:TOP]
        out.append({"text": text, "ids": ids, "top": [[int(j), round(float(logits[j]), 4)] for j in top]})
    with open(os.path.join(HERE, "logits_reference.json"), "w") as f:
        f.write("[\n" + ",\n".join(json.dumps(c) for c in out) + "\n]\n")


if __name__ == "__main__":
    main(sys.argv[1])
