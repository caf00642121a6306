//! AdaPlanner as haotiansun14/AdaPlanner runs it: the model writes `solution(agent,
//! start_from=1)` in Python, a syntax check may revise it, and it runs in the sandbox, each
//! agent method call one action. On failure the error message goes back with the task and the
//! example (not the code), and the model names the step where its revision begins; the next
//! run starts there (the first three tries; later ones start at step 1). Six tries at most; the
//! environment is never reset.

use super::ctx::{Ctx, Stop};
use super::history::{family_suffix, shown_examples};
use super::sandbox::{CodeError, Limits, Method, Run, Value, Yield, extract_code};
use crate::env::Family;
use crate::trace::{NoteKind, Phase};

/// The agent class's methods per family (names as the API prompts show them).
fn methods(family: Family) -> &'static [Method] {
    const ARM: &[Method] = &[Method::new("move", &["x", "y"]), Method::new("check", &[])];
    const NAV: &[Method] = &[
        Method::new("forward", &[]),
        Method::new("backward", &[]),
        Method::new("left", &[]),
        Method::new("right", &[]),
        Method::new("pick_up", &[]),
        Method::new("drop", &[]),
        Method::new("check", &[]),
    ];
    const PAINT: &[Method] = &[
        Method::new("add", &["tube", "container"]),
        Method::new("clean", &["container"]),
        Method::new("check", &["container"]),
    ];
    const STACK: &[Method] = &[
        Method::new("pick_up", &["colour", "stack"]),
        Method::new("place", &["colour", "stack"]),
        Method::new("check", &[]),
        Method::new("check_inventory", &[]),
    ];
    // A bridged task's actions are free text: one method sends any of them.
    const BRIDGE: &[Method] = &[Method::new("act", &["text"])];
    match family {
        Family::Bridge => BRIDGE,
        Family::Arm => ARM,
        Family::Nav => NAV,
        Family::Paint => PAINT,
        Family::StackSingle | Family::StackMultiple => STACK,
    }
}

fn text(v: &Value) -> String {
    match v {
        Value::Str(s) => s.clone(),
        Value::Int(i) => i.to_string(),
        Value::Float(x) if x.fract() == 0.0 => format!("{x:.1}"),
        Value::Float(x) => format!("{x}"),
        Value::Bool(b) => b.to_string(),
        Value::None => "None".to_string(),
    }
}

/// The environment action a method call stands for.
pub fn action_of(family: Family, method: &str, args: &[Value]) -> String {
    let a = |i: usize| args.get(i).map(text).unwrap_or_default();
    let place = |v: Option<&Value>| match v {
        Some(Value::Str(s)) if s.eq_ignore_ascii_case("inventory") => "inventory".to_string(),
        Some(v) => format!("stack {}", text(v)),
        None => String::new(),
    };
    match (family, method) {
        (Family::Bridge, _) => a(0),
        (Family::Arm, "move") => format!("Move {} {}", a(0), a(1)),
        (Family::Arm, "check") => "Check".to_string(),
        (Family::Nav, m) => m.replace('_', " "),
        (Family::Paint, "add") => format!("Add {} to {}", a(0), a(1)),
        (Family::Paint, "clean") => format!("Clean {}", a(0)),
        (Family::Paint, "check") => format!("Check {}", a(0)),
        (_, "pick_up") => format!("pick up {} from {}", a(0), place(args.get(1))),
        (_, "place") => match place(args.get(1)).as_str() {
            "inventory" => format!("place {} in inventory", a(0)),
            p => format!("place {} on {p}", a(0)),
        },
        (_, "check_inventory") => "check inventory".to_string(),
        (_, m) => m.replace('_', " "),
    }
}

/// Executions of a solution per episode, as the original code's `NUM_TRY`.
pub const TRIES: u32 = 6;
/// Executions that may resume at a later step; from this try on, every run starts at step 1
/// (the original's `NUM_TRY_RESET`).
pub const TRIES_RESUMING: u32 = 3;

