#!/usr/bin/env python3
"""Both engines in one go, in turn: `llm_speed --json` and `llama_cpp_speed.py` on the same
token ids, alternating for a few rounds, then one side-by-side table of medians and ratios
(above 1.0: this project's engine is faster), with the date, the CPU and the load average.

    cargo build --release --bin llm_speed
    /work/venv-llama/bin/python benches/engine_vs_llama.py --model FILE [--rounds 2] [--runs 1]

Run it with the Python that has llama-cpp-python installed.
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))

ROWS = [
    ("prompt_tps", "prompt, 222 tokens (tok/s)", False),
    ("prompt_tps_2k", "prompt, 2,000 tokens (tok/s)", False),
    ("decode_tps_short", "decode after 44 tokens (tok/s)", False),
    ("decode_tps_long", "decode after 808 tokens (tok/s)", False),
    ("decode_tps_2k", "decode after 2,000 tokens (tok/s)", False),
    ("ttft_cold_ms", "first token, 2,000-token prompt, cold (ms)", True),
    ("ttft_prefix_ms", "first token, same prompt after a call sharing all but 50 (ms)", True),
    ("batch1_tps", "decode, one sequence after 44 tokens (tok/s)", False),
    ("batch4_tps", "decode, four sequences at once, aggregate (tok/s)", False),
]


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def load():
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--runs", type=int, default=1, help="runs per invocation of each engine")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--gen-tokens", type=int, default=64)
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(HERE, "..", "target"))
    ap.add_argument("--speed-bin", default=os.path.join(target, "release", "llm_speed"))
    args = ap.parse_args()
    prompts = os.path.join(tempfile.mkdtemp(), "prompts.json")
    ours, theirs = [], []
    loads = [load()]
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    for r in range(args.rounds):
        out = subprocess.run(
            [args.speed_bin, "--json", "--model", args.model, "--threads", str(args.threads),
             "--runs", str(args.runs), "--gen-tokens", str(args.gen_tokens),
             "--write-prompts", prompts],
            check=True, capture_output=True, text=True).stdout
        ours.append(json.loads(out.strip().splitlines()[-1]))
        out = subprocess.run(
            [sys.executable, os.path.join(HERE, "llama_cpp_speed.py"), "--model", args.model,
             "--prompts", prompts, "--threads", str(args.threads), "--runs", str(args.runs)],
            check=True, capture_output=True, text=True).stdout
        theirs.append(json.loads(out.strip().splitlines()[-1]))
        loads.append(load())
        print(f"round {r + 1}: ours {json.dumps(ours[-1])}", file=sys.stderr)
        print(f"round {r + 1}: llama.cpp {json.dumps(theirs[-1])}", file=sys.stderr)
    print(f"{started}, {cpu_name()}, {os.cpu_count()} cores, {args.threads} threads; "
          f"{args.rounds} rounds of {args.runs} run(s) per engine, alternating; "
          f"load average (1, 5, 15 min) before and after each round: {' | '.join(loads)}")
    print()
    print("| | this project | llama.cpp | ratio |")
    print("| --- | --- | --- | --- |")
    for key, label, lower_is_better in ROWS:
        a = statistics.median(o[key] for o in ours)
        b = statistics.median(t[key] for t in theirs)
        ratio = (b / a if lower_is_better else a / b) if a and b else float("nan")
        print(f"| {label} | {a:.1f} | {b:.1f} | {ratio:.2f}× |")
    print()
    print("ratio: this project over llama.cpp (for times: llama.cpp's over this project's), "
          "above 1.0 is faster here; llama.cpp's four sequences run one after another.")


if __name__ == "__main__":
    main()
