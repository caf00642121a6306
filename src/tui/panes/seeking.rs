//! Information seeking: the seeking phase's reasoning, each step's goal, and each probing
//! action with its answer and ✓/✗, as they happen.

use super::{action_line, attempt_heading, is_seeking, streaming_lines};
use crate::trace::{Event, NoteKind};
use crate::tui::app::{App, RunState};
use crate::tui::text::span;
use crate::tui::theme::Meaning;
use ratatui::text::Line;

pub fn lines(app: &App) -> Vec<Line<'static>> {
    let t = &app.theme;
    let mut out = Vec::new();
    let mut heading: Option<u32> = None;
    let mut head = |out: &mut Vec<Line<'static>>, n: u32| {
        if heading != Some(n) {
            heading = Some(n);
            out.push(attempt_heading(app, n));
        }
    };
    for e in app.shown() {
        match e {
            Event::Note {
                phase,
                attempt,
                kind,
                text,
            } if is_seeking(*phase) => {
                head(&mut out, *attempt);
                let (label, m) = match kind {
                    NoteKind::Reasoning => ("thinking: ", Meaning::Muted),
                    NoteKind::StepGoal => ("goal: ", Meaning::Accent),
                    NoteKind::Plan => ("probes: ", Meaning::Text),
                    NoteKind::ParseError => ("could not parse: ", Meaning::Failure),
                    NoteKind::ModelError => ("model error: ", Meaning::Failure),
                    NoteKind::PromptError => ("prompt error: ", Meaning::Failure),
                    _ => ("", Meaning::Text),
                };
                out.push(Line::from(vec![
                    span(label, t.style(m)),
                    span(text, t.style(Meaning::Text)),
                ]));
            }
            Event::Action {
                phase,
                attempt,
                action,
                observation,
                ok,
                ..
            } if is_seeking(*phase) => {
                head(&mut out, *attempt);
                out.push(action_line(app, action, observation, *ok));
            }
            Event::Llm {
                phase,
                attempt,
                error: Some(err),
                ..
            } if is_seeking(*phase) => {
                head(&mut out, *attempt);
                out.push(Line::from(span(
                    &format!("model call failed: {err}"),
                    t.style(Meaning::Failure),
                )));
            }
            _ => {}
        }
    }
    out.extend(streaming_lines(app, is_seeking));
    if let RunState::Failed(msg) = &app.state {
        out.push(Line::from(span(
            &format!("{} {msg}", app.glyphs.fail),
            t.style(Meaning::Failure),
        )));
    }
    if out.is_empty() {
        out.push(Line::from(span(
            "no information-seeking yet (s steps one event, r runs)",
            t.style(Meaning::Muted),
        )));
    }
    out
}