/// What the original feeds back when `solution()` returns without reaching the goal.
const RETURNED_WITHOUT_GOAL: &str = "You executed the solution function successfully but the task is not completed. Please check your solution function.";

/// Runs one solution until it finishes, fails, or the episode stops.
async fn execute(
    ctx: &mut Ctx,
    family: Family,
    code: &str,
    start_from: u32,
) -> Result<Option<CodeError>, Stop> {
    let (mut run, mut y) = Run::start(code, start_from, methods(family), Limits::default());
    loop {
        match y {
            Yield::Call { method, args } => {
                let action = action_of(family, &method, &args);
                let ex = ctx.act(Phase::Code, &action).await?;
                y = run.resume(ex.observation);
            }
            Yield::Finished => return Ok(None),
            Yield::Failed(e) => return Ok(Some(e)),
        }
    }
}

/// The code check's answer: `Some(revised code)` when it says the code has a syntax error and
/// gives a usable revision (the original's `[Decision]` / `[Revised code]` markers).
fn revised_by_check(answer: &str) -> Option<String> {
    let after_decision = answer
        .split_once("[Decision]")
        .map_or(answer, |(_, rest)| rest);
    let (decision, revised) = after_decision.split_once("[Revised code]")?;
    if !decision.contains("Yes") {
        return None;
    }
    extract_code(revised)
}

/// The first digit of the model's answer to the start-step question (the original's rule).
fn first_digit(answer: &str) -> Option<u32> {
    answer.chars().find_map(|c| c.to_digit(10))
}

