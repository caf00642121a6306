//! The report over one or more store files: rows agent × model (× non-default setting),
//! columns the eleven configurations; success rates with Wilson intervals, mean steps to
//! success, where the goal was reached (seeking or task plan), how episodes ended, and the
//! success-versus-steps and -attempts curves.

use super::chart::{Series, line_chart};
use super::matrix::prompts_hash;
use super::wilson::{Z95, wilson};
use crate::env::TaskId;
use crate::store::migrate::{StoreError, open_read_only};
use crate::store::results::{EpisodeRecord, FINISHED, load_episodes};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::Path;

/// Episode rows merged from several files: each episode once (shards are disjoint; the same
/// file given twice, or overlapping runs, count once, a finished row winning).
#[derive(Clone, Debug, Default)]
pub struct Merged {
    pub episodes: Vec<EpisodeRecord>,
    /// Rows seen more than once across the files.
    pub duplicates: usize,
}

/// Reads and merges the store files.
pub fn load(paths: &[impl AsRef<Path>]) -> Result<Merged, StoreError> {
    let mut by_key: BTreeMap<String, EpisodeRecord> = BTreeMap::new();
    let mut duplicates = 0;
    for p in paths {
        let conn = open_read_only(p.as_ref())?;
        for row in load_episodes(&conn)? {
            match by_key.get(&row.episode_key) {
                None => {
                    by_key.insert(row.episode_key.clone(), row);
                }
                Some(old) => {
                    duplicates += 1;
                    if old.status != FINISHED && row.status == FINISHED {
                        by_key.insert(row.episode_key.clone(), row);
                    }
                }
            }
        }
    }
    Ok(Merged {
        episodes: by_key.into_values().collect(),
        duplicates,
    })
}

/// What a row of the table stands for.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RowKey {
    /// Position of the agent in `AgentKind::ALL` (the row order).
    pub order: usize,
    /// The agent with its switches, e.g. `infoseeker (no seek)`.
    pub agent: String,
    pub model: String,
    /// Budgets and options that differ from the defaults, e.g. `wall clock 60 s`.
    pub setting: String,
}

/// One cell: a configuration's episodes for one row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cell {
    pub successes: u64,
    pub n: u64,
    /// Successes whose goal first held during an information-seeking plan.
    pub seek: u64,
    /// Successes whose goal first held during a task plan (or another agent's action).
    pub task: u64,
    /// Sum of steps over the successful episodes.
    steps_to_success: u64,
}

impl Cell {
    pub fn rate(&self) -> Option<f64> {
        (self.n > 0).then(|| self.successes as f64 / self.n as f64)
    }
    pub fn interval(&self) -> (f64, f64) {
        wilson(self.successes, self.n, Z95)
    }
    pub fn mean_steps_to_success(&self) -> Option<f64> {
        (self.successes > 0).then(|| self.steps_to_success as f64 / self.successes as f64)
    }
    /// Successes stored without their phase (InfoSeeker rows of stores from before it was
    /// recorded).
    pub fn phase_unknown(&self) -> u64 {
        self.successes.saturating_sub(self.seek + self.task)
    }
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Row {
    pub cells: BTreeMap<TaskId, Cell>,
    /// Finished episodes by how they stopped (`success`, `step_budget`, ...).
    pub stops: BTreeMap<String, u64>,
    /// Failures by the ideal observer's category, where recorded.
    pub failures: BTreeMap<String, u64>,
    /// Episodes stored but not finished (model errors, errors): retried by a rerun.
    pub unfinished: u64,
    /// For each finished episode: the step and attempt of its success, if any.
    points: Vec<(Option<i64>, Option<i64>)>,
    max_steps: i64,
    max_attempts: i64,
}

impl Row {
    pub fn total(&self) -> Cell {
        let mut t = Cell::default();
        for c in self.cells.values() {
            t.successes += c.successes;
            t.n += c.n;
            t.seek += c.seek;
            t.task += c.task;
            t.steps_to_success += c.steps_to_success;
        }
        t
    }

    /// Fraction of the row's episodes that succeeded within k steps, k = 0..=K_max.
    pub fn success_vs_steps(&self) -> Vec<(f64, f64)> {
        curve(self.points.iter().map(|p| p.0), 0, self.max_steps)
    }

