//! Runs of whole solutions through the sandbox, with a fake host answering the agent's calls.

use super::*;

const METHODS: &[Method] = &[
    Method::new("move", &["dx", "dy"]),
    Method::new("check", &[]),
    Method::new("add", &["colour", "container"]),
    Method::new("pick_up", &["colour", "count"]),
];

/// Small budgets so that the runaway cases stop quickly.
fn tight() -> Limits {
    Limits {
        max_steps: 200_000,
        max_memory_bytes: 1 << 20,
        max_wall: Duration::from_secs(5),
    }
}

/// Runs `code`, answering every call with `answer(method, args)`, and returns the calls made
/// and how the run ended.
fn run_with(
    code: &str,
    start_from: u32,
    limits: Limits,
    answer: impl Fn(&str, &[Value]) -> String,
) -> (Vec<(String, Vec<Value>)>, Yield) {
    let (mut run, mut outcome) = Run::start(code, start_from, METHODS, limits);
    let mut calls = Vec::new();
    while let Yield::Call { method, args } = outcome {
        let observation = answer(&method, &args);
        calls.push((method, args));
        assert!(calls.len() < 100_000, "the solution never stops calling");
        outcome = run.resume(observation);
    }
    (calls, outcome)
}

fn failure(code: &str) -> CodeError {
    match run_with(code, 1, tight(), |_, _| "OK.".into()).1 {
        Yield::Failed(error) => error,
        other => panic!("expected a failure, got {other:?}"),
    }
}

const SOLUTION: &str = r#"
def solution(agent, start_from=1):
    # [Step 1] look at the scene
    if start_from <= 1:
        obs = agent.check()
        assert 'cube' in obs, f'Error in [Step 1]: no cube in "{obs}"'
    # [Step 2] move right, then up, checking each move
    if start_from <= 2:
        for dx, dy in [(1.0, 0.0), (0.0, 0.5)]:
            obs = agent.move(dx, dy=dy)
            assert obs.startswith('You move'), f'Error in [Step 2]: {obs}'
    # [Step 3] put two reds into A
    if start_from <= 3:
        n = 2
        reds = ['red'] * n
        for colour in reds:
            agent.add(colour, "A")
        agent.pick_up(colour="red", count=n)
"#;

fn scene(method: &str, _: &[Value]) -> String {
    match method {
        "check" => "You see a cube.".into(),
        "move" => "You move.".into(),
        _ => "Done.".into(),
    }
}

#[test]
fn a_passing_solution_makes_its_calls_in_order_and_finishes() {
    let (calls, outcome) = run_with(SOLUTION, 1, Limits::default(), scene);
    assert_eq!(outcome, Yield::Finished);
    let red = || Value::Str("red".into());
    let expected = vec![
        ("check".to_owned(), vec![]),
        (
            "move".to_owned(),
            vec![Value::Float(1.0), Value::Float(0.0)],
        ),
        (
            "move".to_owned(),
            vec![Value::Float(0.0), Value::Float(0.5)],
        ),
        ("add".to_owned(), vec![red(), Value::Str("A".into())]),
        ("add".to_owned(), vec![red(), Value::Str("A".into())]),
        ("pick_up".to_owned(), vec![red(), Value::Int(2)]),
    ];
    assert_eq!(calls, expected);
}

#[test]
fn a_failed_assertion_reports_its_message_and_step() {
    let answer = |method: &str, args: &[Value]| match method {
        "move" if args.first() == Some(&Value::Float(0.0)) => {
            "Failed! A wall is in the way.".into()
        }
        other => scene(other, args),
    };
    let (calls, outcome) = run_with(SOLUTION, 1, Limits::default(), answer);
    assert_eq!(calls.len(), 3, "the run stops at the failing check");
    assert_eq!(
        outcome,
        Yield::Failed(CodeError::Assertion {
            message: "Error in [Step 2]: Failed! A wall is in the way.".into(),
            step: Some(2),
        })
    );
}

#[test]
fn an_assertion_without_a_step_tag_takes_the_step_of_its_block() {
    let code = "def solution(agent, start_from=1):\n    if start_from <= 1:\n        agent.check()\n    if start_from <= 4:\n        obs = agent.check()\n        assert 'cube' in obs, 'nothing there'\n";
    let (_, outcome) = run_with(code, 1, tight(), |_, _| "empty".into());
    assert_eq!(
        outcome,
        Yield::Failed(CodeError::Assertion {
            message: "nothing there".into(),
            step: Some(4)
        })
    );
}

