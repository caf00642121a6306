//! Replay-then-live: the recorded events an episode re-enacts before it goes live. Effects
//! (model calls, actions) are checked against the recording and served from it; what the agent
//! derives again (notes, attempt marks, resets, observer updates) replaces its recorded copy.

use crate::llm::{LlmError, Request, Response};
use crate::trace::{Event, Marks, headline};
use std::collections::VecDeque;

/// The recorded prefix still to be replayed.
#[derive(Debug, Default)]
pub struct Replay {
    events: VecDeque<Event>,
}

/// How a recorded effect disagrees with what the agent did.
pub type Divergence = String;

impl Replay {
    pub fn new(events: Vec<Event>) -> Self {
        Replay {
            events: events.into(),
        }
    }

    /// Whether everything has been replayed (the episode is live).
    pub fn is_done(&self) -> bool {
        self.events.is_empty()
    }

    /// Drops the recorded copy of an event the agent has just derived again (a note, an
    /// attempt mark, a reset, an observer update), if it is next.
    pub fn rederived(&mut self, derived: &Event) {
        let same_kind = |e: &Event| std::mem::discriminant(e) == std::mem::discriminant(derived);
        if self.events.front().is_some_and(same_kind) {
            self.events.pop_front();
        }
    }

    /// The recorded answer to a model call, `None` once live. The request must be the
    /// recorded one: a replayed prefix that asks differently has diverged.
    pub fn model_call(
        &mut self,
        request: &Request,
        call: u32,
    ) -> Option<Result<Result<Response, LlmError>, Divergence>> {
        let next = self.events.pop_front()?;
        Some(match next {
            Event::Llm {
                request: recorded,
                response,
                error,
                ..
            } => {
                if &recorded != request {
                    Err(format!("model call {call} differs from the recording"))
                } else {
                    Ok(match (response, error) {
                        (Some(r), _) => Ok(r),
                        (None, e) => {
                            Err(LlmError::Replayed(e.unwrap_or_else(|| {
                                "recorded call has no response".to_string()
                            })))
                        }
                    })
                }
            }
            other => Err(format!(
                "expected {} in the recording, the agent made a model call",
                quoted(&other)
            )),
        })
    }

    /// Checks an action the agent sent, with the answer it got, against the recording.
    pub fn action(&mut self, action: &str, observation: &str) -> Result<(), Divergence> {
        match self.events.pop_front() {
            None => Ok(()),
            Some(Event::Action {
                action: a,
                observation: o,
                ..
            }) if a == action && o == observation => Ok(()),
            Some(other) => Err(format!(
                "expected {}, the agent sent '{action}' and got '{observation}'",
                quoted(&other)
            )),
        }
    }

    /// The next line a person typed, while the recording still has one.
    pub fn typed_line(&self) -> Option<String> {
        match self.events.front() {
            Some(Event::Action { action, .. } | Event::Meta { action, .. }) => Some(action.clone()),
            _ => None,
        }
    }
}

/// An event as an error message names it.
fn quoted(e: &Event) -> String {
    format!("`{}`", headline(e, Marks::ASCII))
}
