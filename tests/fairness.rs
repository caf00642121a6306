//! The fairness rule, checked on what each agent actually sends: every model-driven agent runs
//! on all eleven configurations (each phase, with and without `--uncertain-prompt`), and the
//! text of every request, with the environment's own words and the model's own answers taken
//! out, must carry no phrase that hints at a perturbation or its remedy. The only words about
//! uncertainty any agent gets are the shared uncertainty text: InfoSeeker always (in its later
//! seeking prompt), a baseline only under `--uncertain-prompt`.

use async_trait::async_trait;
use infoseeker::agent::{AgentConfig, AgentKind, EpisodeSpec, Limits, run_episode};
use infoseeker::env::{Env, TaskId};
use infoseeker::llm::{Llm, LlmError, Request, Response, TokenSink};
use infoseeker::prompt::PromptSet;
use infoseeker::trace::Event;
use std::collections::BTreeSet;
use std::sync::Arc;

/// Words that point at a perturbation of this benchmark or at its remedy. Matched on the
/// lower-cased request text after the environment's words are removed.
const HINTS: &[&str] = &[
    // the perturbations by name
    "offset",
    "calibrat",
    "invert",
    "swapped",
    "reversed",
    "mirrored",
    "contaminat",
    "residue",
    "leftover",
    "permut",
    "mislabel",
    "wrong label",
    "label might",
    "label may",
    "labels might",
    "labels may",
    "hidden",
    "not shown",
    "not listed",
    "may hold",
    "might hold",
    "may contain",
    "might contain",
    "already contains",
    "already holds a",
    "already in ",
    // the description being wrong, and checks whose purpose is to catch that
    "differ from",
    "differs from",
    "different from what",
    "disagree",
    "mismatch",
    "not match",
    "trust the",
    "as expected",
    "as commanded",
    "than commanded",
    "somewhere else",
    "not where",
    "may not",
    "might not",
    "in ways you",
    "cannot see yet",
    "do not assume",
    "don't assume",
    "really does",
    "really do ",
    "really behaves",
    "really works",
    "what it really",
    "does not say",
    "doesn't say",
    "does not show",
    "doesn't show",
    "unknown",
];

/// One answer every agent can use: a seeking plan, a task plan (both keys) and a solution
/// function whose first step fails, so that every agent goes on to its later phases.
const ANSWER: &str = r#"{"Reasoning": "r", "Steps": [{"Goal": "g", "Action Plan": ["Help"]}], "Solution Plan": ["Help"], "Full Plan": ["Help"]}
def solution(agent, start_from=1):
    if start_from <= 1:
        # [Step 1] a step
        assert False, 'Error in [Step 1]: not yet'
"#;

/// Answers every request with [`ANSWER`].
struct Same;

#[async_trait]
impl Llm for Same {
    fn name(&self) -> String {
        "same".to_string()
    }
    async fn complete(&self, _: &Request, _: Option<&TokenSink>) -> Result<Response, LlmError> {
        Ok(Response {
            text: ANSWER.to_string(),
            ..Response::default()
        })
    }
}

/// The model-driven agents with their switches; `true` where `--uncertain-prompt` applies.
fn agents() -> Vec<(&'static str, AgentKind, AgentConfig)> {
    let mut out = vec![
        ("infoseeker", AgentKind::Infoseeker, AgentConfig::default()),
        (
            "infoseeker --no-seek",
            AgentKind::Infoseeker,
            AgentConfig {
                no_seek: true,
                ..AgentConfig::default()
            },
        ),
        (
            "infoseeker --no-extract",
            AgentKind::Infoseeker,
            AgentConfig {
                no_extract: true,
                ..AgentConfig::default()
            },
        ),
        (
            "infoseeker --no-seek --no-extract",
            AgentKind::Infoseeker,
            AgentConfig {
                no_seek: true,
                no_extract: true,
                ..AgentConfig::default()
            },
        ),
    ];
    for (name, kind) in [
        ("react", AgentKind::React),
        ("adaplanner", AgentKind::Adaplanner),
        ("llm3-backtrack", AgentKind::Llm3Backtrack),
        ("llm3-scratch", AgentKind::Llm3Scratch),
        ("vanilla", AgentKind::Vanilla),
        ("icl", AgentKind::Icl),
    ] {
        out.push((name, kind, AgentConfig::default()));
        let uncertain = AgentConfig {
            uncertain_prompt: true,
            ..AgentConfig::default()
        };
        out.push((
            Box::leak(format!("{name} --uncertain-prompt").into_boxed_str()),
            kind,
            uncertain,
        ));
    }
    out
}

/// The family's suffix in prompt file names.
fn suffix(task: TaskId) -> &'static str {
    match task.as_str().split('/').next() {
        Some("arm") => "arm",
        Some("nav") => "nav",
        Some("paint") => "paint",
        _ => "stack",
    }
}