    /// Fraction that succeeded within a planning attempts, a = 1..=N_max.
    pub fn success_vs_attempts(&self) -> Vec<(f64, f64)> {
        curve(self.points.iter().map(|p| p.1), 1, self.max_attempts)
    }
}

fn curve(points: impl Iterator<Item = Option<i64>> + Clone, from: i64, to: i64) -> Vec<(f64, f64)> {
    let n = points.clone().count();
    if n == 0 {
        return Vec::new();
    }
    let mut at: BTreeMap<i64, usize> = BTreeMap::new();
    for p in points.flatten() {
        *at.entry(p).or_default() += 1;
    }
    let mut acc = at.range(..from).map(|(_, c)| c).sum::<usize>();
    (from..=to.max(from))
        .map(|k| {
            acc += at.get(&k).copied().unwrap_or(0);
            (k as f64, acc as f64 / n as f64)
        })
        .collect()
}

/// The whole report, ready to print.
#[derive(Clone, Debug, Default)]
pub struct Report {
    pub rows: BTreeMap<RowKey, Row>,
    pub duplicates: usize,
}

fn agent_label(agent: &str, config_json: &str) -> String {
    let map: BTreeMap<String, serde_json::Value> =
        serde_json::from_str(config_json).unwrap_or_default();
    let mut parts: Vec<String> = Vec::new();
    for (k, v) in &map {
        if k == "script" {
            let text = v.to_string();
            let h = sha2::Digest::finalize(<sha2::Sha256 as sha2::Digest>::new_with_prefix(text));
            parts.push(format!("script {}", &hex::encode(h)[..6]));
        } else if v == &serde_json::Value::Bool(true) {
            parts.push(k.replace('_', " "));
        }
    }
    if parts.is_empty() {
        agent.to_string()
    } else {
        format!("{agent} ({})", parts.join(", "))
    }
}

fn setting_label(e: &EpisodeRecord, builtin_prompts: &str) -> String {
    let mut parts = Vec::new();
    if e.max_steps != 100 {
        parts.push(format!("K_max {}", e.max_steps));
    }
    if e.max_attempts != 20 {
        parts.push(format!("N_max {}", e.max_attempts));
    }
    if let Some(ms) = e.wall_clock_ms {
        parts.push(format!("wall clock {} s", ms as f64 / 1000.0));
    }
    let generation: BTreeMap<String, serde_json::Value> =
        serde_json::from_str(&e.generation).unwrap_or_default();
    for (k, v) in &generation {
        match v {
            serde_json::Value::Null | serde_json::Value::Bool(false) => {}
            serde_json::Value::Bool(true) => parts.push(k.replace('_', " ")),
            other => parts.push(format!("{} {other}", k.replace('_', " "))),
        }
    }
    if e.prompts != builtin_prompts {
        parts.push(format!("prompts {}", &e.prompts[..e.prompts.len().min(6)]));
    }
    parts.join(", ")
}

/// Aggregates the merged rows; every player's episodes pool into their agent's row.
pub fn build(merged: &Merged) -> Report {
    build_by(merged, false)
}

/// Aggregates the merged rows; with `by_player`, the episodes played by hand make one row per
/// player (`human: alice`).
pub fn build_by(merged: &Merged, by_player: bool) -> Report {
    let builtin = prompts_hash(&crate::prompt::PromptSet::builtin());
    let order: HashMap<&str, usize> = crate::agent::AgentKind::ALL
        .iter()
        .enumerate()
        .map(|(i, a)| (a.as_str(), i))
        .collect();
    let mut rows: BTreeMap<RowKey, Row> = BTreeMap::new();
    for e in &merged.episodes {
        let key = RowKey {
            order: order.get(e.agent.as_str()).copied().unwrap_or(usize::MAX),
            agent: match e.player.as_deref().filter(|_| by_player) {
                Some(p) => format!("{}: {p}", agent_label(&e.agent, &e.agent_config)),
                None => agent_label(&e.agent, &e.agent_config),
            },
            model: e.model.clone(),
            setting: setting_label(e, &builtin),
        };
        let row = rows.entry(key).or_default();
        if e.status != FINISHED {
            row.unfinished += 1;
            continue;
        }
        let Ok(task) = e.task.parse::<TaskId>() else {
            row.unfinished += 1;
            continue;
        };
        let success = e.success.unwrap_or(false);
        let cell = row.cells.entry(task).or_default();
        cell.n += 1;
        if success {
            cell.successes += 1;
            cell.steps_to_success += e.steps.unwrap_or(0).max(0) as u64;
            match e.success_phase.as_deref() {
                Some("seek") => cell.seek += 1,
                Some("task") => cell.task += 1,
                _ => {}
            }
        }
        *row.stops
            .entry(e.stop.clone().unwrap_or_else(|| "unknown".into()))
            .or_default() += 1;
        if let Some(f) = &e.failure {
            *row.failures.entry(f.clone()).or_default() += 1;
        }
        row.points.push(if success {
            (e.success_step, e.success_attempt)
        } else {
            (None, None)
        });
        row.max_steps = row.max_steps.max(e.max_steps);
        row.max_attempts = row.max_attempts.max(e.max_attempts);
    }
    Report {
        rows,
        duplicates: merged.duplicates,
    }
}

fn pct(x: f64) -> String {
    format!("{:.0}", x * 100.0)
}

fn md_row(cells: &[String]) -> String {
    format!("| {} |\n", cells.join(" | "))
}

impl Report {
    fn has_settings(&self) -> bool {
        self.rows.keys().any(|k| !k.setting.is_empty())
    }

