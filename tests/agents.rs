//! Every agent driven by scripted model answers through the real runner and Ctx: success on
//! every family, each failure path, Algorithm 1's history rule, determinism and replay.

use infoseeker::agent::{AgentConfig, AgentKind, EpisodeSpec, Limits, run_episode};
use infoseeker::env::TaskId;
use infoseeker::llm::scripted::ScriptedLlm;
use infoseeker::llm::{Llm, LlmError};
use infoseeker::trace::{Event, NoteKind, Phase, StopReason};
use serde_json::json;
use std::sync::Arc;

#[path = "support/scripts.rs"]
mod scripts;
use scripts::{
    VARIANTS, Variant, adaplanner_solutions, inputs, plan_answer, probe, python_call, solution,
};

/// Every configuration: each agent must reach a verdict (here, success) on all eleven.
const TASKS: [TaskId; 11] = TaskId::ALL;

fn seek_answer(task: TaskId) -> String {
    json!({"Reasoning": "probe first", "Steps": [{"Goal": "look", "Action Plan": [probe(task)]}]})
        .to_string()
}

async fn run(spec: EpisodeSpec) -> infoseeker::agent::EpisodeResult {
    run_episode(spec).await.expect("episode runs")
}

fn spec_with(
    task: TaskId,
    agent: AgentKind,
    answers: Vec<String>,
) -> (EpisodeSpec, Arc<ScriptedLlm>) {
    let llm = Arc::new(ScriptedLlm::new(answers));
    let mut spec = EpisodeSpec::new(task, 0, agent);
    spec.llm = Some(llm.clone() as Arc<dyn Llm>);
    (spec, llm)
}

fn actions(events: &[Event]) -> Vec<(Phase, String)> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Action { phase, action, .. } => Some((*phase, action.clone())),
            _ => None,
        })
        .collect()
}

#[tokio::test]
async fn infoseeker_succeeds_on_every_family() {
    for task in TASKS {
        let plan = solution(task, 0);
        let answers = vec![
            seek_answer(task),
            "- nothing unexpected".to_string(),
            plan_answer("Solution Plan", &plan),
        ];
        let (spec, _) = spec_with(task, AgentKind::Infoseeker, answers);
        let r = run(spec).await;
        assert!(r.summary.success, "{task}: {:?}", r.summary);
        assert_eq!(r.summary.attempts, 1);
        assert_eq!(r.summary.llm_calls, 3);
        let acts = actions(&r.events);
        assert_eq!(acts[0], (Phase::Seek, probe(task).to_string()), "{task}");
        assert!(acts[1..].iter().all(|(p, _)| *p == Phase::Plan));
        assert_eq!(r.summary.steps as usize, acts.len());
        assert!(matches!(r.events.last(), Some(Event::Summary(_))));
    }
}

#[tokio::test]
async fn baselines_succeed_on_every_family() {
    for task in TASKS {
        let plan = solution(task, 0);
        // vanilla and icl: one plan.
        for (agent, key) in [
            (AgentKind::Vanilla, "Solution Plan"),
            (AgentKind::Icl, "Full Plan"),
        ] {
            let (spec, _) = spec_with(task, agent, vec![plan_answer(key, &plan)]);
            let r = run(spec).await;
            assert!(r.summary.success, "{agent} {task}: {:?}", r.summary);
        }
        // react: a thought, then one action per call.
        let mut answers = vec!["think: I will follow the obvious route.".to_string()];
        answers.extend(plan.iter().map(|a| format!("> {a}\n")));
        let (spec, _) = spec_with(task, AgentKind::React, answers);
        let r = run(spec).await;
        assert!(r.summary.success, "react {task}: {:?}", r.summary);
        assert_eq!(r.summary.steps as usize, plan.len());
        assert!(
            r.events
                .iter()
                .any(|e| matches!(e, Event::Meta { observation, .. } if observation == "OK."))
        );
        // llm3: a failing first plan, then the solution after a reset.
        for agent in [AgentKind::Llm3Backtrack, AgentKind::Llm3Scratch] {
            let bad = plan_answer(
                "Full Plan",
                &["fly to the moon".to_string(), plan[0].clone()],
            );
            let (spec, _) = spec_with(task, agent, vec![bad, plan_answer("Full Plan", &plan)]);
            let r = run(spec).await;
            assert!(r.summary.success, "{agent} {task}: {:?}", r.summary);
            assert_eq!(r.summary.attempts, 2);
            assert!(
                r.events
                    .iter()
                    .any(|e| matches!(e, Event::Reset { attempt: 2 }))
            );
            // The first rollout stopped at its first failure: the second action never ran.
            assert_eq!(actions(&r.events)[0].1, "fly to the moon");
            assert_eq!(r.summary.steps as usize, 1 + plan.len());
        }
        // scripted
        let mut spec = EpisodeSpec::new(task, 0, AgentKind::Scripted);
        spec.config = AgentConfig {
            script: plan.clone(),
            ..AgentConfig::default()
        };
        assert!(run(spec).await.summary.success, "scripted {task}");
    }
}

