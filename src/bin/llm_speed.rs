//! Speed benchmark of the embedded model at fixed token counts: prompt reading (222 and 2,000
//! tokens), decoding after 44, 808 and 2,000 tokens, time to first token cold and after a call
//! sharing the prompt's prefix, and the aggregate decode rate of 4 concurrent sequences (their
//! prompts read beforehand) beside one sequence's.
//!
//! `cargo run --release --bin llm_speed -- [--json] [--model PATH] [--threads N] [--runs N]
//! [--gen-tokens N] [--write-prompts FILE]`; `benches/llama_cpp_speed.py` measures llama.cpp on
//! the prompts `--write-prompts` saves, and `benches/engine_vs_llama.py` runs both in turn.

use clap::Parser;
use infoseeker::llm::Message;
use infoseeker::llm::local::chat_template;
use infoseeker::llm::local::{self, Generation, IdsRequest, LoadOptions, LocalLlm};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Parser)]
#[command(about = "Prompt and decode tokens/s of the embedded model at fixed token counts")]
struct Args {
    /// The GGUF file (default: the installed model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Threads for the model (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Tokens decoded per decode measurement (and per sequence of the batch).
    #[arg(long, default_value_t = 64)]
    gen_tokens: usize,
    /// Runs of each measurement (the median is reported).
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// Print one JSON object instead of lines.
    #[arg(long)]
    json: bool,
    /// Write the prompts' token ids as JSON to this file (for the llama.cpp script).
    #[arg(long)]
    write_prompts: Option<PathBuf>,
}

/// Prompt lengths measured, in tokens.
const PROMPT: usize = 222;
const SHORT: usize = 44;
const LONG: usize = 808;
const LONGEST: usize = 2_000;
/// The prefix call shares all of the longest prompt but this many tokens.
const PREFIX_NEW: usize = 50;
/// Concurrent sequences of the batch measurement.
const BATCH: usize = 4;

const STORY: &str = "The robot arm stands over a table with a red block, a blue block and a \
    green block. Its controller reads a target coordinate, moves the gripper there, and reports \
    the position it believes it reached. A camera checks that position. ";

/// The token ids every measurement uses (both engines read the same ones).
struct Prompts {
    /// The first `n` tokens of one long conversation serve every single-sequence measurement.
    stream: Vec<u32>,
    /// One conversation per concurrent sequence, each `SHORT` tokens, different from the start.
    batch: Vec<Vec<u32>>,
}

