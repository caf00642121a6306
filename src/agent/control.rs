//! A driver's handle on a running episode (pause before each event, step one event, one phase
//! or one attempt, run, cancel) and the updates the episode sends back to it.

use crate::trace::{Event, Phase, Summary};
use std::sync::{Arc, Mutex};
use tokio::sync::Notify;

/// How far a step command lets the episode go before it pauses again.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Granularity {
    /// One model call or one action.
    Event,
    /// Until the phase (seek, extract, plan, ...) changes.
    Phase,
    /// Until the next planning attempt begins.
    Attempt,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Running,
    Paused,
    /// Stepping; `from` is where the step began, filled at the first gate it passes.
    Step {
        by: Granularity,
        from: Option<Position>,
    },
}

/// Where an episode is: the phase and attempt of the next event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Position {
    pub phase: Phase,
    pub attempt: u32,
}

#[derive(Debug)]
struct State {
    mode: Mode,
    cancelled: bool,
    waiting: bool,
}

/// Shared between the driver (playground, tests) and the episode's Ctx. Cloning shares it.
#[derive(Clone, Debug)]
pub struct Control {
    state: Arc<Mutex<State>>,
    changed: Arc<Notify>,
}

/// The episode was cancelled by its driver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cancelled;

impl Control {
    /// A handle; `paused` makes the episode wait before its first event.
    pub fn new(paused: bool) -> Self {
        let mode = if paused { Mode::Paused } else { Mode::Running };
        Control {
            state: Arc::new(Mutex::new(State {
                mode,
                cancelled: false,
                waiting: false,
            })),
            changed: Arc::new(Notify::new()),
        }
    }

    fn set(&self, f: impl FnOnce(&mut State)) {
        if let Ok(mut s) = self.state.lock() {
            f(&mut s);
        }
        self.changed.notify_waiters();
    }

    /// Run to the end without pausing.
    pub fn run(&self) {
        self.set(|s| s.mode = Mode::Running);
    }
    /// Pause before the next event.
    pub fn pause(&self) {
        self.set(|s| s.mode = Mode::Paused);
    }
    /// Let the episode go one event, phase or attempt further, then pause.
    pub fn step(&self, by: Granularity) {
        self.set(|s| s.mode = Mode::Step { by, from: None });
    }
    /// Stop the episode at its next event (a model call in flight is dropped).
    pub fn cancel(&self) {
        self.set(|s| s.cancelled = true);
    }
    pub fn is_cancelled(&self) -> bool {
        self.state.lock().map(|s| s.cancelled).unwrap_or(true)
    }
    /// Whether the episode is waiting at a gate for the driver.
    pub fn is_waiting(&self) -> bool {
        self.state.lock().map(|s| s.waiting).unwrap_or(false)
    }
    pub fn is_paused(&self) -> bool {
        self.state
            .lock()
            .map(|s| s.mode == Mode::Paused)
            .unwrap_or(false)
    }

    /// Resolves when the driver cancels.
    pub async fn cancelled(&self) {
        loop {
            let notified = self.changed.notified();
            if self.is_cancelled() {
                return;
            }
            notified.await;
        }
    }

    /// Called by the Ctx before each event at `at`; waits while the driver holds it back.
    pub(crate) async fn gate(&self, at: Position) -> Result<(), Cancelled> {
        loop {
            let notified = self.changed.notified();
            {
                let Ok(mut s) = self.state.lock() else {
                    return Err(Cancelled);
                };
                if s.cancelled {
                    return Err(Cancelled);
                }
                let pass = match s.mode {
                    Mode::Running => true,
                    Mode::Paused => false,
                    Mode::Step { by, from: None } => {
                        // The first event of a step always passes; single-event steps pause after it.
                        s.mode = match by {
                            Granularity::Event => Mode::Paused,
                            _ => Mode::Step { by, from: Some(at) },
                        };
                        true
                    }
                    Mode::Step {
                        by,
                        from: Some(from),
                    } => {
                        let same = match by {
                            Granularity::Event => false,
                            Granularity::Phase => {
                                from.phase == at.phase && from.attempt == at.attempt
                            }
                            Granularity::Attempt => from.attempt == at.attempt,
                        };
                        if !same {
                            s.mode = Mode::Paused;
                        }
                        same
                    }
                };
                s.waiting = !pass;
                if pass {
                    return Ok(());
                }
            }
            notified.await;
        }
    }
}

/// What an episode tells its driver, in order.
// Each update is sent once over a channel and consumed at once: boxing the large variant
// would only add an allocation per event.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Update {
    /// A trace event was recorded; `index` is its position in the trace (the header is 0).
    Event { index: usize, event: Event },
    /// A model call started (the playground shows a spinner).
    Waiting { phase: Phase, template: String },
    /// A piece of model text as it streams in.
    Token(String),
    /// The episode waits at a gate before its next event.
    Paused,
    /// The episode ended.
    Finished(Summary),
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn at(phase: Phase, attempt: u32) -> Position {
        Position { phase, attempt }
    }

    #[tokio::test]
    async fn step_event_passes_exactly_one() {
        let c = Control::new(true);
        c.step(Granularity::Event);
        assert!(c.gate(at(Phase::Seek, 1)).await.is_ok());
        let blocked = tokio::time::timeout(Duration::from_millis(50), c.gate(at(Phase::Seek, 1)));
        assert!(blocked.await.is_err(), "second event must wait");
        assert!(c.is_waiting());
    }

    #[tokio::test]
    async fn step_phase_stops_at_phase_change() {
        let c = Control::new(true);
        c.step(Granularity::Phase);
        for _ in 0..3 {
            assert!(c.gate(at(Phase::Seek, 1)).await.is_ok());
        }
        let blocked =
            tokio::time::timeout(Duration::from_millis(50), c.gate(at(Phase::Extract, 1)));
        assert!(blocked.await.is_err());
        c.run();
        assert!(c.gate(at(Phase::Extract, 1)).await.is_ok());
    }

    #[tokio::test]
    async fn step_attempt_and_cancel() {
        let c = Control::new(true);
        c.step(Granularity::Attempt);
        assert!(c.gate(at(Phase::Seek, 1)).await.is_ok());
        assert!(c.gate(at(Phase::Plan, 1)).await.is_ok());
        let c2 = c.clone();
        let waiter = tokio::spawn(async move { c2.gate(at(Phase::Seek, 2)).await });
        tokio::time::sleep(Duration::from_millis(20)).await;
        c.cancel();
        assert_eq!(waiter.await.ok(), Some(Err(Cancelled)));
    }
}
