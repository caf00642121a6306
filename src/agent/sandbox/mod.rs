//! Runs the Python `solution(agent, start_from=1)` that the AdaPlanner baseline writes, inside
//! the Monty interpreter, pausing at every `agent.<method>(...)` call so the host can act.
//!
//! The code gets no file system, network, environment or imports outside a small allow-list,
//! and runs under an instruction budget, an execution-time budget and a heap budget. Each agent
//! method call surfaces as [`Yield::Call`]; the host performs the action (awaiting whatever it
//! likes meanwhile, since nothing here blocks) and hands the observation to [`Run::resume`].

mod extract;
mod meter;
mod policy;
#[cfg(test)]
mod tests;

use std::time::Duration;

use monty::{FunctionCall, MontyRun, RunProgress};
use monty_types::{
    CompileOptions, ExcType, MontyException, MontyObject, NameLookupResult, PrintWriter,
};

pub use extract::extract_code;
use meter::{Meter, Trip, TripFlag};

/// Budgets for one run of a solution, counted across all its resumptions. Time the host
/// spends between a [`Yield::Call`] and [`Run::resume`] does not count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Bytecode instructions the interpreter may execute.
    pub max_steps: u64,
    /// Heap bytes the code may hold, as Monty estimates them. The estimate of small objects runs
    /// low: a heap of many small lists filling a 32 MiB budget measured about 160 MB resident.
    pub max_memory_bytes: usize,
    /// Execution time the interpreter may use.
    pub max_wall: Duration,
}

impl Default for Limits {
    /// Generous for a solution of a few dozen actions; a runaway loop stops within a second
    /// (5 million instructions took 0.35 s here) and a runaway heap at some tens of megabytes.
    fn default() -> Self {
        Self {
            max_steps: 5_000_000,
            max_memory_bytes: 8 << 20,
            max_wall: Duration::from_secs(1),
        }
    }
}

/// An argument of an agent method call.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Str(String),
    Int(i64),
    Float(f64),
    Bool(bool),
    None,
}

/// One method the `agent` object offers, with its parameter names (keyword arguments are put
/// in their place, so `agent.move(dy=0.0, dx=1.0)` arrives as `[dx, dy]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Method {
    pub name: &'static str,
    pub params: &'static [&'static str],
}

impl Method {
    pub const fn new(name: &'static str, params: &'static [&'static str]) -> Self {
        Self { name, params }
    }
}

/// Where a run stands after [`Run::start`] or [`Run::resume`].
#[derive(Debug, Clone, PartialEq)]
pub enum Yield {
    /// The code called `agent.<method>(args...)`: perform it, then resume with the observation.
    Call { method: String, args: Vec<Value> },
    /// `solution` returned.
    Finished,
    /// The code stopped with an error; the run is over.
    Failed(CodeError),
}

/// Why a solution stopped early.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CodeError {
    /// An `assert` failed. `step` comes from `[Step N]` in the message, else from the
    /// `[Step N]` block the assertion sits in.
    #[error("assertion failed{}: {message}", step.map(|n| format!(" in step {n}")).unwrap_or_default())]
    Assertion { message: String, step: Option<u32> },
    /// The code does not parse; the text starts with `line N:`.
    #[error("syntax error: {0}")]
    Syntax(String),
    /// Any other exception, a call to a method the agent lacks, or bad arguments to one.
    #[error("runtime error: {0}")]
    Runtime(String),
    /// The code tried to reach a file, the network, the process or an import it may not have.
    #[error("forbidden: {0}")]
    Forbidden(String),
    /// The instruction or execution-time budget ran out.
    #[error("the code ran out of time")]
    Timeout,
    /// The heap budget ran out.
    #[error("the code ran out of memory")]
    MemoryLimit,
}

/// The inputs the driver line passes to `solution`; underscored so that no solution clashes.
const AGENT_INPUT: &str = "_sandbox_agent";
const START_FROM_INPUT: &str = "_sandbox_start_from";

/// One execution of a solution, paused at an agent method call or ended.
#[derive(Debug)]
pub struct Run {
    /// The solution as given, for locating the step of a failed assertion.
    code: String,
    methods: Vec<Method>,
    paused: Option<FunctionCall<Meter>>,
    trip: TripFlag,
}

