"""Writes tests/data/tokenizer_reference.json: reference token ids for SmolLM2-135M-Instruct.

Run by hand (never by the tests) with `pip install tokenizers gguf`:
    python tests/data/make_tokenizer_reference.py PATH/TO/SmolLM2-135M-Instruct.Q4_1.gguf

The reference tokenizer is the model's published `tokenizer.json` configuration rebuilt with
Hugging Face's own library from the GGUF's vocabulary and merges: byte-level BPE, digits split
one by one, the GPT-2 pre-tokenizer regex, no prefix space, and the control tokens as specials.
"""
import json
import sys

from gguf import GGUFReader
from tokenizers import AddedToken, Tokenizer, decoders, models, pre_tokenizers

CASES = [
    "Hello world",
    "hello",
    " leading space",
    "two  spaces and   three",
    "12345",
    "Move 1.0 -2.5",
    "Move -10.0 3.2 then Check",
    "price: $1,234.56 (approx.)",
    '{"Reasoning": "x", "Solution Plan": ["Move 1.0 0.0", "Check"]}',
    "{}[]{{}}",
    "<|im_start|>user\nWhat is 2+2?<|im_end|>\n<|im_start|>assistant\n",
    "<|im_start|>system\nYou are a planner.<|im_end|>\n",
    "line one\nline two\n\n  indented\ttab",
    "I'm sure it's 'quoted' and they'll go",
    "pick up red from stack 1",
    "Mix red and blue; pour into beaker B3.",
    "naïve café — 日本語 😀",
    "<|endoftext|>",
    "   ",
    "x=3.14159, y=-0.001",
]


def main(path):
    r = GGUFReader(path)
    f = r.fields
    tokens = [str(bytes(f["tokenizer.ggml.tokens"].parts[i]), "utf-8") for i in f["tokenizer.ggml.tokens"].data]
    types = [int(f["tokenizer.ggml.token_type"].parts[i][0]) for i in f["tokenizer.ggml.token_type"].data]
    merges = [str(bytes(f["tokenizer.ggml.merges"].parts[i]), "utf-8") for i in f["tokenizer.ggml.merges"].data]
    vocab = {t: i for i, t in enumerate(tokens)}
    bpe = models.BPE(vocab, [tuple(m.split(" ", 1)) for m in merges])
    tok = Tokenizer(bpe)
    tok.pre_tokenizer = pre_tokenizers.Sequence(
        [
            pre_tokenizers.Digits(individual_digits=True),
            pre_tokenizers.ByteLevel(add_prefix_space=False, trim_offsets=True, use_regex=True),
        ]
    )
    tok.decoder = decoders.ByteLevel()
    tok.add_special_tokens([AddedToken(t, special=True, normalized=False) for t, ty in zip(tokens, types) if ty == 3])
    out = [{"text": c, "ids": tok.encode(c, add_special_tokens=False).ids} for c in CASES]
    for o in out:
        assert tok.decode(o["ids"], skip_special_tokens=False) == o["text"], o
    sys.stdout.write("[\n" + ",\n".join(json.dumps(o, ensure_ascii=False) for o in out) + "\n]\n")


if __name__ == "__main__":
    main(sys.argv[1])
