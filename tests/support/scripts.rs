//! Scripted inputs that take every agent through a failed first attempt to success on any
//! configuration: the model's answers, the lines a person types, the scripted agent's list.
//! Plans come from the environment's solver; prompts are never quoted.

use infoseeker::agent::{AgentConfig, AgentKind};
use infoseeker::env::{Env, Family, TaskId};
use serde_json::json;

/// An action that is answered as invalid: a failed step that changes nothing.
pub const INVALID: &str = "Jump over the moon";

/// An agent with its command-line switches.
#[derive(Clone, Copy, Debug)]
pub struct Variant {
    pub agent: AgentKind,
    pub switches: &'static [&'static str],
}

const fn v(agent: AgentKind, switches: &'static [&'static str]) -> Variant {
    Variant { agent, switches }
}

/// Every agent of the benchmark, with InfoSeeker's ablations and extension and a baseline
/// with `--uncertain-prompt`.
pub const VARIANTS: [Variant; 15] = [
    v(AgentKind::Infoseeker, &[]),
    v(AgentKind::Infoseeker, &["--no-seek"]),
    v(AgentKind::Infoseeker, &["--no-extract"]),
    v(AgentKind::Infoseeker, &["--no-seek", "--no-extract"]),
    v(AgentKind::Infoseeker, &["--keep-insights"]),
    v(AgentKind::React, &[]),
    v(AgentKind::React, &["--uncertain-prompt"]),
    v(AgentKind::Adaplanner, &[]),
    v(AgentKind::Llm3Backtrack, &[]),
    v(AgentKind::Llm3Scratch, &[]),
    v(AgentKind::Vanilla, &[]),
    v(AgentKind::Icl, &[]),
    v(AgentKind::Human, &[]),
    v(AgentKind::Scripted, &[]),
    v(AgentKind::Bayes, &[]),
];

impl Variant {
    /// `infoseeker --no-seek`.
    pub fn name(&self) -> String {
        std::iter::once(self.agent.as_str())
            .chain(self.switches.iter().copied())
            .collect::<Vec<_>>()
            .join(" ")
    }

    fn has(&self, switch: &str) -> bool {
        self.switches.contains(&switch)
    }

    /// The agent's configuration these switches give (the script aside).
    pub fn config(&self) -> AgentConfig {
        AgentConfig {
            no_seek: self.has("--no-seek"),
            no_extract: self.has("--no-extract"),
            keep_insights: self.has("--keep-insights"),
            uncertain_prompt: self.has("--uncertain-prompt"),
            script: Vec::new(),
        }
    }
}

/// A state-preserving probe for the seeking plan.
pub fn probe(task: TaskId) -> &'static str {
    match task.family() {
        Family::Arm => "Check",
        Family::Nav => "check",
        Family::Paint => "Check A",
        _ => "check inventory",
    }
}

/// The solver's plan for the instance, from its initial state.
pub fn solution(task: TaskId, index: usize) -> Vec<String> {
    Env::open(task, index)
        .unwrap_or_else(|e| panic!("{task} {index}: {e}"))
        .solve()
        .expect("certified instances are solvable")
}

/// A planner's answer with `plan` under `key`, wrapped in prose and a code fence.
pub fn plan_answer(key: &str, plan: &[String]) -> String {
    format!(
        "Here you go:\n```json\n{}\n```",
        json!({"Reasoning": "use what was learned", key: plan})
    )
}

/// The Python call for one action of the solution plan (the API of prompts/adaplanner/api_*).
pub fn python_call(action: &str) -> String {
    let w: Vec<&str> = action.split_whitespace().collect();
    let q = |s: &str| format!("\"{s}\"");
    match w.as_slice() {
        ["Move", x, y] => format!("agent.move({x}, {y})"),
        ["Add", t, "to", c] => format!("agent.add({}, {})", q(t), q(c)),
        ["Clean", c] => format!("agent.clean({})", q(c)),
        ["pick", "up"] => "agent.pick_up()".to_string(),
        ["pick", "up", c, "from", "stack", n] => format!("agent.pick_up({}, {n})", q(c)),
        ["pick", "up", c, "from", "inventory"] => format!("agent.pick_up({}, \"inventory\")", q(c)),
        ["place", c, "on", "stack", n] => format!("agent.place({}, {n})", q(c)),
        ["place", c, "in", "inventory"] => format!("agent.place({}, \"inventory\")", q(c)),
        [dir] => format!("agent.{dir}()"),
        _ => panic!("no Python call for {action}"),
    }
}

