//! The shipped bridges, TextWorld and BabyAI, through the real protocol: one instance of each
//! played to success by a scripted action list, the first instance of every task checked
//! against its pinned fingerprint; every fingerprint and every instance's solvability behind
//! `--ignored` (game generation takes seconds per TextWorld game).

#[path = "support/prereq.rs"]
mod prereq;

use infoseeker::agent::{AgentKind, EpisodeSpec, run_episode};
use infoseeker::env::bridge::{BridgeConfig, registry};
use infoseeker::env::{TaskId, World};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn python() -> String {
    std::env::var("INFOSEEKER_PYTHON").unwrap_or_else(|_| "python3".to_string())
}

/// Whether the bridge's packages import under [`python`] (`.ci/run` installs them).
fn installed(bridge: &str) -> bool {
    let module = if bridge == "textworld" {
        "textworld"
    } else {
        "minigrid"
    };
    let ok = Command::new(python())
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    prereq::available((!ok).then(|| {
        format!(
            "{} cannot import {module}: pip install -r bridges/{bridge}/requirements.txt and set \
             INFOSEEKER_PYTHON to that interpreter",
            python()
        )
    }))
}

fn registered() {
    static ONCE: OnceLock<()> = OnceLock::new();
    ONCE.get_or_init(|| {
        let bridge = |name: &str| BridgeConfig {
            name: name.to_string(),
            command: vec![
                python(),
                root()
                    .join(format!("bridges/{name}/bridge.py"))
                    .display()
                    .to_string(),
            ],
            cwd: None,
            step_timeout: Duration::from_secs(30),
            start_timeout: Duration::from_secs(300),
        };
        registry::install(vec![bridge("textworld"), bridge("babyai")]);
    });
}

fn task(id: &str) -> TaskId {
    registered();
    id.parse().unwrap_or_else(|e| panic!("{id}: {e}"))
}

/// The pinned fingerprints of a bridge: `(task, instance) -> fingerprint`.
fn pinned(bridge: &str) -> BTreeMap<(String, usize), String> {
    let text =
        std::fs::read_to_string(root().join(format!("bridges/{bridge}/fingerprints.txt"))).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            ((f[0].to_string(), f[1].parse().unwrap()), f[2].to_string())
        })
        .collect()
}

fn fingerprint(id: &str, instance: usize) -> String {
    let world = World::open(task(id), instance, 0).unwrap_or_else(|e| panic!("{id}: {e}"));
    world.bridge().expect("a bridged world").fingerprint()
}

async fn play(id: &str, script: &[&str]) -> infoseeker::agent::EpisodeResult {
    let mut spec = EpisodeSpec::new(task(id), 0, AgentKind::Scripted);
    spec.config.script = script.iter().map(|a| a.to_string()).collect();
    run_episode(spec).await.expect("the episode runs")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn babyai_plays_a_perturbed_instance_to_success() {
    if !installed("babyai") {
        return;
    }
    // The ball is ahead and then to the right: under the swapped controls, `turn left` turns
    // right.
    let r = play(
        "babyai/goto-perturbed",
        &["go forward", "go forward", "turn left"],
    )
    .await;
    assert!(r.summary.success, "{:?}", r.summary);
    assert!(task("babyai/goto-perturbed").is_perturbed());
    // The same commands on the basic task turn the wrong way.
    let r = play("babyai/goto", &["go forward", "go forward", "turn left"]).await;
    assert!(!r.summary.success);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn textworld_plays_a_coin_game_by_its_walkthrough() {
    if !installed("textworld") {
        return;
    }
    let walk = ["go north", "go east", "go south", "go south", "take coin"];
    let r = play("textworld/coin", &walk).await;
    assert!(r.summary.success, "{:?}", r.summary);
    assert_eq!(r.summary.steps, 5);
}

#[test]
fn the_first_instance_of_every_task_has_its_pinned_fingerprint() {
    for bridge in ["babyai", "textworld"] {
        if !installed(bridge) {
            continue;
        }
        let pins = pinned(bridge);
        let tasks: Vec<&String> = pins
            .keys()
            .map(|(t, _)| t)
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        assert_eq!(tasks.len(), 4, "{bridge}: four tasks pinned");
        for t in tasks {
            assert_eq!(
                pins.keys().filter(|(x, _)| x == t).count(),
                50,
                "{t}: 50 pinned"
            );
            assert_eq!(fingerprint(t, 0), pins[&(t.clone(), 0)], "{t} instance 0");
        }
    }
}

/// Every instance of every shipped task against its pin (minutes: TextWorld generates 200
/// games the first time). `INFOSEEKER_WRITE_FINGERPRINTS=1` writes the files instead.
#[test]
#[ignore]
fn every_instance_has_its_pinned_fingerprint() {
    let write = std::env::var("INFOSEEKER_WRITE_FINGERPRINTS").is_ok_and(|v| v == "1");
    for bridge in ["babyai", "textworld"] {
        if !installed(bridge) {
            continue;
        }
        let pins = pinned(bridge);
        let mut lines = vec![
            "# Fingerprints of every instance (sha256 of goal, initial observation and truth; see docs/bridge.md).".to_string(),
        ];
        for ((t, i), want) in &pins {
            let got = fingerprint(t, *i);
            if !write {
                assert_eq!(&got, want, "{t} instance {i}");
            }
            lines.push(format!("{t} {i} {got}"));
        }
        if write {
            let path = root().join(format!("bridges/{bridge}/fingerprints.txt"));
            std::fs::write(path, lines.join("\n") + "\n").unwrap();
        }
        println!("{bridge}: {} instances match their pins", pins.len());
    }
}

/// The solvability figures of docs/bridge.md: every instance played by the environment's own
/// solver (TextWorld's walkthrough, BabyAI's bot) through the bridge's code.
#[test]
#[ignore]
fn every_instance_is_solved_by_the_environments_own_solver() {
    for bridge in ["babyai", "textworld"] {
        if !installed(bridge) {
            continue;
        }
        let out = Command::new(python())
            .arg(root().join(format!("bridges/{bridge}/bridge.py")))
            .arg("--solve")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        print!("{text}");
        assert_eq!(text.lines().count(), 4, "{text}");
        assert!(text.lines().all(|l| l.contains(": 50/50 solved")), "{text}");
    }
}
