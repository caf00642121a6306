//! A bridge's overhead per step: one `step` through `World::step` (what the runner calls) to a
//! real subprocess and back, against bridges whose environment does nothing, so that what is
//! measured is the protocol's round trip alone.
//!
//! `json`: the bridge decodes each request and encodes its answer with Python's `json`, as
//! every bridge must (the documented example does), and the answer is a typical one
//! (an observation, eight admissible actions, a seven-line view): the figure a bridge pays.
//! `fixed_line`: the bridge writes a constant short line without decoding anything, the floor
//! set by the pipes, the process switches and this program's side.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infoseeker::env::TaskId;
use infoseeker::env::bridge::{BridgeConfig, registry};
use infoseeker::env::world::World;
use std::hint::black_box;
use std::time::Duration;

/// Decodes every request and answers it with `json.dumps`; the environment does nothing.
const JSON: &str = r#"
import json, sys
TASKS = [{"name": "noop", "instances": 1}]
ACTIONS = ["go north", "go south", "go east", "go west", "look", "inventory",
           "take coin", "open door"]
VIEW = "\n".join(["+-----+", "|.....|", "|..@..|", "|.....|", "|...c.|", "|.....|",
                  "+-----+"])
for line in sys.stdin:
    req = json.loads(line)
    op = req["op"]
    if op == "hello":
        ans = {"protocol": 1, "tasks": TASKS}
    elif op == "reset":
        ans = {"domain": "d", "goal": "g", "observation": "o", "actions": ACTIONS}
    elif op == "step":
        ans = {"observation": "You are in a room. There is a coin here. Exits: north, east.",
               "ok": True, "goal_reached": False, "done": False, "actions": ACTIONS,
               "view": VIEW}
    else:
        ans = {}
    print(json.dumps(ans), flush=True)
    if op == "close":
        break
"#;

/// Answers every request with a fixed line: no JSON on its side.
const FIXED: &str = r#"
import sys
out = sys.stdout
HELLO = '{"protocol": 1, "tasks": [{"name": "noop", "instances": 1}]}\n'
RESET = '{"domain": "d", "goal": "g", "observation": "o"}\n'
STEP = '{"observation": "You wait.", "ok": true, "goal_reached": false, "done": false}\n'
for line in sys.stdin:
    out.write(STEP if '"step"' in line else HELLO if '"hello"' in line else RESET)
    out.flush()
"#;

fn config(name: &str, python: &str, script: &str) -> BridgeConfig {
    BridgeConfig {
        name: name.to_string(),
        command: vec![python.to_string(), "-c".to_string(), script.to_string()],
        cwd: None,
        step_timeout: Duration::from_secs(5),
        start_timeout: Duration::from_secs(30),
    }
}

fn bench(c: &mut Criterion) {
    let python = std::env::var("INFOSEEKER_PYTHON").unwrap_or_else(|_| "python3".to_string());
    registry::install(vec![
        config("json", &python, JSON),
        config("fixed", &python, FIXED),
    ]);
    let mut g = c.benchmark_group("bridge_step");
    g.throughput(Throughput::Elements(1));
    for (name, id) in [("json", "json/noop"), ("fixed_line", "fixed/noop")] {
        let task: TaskId = id.parse().expect("the bench's bridges register");
        let mut world = World::open(task, 0, 0).expect("the bridge starts");
        g.bench_function(name, |b| {
            b.iter(|| black_box(world.step(black_box("look")).expect("an answer")))
        });
        world.close();
    }
    g.finish();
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
