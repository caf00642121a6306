//! A bridge's overhead per step: one `step` request and its answer through the real protocol
//! (a subprocess, JSON lines both ways, the answer parsed), against a bridge whose environment
//! does nothing, so that what is measured is the round trip and the bridge's line loop.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infoseeker::env::TaskId;
use infoseeker::env::bridge::{BridgeConfig, BridgeEnv, registry};
use std::hint::black_box;
use std::time::Duration;

/// Answers every request with a fixed line: no environment, no JSON parsing on its side.
const ECHO: &str = r#"
import sys
out = sys.stdout
HELLO = '{"protocol": 1, "tasks": [{"name": "noop", "instances": 1}]}\n'
RESET = '{"domain": "d", "goal": "g", "observation": "o"}\n'
STEP = '{"observation": "You wait.", "ok": true, "goal_reached": false, "done": false}\n'
for line in sys.stdin:
    out.write(STEP if '"step"' in line else HELLO if '"hello"' in line else RESET)
    out.flush()
"#;

fn bench(c: &mut Criterion) {
    let python = std::env::var("INFOSEEKER_PYTHON").unwrap_or_else(|_| "python3".to_string());
    registry::install(vec![BridgeConfig {
        name: "echo".to_string(),
        command: vec![python, "-c".to_string(), ECHO.to_string()],
        cwd: None,
        step_timeout: Duration::from_secs(5),
        start_timeout: Duration::from_secs(30),
    }]);
    let task: TaskId = "echo/noop".parse().expect("the echo bridge registers");
    let mut env = BridgeEnv::open(task.bridged().expect("bridged"), 0, 0).expect("it starts");
    let mut g = c.benchmark_group("bridge");
    g.throughput(Throughput::Elements(1));
    g.bench_function("step_round_trip", |b| {
        b.iter(|| black_box(env.step(black_box("wait")).expect("an answer")))
    });
    g.finish();
    env.close();
}

criterion_group! {
    name = benches;
    // A short run: the machine is shared.
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    targets = bench
}
criterion_main!(benches);
