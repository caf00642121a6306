//! Task plan: each parsed plan with execution marks (✓ done, ✗ failed, · not reached), and the
//! actions of agents that act one at a time (ReAct, code, a person).

use super::{action_line, attempt_heading, is_acting, streaming_lines};
use crate::trace::{Event, NoteKind, Phase};
use crate::tui::app::App;
use crate::tui::text::span;
use crate::tui::theme::Meaning;
use ratatui::text::Line;

pub fn lines(app: &App) -> Vec<Line<'static>> {
    let t = &app.theme;
    let g = &app.glyphs;
    let shown = app.shown();
    let mut out = Vec::new();
    let mut heading: Option<u32> = None;
    let mut i = 0;
    while i < shown.len() {
        match &shown[i] {
            Event::Note {
                phase: Phase::Plan,
                attempt,
                kind: NoteKind::Plan,
                text,
            } => {
                if heading != Some(*attempt) {
                    heading = Some(*attempt);
                    out.push(attempt_heading(app, *attempt));
                }
                // The plan's actions, matched in order with the Plan-phase actions after it.
                let executed: Vec<(bool, String)> = shown[i + 1..]
                    .iter()
                    .take_while(|e| {
                        !matches!(
                            e,
                            Event::Note {
                                kind: NoteKind::Plan,
                                ..
                            } | Event::Attempt { .. }
                        )
                    })
                    .filter_map(|e| match e {
                        Event::Action {
                            phase: Phase::Plan,
                            ok,
                            observation,
                            ..
                        } => Some((*ok, observation.clone())),
                        Event::Meta {
                            phase: Phase::Plan,
                            observation,
                            ..
                        } => Some((true, observation.clone())),
                        _ => None,
                    })
                    .collect();
                for (k, step) in text.lines().filter(|l| !l.trim().is_empty()).enumerate() {
                    let (mark, m, answer) = match executed.get(k) {
                        Some((true, o)) => (g.ok, Meaning::Success, Some(o)),
                        Some((false, o)) => (g.fail, Meaning::Failure, Some(o)),
                        None => (g.pending, Meaning::Muted, None),
                    };
                    let mut spans = vec![
                        span(&format!("{mark} {:>2}. ", k + 1), t.style(m)),
                        span(step.trim(), t.style(Meaning::Text)),
                    ];
                    if let Some(o) = answer.filter(|o| !o.is_empty()) {
                        spans.push(span(&format!(" {} {o}", g.arrow), t.style(Meaning::Muted)));
                    }
                    out.push(Line::from(spans));
                }
            }
            Event::Note {
                phase,
                attempt,
                kind,
                text,
            } if is_acting(*phase) && !matches!(kind, NoteKind::Plan | NoteKind::EnvState) => {
                if heading != Some(*attempt) {
                    heading = Some(*attempt);
                    out.push(attempt_heading(app, *attempt));
                }
                let (label, m) = match kind {
                    NoteKind::Reasoning => ("reasoning: ", Meaning::Muted),
                    NoteKind::ParseError => ("could not parse: ", Meaning::Failure),
                    NoteKind::Code => ("code:\n", Meaning::Muted),
                    NoteKind::CodeError => ("code error: ", Meaning::Failure),
                    NoteKind::ModelError => ("model error: ", Meaning::Failure),
                    NoteKind::PromptError => ("prompt error: ", Meaning::Failure),
                    _ => ("", Meaning::Muted),
                };
                out.push(Line::from(vec![
                    span(label, t.style(m)),
                    span(text, t.style(Meaning::Text)),
                ]));
            }
            Event::Action {
                phase: Phase::React | Phase::Code | Phase::Manual,
                attempt,
                action,
                observation,
                ok,
                ..
            } => {
                if heading != Some(*attempt) {
                    heading = Some(*attempt);
                    out.push(attempt_heading(app, *attempt));
                }
                out.push(action_line(app, action, observation, *ok));
            }
            Event::Meta {
                phase: Phase::React | Phase::Manual,
                action,
                observation,
                ..
            } => {
                out.push(Line::from(span(
                    &format!("{action} {} {observation}", g.arrow),
                    t.style(Meaning::Muted),
                )));
            }
            _ => {}
        }
        i += 1;
    }
    out.extend(streaming_lines(app, is_acting));
    if out.is_empty() {
        out.push(Line::from(span("no plan yet", t.style(Meaning::Muted))));
    }
    out
}
