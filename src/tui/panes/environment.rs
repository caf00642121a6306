//! The Environment pane: the goal, the last answer, and the family's drawing of the state at
//! the viewed event, with the hidden truth drawn over it when revealed.

use super::{arm, nav, paint, stack};
use crate::env::{Hidden, View};
use crate::tui::app::{App, RunState};
use crate::tui::text::{span, wrap};
use crate::tui::theme::Meaning;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph};

pub fn draw(frame: &mut Frame, area: Rect, app: &App, focused: bool) {
    let t = &app.theme;
    let title = if app.reveal {
        format!(" Environment {} truth revealed ", app.glyphs.dot)
    } else {
        " Environment ".to_string()
    };
    let block = Block::default()
        .borders(Borders::ALL)
        .border_set(app.glyphs.border)
        .border_style(t.style(if focused {
            Meaning::Accent
        } else {
            Meaning::Border
        }))
        .title(Span::styled(title, t.style(Meaning::Title)));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    if inner.width == 0 || inner.height == 0 {
        return;
    }
    let scene = &app.scene;
    if let Some(err) = &scene.error {
        let lines = vec![Line::from(span(
            &format!("no environment: {err}"),
            t.style(Meaning::Failure),
        ))];
        frame.render_widget(Paragraph::new(wrap(&lines, inner.width)), inner);
        return;
    }
    // A bridged task's goal is known once the bridge has answered `reset`; until then the
    // pane says it waits rather than drawing a label with nothing after it.
    let mut head = Vec::new();
    if !scene.goal.is_empty() {
        head.push(Line::from(vec![
            span("goal ", t.style(Meaning::Muted)),
            span(&scene.goal, t.style(Meaning::Goal)),
        ]));
    } else if scene.bridged.is_some()
        && app.following()
        && matches!(app.state, RunState::Starting | RunState::Running)
    {
        head.push(Line::from(span(
            "waiting for the bridge's first answer",
            t.style(Meaning::Muted),
        )));
    }
    if let Some(o) = &scene.last_observation {
        head.push(Line::from(vec![
            span("last ", t.style(Meaning::Muted)),
            span(o, t.style(Meaning::Text)),
        ]));
    }
    if let RunState::Failed(msg) = &app.state {
        head.push(Line::from(span(
            &format!("{} {msg}", app.glyphs.fail),
            t.style(Meaning::Failure),
        )));
    }
    let mut head = wrap(&head, inner.width);
    // The drawing gets at least two thirds of the pane.
    let max_head = (usize::from(inner.height) * 2 / 5).max(1);
    head.truncate(max_head);
    let [top, body] =
        Layout::vertical([Constraint::Length(head.len() as u16), Constraint::Min(0)]).areas(inner);
    frame.render_widget(Paragraph::new(head), top);
    if body.height == 0 {
        return;
    }
    let hidden = if app.reveal {
        scene.hidden.as_ref()
    } else {
        None
    };
    match (&scene.view, hidden) {
        (Some(View::Arm(v)), h) => arm::draw(frame, body, app, v, h.and_then(as_arm)),
        (Some(View::Nav(v)), h) => nav::draw(frame, body, app, v, h.and_then(as_nav)),
        (Some(View::Paint(v)), h) => paint::draw(frame, body, app, v, h.and_then(as_paint)),
        (Some(View::Stack(v)), h) => stack::draw(frame, body, app, v, h.and_then(as_stack)),
        (None, _) => {
            if let Some(state) = &scene.bridged {
                bridged(frame, body, app, state);
            }
        }
    }
}

/// A bridged task: its truth when revealed, then the bridge's drawing. The truth comes first
/// so a drawing taller than the pane is what gets cut, never what the reveal key asked for.
/// `span` makes the bridge's text inert before it is drawn.
fn bridged(frame: &mut Frame, area: Rect, app: &App, state: &crate::env::world::EnvState) {
    let t = &app.theme;
    let mut lines: Vec<Line> = Vec::new();
    if app.reveal {
        match &state.truth {
            Some(truth) => {
                lines.push(Line::from(span("truth", t.style(Meaning::Warning))));
                lines.extend(
                    truth
                        .lines()
                        .map(|l| Line::from(span(l, t.style(Meaning::Warning)))),
                );
            }
            None => lines.push(Line::from(span(
                "this bridge tells no hidden truth",
                t.style(Meaning::Muted),
            ))),
        }
        lines.push(Line::from(""));
    }
    let text = state.view.as_deref().unwrap_or("");
    lines.extend(
        text.lines()
            .map(|l| Line::from(span(l, t.style(Meaning::Text)))),
    );
    frame.render_widget(Paragraph::new(wrap(&lines, area.width)), area);
}

fn as_arm(h: &Hidden) -> Option<&crate::env::arm::ArmHidden> {
    match h {
        Hidden::Arm(x) => Some(x),
        _ => None,
    }
}
fn as_nav(h: &Hidden) -> Option<&crate::env::nav::NavHidden> {
    match h {
        Hidden::Nav(x) => Some(x),
        _ => None,
    }
}
fn as_paint(h: &Hidden) -> Option<&crate::env::paint::PaintHidden> {
    match h {
        Hidden::Paint(x) => Some(x),
        _ => None,
    }
}
fn as_stack(h: &Hidden) -> Option<&crate::env::stack::StackHidden> {
    match h {
        Hidden::Stack(x) => Some(x),
        _ => None,
    }
}