#[tokio::test]
async fn human_agent_plays_typed_lines() {
    let task = TaskId::NavBasic;
    let (tx, rx) = tokio::sync::mpsc::channel(64);
    for a in solution(task, 0) {
        tx.send(a).await.unwrap();
    }
    let mut spec = EpisodeSpec::new(task, 0, AgentKind::Human);
    spec.human = Some(rx);
    let r = run(spec).await;
    assert!(r.summary.success);
    assert!(actions(&r.events).iter().all(|(p, _)| *p == Phase::Manual));
}

#[tokio::test]
async fn unparseable_output_costs_the_attempt_not_the_run() {
    let task = TaskId::ArmBasic;
    let plan = solution(task, 0);
    let answers = vec![
        "I would rather not answer in JSON.".to_string(),
        "{\"Reasoning\": \"no plan key\"}".to_string(),
        plan_answer("Solution Plan", &plan),
    ];
    let (mut spec, _) = spec_with(task, AgentKind::Infoseeker, answers);
    spec.config.no_seek = true;
    spec.config.no_extract = true;
    let r = run(spec).await;
    assert!(r.summary.success, "{:?}", r.summary);
    assert_eq!(r.summary.attempts, 3);
    let parse_errors: Vec<&String> = r
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Note {
                kind: NoteKind::ParseError,
                text,
                ..
            } => Some(text),
            _ => None,
        })
        .collect();
    assert_eq!(parse_errors.len(), 2);
    assert!(
        parse_errors[0].contains("I would rather not answer"),
        "raw text is kept"
    );
}

#[tokio::test]
async fn invalid_actions_count_as_steps_and_stop_task_plans() {
    let task = TaskId::PaintBasic;
    let answers = vec![plan_answer(
        "Solution Plan",
        &["Paint the wall".to_string(), "Check A".to_string()],
    )];
    let (mut spec, _) = spec_with(task, AgentKind::Vanilla, answers);
    spec.limits.max_attempts = 1;
    let r = run(spec).await;
    assert!(!r.summary.success);
    assert_eq!(r.summary.stop, StopReason::AttemptBudget);
    assert_eq!(
        r.summary.steps, 1,
        "the failed action counts; the plan stops there"
    );
    assert!(r.events.iter().any(|e| matches!(e, Event::Action { observation, ok: false, .. } if observation.starts_with("Invalid action: 'Paint the wall'"))));
}

#[tokio::test]
async fn seeking_plans_run_through_failures() {
    let task = TaskId::PaintBasic;
    let seek = json!({"Reasoning": "r", "Steps": [{"Goal": "g", "Action Plan": ["Paint it", "Check A", "Check B"]}]}).to_string();
    let (mut spec, _) = spec_with(
        task,
        AgentKind::Infoseeker,
        vec![
            seek,
            "nothing".into(),
            plan_answer("Solution Plan", &solution(task, 0)),
        ],
    );
    spec.limits.max_attempts = 1;
    let r = run(spec).await;
    let seek_actions: Vec<_> = actions(&r.events)
        .into_iter()
        .filter(|(p, _)| *p == Phase::Seek)
        .collect();
    assert_eq!(seek_actions.len(), 3);
    assert!(r.summary.success);
}