#[test]
fn start_from_skips_the_earlier_steps() {
    let (calls, outcome) = run_with(SOLUTION, 2, Limits::default(), scene);
    assert_eq!(outcome, Yield::Finished);
    assert_eq!(calls.first().map(|c| c.0.as_str()), Some("move"));
    assert!(calls.iter().all(|(method, _)| method != "check"));
    let (calls, _) = run_with(SOLUTION, 3, Limits::default(), scene);
    assert_eq!(calls.len(), 3);
}

#[test]
fn file_system_and_process_access_is_forbidden() {
    for code in [
        "import os\ndef solution(agent, start_from=1):\n    agent.check()\n",
        "def solution(agent, start_from=1):\n    import socket\n",
        "def solution(agent, start_from=1):\n    from subprocess import run\n",
        "def solution(agent, start_from=1):\n    f = open('/etc/passwd')\n",
        "def solution(agent, start_from=1):\n    eval('1 + 1')\n",
        "def solution(agent, start_from=1):\n    exec('x = 1')\n",
        "def solution(agent, start_from=1):\n    __import__('os').system('true')\n",
    ] {
        assert!(
            matches!(failure(code), CodeError::Forbidden(_)),
            "{code}: {:?}",
            failure(code)
        );
    }
}

#[test]
fn an_endless_loop_times_out() {
    assert_eq!(
        failure("def solution(agent, start_from=1):\n    while True:\n        pass\n"),
        CodeError::Timeout
    );
    // Catching everything does not catch the budget.
    let code = "def solution(agent, start_from=1):\n    while True:\n        try:\n            while True:\n                pass\n        except BaseException:\n            pass\n";
    assert_eq!(failure(code), CodeError::Timeout);
}

#[test]
fn the_step_budget_spans_resumptions() {
    // Each call is cheap, but together the loop outruns the budget.
    let code = "def solution(agent, start_from=1):\n    while True:\n        agent.check()\n";
    let limits = Limits {
        max_steps: 10_000,
        ..tight()
    };
    let (calls, outcome) = run_with(code, 1, limits, |_, _| "OK.".into());
    assert_eq!(outcome, Yield::Failed(CodeError::Timeout));
    assert!(
        calls.len() > 10 && calls.len() < 10_000,
        "{} calls",
        calls.len()
    );
}

#[test]
fn unbounded_allocation_hits_the_memory_limit() {
    for code in [
        "def solution(agent, start_from=1):\n    x = [0] * 10**9\n",
        "def solution(agent, start_from=1):\n    s = 'ab'\n    while True:\n        s = s + s\n",
        "def solution(agent, start_from=1):\n    xs = []\n    while True:\n        xs.append('x' * 100)\n",
    ] {
        let limits = Limits {
            max_steps: u64::MAX,
            max_wall: Duration::from_secs(60),
            ..tight()
        };
        let outcome = run_with(code, 1, limits, |_, _| "OK.".into()).1;
        assert_eq!(outcome, Yield::Failed(CodeError::MemoryLimit), "{code}");
    }
}

#[test]
fn syntax_errors_name_their_line() {
    let error =
        failure("def solution(agent, start_from=1):\n    x = 1\n    if x >\n        pass\n");
    let CodeError::Syntax(message) = error else {
        panic!("not a syntax error: {error:?}")
    };
    assert!(message.starts_with("line 3:"), "{message}");
    let error = failure("def solution(agent, start_from=1):\n    agent.move(1.0,\n");
    let CodeError::Syntax(message) = error else {
        panic!("not a syntax error: {error:?}")
    };
    assert!(message.starts_with("line 2:"), "{message}");
}

#[test]
fn unknown_methods_and_bad_arguments_are_runtime_errors() {
    let error = failure("def solution(agent, start_from=1):\n    agent.fly(1)\n");
    let CodeError::Runtime(message) = error else {
        panic!("{error:?}")
    };
    assert!(message.contains("`fly`"), "{message}");
    for code in [
        "def solution(agent, start_from=1):\n    agent.move(1.0)\n",
        "def solution(agent, start_from=1):\n    agent.move(1.0, 2.0, 3.0)\n",
        "def solution(agent, start_from=1):\n    agent.move(1.0, dz=2.0)\n",
        "def solution(agent, start_from=1):\n    agent.add(['red'], 'A')\n",
    ] {
        let error = failure(code);
        let CodeError::Runtime(message) = &error else {
            panic!("{code}: {error:?}")
        };
        assert!(message.contains("agent."), "{message}");
    }
}