impl Run {
    /// Compiles `code` (which must define `solution(agent, start_from=1)`), calls
    /// `solution(agent, start_from)` and runs it to its first agent method call or its end.
    pub fn start(code: &str, start_from: u32, methods: &[Method], limits: Limits) -> (Run, Yield) {
        let mut run = Run {
            code: code.to_owned(),
            methods: methods.to_vec(),
            paused: None,
            trip: TripFlag::default(),
        };
        let outcome = run.begin(start_from, limits);
        (run, outcome)
    }

    /// Continues after a [`Yield::Call`], the call returning `observation` to the code.
    /// Once the run has ended this only says so, as a runtime error.
    pub fn resume(&mut self, observation: String) -> Yield {
        let Some(call) = self.paused.take() else {
            return Yield::Failed(CodeError::Runtime("the run has already ended".into()));
        };
        let progress =
            guarded(|| call.resume(MontyObject::String(observation), PrintWriter::Disabled));
        self.drive(progress)
    }

    fn begin(&mut self, start_from: u32, limits: Limits) -> Yield {
        if let Some(message) = policy::forbidden_import(&self.code) {
            return Yield::Failed(CodeError::Forbidden(message));
        }
        // A newline first, so that a last line without one still ends before the driver.
        let program = format!(
            "{}\n\nsolution({AGENT_INPUT}, {START_FROM_INPUT})\n",
            self.code
        );
        let inputs = vec![AGENT_INPUT.to_owned(), START_FROM_INPUT.to_owned()];
        let runner = match MontyRun::new(program, "solution.py", inputs, CompileOptions::default())
        {
            Ok(runner) => runner,
            Err(error) => return Yield::Failed(self.classify(&error)),
        };
        let agent = MontyObject::Dataclass {
            name: "Agent".into(),
            type_id: 0,
            field_names: Vec::new(),
            attrs: Vec::new().into(),
            frozen: true,
        };
        let meter = Meter::new(limits, self.trip.clone());
        let inputs = vec![agent, MontyObject::Int(i64::from(start_from))];
        let progress = guarded(|| runner.start(inputs, meter, PrintWriter::Disabled));
        self.drive(progress)
    }

    /// Answers what the host never provides (files, unknown names) and stops at the next agent
    /// method call or at the end.
    fn drive(&mut self, mut progress: Result<RunProgress<Meter>, MontyException>) -> Yield {
        loop {
            let step = match progress {
                Err(error) => return Yield::Failed(self.classify(&error)),
                Ok(step) => step,
            };
            progress = match step {
                RunProgress::Complete(_) => return Yield::Finished,
                RunProgress::FunctionCall(call) => match self.agent_call(&call) {
                    Ok((method, args)) => {
                        self.paused = Some(call);
                        return Yield::Call { method, args };
                    }
                    Err(error) => return Yield::Failed(error),
                },
                RunProgress::OsCall(call) => {
                    return Yield::Failed(CodeError::Forbidden(format!(
                        "`{}` would reach the operating system",
                        call.function_call.name()
                    )));
                }
                RunProgress::NameLookup(lookup) => {
                    if policy::is_forbidden_name(&lookup.name) {
                        return Yield::Failed(CodeError::Forbidden(format!(
                            "`{}` is not available in the sandbox",
                            lookup.name
                        )));
                    }
                    guarded(|| lookup.resume(NameLookupResult::Undefined, PrintWriter::Disabled))
                }
                RunProgress::ResolveFutures(_) => {
                    return Yield::Failed(CodeError::Runtime(
                        "`await` is not supported: agent methods return at once".into(),
                    ));
                }
            };
        }
    }