#[tokio::test]
async fn a_model_error_mid_episode_ends_it_recorded() {
    let task = TaskId::ArmBasic;
    let llm = Arc::new(ScriptedLlm::with_results(vec![
        Ok(seek_answer(task)),
        Err(LlmError::Server {
            backend: "test".into(),
            status: 503,
            detail: "overloaded".into(),
        }),
    ]));
    let mut spec = EpisodeSpec::new(task, 0, AgentKind::Infoseeker);
    spec.llm = Some(llm);
    let r = run(spec).await;
    assert_eq!(r.summary.stop, StopReason::ModelError);
    assert!(
        r.events
            .iter()
            .any(|e| matches!(e, Event::Llm { error: Some(msg), .. } if msg.contains("503")))
    );
}

#[tokio::test]
async fn step_budget_is_over_the_whole_episode() {
    let task = TaskId::NavBasic;
    let checks: Vec<String> = vec!["check".to_string(); 4];
    let answers: Vec<String> = (0..10)
        .map(|_| plan_answer("Solution Plan", &checks))
        .collect();
    let (mut spec, _) = spec_with(task, AgentKind::Vanilla, answers);
    spec.limits = Limits {
        max_steps: 10,
        ..Limits::default()
    };
    let r = run(spec).await;
    assert_eq!(r.summary.stop, StopReason::StepBudget);
    assert_eq!(r.summary.steps, 10);
    assert_eq!(r.summary.attempts, 3);
}

#[tokio::test]
async fn react_gets_at_most_two_calls_per_step() {
    let task = TaskId::ArmBasic;
    let answers: Vec<String> = (0..50)
        .map(|i| format!("think: still thinking {i}"))
        .collect();
    let (mut spec, _) = spec_with(task, AgentKind::React, answers);
    spec.limits.max_steps = 10;
    let r = run(spec).await;
    assert_eq!(r.summary.stop, StopReason::ModelCallBudget);
    assert_eq!(r.summary.llm_calls, 20);
    assert_eq!(r.summary.steps, 0, "thoughts are not steps");
    // Every ReAct request asks for one line: stop at a line break, at most 100 tokens.
    let asks: Vec<(&Vec<String>, Option<u32>)> = r
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Llm { request, .. } => Some((&request.stop, request.max_tokens)),
            _ => None,
        })
        .collect();
    assert_eq!(asks.len(), 20);
    assert!(
        asks.iter()
            .all(|(s, m)| s.as_slice() == ["\n"] && *m == Some(100)),
        "{asks:?}"
    );
}

/// A model that answers its first calls at once and never answers the next one.
struct Stalls(ScriptedLlm, usize);

#[async_trait::async_trait]
impl Llm for Stalls {
    fn name(&self) -> String {
        "stalls".into()
    }
    async fn complete(
        &self,
        r: &infoseeker::llm::Request,
        s: Option<&infoseeker::llm::TokenSink>,
    ) -> Result<infoseeker::llm::Response, LlmError> {
        if self.0.requests().len() >= self.1 {
            std::future::pending::<()>().await;
        }
        self.0.complete(r, s).await
    }
}

#[tokio::test]
async fn the_wall_clock_budget_cuts_a_model_call_in_flight() {
    let task = TaskId::ArmBasic;
    let answers: Vec<String> = (0..2)
        .map(|_| plan_answer("Solution Plan", &["Check".to_string()]))
        .collect();
    let mut spec = EpisodeSpec::new(task, 0, AgentKind::Vanilla);
    spec.llm = Some(Arc::new(Stalls(ScriptedLlm::new(answers), 2)));
    let budget = std::time::Duration::from_millis(300);
    spec.limits.wall_clock = Some(budget);
    // The third call never returns: only the budget can end the episode.
    let r = run(spec).await;
    assert_eq!(r.summary.stop, StopReason::WallClock);
    assert_eq!(r.summary.llm_calls, 3);
    assert!(u128::from(r.summary.wall_ms) >= budget.as_millis());
    let last_call = r.events.iter().rev().find_map(|e| match e {
        Event::Llm {
            response, error, ..
        } => Some((response.is_none(), error.clone())),
        _ => None,
    });
    assert_eq!(
        last_call,
        Some((
            true,
            Some("the wall-clock budget ran out during the call".to_string())
        ))
    );
}