    fn head(&self) -> Vec<String> {
        let mut h = vec!["agent".to_string(), "model".to_string()];
        if self.has_settings() {
            h.push("setting".to_string());
        }
        h
    }

    fn lead(&self, k: &RowKey) -> Vec<String> {
        let mut v = vec![k.agent.clone(), k.model.clone()];
        if self.has_settings() {
            v.push(k.setting.clone());
        }
        v
    }

    fn series(&self, attempts: bool) -> Vec<Series> {
        self.rows
            .iter()
            .filter(|(_, r)| r.total().n > 0)
            .map(|(k, r)| Series {
                label: label_of(k),
                points: if attempts {
                    r.success_vs_attempts()
                } else {
                    r.success_vs_steps()
                },
            })
            .collect()
    }

    /// Success rate versus interaction steps, one series per row.
    pub fn steps_series(&self) -> Vec<Series> {
        self.series(false)
    }

    /// Success rate versus planning attempts, one series per row.
    pub fn attempts_series(&self) -> Vec<Series> {
        self.series(true)
    }

    /// The table's task columns: the eleven configurations, then any bridged task stored.
    fn columns(&self) -> Vec<TaskId> {
        let mut cols = TaskId::ALL.to_vec();
        for r in self.rows.values() {
            for t in r.cells.keys() {
                if t.bridged().is_some() && !cols.contains(t) {
                    cols.push(*t);
                }
            }
        }
        cols
    }

    /// What the figures cannot say about bridged tasks, when the report has any.
    fn bridged_caveat(&self) -> Option<&'static str> {
        self.columns()
            .iter()
            .any(|t| t.bridged().is_some())
            .then_some(
                "Bridged tasks have no hypothesis space: the reference agent does not run on them \
             and the ideal observer is absent, so they have no bits per step and no failure \
             category.\n",
            )
    }

    /// Table 1: success rates with Wilson 95% intervals and n, in percent.
    pub fn success_table_md(&self) -> String {
        let mut head = self.head();
        head.extend(self.columns().iter().map(|t| t.as_str().to_string()));
        head.push("all".to_string());
        let mut out = md_row(&head);
        out.push_str(&md_row(&vec!["---".to_string(); head.len()]));
        for (k, r) in &self.rows {
            let mut cells = self.lead(k);
            let fmt = |c: &Cell| match c.rate() {
                Some(p) => {
                    let (lo, hi) = c.interval();
                    format!("{} [{}–{}] n={}", pct(p), pct(lo), pct(hi), c.n)
                }
                None => "–".to_string(),
            };
            for t in self.columns() {
                cells.push(r.cells.get(&t).map_or("–".to_string(), fmt));
            }
            cells.push(fmt(&r.total()));
            out.push_str(&md_row(&cells));
        }
        out
    }

    /// Mean interaction steps of the successful episodes.
    pub fn steps_table_md(&self) -> String {
        let mut head = self.head();
        head.extend(self.columns().iter().map(|t| t.as_str().to_string()));
        head.push("all".to_string());
        let mut out = md_row(&head);
        out.push_str(&md_row(&vec!["---".to_string(); head.len()]));
        let fmt = |c: Option<&Cell>| {
            c.and_then(Cell::mean_steps_to_success)
                .map_or("–".to_string(), |m| format!("{m:.1}"))
        };
        for (k, r) in &self.rows {
            let mut cells = self.lead(k);
            for t in self.columns() {
                cells.push(fmt(r.cells.get(&t)));
            }
            cells.push(fmt(Some(&r.total())));
            out.push_str(&md_row(&cells));
        }
        out
    }

