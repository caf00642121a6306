//! The module graph of `src/` has no cycle: with each top-level folder and top-level file as a
//! node and every `crate::` path in its code as an edge, lower layers never reach higher ones.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file below `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source folder") {
        let path = entry.expect("folder entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The node a file belongs to: its top-level folder under `src/`, or its own name.
fn node(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("inside src");
    let first = rel.components().next().expect("non-empty path");
    let name = first.as_os_str().to_string_lossy();
    name.trim_end_matches(".rs").to_string()
}

/// The code of a file without its comments (so that prose naming a module is no edge).
fn code(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules a file's code names through `crate::`, including `use crate::{a, b}`.
fn targets(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        let group = rest.strip_prefix('{');
        let names: Vec<&str> = match group {
            Some(g) => g
                .split('}')
                .next()
                .unwrap_or("")
                .split(',')
                .map(|n| n.trim().split("::").next().unwrap_or("").trim())
                .collect(),
            None => vec![
                rest.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .next()
                    .unwrap_or(""),
            ],
        };
        out.extend(
            names
                .into_iter()
                .filter(|n| !n.is_empty())
                .map(str::to_string),
        );
    }
    out
}

/// A cycle through `start`, if the graph has one.
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|p| p == n) {
            let mut c = path[at..].to_vec();
            c.push(n.to_string());
            return Some(c);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for m in graph.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for n in graph.keys() {
        if let Some(c) = visit(n, graph, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in files {
        let from = node(&src, &f);
        if from == "lib" || from == "main" {
            continue; // the crate root declares every module; main uses the library by name
        }
        let text = std::fs::read_to_string(&f).expect("readable source");
        let to = targets(&code(&text));
        let edges = graph.entry(from.clone()).or_default();
        edges.extend(to.into_iter().filter(|t| *t != from));
    }
    graph
}

#[test]
fn the_module_graph_of_src_has_no_cycle() {
    let g = graph();
    assert!(g.len() > 8, "the graph was read: {g:?}");
    if let Some(c) = cycle(&g) {
        panic!("the modules import each other: {}", c.join(" -> "));
    }
}

#[test]
fn the_cycle_check_finds_a_cycle_and_reads_grouped_imports() {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let edges = targets(&code(
        "use crate::{env::Env, llm};\nlet x = crate::agent::run(); // crate::tui\n",
    ));
    assert_eq!(
        edges,
        ["agent", "env", "llm"]
            .map(String::from)
            .into_iter()
            .collect()
    );
    g.insert("bayes".into(), edges);
    g.insert("agent".into(), ["bayes".to_string()].into_iter().collect());
    assert_eq!(
        cycle(&g),
        Some(vec!["agent".into(), "bayes".into(), "agent".into()])
    );
}