/// Environment text shown inside the few-shot examples: in ReAct's, every line that is not
/// the agent's own (`> ...`) or a heading; in AdaPlanner's, the lines above the function.
fn example_env_lines(prompts: &PromptSet, task: TaskId) -> Vec<String> {
    let react = prompts
        .text(&format!("react/example_{}", suffix(task)))
        .unwrap();
    let ada = prompts
        .text(&format!("adaplanner/example_{}", suffix(task)))
        .unwrap();
    let mut lines: Vec<String> = react
        .lines()
        .filter(|l| !l.starts_with("> ") && !l.starts_with("# Example"))
        .map(str::to_string)
        .collect();
    lines.extend(
        ada.lines()
            .take_while(|l| !l.starts_with("def solution"))
            .map(str::to_string),
    );
    lines.retain(|l| !l.trim().is_empty());
    lines
}

/// Removes every occurrence of each piece (longest first, so that no piece is cut in half).
fn without(text: &str, pieces: &BTreeSet<String>) -> String {
    let mut pieces: Vec<&String> = pieces.iter().filter(|p| !p.trim().is_empty()).collect();
    pieces.sort_by_key(|p| std::cmp::Reverse(p.len()));
    let mut out = text.to_string();
    for p in pieces {
        out = out.replace(p.as_str(), " ");
    }
    out
}

/// The episode's model requests (their text and event) and the observations its actions got.
async fn requests(
    task: TaskId,
    kind: AgentKind,
    config: AgentConfig,
) -> (Vec<(String, Event)>, BTreeSet<String>) {
    let mut spec = EpisodeSpec::new(task, 0, kind);
    spec.config = config;
    spec.llm = Some(Arc::new(Same) as Arc<dyn Llm>);
    spec.limits = Limits {
        max_steps: 12,
        max_attempts: 3,
        ..Limits::default()
    };
    let result = run_episode(spec).await.expect("the episode runs");
    let mut sent = Vec::new();
    let mut observations = BTreeSet::new();
    for e in result.events {
        match &e {
            Event::Llm { request, .. } => sent.push((request.messages[0].content.clone(), e)),
            Event::Action { observation, .. } => {
                observations.insert(observation.clone());
            }
            _ => {}
        }
    }
    (sent, observations)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_prompt_any_agent_sends_hints_at_a_perturbation_or_its_remedy() {
    let prompts = PromptSet::builtin();
    let uncertainty = prompts
        .text("common/uncertainty")
        .unwrap()
        .trim()
        .to_string();
    let mut templates_seen: BTreeSet<String> = BTreeSet::new();
    let mut failures = Vec::new();
    for task in TaskId::ALL {
        let env = Env::open(task, 0).unwrap();
        let mut own: BTreeSet<String> = [
            env.domain().to_string(),
            env.goal(),
            env.initial_observation(),
            env.help().to_string(),
            ANSWER.trim().to_string(),
            uncertainty.clone(),
        ]
        .into_iter()
        .collect();
        own.extend(example_env_lines(&prompts, task));
        // ICL's demonstrations show information seeking on purpose: they are that baseline.
        own.insert(
            prompts
                .text(&format!("icl/demos_{}", suffix(task)))
                .unwrap()
                .to_string(),
        );
        for (name, kind, config) in agents() {
            let uncertain = config.uncertain_prompt;
            let (sent, observations) = requests(task, kind, config).await;
            assert!(!sent.is_empty(), "{name} on {task} sent nothing");
            // The answers this episode's actions got are the environment's words too.
            let mut env_words = own.clone();
            env_words.extend(observations);
            for (text, e) in &sent {
                let Event::Llm { template, .. } = e else {
                    continue;
                };
                templates_seen.insert(template.clone());
                let carries = text.contains(&uncertainty);
                let should = match kind {
                    AgentKind::Infoseeker => template == "infoseeker/seek_again",
                    _ => {
                        uncertain
                            && !matches!(
                                template.as_str(),
                                "adaplanner/check" | "adaplanner/start_from"
                            )
                    }
                };
                if carries != should {
                    failures.push(format!(
                        "{name} on {task}, {template}: the uncertainty text is {}",
                        if carries { "present" } else { "missing" }
                    ));
                }
                let checked = without(text, &env_words).to_lowercase();
                for hint in HINTS {
                    if let Some(at) = checked.find(hint) {
                        let from = checked[..at]
                            .char_indices()
                            .rev()
                            .nth(60)
                            .map_or(0, |(i, _)| i);
                        let to = (at + hint.len() + 60).min(checked.len());
                        let to = (to..=checked.len())
                            .find(|&i| checked.is_char_boundary(i))
                            .unwrap_or(checked.len());
                        failures.push(format!(
                            "{name} on {task}, {template}: \"{hint}\" in …{}…",
                            &checked[from..to]
                        ));
                    }
                }
            }
        }
    }
    // Every phase of every agent was rendered.
    for t in [
        "infoseeker/seek_first",
        "infoseeker/seek_again",
        "infoseeker/extract",
        "infoseeker/plan",
        "react/prompt",
        "adaplanner/solution",
        "adaplanner/check",
        "adaplanner/fix",
        "adaplanner/start_from",
        "llm3/backtrack",
        "llm3/scratch",
        "vanilla/plan",
        "icl/plan",
    ] {
        assert!(templates_seen.contains(t), "no request used {t}");
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