#[tokio::test]
async fn algorithm_one_resets_the_history_after_planning() {
    // Attempt 1: seek (Check), plan (one failing action). Attempt 2: the seeking prompt must
    // show the attempt-1 task execution and not the attempt-1 seeking actions.
    let task = TaskId::ArmPerturbed;
    let plan = solution(task, 0);
    let answers = vec![
        json!({"Reasoning": "r", "Steps": [{"Goal": "g", "Action Plan": ["Help"]}]}).to_string(),
        "insight one".to_string(),
        plan_answer("Solution Plan", &["Move 9.0 9.0".to_string()]),
        json!({"Reasoning": "r", "Steps": [{"Goal": "g", "Action Plan": ["Check"]}]}).to_string(),
        "insight two".to_string(),
        plan_answer("Solution Plan", &plan),
    ];
    let (spec, llm) = spec_with(task, AgentKind::Infoseeker, answers);
    let r = run(spec).await;
    assert!(r.summary.success, "{:?}", r.summary);
    let reqs = llm.requests();
    let text = |i: usize| reqs[i].messages[0].content.clone();
    // Extraction in attempt 1 sees the seeking action.
    assert!(text(1).contains("Help"));
    // The attempt-2 seeking prompt sees the failed task action, not attempt 1's seeking.
    assert!(text(3).contains("Move 9.0 9.0") && text(3).contains("out of reach"));
    assert!(!text(3).contains("Action: Help"));
    // The attempt-2 extraction sees attempt-1 task execution and attempt-2 seeking.
    assert!(text(4).contains("Move 9.0 9.0") && text(4).contains("Action: Check"));
    // Insights reach the planner.
    assert!(text(5).contains("insight two"));
    // Steps: Help, Move 9 9, Check, then the plan.
    assert_eq!(r.summary.steps as usize, 3 + plan.len());
}

fn strip_times(events: &[Event]) -> Vec<serde_json::Value> {
    events
        .iter()
        .map(|e| {
            let mut v = serde_json::to_value(e).unwrap();
            for key in ["started_at", "wall_ms", "latency_ms"] {
                strip(&mut v, key);
            }
            v
        })
        .collect()
}

fn strip(v: &mut serde_json::Value, key: &str) {
    match v {
        serde_json::Value::Object(m) => {
            m.remove(key);
            m.values_mut().for_each(|x| strip(x, key));
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|x| strip(x, key)),
        _ => {}
    }
}

fn recorded_answers(events: &[Event]) -> Vec<String> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Llm {
                response: Some(r), ..
            } => Some(r.text.clone()),
            _ => None,
        })
        .collect()
}

/// The episode of a variant on `task`, replaying `replay` first when given; its model (when
/// it has one) answers `answers`, its person types `answers`. A replay that does not match
/// the recording fails the test with the runner's words.
async fn episode_of(
    v: &Variant,
    task: TaskId,
    answers: Vec<String>,
    replay: Option<(Vec<Event>, usize)>,
) -> (infoseeker::agent::EpisodeResult, Option<Arc<ScriptedLlm>>) {
    let mut spec = EpisodeSpec::new(task, 0, v.agent);
    spec.config = v.config();
    spec.observer = infoseeker::bayes::observer::for_task(task, 0);
    spec.replay = replay;
    let mut llm = None;
    match v.agent {
        AgentKind::Scripted => spec.config.script = inputs(v, task),
        AgentKind::Human => {
            let (tx, rx) = tokio::sync::mpsc::channel(answers.len().max(1));
            for line in answers {
                tx.send(line).await.unwrap();
            }
            spec.human = Some(rx);
        }
        AgentKind::Bayes => {}
        _ => {
            let l = Arc::new(ScriptedLlm::new(answers));
            spec.llm = Some(l.clone() as Arc<dyn Llm>);
            llm = Some(l);
        }
    }
    let result = run_episode(spec)
        .await
        .unwrap_or_else(|e| panic!("{} on {task}: {e}", v.name()));
    (result, llm)
}

/// The lines a person typed, in order, from a recording.
fn typed_lines(events: &[Event]) -> Vec<String> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Action { action, .. } | Event::Meta { action, .. } => Some(action.clone()),
            _ => None,
        })
        .collect()
}