/// The Python call of [`probe`].
pub fn probe_call(task: TaskId) -> &'static str {
    match task.family() {
        Family::Arm | Family::Nav => "agent.check()",
        Family::Paint => "agent.check(\"A\")",
        _ => "agent.check_inventory()",
    }
}

/// AdaPlanner's first solution (a probe, then a failed assertion at step 2) and its fix
/// (the probe, then the plan from step 2).
pub fn adaplanner_solutions(task: TaskId, plan: &[String]) -> (String, String) {
    let first = format!(
        "```python\ndef solution(agent, start_from=1):\n    if start_from <= 1:\n        # [Step 1] look\n        observation = {}\n    if start_from <= 2:\n        # [Step 2] a wrong expectation\n        assert False, f'ERROR in [Step 2]: not what I expected'\n```",
        probe_call(task)
    );
    let body: String = plan
        .iter()
        .map(|a| format!("        {}\n", python_call(a)))
        .collect();
    let second = format!(
        "def solution(agent, start_from=1):\n    if start_from <= 1:\n        # [Step 1] look\n        observation = {}\n    if start_from <= 2:\n        # [Step 2] do it\n{body}",
        probe_call(task)
    );
    (first, second)
}

/// What drives a variant through a failed first attempt to success on instance 0 of `task`:
/// the model's answers; for `human` the lines typed, for `scripted` its script; nothing for
/// `bayes`.
pub fn inputs(v: &Variant, task: TaskId) -> Vec<String> {
    let plan = solution(task, 0);
    let bad = vec![INVALID.to_string()];
    let seek = |actions: &[&str]| {
        json!({"Reasoning": "test the controls", "Steps": [
            {"Goal": "look", "Action Plan": actions},
            {"Goal": "try something odd", "Action Plan": [INVALID]}
        ]})
        .to_string()
    };
    let p = probe(task);
    let cfg = v.config();
    match v.agent {
        AgentKind::Infoseeker => {
            let mut a = Vec::new();
            for (attempt, task_plan) in [(1, &bad), (2, &plan)] {
                if !cfg.no_seek {
                    a.push(seek(&[p]));
                }
                // Extraction runs once there is a history: from the start when seeking, from
                // the second attempt (the first attempt's task execution) without it.
                if !cfg.no_extract && (!cfg.no_seek || attempt == 2) {
                    a.push(format!("- insight of attempt {attempt}"));
                }
                a.push(plan_answer("Solution Plan", task_plan));
            }
            a
        }
        AgentKind::Vanilla => vec![
            plan_answer("Solution Plan", &bad),
            plan_answer("Solution Plan", &plan),
        ],
        AgentKind::Icl => vec![
            plan_answer("Full Plan", &bad),
            plan_answer("Full Plan", &plan),
        ],
        AgentKind::Llm3Backtrack | AgentKind::Llm3Scratch => {
            // The rollout stops at the invalid action; the environment is reset after it.
            let first = vec![INVALID.to_string(), plan[0].clone()];
            vec![
                plan_answer("Full Plan", &first),
                plan_answer("Full Plan", &plan),
            ]
        }
        AgentKind::React => {
            // A thought (its second line is cut), an invalid action, an empty answer, the plan.
            let mut a = vec![
                "think: I should look first.\nand this line is not read".to_string(),
                format!("> {p}"),
                INVALID.to_string(),
                String::new(),
            ];
            a.extend(plan.iter().map(|x| format!("> {x}")));
            a
        }
        AgentKind::Adaplanner => {
            // The first solution and the code check's verdict on it; after its failed
            // assertion, a fix without code; then the first solution again; after its
            // failure, the solution, and where that revision starts.
            let (first, second) = adaplanner_solutions(task, &plan);
            vec![
                first.clone(),
                "[Decision] No".to_string(),
                "I cannot write code.".to_string(),
                first,
                second,
                "The revision starts at [Step 2].".to_string(),
            ]
        }
        AgentKind::Human | AgentKind::Scripted => {
            let mut a = vec![
                INVALID.to_string(),
                p.to_string(),
                "think: now the plan".to_string(),
            ];
            a.extend(plan);
            a
        }
        AgentKind::Bayes => Vec::new(),
    }
}
