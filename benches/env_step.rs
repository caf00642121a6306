//! Step throughput per family: one action on a live environment, answer included.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infoseeker::env::{Env, TaskId};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let cases: [(&str, TaskId, &[&str]); 5] = [
        (
            "nav",
            TaskId::NavBasic,
            &["check", "left", "right", "forward", "backward"],
        ),
        (
            "paint",
            TaskId::PaintBasic,
            &["Add red to A", "Check A", "Clean A"],
        ),
        (
            "stack",
            TaskId::StackSingleBasic,
            &["check", "check inventory"],
        ),
        ("arm-check", TaskId::ArmBasic, &["Check"]),
        (
            "arm-move",
            TaskId::ArmBasic,
            &[
                "Move 2.0 0.0",
                "Move 2.5 0.5",
                "Move 2.0 0.0",
                "Move 1.0 0.0",
            ],
        ),
    ];
    let mut g = c.benchmark_group("env_step");
    g.throughput(Throughput::Elements(1));
    for (name, task, actions) in cases {
        let mut env = Env::open(task, 0).expect("instance 0");
        let mut i = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                let a = actions[i % actions.len()];
                i += 1;
                black_box(env.step(black_box(a)))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
