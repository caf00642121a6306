//! The trace reader (`trace::read`) and `replay:` (`ReplayLlm::open`) on real traces of
//! scripted episodes: the trace read back is the episode (round trip), and the same lines
//! dropped, repeated, swapped, mutated or cut anywhere end in events or a clear error.

use crate::harness::{Edit, apply, edits, fuzz, random_text};
use infoseeker::agent::{AgentKind, EpisodeSpec, run_episode};
use infoseeker::env::{Env, TaskId};
use infoseeker::llm::Llm;
use infoseeker::llm::replay::ReplayLlm;
use infoseeker::llm::scripted::ScriptedLlm;
use infoseeker::trace;
use proptest::prelude::*;
use serde_json::json;
use std::path::PathBuf;
use std::sync::Arc;

/// The trace of an InfoSeeker episode on `task` with scripted answers, and its events as
/// JSON.
fn real_trace(task: TaskId, dir: &std::path::Path) -> (String, Vec<serde_json::Value>) {
    let plan = Env::open(task, 0).unwrap().solve().unwrap();
    let probe = if task.as_str().starts_with("arm") {
        "Check"
    } else {
        "help"
    };
    let answers = vec![
        json!({"Reasoning": "look first", "Steps": [{"Goal": "see", "Action Plan": [probe]}]})
            .to_string(),
        "- nothing unexpected".to_string(),
        json!({"Reasoning": "go", "Solution Plan": plan}).to_string(),
    ];
    let path = dir.join(format!("{}.jsonl", task.as_str().replace('/', "-")));
    let mut spec = EpisodeSpec::new(task, 0, AgentKind::Infoseeker);
    spec.llm = Some(Arc::new(ScriptedLlm::new(answers)) as Arc<dyn Llm>);
    spec.trace_path = Some(path.clone());
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let result = rt.block_on(run_episode(spec)).unwrap();
    let events = result
        .events
        .iter()
        .map(|e| serde_json::to_value(e).unwrap())
        .collect();
    (std::fs::read_to_string(&path).unwrap(), events)
}

#[derive(Clone, Debug)]
enum LineEdit {
    Drop(usize),
    Repeat(usize),
    Swap(usize, usize),
    Mutate(usize, Vec<Edit>),
    Replace(usize, String),
    CutFile(usize),
}

fn line_edits() -> impl Strategy<Value = Vec<LineEdit>> {
    let e = proptest::prop_oneof![
        1 => any::<usize>().prop_map(LineEdit::Drop),
        1 => any::<usize>().prop_map(LineEdit::Repeat),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| LineEdit::Swap(a, b)),
        3 => (any::<usize>(), edits()).prop_map(|(i, e)| LineEdit::Mutate(i, e)),
        1 => (any::<usize>(), random_text()).prop_map(|(i, t)| LineEdit::Replace(i, t)),
        1 => any::<usize>().prop_map(LineEdit::CutFile),
    ];
    proptest::collection::vec(e, 1..4)
}

fn damage(text: &str, edits: &[LineEdit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cut = None;
    for e in edits {
        let n = lines.len().max(1);
        match e {
            LineEdit::Drop(i) if !lines.is_empty() => {
                lines.remove(i % n);
            }
            LineEdit::Repeat(i) if !lines.is_empty() => {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
            LineEdit::Swap(a, b) if !lines.is_empty() => lines.swap(a % n, b % n),
            LineEdit::Mutate(i, e) if !lines.is_empty() => lines[i % n] = apply(&lines[i % n], e),
            LineEdit::Replace(i, t) if !lines.is_empty() => lines[i % n] = t.replace('\n', " "),
            LineEdit::CutFile(at) => cut = Some(*at),
            _ => {}
        }
    }
    let mut out = lines.join("\n");
    out.push('\n');
    if let Some(at) = cut {
        let mut at = at % (out.len() + 1);
        while !out.is_char_boundary(at) {
            at -= 1;
        }
        out.truncate(at);
    }
    out
}

struct Corpus {
    traces: Vec<(String, Vec<serde_json::Value>)>,
    dir: tempfile::TempDir,
}

fn corpus() -> Corpus {
    let dir = tempfile::tempdir().unwrap();
    let traces = [
        TaskId::ArmBasic,
        TaskId::NavBasic,
        TaskId::PaintBasic,
        TaskId::StackMultiplePerturbed,
    ]
    .into_iter()
    .map(|t| real_trace(t, dir.path()))
    .collect();
    Corpus { traces, dir }
}

fn case_path(c: &Corpus) -> PathBuf {
    c.dir
        .path()
        .join(format!("case-{:?}.jsonl", std::thread::current().id()))
}

#[test]
fn real_traces_read_back_whole() {
    let c = corpus();
    let n = c.traces.len();
    fuzz("trace/roundtrip", 0.05, 0..n, |&i| {
        let (text, events) = &c.traces[i];
        let path = case_path(&c);
        std::fs::write(&path, text).unwrap();
        let read = trace::read(&path).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let read: Vec<serde_json::Value> = read
            .iter()
            .map(|e| serde_json::to_value(e).unwrap())
            .collect();
        prop_assert_eq!(&read, events);
        prop_assert!(ReplayLlm::open(&path).is_ok());
        Ok(())
    });
}

#[test]
fn damaged_traces_are_read_or_refused() {
    let c = corpus();
    let n = c.traces.len();
    fuzz("trace/damaged", 0.1, (0..n, line_edits()), |(i, edits)| {
        let text = damage(&c.traces[*i].0, edits);
        let path = case_path(&c);
        std::fs::write(&path, &text).unwrap();
        if let Ok(events) = trace::read(&path) {
            prop_assert!(events.len() <= text.lines().count());
        }
        if let Ok(replay) = ReplayLlm::open(&path) {
            prop_assert!(replay.len() <= text.lines().count());
        }
        Ok(())
    });
}
