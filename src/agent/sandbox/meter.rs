//! The resource meter Monty consults while it runs: an instruction budget, a budget of execution
//! time (time spent waiting on the host does not count) and a budget of estimated heap bytes.

use std::cell::Cell;
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};
use std::time::{Duration, Instant};

use monty_types::{ResourceError, ResourceTracker};

use super::Limits;

/// Deepest Python call stack a solution may build (its own helpers calling each other).
const MAX_CALL_DEPTH: usize = 100;
/// The wall clock is read once every this many instructions.
const CLOCK_EVERY: u64 = 1024;

/// Which budget ran out first, shared with the run so that it can tell a budget stop from a
/// `TimeoutError` or `MemoryError` the code raised itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Trip {
    None = 0,
    Steps = 1,
    Wall = 2,
    Memory = 3,
}

#[derive(Debug, Clone, Default)]
pub(super) struct TripFlag(Arc<AtomicU8>);

impl TripFlag {
    pub(super) fn get(&self) -> Trip {
        match self.0.load(Ordering::Relaxed) {
            1 => Trip::Steps,
            2 => Trip::Wall,
            3 => Trip::Memory,
            _ => Trip::None,
        }
    }

    /// Keeps the first budget that ran out.
    fn set(&self, trip: Trip) {
        let _ = self
            .0
            .compare_exchange(0, trip as u8, Ordering::Relaxed, Ordering::Relaxed);
    }
}

/// Implements Monty's `ResourceTracker`: `check_time` is called before every bytecode
/// instruction (and inside long builtin loops), so it doubles as the instruction counter.
#[derive(Debug)]
pub(super) struct Meter {
    limits: Limits,
    steps: Cell<u64>,
    executed: Cell<Duration>,
    running_since: Cell<Option<Instant>>,
    heap_bytes: Cell<usize>,
    trip: TripFlag,
}

impl Meter {
    pub(super) fn new(limits: Limits, trip: TripFlag) -> Self {
        Self {
            limits,
            steps: Cell::new(0),
            executed: Cell::new(Duration::ZERO),
            running_since: Cell::new(None),
            heap_bytes: Cell::new(0),
            trip,
        }
    }

    fn elapsed(&self) -> Duration {
        let running = self
            .running_since
            .get()
            .map_or(Duration::ZERO, |since| since.elapsed());
        self.executed.get() + running
    }

    fn out_of_time(&self, trip: Trip) -> ResourceError {
        self.trip.set(trip);
        ResourceError::Time {
            limit: self.limits.max_wall,
            elapsed: self.elapsed(),
        }
    }

    fn grow(&self, additional: usize, commit: bool) -> Result<(), ResourceError> {
        let used = self.heap_bytes.get().saturating_add(additional);
        if used > self.limits.max_memory_bytes {
            self.trip.set(Trip::Memory);
            return Err(ResourceError::Memory {
                limit: self.limits.max_memory_bytes,
                used,
            });
        }
        if commit {
            self.heap_bytes.set(used);
        }
        Ok(())
    }
}

impl ResourceTracker for Meter {
    fn on_free(&self, get_size: impl FnOnce() -> usize) {
        self.heap_bytes
            .set(self.heap_bytes.get().saturating_sub(get_size()));
    }

    fn check_time(&self) -> Result<(), ResourceError> {
        // Once a budget has run out every later check fails too: some of Monty's callers
        // swallow one error and rely on the next check to stop the run.
        match self.trip.get() {
            Trip::Steps => return Err(self.out_of_time(Trip::Steps)),
            Trip::Wall => return Err(self.out_of_time(Trip::Wall)),
            Trip::Memory | Trip::None => {}
        }
        let steps = self.steps.get() + 1;
        self.steps.set(steps);
        if steps > self.limits.max_steps {
            return Err(self.out_of_time(Trip::Steps));
        }
        if steps.is_multiple_of(CLOCK_EVERY) && self.elapsed() > self.limits.max_wall {
            return Err(self.out_of_time(Trip::Wall));
        }
        Ok(())
    }

    fn check_recursion_depth(&self, current_depth: usize) -> Result<(), ResourceError> {
        if current_depth >= MAX_CALL_DEPTH {
            return Err(ResourceError::Recursion {
                limit: MAX_CALL_DEPTH,
                depth: current_depth + 1,
            });
        }
        Ok(())
    }

    fn check_large_result(&self, estimated_bytes: usize) -> Result<(), ResourceError> {
        self.grow(estimated_bytes, false)
    }

    fn on_grow(&self, get_additional: impl FnOnce() -> usize) -> Result<(), ResourceError> {
        self.grow(get_additional(), true)
    }

    fn gc_interval(&self) -> Option<usize> {
        None
    }

    fn on_execution_start(&self) {
        self.running_since.set(Some(Instant::now()));
    }

    fn on_execution_stop(&self) {
        if let Some(since) = self.running_since.take() {
            self.executed.set(self.executed.get() + since.elapsed());
        }
    }
}