#[test]
fn other_exceptions_are_runtime_errors_with_their_line() {
    let error =
        failure("def solution(agent, start_from=1):\n    x = 1\n    y = undefined_name + x\n");
    let CodeError::Runtime(message) = error else {
        panic!("{error:?}")
    };
    assert!(
        message.starts_with("line 3:") && message.contains("undefined_name"),
        "{message}"
    );
    let error = failure("def solution(agent, start_from=1):\n    raise MemoryError('mine')\n");
    assert!(matches!(error, CodeError::Runtime(_)), "{error:?}");
}

#[test]
fn resuming_an_ended_run_says_so() {
    let (mut run, outcome) = Run::start(
        "def solution(agent, start_from=1):\n    pass\n",
        1,
        METHODS,
        tight(),
    );
    assert_eq!(outcome, Yield::Finished);
    assert!(matches!(
        run.resume("late".into()),
        Yield::Failed(CodeError::Runtime(_))
    ));
}

#[test]
fn a_paused_run_can_cross_threads() {
    fn is_send<T: Send>(_: &T) {}
    let (run, _) = Run::start(SOLUTION, 1, METHODS, tight());
    is_send(&run);
}

#[test]
fn the_python_that_solutions_use_runs() {
    // Defaults, helpers and closures, f-strings with format specs, string methods, `in`,
    // lists, dicts, tuples, comprehensions, loops with break and continue, try/except, floats,
    // builtins, and agent calls from inside a helper and a comprehension.
    let code = r#"
def solution(agent, start_from=1, scale=2.0):
    def go(dx, dy=0.0):
        return agent.move(dx * scale, dy)

    if start_from <= 1:
        seen = {}
        for i in range(5):
            if i == 1:
                continue
            elif i >= 3:
                break
            else:
                obs = go(i / 2)
                seen[i] = obs.lower().strip()
        assert all('moved' in v for v in seen.values()), f"[Step 1] {seen}"
    if start_from <= 2:
        readings = [agent.check() for _ in range(2)]
        values = [float(r.split('=')[1]) for r in readings]
        total, count = sum(values), len(values)
        mean = round(total / count, 2)
        agent.add(f"{mean:.1f}|{max(values)}|{abs(-3)}", 'A' if mean > 1 else 'B')
        try:
            int('not a number')
        except ValueError as error:
            agent.add(type(error).__name__, str(len(readings)))
        k = 0
        while True:
            k += 1
            if k * k > 10:
                break
        agent.pick_up(', '.join(sorted({'b', 'a'})), k)
        return None
"#;
    let answer = |method: &str, _: &[Value]| match method {
        "move" => "  You MOVED.  ".to_owned(),
        "check" => "height=1.25".to_owned(),
        _ => "OK.".to_owned(),
    };
    let (calls, outcome) = run_with(code, 1, Limits::default(), answer);
    assert_eq!(outcome, Yield::Finished);
    let s = |text: &str| Value::Str(text.into());
    let expected = vec![
        (
            "move".to_owned(),
            vec![Value::Float(0.0), Value::Float(0.0)],
        ),
        (
            "move".to_owned(),
            vec![Value::Float(2.0), Value::Float(0.0)],
        ),
        ("check".to_owned(), vec![]),
        ("check".to_owned(), vec![]),
        ("add".to_owned(), vec![s("1.2|1.25|3"), s("A")]),
        ("add".to_owned(), vec![s("ValueError"), s("2")]),
        ("pick_up".to_owned(), vec![s("a, b"), Value::Int(4)]),
    ];
    assert_eq!(calls, expected);
}

#[test]
fn the_wall_clock_budget_stops_a_loop_too() {
    let limits = Limits {
        max_steps: u64::MAX,
        max_wall: Duration::from_millis(20),
        ..tight()
    };
    let code = "def solution(agent, start_from=1):\n    while True:\n        pass\n";
    let outcome = run_with(code, 1, limits, |_, _| "OK.".into()).1;
    assert_eq!(outcome, Yield::Failed(CodeError::Timeout));
}

#[test]
fn a_solution_that_is_missing_is_a_runtime_error() {
    let error = failure("def plan(agent):\n    agent.check()\n");
    let CodeError::Runtime(message) = error else {
        panic!("{error:?}")
    };
    assert!(message.contains("solution"), "{message}");
}

#[test]
fn runaway_recursion_is_a_runtime_error() {
    let error = failure(
        "def solution(agent, start_from=1):\n    def down(n):\n        return down(n + 1)\n    down(0)\n",
    );
    let CodeError::Runtime(message) = error else {
        panic!("{error:?}")
    };
    assert!(message.contains("RecursionError"), "{message}");
}