#[tokio::test]
async fn every_agent_forks_from_every_event_with_the_replayed_prefix_as_recorded() {
    for task in [TaskId::ArmPerturbed, TaskId::NavPerturbed] {
        for v in &VARIANTS {
            let who = format!("{} on {task}", v.name());
            // Record twice: the same inputs give the same trace, times aside.
            let (recorded, _) = episode_of(v, task, inputs(v, task), None).await;
            let (again, _) = episode_of(v, task, inputs(v, task), None).await;
            assert_eq!(
                strip_times(&recorded.events),
                strip_times(&again.events),
                "{who}: same inputs, same trace"
            );
            let s = &recorded.summary;
            assert!(s.success, "{who}: {s:?}");
            // Agents that plan more than once get there after a failed attempt.
            let replans = !matches!(
                v.agent,
                AgentKind::React | AgentKind::Human | AgentKind::Scripted | AgentKind::Bayes
            );
            assert!(!replans || s.attempts >= 2, "{who}: {s:?}");
            let recorded = recorded.events;
            let want = strip_times(&recorded);
            let body = recorded.len() - 2; // the events between header and summary
            for upto in 0..=body {
                let prefix = &recorded[1..=upto];
                let replayed_calls = prefix
                    .iter()
                    .filter(|e| matches!(e, Event::Llm { .. }))
                    .count();
                let rest: Vec<String> = match v.agent {
                    AgentKind::Human => typed_lines(&recorded)
                        .into_iter()
                        .skip(typed_lines(prefix).len())
                        .collect(),
                    _ => recorded_answers(&recorded)
                        .into_iter()
                        .skip(replayed_calls)
                        .collect(),
                };
                let (forked, llm) = episode_of(v, task, rest, Some((recorded.clone(), upto))).await;
                let got = strip_times(&forked.events);
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert_eq!(g, w, "{who}, fork after {upto} events: event {i} differs");
                }
                assert_eq!(got.len(), want.len(), "{who}, fork after {upto} events");
                // The replayed calls came from the recording, not from the model.
                if let Some(llm) = llm {
                    assert_eq!(
                        llm.requests().len(),
                        recorded_answers(&recorded).len() - replayed_calls,
                        "{who}, fork after {upto} events: live calls"
                    );
                }
            }
        }
    }
}

#[tokio::test]
async fn adaplanner_refines_from_the_failed_step_on_every_family() {
    for task in TASKS {
        let plan = solution(task, 0);
        let (first, second) = adaplanner_solutions(task, &plan);
        // The first solution, the syntax check's verdict, the fix, and where the fix starts.
        let answers = vec![
            first.clone(),
            "No".to_string(),
            second,
            "[Step 2]".to_string(),
        ];
        let (spec, llm) = spec_with(task, AgentKind::Adaplanner, answers);
        let r = run(spec).await;
        assert!(r.summary.success, "{task}: {:?}", r.summary);
        assert_eq!(r.summary.attempts, 2);
        // Step 1 ran once: the second run resumed at step 2, without a reset.
        assert_eq!(r.summary.steps as usize, 1 + plan.len(), "{task}");
        assert!(!r.events.iter().any(|e| matches!(e, Event::Reset { .. })));
        let sent = llm.requests();
        let text = |i: usize| sent[i].messages[0].content.clone();
        assert!(text(1).contains("[Code]") && text(1).contains("# [Step 2] a wrong expectation"));
        let fix = text(2);
        assert!(
            fix.contains("not what I expected"),
            "the error goes back to the model"
        );
        assert!(
            !fix.contains("# [Step 2] a wrong expectation"),
            "as in the original, the fix prompt does not show the failed code"
        );
        assert!(text(3).contains("[Previous solution]") && text(3).contains("# [Step 2] do it"));
    }
}

