//! Speed benchmark of the embedded model: prompt reading and decoding, in tokens per second.
//!
//! `cargo run --release --bin llm_speed -- [--model PATH] [--threads N] [--runs N] [--gen-tokens N]`

use clap::Parser;
use infoseeker::llm::local::{self, LoadOptions, LocalLlm};
use infoseeker::llm::{Message, Request};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

#[derive(Debug, Parser)]
#[command(about = "Prompt and decode tokens/s of the embedded model")]
struct Args {
    /// The GGUF file (default: the installed model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Threads for the model (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Tokens to generate per decode run.
    #[arg(long, default_value_t = 128)]
    gen_tokens: u32,
    /// Runs of each measurement (the median is reported).
    #[arg(long, default_value_t = 3)]
    runs: usize,
}

/// CPU seconds this process has used (user + system), from /proc on Linux.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name, which is in parentheses and may contain spaces.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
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
    println!(
        "load: {:.2} s (context window {} tokens)",
        t.elapsed().as_secs_f64(),
        llm.context_window()
    );
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "threads: {} (cores: {cores}; AVX2 kernels: {})",
        llm.threads(),
        local::simd::has_avx2()
    );

    let cancel = AtomicBool::new(false);
    let story = "The robot arm stands over a table with a red block, a blue block and a green \
                 block. Its controller reads a target coordinate, moves the gripper there, and \
                 reports the position it believes it reached. A camera checks that position. ";
    let prompt_req = Request {
        messages: vec![
            Message::system("You are a careful planner for a robot arm."),
            Message::user(story.repeat(4) + "Summarise in one word."),
        ],
        max_tokens: Some(1),
        ..Request::default()
    };
    let mut prompt_rates = Vec::new();
    let mut prompt_len = 0;
    let mut prompt_cpu = 0.0;
    let mut prompt_total = 0usize;
    for _ in 0..args.runs {
        llm.clear_cache();
        let cpu0 = cpu_seconds();
        let g = llm.generate(&prompt_req, &mut |_| {}, &cancel)?;
        if let (Some(a), Some(b)) = (cpu0, cpu_seconds()) {
            prompt_cpu += b - a;
        }
        prompt_len = g.prompt_tokens;
        prompt_total += g.prompt_tokens;
        prompt_rates.push(g.prompt_tokens as f64 / (g.prompt_ms / 1e3));
    }
    println!(
        "prompt: {:.1} tokens/s (median of {}, {} tokens each; {:.1} tokens per CPU-second)",
        median(prompt_rates),
        args.runs,
        prompt_len,
        prompt_total as f64 / prompt_cpu
    );

    let short = "Write a long story about a robot arm that learns to stack blocks.".to_string();
    decode(&llm, &args, &cancel, "decode", short)?;
    // Agents' prompts run to one or two thousand tokens: decoding there also pays attention
    // over the whole context.
    let long = story.repeat(16) + "Now write a long story about this robot arm.";
    decode(&llm, &args, &cancel, "decode after a long prompt", long)?;
    Ok(())
}

/// Decodes `gen_tokens` sampled tokens after `prompt`, `runs` times, and prints the rates.
fn decode(
    llm: &LocalLlm,
    args: &Args,
    cancel: &AtomicBool,
    label: &str,
    prompt: String,
) -> anyhow::Result<()> {
    let mut rates = Vec::new();
    let (mut produced, mut context) = (0, 0);
    let (mut cpu, mut total) = (0.0, 0usize);
    for run in 0..args.runs {
        llm.clear_cache();
        let req = Request {
            messages: vec![Message::user(prompt.clone())],
            max_tokens: Some(args.gen_tokens),
            temperature: Some(0.8),
            seed: Some(run as u64),
            ..Request::default()
        };
        let cpu0 = cpu_seconds();
        let g = llm.generate(&req, &mut |_| {}, cancel)?;
        if let (Some(a), Some(b)) = (cpu0, cpu_seconds()) {
            // The prompt's CPU time is counted in: per CPU-second is a lower bound.
            cpu += b - a;
        }
        total += g.output_tokens;
        produced = g.output_tokens;
        context = g.prompt_tokens;
        if g.output_tokens > 1 {
            rates.push((g.output_tokens - 1) as f64 / (g.decode_ms / 1e3));
        }
    }
    if rates.is_empty() {
        println!("{label}: the model stopped after one token");
    } else {
        println!(
            "{label}: {:.1} tokens/s (median of {}, {context} prompt tokens, {produced} generated in the last run; {:.1} tokens per CPU-second)",
            median(rates),
            args.runs,
            total as f64 / cpu
        );
    }
    Ok(())
}
