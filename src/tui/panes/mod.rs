//! The panes: each turns the events shown (up to the cursor) into styled lines or a drawing.

pub mod arm;
pub mod environment;
pub mod insights;
pub mod nav;
pub mod paint;
pub mod plan;
pub mod seeking;
pub mod stack;
pub mod status;
pub mod trajectory;

use super::app::App;
use super::text::span;
use super::theme::Meaning;
use crate::trace::{Event, Phase};
use ratatui::text::Line;

/// The phases whose events the Information-seeking pane shows.
pub fn is_seeking(p: Phase) -> bool {
    matches!(p, Phase::Seek | Phase::Probe)
}

/// The phases whose events the Task-plan pane shows.
pub fn is_acting(p: Phase) -> bool {
    matches!(p, Phase::Plan | Phase::React | Phase::Code | Phase::Manual)
}

/// An attempt heading, once per attempt in a pane.
pub fn attempt_heading(app: &App, n: u32) -> Line<'static> {
    Line::from(span(
        &format!("{r} attempt {n} {r}", r = app.glyphs.rule),
        app.theme.style(Meaning::Muted),
    ))
}

/// An executed action with its answer and mark.
pub fn action_line(app: &App, action: &str, observation: &str, ok: bool) -> Line<'static> {
    let (mark, m) = if ok {
        (app.glyphs.ok, Meaning::Success)
    } else {
        (app.glyphs.fail, Meaning::Failure)
    };
    Line::from(vec![
        span(&format!("{mark} "), app.theme.style(m)),
        span(action, app.theme.style(Meaning::Text)),
        span(
            &format!(" {} ", app.glyphs.arrow),
            app.theme.style(Meaning::Muted),
        ),
        span(observation, app.theme.style(m)),
    ])
}

/// The streaming model text, when the call in flight belongs to a pane's phases.
pub fn streaming_lines(app: &App, wants: fn(Phase) -> bool) -> Vec<Line<'static>> {
    let Some(w) = &app.waiting else {
        return Vec::new();
    };
    if !wants(w.phase) || !app.following() {
        return Vec::new();
    }
    let mut out = vec![Line::from(span(
        &format!("model ({}) is answering{}", w.template, app.glyphs.ellipsis),
        app.theme.style(Meaning::Muted),
    ))];
    if !app.stream.is_empty() {
        out.push(Line::from(span(
            &app.stream,
            app.theme.style(Meaning::Streaming),
        )));
    }
    out
}

/// The attempt an event belongs to, if it says.
pub fn attempt_of(e: &Event) -> Option<u32> {
    match e {
        Event::Llm { attempt, .. }
        | Event::Action { attempt, .. }
        | Event::Meta { attempt, .. }
        | Event::Note { attempt, .. } => Some(*attempt),
        Event::Attempt { n } => Some(*n),
        _ => None,
    }
}