#[tokio::test]
async fn adaplanner_sandbox_stops_hostile_code_and_the_episode_goes_on() {
    let task = TaskId::ArmBasic;
    let plan = solution(task, 0);
    let body: String = plan
        .iter()
        .map(|a| format!("    {}\n", python_call(a)))
        .collect();
    // Each fix is followed by the question of where it starts, when there are two versions.
    let answers = vec![
        "def solution(agent, start_from=1):\n    open('/etc/passwd').read()\n".to_string(),
        "No".to_string(),
        "def solution(agent, start_from=1):\n    import socket\n    socket.socket()\n".to_string(),
        "1".to_string(),
        "def solution(agent, start_from=1):\n    while True:\n        pass\n".to_string(),
        "1".to_string(),
        "def solution(agent, start_from=1):\n    x = [0] * 10**9\n".to_string(),
        "1".to_string(),
        "I cannot write code.".to_string(),
        format!("def solution(agent, start_from=1):\n{body}"),
    ];
    let (spec, _) = spec_with(task, AgentKind::Adaplanner, answers);
    let r = run(spec).await;
    assert!(r.summary.success, "{:?}", r.summary);
    assert_eq!(r.summary.attempts, 6);
    let errors: Vec<String> = r
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Note {
                kind: NoteKind::CodeError | NoteKind::ParseError,
                text,
                ..
            } => Some(text.clone()),
            _ => None,
        })
        .collect();
    // Four sandbox errors, the answer without code (a parse error), and the try it costs.
    assert_eq!(errors.len(), 6, "{errors:#?}");
}

// ---------------------------------------------------------------- where the goal was reached

/// A seeking plan whose one step is the solution: the goal holds while seeking.
fn seek_to_goal(task: TaskId) -> String {
    json!({"Reasoning": "try the straight route", "Steps": [{"Goal": "see whether the move works", "Action Plan": solution(task, 0)}]})
        .to_string()
}

#[tokio::test]
async fn a_goal_reached_while_seeking_is_a_seek_success() {
    use infoseeker::trace::SuccessPhase;
    let task = TaskId::ArmBasic;
    let (spec, _) = spec_with(task, AgentKind::Infoseeker, vec![seek_to_goal(task)]);
    let r = run(spec).await;
    assert!(r.summary.success, "{:?}", r.summary);
    assert_eq!(r.summary.success_phase, Some(SuccessPhase::Seek));
    assert_eq!(r.summary.llm_calls, 1, "no task plan was asked for");
    assert!(actions(&r.events).iter().all(|(p, _)| *p == Phase::Seek));
    // The trace's end event carries it.
    let Some(Event::Summary(end)) = r.events.last() else {
        panic!("no summary event")
    };
    let line = serde_json::to_value(end).unwrap();
    assert_eq!(line["success_phase"], "seek");
}

#[tokio::test]
async fn a_goal_reached_by_a_task_plan_is_a_task_success_and_a_failure_has_no_phase() {
    use infoseeker::trace::SuccessPhase;
    let task = TaskId::ArmBasic;
    let plan = solution(task, 0);
    // InfoSeeker: a probe while seeking, the solution as the task plan.
    let answers = vec![
        seek_answer(task),
        "- nothing unexpected".to_string(),
        plan_answer("Solution Plan", &plan),
    ];
    let (spec, _) = spec_with(task, AgentKind::Infoseeker, answers);
    let r = run(spec).await;
    assert_eq!(
        (r.summary.success, r.summary.success_phase),
        (true, Some(SuccessPhase::Task))
    );
    // Any other agent's success is a task success.
    let (spec, _) = spec_with(
        task,
        AgentKind::Vanilla,
        vec![plan_answer("Solution Plan", &plan)],
    );
    assert_eq!(
        run(spec).await.summary.success_phase,
        Some(SuccessPhase::Task)
    );
    // A failure has none, in the summary and in the trace's end event.
    let stuck = plan_answer("Solution Plan", &["Move 9.0 9.0".to_string()]);
    let (mut spec, _) = spec_with(task, AgentKind::Vanilla, vec![stuck.clone(), stuck]);
    spec.limits.max_attempts = 2;
    let r = run(spec).await;
    assert!(!r.summary.success);
    assert_eq!(r.summary.success_phase, None);
    let Some(Event::Summary(end)) = r.events.last() else {
        panic!("no summary event")
    };
    assert_eq!(
        serde_json::to_value(end).unwrap()["success_phase"],
        serde_json::Value::Null
    );
}