    /// Successes by where the goal first held: `seek n / task n` (and `unknown n` for
    /// successes stored without it).
    pub fn phases_table_md(&self) -> String {
        let mut head = self.head();
        head.extend(self.columns().iter().map(|t| t.as_str().to_string()));
        head.push("all".to_string());
        let mut out = md_row(&head);
        out.push_str(&md_row(&vec!["---".to_string(); head.len()]));
        let fmt = |c: &Cell| {
            if c.n == 0 {
                return "–".to_string();
            }
            let mut s = format!("seek {} / task {}", c.seek, c.task);
            if c.phase_unknown() > 0 {
                let _ = write!(s, " / unknown {}", c.phase_unknown());
            }
            s
        };
        for (k, r) in &self.rows {
            let mut cells = self.lead(k);
            for t in self.columns() {
                cells.push(r.cells.get(&t).map_or("–".to_string(), fmt));
            }
            cells.push(fmt(&r.total()));
            out.push_str(&md_row(&cells));
        }
        out
    }

    /// How the finished episodes ended, and the failure categories where recorded.
    pub fn endings_table_md(&self) -> String {
        let stops: std::collections::BTreeSet<&String> =
            self.rows.values().flat_map(|r| r.stops.keys()).collect();
        let failures: std::collections::BTreeSet<&String> =
            self.rows.values().flat_map(|r| r.failures.keys()).collect();
        let mut head = self.head();
        head.push("finished".to_string());
        head.extend(stops.iter().map(|s| s.replace('_', " ")));
        head.extend(failures.iter().map(|f| format!("{f} failure")));
        head.push("unfinished".to_string());
        let mut out = md_row(&head);
        out.push_str(&md_row(&vec!["---".to_string(); head.len()]));
        for (k, r) in &self.rows {
            let mut cells = self.lead(k);
            cells.push(r.total().n.to_string());
            cells.extend(
                stops
                    .iter()
                    .map(|s| r.stops.get(*s).copied().unwrap_or(0).to_string()),
            );
            cells.extend(
                failures
                    .iter()
                    .map(|f| r.failures.get(*f).copied().unwrap_or(0).to_string()),
            );
            cells.push(r.unfinished.to_string());
            out.push_str(&md_row(&cells));
        }
        out
    }

    /// The whole report as Markdown, with the curves as text charts.
    pub fn markdown(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "## Success rate, % [Wilson 95% interval] n\n\n{}",
            self.success_table_md()
        );
        let _ = writeln!(
            out,
            "## Successes by where the goal was reached: information-seeking plan (seek) or task plan (task)\n\n{}",
            self.phases_table_md()
        );
        let _ = writeln!(
            out,
            "## Mean interaction steps to success\n\n{}",
            self.steps_table_md()
        );
        let _ = writeln!(out, "## How episodes ended\n\n{}", self.endings_table_md());
        let unfinished: u64 = self.rows.values().map(|r| r.unfinished).sum();
        if unfinished > 0 {
            let _ = writeln!(
                out,
                "{unfinished} episodes are stored unfinished (model or run errors) and are not counted; rerunning the bench retries them.\n"
            );
        }
        if let Some(caveat) = self.bridged_caveat() {
            let _ = writeln!(out, "{caveat}");
        }
        if self.duplicates > 0 {
            let _ = writeln!(
                out,
                "{} episodes appeared in more than one file and were counted once.\n",
                self.duplicates
            );
        }
        let _ = writeln!(
            out,
            "## Success versus interaction steps\n\n```text\n{}```\n",
            line_chart(
                "success rate",
                "interaction steps",
                &self.steps_series(),
                64,
                14
            )
        );
        let _ = writeln!(
            out,
            "## Success versus planning attempts\n\n```text\n{}```\n",
            line_chart(
                "success rate",
                "planning attempts",
                &self.attempts_series(),
                64,
                14
            )
        );
        out
    }

    /// Table 1 as CSV: per configuration the rate, the interval bounds and n (fractions), the
    /// mean steps to success; then, per configuration, the successes by phase.
    pub fn csv(&self) -> String {
        let mut head = vec![
            "agent".to_string(),
            "model".to_string(),
            "setting".to_string(),
        ];
        for t in self.columns().iter().map(|t| t.as_str()).chain(["all"]) {
            for suffix in ["rate", "low", "high", "n", "mean_steps_to_success"] {
                head.push(format!("{t} {suffix}"));
            }
        }
        for t in self.columns().iter().map(|t| t.as_str()).chain(["all"]) {
            for suffix in [
                "successes_seek",
                "successes_task",
                "successes_phase_unknown",
            ] {
                head.push(format!("{t} {suffix}"));
            }
        }
        let mut out = csv_line(&head);
        for (k, r) in &self.rows {
            let mut cells = vec![k.agent.clone(), k.model.clone(), k.setting.clone()];
            let total = r.total();
            let all: Vec<Cell> = self
                .columns()
                .iter()
                .map(|t| r.cells.get(t).cloned().unwrap_or_default())
                .chain([total])
                .collect();
            for c in &all {
                match c.rate() {
                    Some(p) => {
                        let (lo, hi) = c.interval();
                        cells.push(format!("{p:.4}"));
                        cells.push(format!("{lo:.4}"));
                        cells.push(format!("{hi:.4}"));
                        cells.push(c.n.to_string());
                        cells.push(
                            c.mean_steps_to_success()
                                .map_or(String::new(), |m| format!("{m:.2}")),
                        );
                    }
                    None => cells.extend(
                        std::iter::repeat_n(String::new(), 3).chain(["0".into(), String::new()]),
                    ),
                }
            }
            for c in &all {
                cells.extend([c.seek, c.task, c.phase_unknown()].map(|v| v.to_string()));
            }
            out.push_str(&csv_line(&cells));
        }
        out
    }
}

