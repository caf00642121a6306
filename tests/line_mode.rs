//! The binary's line mode (`infoseeker env`) and `list tasks`, as a user runs them.

use std::io::Write;
use std::process::{Command, Stdio};

fn infoseeker(args: &[&str], stdin: &str) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_infoseeker"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn paper_fixtures_through_env_json() {
    let (code, out, _) = infoseeker(
        &["env", "arm/basic", "--instance", "0", "--json"],
        "Move 1.0 0.0\nMove 2.0 0.0\nCheck\nMove 1.0 0.0\n",
    );
    assert_eq!(code, 0);
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines[0]["task"], "arm/basic");
    assert_eq!(lines[0]["suite"], "v1");
    assert!(lines[0]["domain"].as_str().unwrap().len() > 100);
    assert_eq!(
        lines[0]["observation"].as_str().unwrap(),
        "Joint positions: 'Joint 0': [0.00, 0.00] 'Joint 1': [2.00, 0.00] 'Gripper': [3.00, 0.00]"
    );
    assert_eq!(
        lines[1]["observation"],
        "Failed! Collision detected along the path. Move aborted."
    );
    assert_eq!(lines[1]["ok"], false);
    assert_eq!(lines[2]["observation"], "Success!");
    let check = lines[3]["observation"].as_str().unwrap();
    assert!(
        check.contains("'Joint 1': [1.75, -0.97] 'Gripper': [2.00, 0.00]"),
        "{check}"
    );
    assert_eq!(lines[4]["observation"], "Success!");
    assert_eq!(lines[4]["step"], 4);
}

#[test]
fn a_person_plays_to_the_goal() {
    let plan = infoseeker::env::Env::open("arm/perturbed".parse().unwrap(), 0)
        .unwrap()
        .solve()
        .unwrap();
    let input = format!("help\nthink: the offset\n{}\n", plan.join("\n"));
    let (code, out, _) = infoseeker(&["env", "arm/perturbed", "--instance", "0"], &input);
    assert_eq!(code, 0);
    assert!(out.contains("Goal:"), "{out}");
    assert!(
        out.contains(&format!("Goal reached in {} steps.", plan.len() + 1)),
        "{out}"
    );
}

#[test]
fn bad_input_is_a_clear_error() {
    let (code, _, err) = infoseeker(&["env", "arm/sideways", "--instance", "0"], "");
    assert_ne!(code, 0);
    assert!(err.contains("unknown task 'arm/sideways'"), "{err}");
    let (code, _, err) = infoseeker(&["env", "nav/basic", "--instance", "50"], "");
    assert_ne!(code, 0);
    assert!(err.contains("out of range"), "{err}");
    let (code, out, _) = infoseeker(&["env", "paint/basic", "--json"], "Paint the wall\n");
    assert_eq!(code, 0);
    let last: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(last["step"], 1);
    assert_eq!(
        last["observation"],
        "Invalid action: 'Paint the wall'. Type 'Help' to list the available actions."
    );
}

#[test]
fn unreadable_stdin_is_an_error() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_infoseeker"))
        .args(["env", "arm/basic"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"Check\n\xff\xfe\n")
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert_ne!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read an action"));
}

#[test]
fn list_tasks_prints_the_eleven_ids() {
    let (code, out, _) = infoseeker(&["list", "tasks"], "");
    assert_eq!(code, 0);
    assert_eq!(out.lines().count(), 11);
    assert_eq!(out.lines().next(), Some("arm/basic"));
    assert!(out.lines().any(|l| l == "stack-multiple/perturbed"));
}