#[test]
fn run_prints_the_success_phase_in_its_summary_line_and_transcript() {
    let task = TaskId::ArmBasic;
    let dir = tempfile::tempdir().unwrap();
    let answers = dir.path().join("answers.json");
    std::fs::write(&answers, json!([seek_to_goal(task)]).to_string()).unwrap();
    let model = format!("scripted:{}", answers.display());
    let run = |json: bool| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_infoseeker"));
        cmd.args(["run", "--task", "arm/basic", "--agent", "infoseeker"])
            .args(["--model", &model]);
        if json {
            cmd.arg("--json");
        }
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let out = run(true);
    let summary: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    for key in [
        "success",
        "steps",
        "attempts",
        "llm_calls",
        "tokens_in",
        "tokens_out",
        "wall_ms",
        "success_phase",
    ] {
        assert!(summary.get(key).is_some(), "{key} missing from {summary}");
    }
    assert_eq!(summary["success_phase"], "seek");
    let text = run(false);
    let last = text
        .lines()
        .rfind(|l| l.starts_with("Success") || l.starts_with("Failure"))
        .unwrap();
    assert!(
        last.starts_with("Success")
            && last.ends_with("goal reached during an information-seeking plan"),
        "{last}"
    );
}

#[tokio::test]
async fn every_baseline_takes_the_uncertain_prompt() {
    let sentence = infoseeker::prompt::PromptSet::builtin()
        .text("common/uncertainty")
        .unwrap()
        .trim()
        .to_string();
    assert!(!sentence.is_empty());
    let task = TaskId::PaintWronglabel;
    let baselines: Vec<AgentKind> = AgentKind::ALL
        .into_iter()
        .filter(|a| a.is_baseline())
        .collect();
    assert_eq!(baselines.len(), 6);
    for agent in baselines {
        for on in [false, true] {
            let v = Variant {
                agent,
                switches: if on { &["--uncertain-prompt"] } else { &[] },
            };
            let (r, llm) = episode_of(&v, task, inputs(&v, task), None).await;
            assert!(r.summary.success, "{}: {:?}", v.name(), r.summary);
            let first = &llm.expect("a model").requests()[0].messages[0].content;
            assert_eq!(first.contains(&sentence), on, "{}", v.name());
        }
    }
}

#[tokio::test]
async fn keep_insights_carries_insights_across_attempts() {
    let task = TaskId::ArmPerturbed;
    for keep in [false, true] {
        let v = Variant {
            agent: AgentKind::Infoseeker,
            switches: if keep { &["--keep-insights"] } else { &[] },
        };
        let (r, llm) = episode_of(&v, task, inputs(&v, task), None).await;
        assert!(
            r.summary.success && r.summary.attempts == 2,
            "{:?}",
            r.summary
        );
        let sent = llm.expect("a model").requests();
        let plan_of_attempt_2 = &sent.last().unwrap().messages[0].content;
        assert!(plan_of_attempt_2.contains("- insight of attempt 2"));
        assert_eq!(
            plan_of_attempt_2.contains("- insight of attempt 1"),
            keep,
            "keep_insights = {keep}"
        );
    }
}

#[tokio::test]
async fn no_seek_and_no_extract_give_the_ablations_without_those_phases() {
    let task = TaskId::NavPerturbed;
    let templates = |switches: &'static [&'static str]| async move {
        let v = Variant {
            agent: AgentKind::Infoseeker,
            switches,
        };
        let (r, _) = episode_of(&v, task, inputs(&v, task), None).await;
        assert!(r.summary.success, "{}: {:?}", v.name(), r.summary);
        r.events
            .iter()
            .filter_map(|e| match e {
                Event::Llm { template, .. } => Some(template.clone()),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    let per_attempt = |t: &[&str]| -> Vec<String> {
        t.iter()
            .chain(t)
            .map(|s| format!("infoseeker/{s}"))
            .collect()
    };
    let full = templates(&[]).await;
    assert_eq!(
        full,
        [
            "infoseeker/seek_first",
            "infoseeker/extract",
            "infoseeker/plan",
            "infoseeker/seek_again",
            "infoseeker/extract",
            "infoseeker/plan"
        ]
    );
    assert_eq!(
        templates(&["--no-extract"]).await,
        [
            "infoseeker/seek_first",
            "infoseeker/plan",
            "infoseeker/seek_again",
            "infoseeker/plan"
        ]
    );
    // Without seeking the first attempt has no history to extract from.
    assert_eq!(
        templates(&["--no-seek"]).await,
        ["infoseeker/plan", "infoseeker/extract", "infoseeker/plan"]
    );
    assert_eq!(
        templates(&["--no-seek", "--no-extract"]).await,
        per_attempt(&["plan"])
    );
}
