//! AdaPlanner: the model writes `solution(agent, start_from=1)` in Python; it runs in the
//! sandbox, each agent method call one action; a failed assertion and the code go back to the
//! model, and the next run resumes at the failed step. The environment is never reset.

use super::AgentConfig;
use super::ctx::{Ctx, Stop};
use super::history::family_suffix;
use super::infoseeker::{render_prompt, uncertainty};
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
    match family {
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

pub async fn run(ctx: &mut Ctx, cfg: &AgentConfig) -> Result<(), Stop> {
    let family = ctx.task().family();
    let suffix = family_suffix(ctx.task());
    let text_of = |ctx: &Ctx, name: &str| {
        ctx.prompts()
            .text(name)
            .map(str::to_string)
            .map_err(|e| Stop::Model(crate::llm::LlmError::Config(e.to_string())))
    };
    let api = text_of(ctx, &format!("adaplanner/api_{suffix}"))?;
    let example = text_of(ctx, &format!("adaplanner/example_{suffix}"))?;
    let domain = ctx.domain().to_string();
    let goal = ctx.goal();
    let state = ctx.initial_observation();
    let uncertain = uncertainty(ctx, cfg)?;
    let mut last: Option<(String, String)> = None; // (code, error) to refine
    let mut start_from = 1;
    loop {
        ctx.begin_attempt()?;
        let prompt = match &last {
            None => render_prompt(
                ctx,
                "adaplanner/solution",
                &[
                    ("api", &api),
                    ("example", &example),
                    ("goal", &goal),
                    ("state", &state),
                    ("domain", &domain),
                    ("uncertainty", &uncertain),
                ],
            )?,
            Some((code, error)) => render_prompt(
                ctx,
                "adaplanner/fix",
                &[
                    ("api", &api),
                    ("example", &example),
                    ("goal", &goal),
                    ("state", &state),
                    ("code", code),
                    ("error", error),
                    ("domain", &domain),
                    ("uncertainty", &uncertain),
                ],
            )?,
        };
        let answer = ctx.llm(Phase::Code, prompt, None).await?;
        let Some(code) = extract_code(&answer) else {
            ctx.note(
                Phase::Code,
                NoteKind::ParseError,
                format!("no solution() function in the answer\n{answer}"),
            )?;
            let previous = last.as_ref().map(|(c, _)| c.clone()).unwrap_or_default();
            last = Some((
                previous,
                "Your answer contained no `def solution(agent, start_from=1):` function."
                    .to_string(),
            ));
            continue;
        };
        ctx.note(Phase::Code, NoteKind::Code, code.clone())?;
        let error = match execute(ctx, family, &code, start_from).await? {
            None => "solution() returned, but the goal is not reached yet.".to_string(),
            Some(e) => {
                if let CodeError::Assertion { step: Some(n), .. } = &e {
                    start_from = *n;
                }
                e.to_string()
            }
        };
        ctx.note(Phase::Code, NoteKind::CodeError, error.clone())?;
        last = Some((code, error));
        if ctx.steps_left() == 0 {
            return Err(Stop::StepBudget);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