fn label_of(k: &RowKey) -> String {
    let mut s = format!("{} · {}", k.agent, k.model);
    if !k.setting.is_empty() {
        let _ = write!(s, " · {}", k.setting);
    }
    s
}

fn csv_line(cells: &[String]) -> String {
    let quoted: Vec<String> = cells
        .iter()
        .map(|c| {
            if c.contains([',', '"', '\n']) {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.clone()
            }
        })
        .collect();
    format!("{}\n", quoted.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::results::MODEL_ERROR;
    use crate::store::results::tests::record;

    fn rec(key: &str, task: &str, agent: &str, success: bool, step: i64) -> EpisodeRecord {
        let mut r = record(key, FINISHED, success);
        r.task = task.into();
        r.agent = agent.into();
        r.prompts = prompts_hash(&crate::prompt::PromptSet::builtin());
        r.steps = Some(step);
        r.success_step = success.then_some(step);
        r
    }

    #[test]
    fn cells_curves_and_labels_follow_the_rows() {
        let mut eps = vec![
            rec("a", "arm/basic", "bayes", true, 4),
            rec("b", "arm/basic", "bayes", true, 8),
            rec("c", "arm/basic", "bayes", false, 100),
            rec("d", "nav/basic", "bayes", false, 100),
            rec("e", "arm/basic", "scripted", false, 3),
        ];
        let mut err = rec("f", "arm/basic", "bayes", false, 0);
        err.status = MODEL_ERROR.into();
        eps.push(err);
        let report = build(&Merged {
            episodes: eps,
            duplicates: 0,
        });
        assert_eq!(report.rows.len(), 2);
        let agents: Vec<&str> = report.rows.keys().map(|k| k.agent.as_str()).collect();
        assert_eq!(agents, ["bayes", "scripted"], "rows follow AgentKind::ALL");
        let bayes = report.rows.values().next().unwrap();
        let arm = &bayes.cells[&TaskId::ArmBasic];
        assert_eq!((arm.successes, arm.n), (2, 3));
        assert_eq!(arm.mean_steps_to_success(), Some(6.0));
        assert_eq!(bayes.unfinished, 1);
        let curve = bayes.success_vs_steps();
        assert_eq!(curve.len(), 101);
        assert_eq!(curve[3], (3.0, 0.0));
        assert_eq!(curve[4], (4.0, 0.25));
        assert_eq!(curve[100], (100.0, 0.5));
        let md = report.markdown();
        assert!(md.contains("| bayes | none | 67 [21–94] n=3 |"), "{md}");
        let csv = report.csv();
        let bayes_line = csv.lines().find(|l| l.starts_with("bayes,")).unwrap();
        assert!(
            bayes_line.starts_with("bayes,none,,0.6667,0.2077,0.9385,3,6.00,"),
            "{bayes_line}"
        );
        assert_eq!(csv.lines().count(), 3);
        assert_eq!(
            csv.lines().next().unwrap().split(',').count(),
            bayes_line.split(',').count()
        );
    }

    #[test]
    fn players_pool_into_the_human_row_or_split_by_player() {
        let game = |key: &str, player: &str, success: bool| {
            let mut r = rec(key, "nav/perturbed", "human", success, 4);
            r.player = Some(player.to_string());
            r
        };
        let merged = Merged {
            episodes: vec![
                game("a", "alice", true),
                game("b", "bob", false),
                game("c", "alice", true),
            ],
            duplicates: 0,
        };
        let pooled = build(&merged);
        let agents: Vec<&str> = pooled.rows.keys().map(|k| k.agent.as_str()).collect();
        assert_eq!(agents, ["human"]);
        assert_eq!(pooled.rows.values().next().unwrap().total().n, 3);
        let split = build_by(&merged, true);
        let agents: Vec<&str> = split.rows.keys().map(|k| k.agent.as_str()).collect();
        assert_eq!(agents, ["human: alice", "human: bob"]);
        assert!(split.markdown().contains("| human: alice |"));
    }

    #[test]
    fn switches_and_settings_make_their_own_rows() {
        let mut a = rec("a", "arm/basic", "infoseeker", true, 4);
        a.model = "openai:x".into();
        let mut b = a.clone();
        b.episode_key = "b".into();
        b.agent_config = r#"{"no_seek":true}"#.into();
        let mut c = a.clone();
        c.episode_key = "c".into();
        c.wall_clock_ms = Some(60_000);
        let report = build(&Merged {
            episodes: vec![a, b, c],
            duplicates: 0,
        });
        let labels: Vec<(String, String)> = report
            .rows
            .keys()
            .map(|k| (k.agent.clone(), k.setting.clone()))
            .collect();
        assert_eq!(
            labels,
            vec![
                ("infoseeker".into(), "".into()),
                ("infoseeker".into(), "wall clock 60 s".into()),
                ("infoseeker (no seek)".into(), "".into()),
            ]
        );
        assert!(
            report
                .success_table_md()
                .starts_with("| agent | model | setting |")
        );
    }

    #[test]
    fn successes_are_counted_by_where_the_goal_was_reached() {
        let with = |key: &str, task: &str, phase: Option<&str>, success: bool| {
            let mut r = rec(key, task, "infoseeker", success, 5);
            r.model = "openai:x".into();
            r.success_phase = phase.map(str::to_string);
            r
        };
        let report = build(&Merged {
            episodes: vec![
                with("a", "arm/basic", Some("seek"), true),
                with("b", "arm/basic", Some("task"), true),
                with("c", "arm/basic", Some("task"), true),
                with("d", "arm/basic", None, false),
                with("e", "paint/basic", Some("seek"), true),
                // A success stored before the phase was recorded.
                with("f", "paint/basic", None, true),
                rec("g", "nav/basic", "bayes", true, 9),
            ],
            duplicates: 0,
        });
        let md = report.phases_table_md();
        let line = |agent: &str| {
            md.lines()
                .find(|l| l.starts_with(&format!("| {agent} |")))
                .unwrap_or_else(|| panic!("no {agent} row in\n{md}"))
                .to_string()
        };
        // Columns: agent, model, the eleven configurations, all.
        let cells = |l: String| -> Vec<String> {
            l.trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect()
        };
        let info = cells(line("infoseeker"));
        assert_eq!(info.len(), 2 + 11 + 1);
        assert_eq!(info[2], "seek 1 / task 2", "arm/basic");
        assert_eq!(info[4], "seek 1 / task 0 / unknown 1", "paint/basic");
        assert_eq!(info[3], "–", "arm/perturbed has no episodes");
        assert_eq!(info[13], "seek 2 / task 2 / unknown 1", "all");
        let bayes = cells(line("bayes"));
        assert_eq!(bayes[7], "seek 0 / task 1", "nav/basic");
        assert!(
            report
                .markdown()
                .contains("## Successes by where the goal was reached")
        );
        let csv = report.csv();
        let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let row: Vec<&str> = csv
            .lines()
            .find(|l| l.starts_with("infoseeker,"))
            .unwrap()
            .split(',')
            .collect();
        assert_eq!(head.len(), row.len());
        let col = |name: &str| row[head.iter().position(|h| *h == name).unwrap()];
        assert_eq!(col("arm/basic successes_seek"), "1");
        assert_eq!(col("arm/basic successes_task"), "2");
        assert_eq!(col("paint/basic successes_phase_unknown"), "1");
        assert_eq!(col("all successes_seek"), "2");
        assert_eq!(col("arm/basic n"), "4");
    }
}
