#!/usr/bin/env python3
"""llama.cpp (through llama-cpp-python) on the token ids `llm_speed --write-prompts` saves:
the same prompts, token counts and measurements as `llm_speed --json`, printed as one JSON
object with the same keys.

    python3 benches/llama_cpp_speed.py --model FILE --prompts prompts.json [--threads 2] [--runs 3]

llama-cpp-python decodes one sequence at a time (its server serves one request at a time per
model), so `batch4_tps` here is four sequences decoded one after another (decoding time only,
as in `llm_speed`).
"""

import argparse
import json
import statistics
import time

from llama_cpp import Llama


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--prompts", required=True)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    with open(args.prompts) as f:
        p = json.load(f)
    gen = p["gen_tokens"]
    t = time.perf_counter()
    llm = Llama(
        model_path=args.model,
        n_ctx=4096,
        n_batch=512,
        n_threads=args.threads,
        n_threads_batch=args.threads,
        verbose=False,
    )
    load_s = time.perf_counter() - t

    def run(ids, n, cold=True):
        """Greedy generation of `n` tokens after `ids`: (ms to the first token, decode tok/s)."""
        if cold:
            llm.reset()
        t0 = time.perf_counter()
        it = llm.generate(ids, temp=0.0, top_k=1, reset=True)
        next(it)
        t1 = time.perf_counter()
        for _ in range(n - 1):
            next(it)
        t2 = time.perf_counter()
        rate = (n - 1) / (t2 - t1) if n > 1 else float("nan")
        return (t1 - t0) * 1e3, rate

    f = {k: [] for k in [
        "prompt_tps", "prompt_tps_2k", "decode_tps_short", "decode_tps_long", "decode_tps_2k",
        "ttft_cold_ms", "ttft_prefix_ms", "batch4_tps", "batch1_tps"]}
    for _ in range(max(1, args.runs)):
        ms, _ = run(p["prompt"], 1)
        f["prompt_tps"].append(len(p["prompt"]) / (ms / 1e3))
        _, r = run(p["short"], gen)
        f["decode_tps_short"].append(r)
        _, r = run(p["long"], gen)
        f["decode_tps_long"].append(r)
        ms, r = run(p["longest"], gen)
        f["prompt_tps_2k"].append(len(p["longest"]) / (ms / 1e3))
        f["ttft_cold_ms"].append(ms)
        f["decode_tps_2k"].append(r)
        run(p["prefix"], 1)
        ms, _ = run(p["longest"], 1, cold=False)
        f["ttft_prefix_ms"].append(ms)
        _, r = run(p["batch"][0], gen)
        f["batch1_tps"].append(r)
        # Decoding time only, as `llm_speed` measures it: the four one after another.
        spent = 0.0
        for ids in p["batch"]:
            _, r = run(ids, gen)
            spent += (gen - 1) / r
        f["batch4_tps"].append(len(p["batch"]) * (gen - 1) / spent)
    out = {"engine": "llama.cpp", "threads": args.threads, "runs": max(1, args.runs),
           "gen_tokens": gen, "load_s": round(load_s, 2)}
    out.update({k: round(statistics.median(v), 1) for k, v in f.items()})
    print(json.dumps(out))


if __name__ == "__main__":
    main()
