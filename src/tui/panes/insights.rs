//! Insights: what the agent extracted from its history, and beside it what an ideal observer
//! would know from the same trajectory (bits known, hypotheses left), from Belief events.

use super::{attempt_heading, streaming_lines};
use crate::trace::{Event, NoteKind, Phase};
use crate::tui::app::App;
use crate::tui::text::span;
use crate::tui::theme::Meaning;
use ratatui::text::Line;

/// The agent's insights.
pub fn lines(app: &App) -> Vec<Line<'static>> {
    let t = &app.theme;
    let mut out = Vec::new();
    for e in app.shown() {
        match e {
            Event::Note {
                attempt,
                kind: NoteKind::Insights,
                text,
                ..
            } => {
                out.push(attempt_heading(app, *attempt));
                out.push(Line::from(span(text, t.style(Meaning::Text))));
            }
            Event::Note {
                phase: Phase::Extract,
                kind: NoteKind::ParseError,
                text,
                ..
            } => out.push(Line::from(span(
                &format!("could not parse: {text}"),
                t.style(Meaning::Failure),
            ))),
            _ => {}
        }
    }
    out.extend(streaming_lines(app, |p| p == Phase::Extract));
    if out.is_empty() {
        out.push(Line::from(span("no insights yet", t.style(Meaning::Muted))));
    }
    out
}

/// The ideal observer's belief after the last shown step.
pub fn belief_lines(app: &App) -> Vec<Line<'static>> {
    let t = &app.theme;
    let beliefs: Vec<(u32, usize, f64, f64)> = app
        .shown()
        .iter()
        .filter_map(|e| match e {
            Event::Belief {
                step,
                hypotheses,
                entropy_bits,
                bits_learned,
            } => Some((*step, *hypotheses, *entropy_bits, *bits_learned)),
            _ => None,
        })
        .collect();
    let Some(&(step, hyps, entropy, _)) = beliefs.last() else {
        let why = if app.setup.task.bridged().is_some() {
            "no ideal observer: a bridged task has no hypotheses to weigh"
        } else {
            "no observer reports in this trace"
        };
        return vec![Line::from(span(why, t.style(Meaning::Muted)))];
    };
    let known: f64 = beliefs.iter().map(|b| b.3).sum();
    let mut out = vec![
        Line::from(vec![
            span("known ", t.style(Meaning::Muted)),
            span(&format!("{known:.2} bits"), t.style(Meaning::Accent)),
            span("  left ", t.style(Meaning::Muted)),
            span(&format!("{entropy:.2} bits"), t.style(Meaning::Warning)),
        ]),
        Line::from(vec![
            span("hypotheses left ", t.style(Meaning::Muted)),
            span(
                &hyps.to_string(),
                t.style(if hyps <= 1 {
                    Meaning::Success
                } else {
                    Meaning::Text
                }),
            ),
            span(&format!("  after step {step}"), t.style(Meaning::Muted)),
        ]),
    ];
    for &(s, h, _, learned) in beliefs.iter().rev().take(3) {
        out.push(Line::from(span(
            &format!("  step {s}: +{learned:.2} bits, {h} left"),
            t.style(Meaning::Muted),
        )));
    }
    out
}