pub async fn run(ctx: &mut Ctx) -> Result<(), Stop> {
    let family = ctx.task().family();
    let suffix = family_suffix(ctx.task());
    let api = ctx.prompt_text(&format!("adaplanner/api_{suffix}"))?;
    let example = if family == Family::Bridge {
        shown_examples(ctx, Phase::Code)?
    } else {
        ctx.prompt_text(&format!("adaplanner/example_{suffix}"))?
    };
    let task_vars = [("api", api.as_str()), ("example", example.as_str())];

    // The first solution, then the original's syntax check of it.
    ctx.begin_attempt()?;
    let prompt = ctx.prompt("adaplanner/solution", &task_vars)?;
    let answer = ctx.llm(Phase::Code, prompt, None).await?;
    let mut code = extract_code(&answer);
    if let Some(c) = &code {
        let prompt = ctx.prompt("adaplanner/check", &[("code", c)])?;
        let verdict = ctx.llm(Phase::Code, prompt, None).await?;
        if let Some(revised) = revised_by_check(&verdict) {
            ctx.note(
                Phase::Code,
                NoteKind::Reasoning,
                "the code check revised the solution",
            )?;
            code = Some(revised);
        }
    } else {
        ctx.note(
            Phase::Code,
            NoteKind::ParseError,
            format!("no solution() function in the answer\n{answer}"),
        )?;
    }

    let mut start_num: Option<u32> = None;
    for attempt in 1..=TRIES {
        if attempt > 1 {
            ctx.begin_attempt()?;
        }
        let start_from = if attempt <= TRIES_RESUMING {
            start_num.unwrap_or(1)
        } else {
            1
        };
        let error = match &code {
            Some(c) => {
                ctx.note(Phase::Code, NoteKind::Code, c.clone())?;
                match execute(ctx, family, c, start_from).await? {
                    None => RETURNED_WITHOUT_GOAL.to_string(),
                    Some(e) => e.to_string(),
                }
            }
            None => "Your answer contained no `def solution(agent, start_from=1):` function."
                .to_string(),
        };
        ctx.note(Phase::Code, NoteKind::CodeError, error.clone())?;
        if ctx.steps_left() == 0 {
            return Err(Stop::StepBudget);
        }
        if attempt == TRIES {
            break; // the original asks for one more fix here and never runs it
        }

        // Refine from the error; the model then says where the revision starts.
        let previous = code.take();
        let mut vars = task_vars.to_vec();
        vars.push(("error", &error));
        // Not in the shipped fix prompt (the original does not show the code); there for
        // edited prompts that want it.
        vars.push(("code", previous.as_deref().unwrap_or("")));
        let prompt = ctx.prompt("adaplanner/fix", &vars)?;
        let answer = ctx.llm(Phase::Code, prompt, None).await?;
        code = extract_code(&answer);
        start_num = None;
        match (&previous, &code) {
            (Some(p), Some(r)) => {
                let prompt =
                    ctx.prompt("adaplanner/start_from", &[("previous", p), ("revised", r)])?;
                start_num = first_digit(&ctx.llm(Phase::Code, prompt, None).await?);
            }
            (_, None) => ctx.note(
                Phase::Code,
                NoteKind::ParseError,
                format!("no solution() function in the answer\n{answer}"),
            )?,
            (None, Some(_)) => {}
        }
    }
    Err(Stop::AttemptBudget)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::examples_check::{adaplanner_instance, assert_outside_suite, open};
    use crate::prompt::PromptSet;

    #[test]
    fn every_example_solves_a_basic_instance_outside_the_suite_without_a_failed_assertion() {
        let prompts = PromptSet::builtin();
        for family in ["arm", "nav", "paint", "stack"] {
            let text = prompts
                .text(&format!("adaplanner/example_{family}"))
                .unwrap();
            let (task, instance) = adaplanner_instance(family);
            assert!(!task.is_perturbed());
            assert_outside_suite(task, &instance);
            let mut env = open(task, &instance);
            let mut head = format!("# Goal: {}\n# Initial state:\n", env.goal());
            for line in env.initial_observation().lines() {
                head.push_str(&format!("# {line}\n").replace("# \n", "#\n"));
            }
            assert!(
                text.starts_with(&head),
                "{family}: the header must be\n{head}"
            );
            let code = extract_code(text).unwrap();
            let (mut run, mut y) = Run::start(&code, 1, methods(task.family()), Limits::default());
            let mut reached = false;
            loop {
                match y {
                    Yield::Call { method, args } => {
                        assert!(!reached, "{family}: an action after the goal was reached");
                        let o = env.step(&action_of(task.family(), &method, &args));
                        assert!(o.ok, "{family}: {method} failed: {}", o.observation);
                        reached = o.goal_reached;
                        y = run.resume(o.observation);
                    }
                    Yield::Finished => break,
                    Yield::Failed(e) => panic!("{family}: {e}"),
                }
            }
            assert!(reached, "{family}: the example does not reach its goal");
        }
    }

    #[test]
    fn the_code_check_revises_only_on_yes_and_start_steps_take_the_first_digit() {
        let fixed = "def solution(agent, start_from=1):\n    agent.check()";
        assert_eq!(
            revised_by_check(&format!("Yes\n[Revised code]\n```python\n{fixed}\n```")),
            Some(format!("{fixed}\n"))
        );
        assert_eq!(
            revised_by_check(&format!("No\n[Revised code]\n{fixed}")),
            None
        );
        assert_eq!(revised_by_check("Yes, but no code follows"), None);
        assert_eq!(first_digit("The versions differ from [Step 3] on"), Some(3));
        assert_eq!(first_digit("step twelve"), None);
    }

    #[test]
    fn method_calls_become_actions() {
        let f = |x: f64| Value::Float(x);
        assert_eq!(
            action_of(Family::Arm, "move", &[f(1.0), f(-0.5)]),
            "Move 1.0 -0.5"
        );
        assert_eq!(action_of(Family::Nav, "pick_up", &[]), "pick up");
        let s = |x: &str| Value::Str(x.to_string());
        assert_eq!(
            action_of(Family::Paint, "add", &[s("red"), s("A")]),
            "Add red to A"
        );
        assert_eq!(
            action_of(Family::StackSingle, "pick_up", &[s("red"), Value::Int(2)]),
            "pick up red from stack 2"
        );
        assert_eq!(
            action_of(Family::StackMultiple, "place", &[s("red"), s("inventory")]),
            "place red in inventory"
        );
        assert_eq!(
            action_of(Family::StackSingle, "check_inventory", &[]),
            "check inventory"
        );
    }
}