    /// Checks a call against the agent's methods and puts its arguments in parameter order.
    fn agent_call(&self, call: &FunctionCall<Meter>) -> Result<(String, Vec<Value>), CodeError> {
        let name = call.function_name.as_str();
        // Monty hands a call of an undefined name to the host as a plain function call.
        if !call.method_call {
            return Err(if policy::is_forbidden_name(name) {
                CodeError::Forbidden(format!("`{name}` is not available in the sandbox"))
            } else {
                CodeError::Runtime(format!("NameError: name '{name}' is not defined"))
            });
        }
        let method = match self.methods.iter().find(|m| m.name == name) {
            Some(method) => method,
            None => {
                let known: Vec<_> = self.methods.iter().map(|m| m.name).collect();
                return Err(CodeError::Runtime(format!(
                    "the agent has no method `{name}` (it has: {})",
                    known.join(", ")
                )));
            }
        };
        let signature = format!("agent.{}({})", method.name, method.params.join(", "));
        // A method call's first positional argument is the agent itself.
        let positional = call.args.get(1..).unwrap_or_default();
        if positional.len() > method.params.len() {
            return Err(CodeError::Runtime(format!(
                "{signature} takes {} arguments, got {}",
                method.params.len(),
                positional.len()
            )));
        }
        let mut slots: Vec<Option<&MontyObject>> = vec![None; method.params.len()];
        for (slot, arg) in slots.iter_mut().zip(positional) {
            *slot = Some(arg);
        }
        for (key, arg) in &call.kwargs {
            let MontyObject::String(key) = key else {
                return Err(CodeError::Runtime(format!("{signature}: bad keyword")));
            };
            let Some(index) = method.params.iter().position(|p| p == key) else {
                return Err(CodeError::Runtime(format!(
                    "{signature} has no parameter `{key}`"
                )));
            };
            if slots[index].replace(arg).is_some() {
                return Err(CodeError::Runtime(format!("{signature} got `{key}` twice")));
            }
        }
        let mut args = Vec::with_capacity(slots.len());
        for (param, slot) in method.params.iter().zip(slots) {
            let Some(arg) = slot else {
                return Err(CodeError::Runtime(format!(
                    "{signature} is missing `{param}`"
                )));
            };
            args.push(to_value(arg).ok_or_else(|| {
                CodeError::Runtime(format!(
                    "{signature}: `{param}` must be a str, int, float, bool or None, not {}",
                    arg.type_name()
                ))
            })?);
        }
        Ok((method.name.to_owned(), args))
    }

    /// Turns an exception that ended the run into the error reported to the agent.
    fn classify(&self, error: &MontyException) -> CodeError {
        // An error past the solution's last line (an unclosed bracket) is put on that line,
        // so that no line of the driver added below the solution is ever named.
        let last_line = u32::try_from(self.code.lines().count())
            .unwrap_or(u32::MAX)
            .max(1);
        let line = error
            .traceback()
            .last()
            .map(|frame| frame.start.line.min(last_line));
        let at_line = |text: String| match line {
            Some(line) => format!("line {line}: {text}"),
            None => text,
        };
        match error.exc_type() {
            ExcType::AssertionError => {
                // Monty appends `\nassert <operands>` to a message, as pytest does; the model
                // gets its own message back, as from CPython. A bare `assert` keeps the detail.
                let full = error.message().unwrap_or_default();
                let message = full
                    .rsplit_once("\nassert ")
                    .map_or(full, |(own, _)| own)
                    .to_owned();
                let step = policy::step_in_message(&message)
                    .or_else(|| line.and_then(|line| policy::step_at_line(&self.code, line)));
                CodeError::Assertion { message, step }
            }
            ExcType::SyntaxError => CodeError::Syntax(at_line(
                error.message().unwrap_or("invalid syntax").to_owned(),
            )),
            ExcType::TimeoutError if matches!(self.trip.get(), Trip::Steps | Trip::Wall) => {
                CodeError::Timeout
            }
            ExcType::MemoryError if self.trip.get() == Trip::Memory => CodeError::MemoryLimit,
            ExcType::ModuleNotFoundError | ExcType::ImportError => {
                CodeError::Forbidden(at_line(error.summary()))
            }
            _ => CodeError::Runtime(at_line(error.summary())),
        }
    }
}

/// Runs one stretch of the interpreter, turning a panic inside Monty (an interpreter bug, which
/// its docs allow for) into a runtime error instead of taking the agent's task down with it.
fn guarded(
    stretch: impl FnOnce() -> Result<RunProgress<Meter>, MontyException>,
) -> Result<RunProgress<Meter>, MontyException> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(stretch)).unwrap_or_else(|_| {
        Err(MontyException::runtime_error(
            "the interpreter failed on this code",
        ))
    })
}

fn to_value(object: &MontyObject) -> Option<Value> {
    Some(match object {
        MontyObject::String(text) => Value::Str(text.clone()),
        MontyObject::Int(n) => Value::Int(*n),
        MontyObject::Float(x) => Value::Float(*x),
        MontyObject::Bool(b) => Value::Bool(*b),
        MontyObject::None => Value::None,
        _ => return None,
    })
}
