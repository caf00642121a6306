//! One line per trace event, as a person reads it: `run`'s transcript, the playground's
//! trajectory and the replay's error messages say an event the same way, with outside text
//! made inert and flattened to one line.

use super::{Event, NoteKind, StopReason};
use crate::text::sanitize;

/// The marks a headline uses; the playground picks ASCII where Unicode cannot be drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Marks {
    pub ok: &'static str,
    pub fail: &'static str,
    pub arrow: &'static str,
    pub dot: &'static str,
}

impl Marks {
    pub const UNICODE: Marks = Marks {
        ok: "✓",
        fail: "✗",
        arrow: "→",
        dot: "·",
    };
    pub const ASCII: Marks = Marks {
        ok: "+",
        fail: "x",
        arrow: "->",
        dot: "|",
    };
}

impl StopReason {
    /// How a person says why the episode ended.
    pub fn words(&self) -> &'static str {
        match self {
            StopReason::Success => "goal reached",
            StopReason::StepBudget => "out of steps",
            StopReason::AttemptBudget => "out of attempts",
            StopReason::WallClock => "out of time",
            StopReason::AgentEnded => "the agent stopped",
            StopReason::ModelCallBudget => "out of model calls",
            StopReason::ModelError => "model error",
            StopReason::PromptError => "prompt error",
            StopReason::Cancelled => "cancelled",
            StopReason::EnvError => "environment error",
            StopReason::EnvDone => "the environment ended the episode",
        }
    }
}

/// Outside text on one line: control sequences removed, line breaks and tabs as spaces.
pub fn one_line(s: &str) -> String {
    sanitize(s).replace(['\n', '\t'], " ")
}

/// The event in one line (a note's text flattened onto it).
pub fn headline(e: &Event, m: Marks) -> String {
    let text = match e {
        Event::Header(h) => format!(
            "start {} #{} {d} agent {} {d} model {} {d} suite {}",
            h.task,
            h.instance,
            h.agent,
            h.model,
            h.suite,
            d = m.dot
        ),
        Event::Attempt { n } => format!("attempt {n} begins"),
        Event::Reset { .. } => "environment reset".to_string(),
        Event::Llm {
            phase,
            template,
            response,
            error,
            ..
        } => match (response, error) {
            (Some(r), _) => format!(
                "model {} ({template}) {}{}{}{} tok{}, {} ms{}{}",
                phase.as_str(),
                if r.usage.estimated { "~" } else { "" },
                r.usage.tokens_in,
                m.arrow,
                r.usage.tokens_out,
                if r.usage.estimated {
                    " (estimated)"
                } else {
                    ""
                },
                r.latency_ms,
                if r.cached { ", cached" } else { "" },
                r.warnings
                    .iter()
                    .map(|w| format!("; note: {w}"))
                    .collect::<String>()
            ),
            (None, e) => format!(
                "model {} ({template}) failed: {}",
                phase.as_str(),
                e.clone().unwrap_or_default()
            ),
        },
        Event::Action {
            phase,
            step,
            action,
            observation,
            ok,
            ..
        } => format!(
            "{} {} step {step}: {action} {} {observation}",
            if *ok { m.ok } else { m.fail },
            phase.as_str(),
            m.arrow
        ),
        Event::Meta {
            action,
            observation,
            ..
        } => format!("{action} {} {observation}", m.arrow),
        // A bridge's recorded state holds its hidden truth: the Environment pane draws it (the
        // truth behind the reveal key), no headline prints it.
        Event::Note {
            phase,
            kind: NoteKind::EnvState,
            ..
        } => format!("{} {} recorded", phase.as_str(), NoteKind::EnvState.label()),
        Event::Note {
            phase, kind, text, ..
        } if kind.label() == phase.as_str() => format!("{}: {text}", kind.label()),
        Event::Note {
            phase, kind, text, ..
        } => format!("{} {}: {text}", phase.as_str(), kind.label()),
        Event::Belief {
            hypotheses,
            entropy_bits,
            bits_learned,
            ..
        } => format!(
            "observer: {hypotheses} {}, {entropy_bits:.2} bits left (+{bits_learned:.2})",
            if *hypotheses == 1 {
                "hypothesis"
            } else {
                "hypotheses"
            }
        ),
        Event::Summary(s) => format!(
            "end: {} after {} steps, {} attempts, {} model calls ({})",
            if s.success { "success" } else { "failure" },
            s.steps,
            s.attempts,
            s.llm_calls,
            s.stop.words()
        ),
    };
    one_line(&text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bridges_recorded_state_is_not_printed() {
        let e = Event::Note {
            phase: crate::trace::Phase::Plan,
            attempt: 0,
            kind: NoteKind::EnvState,
            text: r#"{"view":"a room","truth":"walkthrough: go north"}"#.to_string(),
        };
        let line = headline(&e, Marks::UNICODE);
        assert_eq!(line, "plan environment state recorded");
    }
    use crate::trace::Phase;

    #[test]
    fn outside_text_is_inert_and_on_one_line() {
        let e = Event::Action {
            phase: Phase::Plan,
            attempt: 1,
            step: 3,
            action: "Move 1 \x1b]52;c;aGVsbG8=\x07 0".to_string(),
            observation: "Invalid action:\r\n'x'".to_string(),
            ok: false,
            goal_reached: false,
        };
        let h = headline(&e, Marks::ASCII);
        assert_eq!(h, "x plan step 3: Move 1  0 -> Invalid action: 'x'");
        assert!(!h.chars().any(|c| c.is_control()));
    }
}