impl Prompts {
    fn new(llm: &LocalLlm) -> anyhow::Result<Self> {
        let tokens = |system: &str, repeats: usize| -> anyhow::Result<Vec<u32>> {
            let text = chat_template::render(&[
                Message::system(system),
                Message::user(STORY.repeat(repeats) + "Now write a long story about this arm."),
            ]);
            Ok(llm.tokenizer().encode(&text)?)
        };
        let stream = tokens("You are a careful planner for a robot arm.", 48)?;
        anyhow::ensure!(stream.len() >= LONGEST, "the benchmark prompt is too short");
        let batch = (0..BATCH)
            .map(|i| {
                let system = format!("Session {}: you plan moves for a robot arm.", i + 1);
                tokens(&system, 2).map(|t| t[..SHORT].to_vec())
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Prompts { stream, batch })
    }

    fn first(&self, n: usize) -> Vec<u32> {
        self.stream[..n].to_vec()
    }
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs.get(xs.len() / 2).copied().unwrap_or(f64::NAN)
}

fn run(llm: &LocalLlm, prompt: Vec<u32>, max_tokens: usize) -> anyhow::Result<Generation> {
    Ok(llm.generate_ids(&IdsRequest {
        prompt,
        max_tokens,
        stop_at_end: false,
    })?)
}

fn decode_rate(g: &Generation) -> f64 {
    g.output_tokens.saturating_sub(1) as f64 / (g.decode_ms / 1e3)
}

/// Median figures over the runs, keyed as in the JSON output.
#[derive(Default)]
struct Figures {
    prompt_tps: Vec<f64>,
    prompt_tps_2k: Vec<f64>,
    decode_tps_short: Vec<f64>,
    decode_tps_long: Vec<f64>,
    decode_tps_2k: Vec<f64>,
    ttft_cold_ms: Vec<f64>,
    ttft_prefix_ms: Vec<f64>,
    batch4_tps: Vec<f64>,
    batch1_tps: Vec<f64>,
    peak_batch: usize,
}

fn measure(llm: &LocalLlm, p: &Prompts, decoded: usize, f: &mut Figures) -> anyhow::Result<()> {
    llm.clear_cache();
    let g = run(llm, p.first(PROMPT), 1)?;
    f.prompt_tps.push(PROMPT as f64 / (g.prompt_ms / 1e3));
    llm.clear_cache();
    let g = run(llm, p.first(SHORT), decoded)?;
    f.decode_tps_short.push(decode_rate(&g));
    llm.clear_cache();
    let g = run(llm, p.first(LONG), decoded)?;
    f.decode_tps_long.push(decode_rate(&g));
    // The longest prompt cold: its reading rate, time to first token, then decoding after it.
    llm.clear_cache();
    let g = run(llm, p.first(LONGEST), decoded)?;
    f.prompt_tps_2k.push(LONGEST as f64 / (g.prompt_ms / 1e3));
    f.ttft_cold_ms.push(g.prompt_ms);
    f.decode_tps_2k.push(decode_rate(&g));
    // The same prompt after a call that shares all but its last tokens.
    llm.clear_cache();
    run(llm, p.first(LONGEST - PREFIX_NEW), 1)?;
    let g = run(llm, p.first(LONGEST), 1)?;
    anyhow::ensure!(
        g.reused_tokens == LONGEST - PREFIX_NEW,
        "the prefix call reused {} tokens",
        g.reused_tokens
    );
    f.ttft_prefix_ms.push(g.prompt_ms);
    // Decoding alone, one sequence, then four at once: each prompt is read first by a call of
    // one token, so the timed calls read one new token each and the time is the decoding's.
    llm.clear_cache();
    for prompt in &p.batch {
        run(llm, prompt.clone(), 1)?;
    }
    let t = Instant::now();
    let g = run(llm, p.batch[0].clone(), decoded)?;
    f.batch1_tps
        .push(g.output_tokens as f64 / t.elapsed().as_secs_f64());
    anyhow::ensure!(
        g.reused_tokens == SHORT - 1,
        "the batch's first call reused {} tokens",
        g.reused_tokens
    );
    // The timed call used up its warm cache: all four are warmed again.
    llm.clear_cache();
    for prompt in &p.batch {
        run(llm, prompt.clone(), 1)?;
    }
    let t = Instant::now();
    let outs = std::thread::scope(|s| {
        let handles: Vec<_> = p
            .batch
            .iter()
            .map(|prompt| s.spawn(|| run(llm, prompt.clone(), decoded)))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .map_err(|_| anyhow::anyhow!("a batch thread panicked"))?
            })
            .collect::<anyhow::Result<Vec<_>>>()
    })?;
    let wall = t.elapsed().as_secs_f64();
    let total: usize = outs.iter().map(|g| g.output_tokens).sum();
    f.batch4_tps.push(total as f64 / wall);
    f.peak_batch = f
        .peak_batch
        .max(outs.iter().map(|g| g.peak_batch).max().unwrap_or(0));
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let path = local::ensure_model(args.model.as_deref(), &mut |m: &str| eprintln!("{m}"))?;
    let opts = LoadOptions {
        threads: args.threads,
        ..LoadOptions::default()
    };
    let t = Instant::now();
    let llm = LocalLlm::load_with(&path, opts)?;
    let load_s = t.elapsed().as_secs_f64();
    let prompts = Prompts::new(&llm)?;
    if let Some(file) = &args.write_prompts {
        let ids = json!({
            "prompt": prompts.first(PROMPT),
            "short": prompts.first(SHORT),
            "long": prompts.first(LONG),
            "longest": prompts.first(LONGEST),
            "prefix": prompts.first(LONGEST - PREFIX_NEW),
            "batch": prompts.batch,
            "gen_tokens": args.gen_tokens,
        });
        std::fs::write(file, serde_json::to_string(&ids)?)?;
    }
    let mut f = Figures::default();
    for _ in 0..args.runs.max(1) {
        measure(&llm, &prompts, args.gen_tokens, &mut f)?;
    }
    let m = |xs: &Vec<f64>| (median(xs.clone()) * 10.0).round() / 10.0;
    let report = json!({
        "engine": "infoseeker",
        "threads": llm.threads(),
        "avx2": local::simd::has_avx2(),
        "runs": args.runs.max(1),
        "gen_tokens": args.gen_tokens,
        "load_s": (load_s * 100.0).round() / 100.0,
        "prompt_tps": m(&f.prompt_tps),
        "prompt_tps_2k": m(&f.prompt_tps_2k),
        "decode_tps_short": m(&f.decode_tps_short),
        "decode_tps_long": m(&f.decode_tps_long),
        "decode_tps_2k": m(&f.decode_tps_2k),
        "ttft_cold_ms": m(&f.ttft_cold_ms),
        "ttft_prefix_ms": m(&f.ttft_prefix_ms),
        "batch4_tps": m(&f.batch4_tps),
        "batch1_tps": m(&f.batch1_tps),
        "batch_peak": f.peak_batch,
    });
    if args.json {
        println!("{report}");
        return Ok(());
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "load {load_s:.2} s; {} threads ({cores} cores; AVX2 kernels: {}); medians of {} runs, {} tokens decoded each",
        llm.threads(),
        local::simd::has_avx2(),
        args.runs.max(1),
        args.gen_tokens
    );
    let r = &report;
    println!("prompt, {PROMPT} tokens: {} tokens/s", r["prompt_tps"]);
    println!("prompt, {LONGEST} tokens: {} tokens/s", r["prompt_tps_2k"]);
    for (label, key) in [
        (SHORT, "decode_tps_short"),
        (LONG, "decode_tps_long"),
        (LONGEST, "decode_tps_2k"),
    ] {
        println!("decode after {label} tokens: {} tokens/s", r[key]);
    }
    println!(
        "first token of a {LONGEST}-token prompt: {} ms cold, {} ms after a call sharing all but {PREFIX_NEW} tokens",
        r["ttft_cold_ms"], r["ttft_prefix_ms"]
    );
    println!(
        "decoding {BATCH} sequences at once: {} tokens/s together; one alone: {} tokens/s (after prompts of {SHORT} tokens, read beforehand)",
        r["batch4_tps"], r["batch1_tps"]
    );
    Ok(())
}
