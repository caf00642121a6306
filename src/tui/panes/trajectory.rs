//! The trajectory: one row per trace event, with the cursor that picks the event whose state
//! the other panes show.

use crate::trace::{Event, NoteKind, headline};
use crate::tui::app::App;
use crate::tui::theme::Meaning;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph};

/// The row of one event: (meaning, text).
pub fn describe(app: &App, index: usize, e: &Event) -> (Meaning, String) {
    let text = headline(e, app.glyphs.marks());
    let m = match e {
        Event::Action { ok: true, .. } => Meaning::Success,
        Event::Action { ok: false, .. } => Meaning::Failure,
        Event::Llm { error: Some(_), .. } => Meaning::Failure,
        Event::Note {
            kind:
                NoteKind::ParseError
                | NoteKind::CodeError
                | NoteKind::ModelError
                | NoteKind::PromptError,
            ..
        } => Meaning::Failure,
        Event::Summary(s) if s.success => Meaning::Success,
        Event::Summary(_) => Meaning::Failure,
        Event::Attempt { .. } | Event::Header(_) => Meaning::Accent,
        _ => Meaning::Text,
    };
    let _ = index;
    (m, text)
}

pub fn draw(frame: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let follow = if app.following() {
        "following"
    } else {
        "viewing"
    };
    let block = Block::default()
        .borders(Borders::ALL)
        .border_set(app.glyphs.border)
        .border_style(t.style(Meaning::Border))
        .title(Span::styled(
            format!(
                " Trajectory {d} {}/{} {d} {follow} ",
                app.upto(),
                app.events.len().saturating_sub(1),
                d = app.glyphs.dot
            ),
            t.style(Meaning::Title),
        ));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    if inner.height == 0 || inner.width == 0 || app.events.is_empty() {
        return;
    }
    let h = usize::from(inner.height);
    let cur = app.upto();
    // Keep the cursor in view, as low as possible so the newest rows show.
    let first = (cur + 1).saturating_sub(h);
    let width = usize::from(inner.width);
    let rows: Vec<Line<'static>> = app
        .events
        .iter()
        .enumerate()
        .skip(first)
        .take(h)
        .map(|(i, e)| {
            let (m, text) = describe(app, i, e);
            let marker = if i == cur { app.glyphs.cursor } else { " " };
            let mut row = format!("{marker}{i:>4} {text}");
            if unicode_width::UnicodeWidthStr::width(row.as_str()) > width {
                row = truncate(&row, width);
            }
            let style = if i == cur {
                t.style(Meaning::Selection)
            } else if i > cur {
                t.style(Meaning::Muted)
            } else {
                t.style(m)
            };
            Line::from(Span::styled(row, style))
        })
        .collect();
    frame.render_widget(Paragraph::new(rows), inner);
}

/// `s` cut to `width` columns.
pub fn truncate(s: &str, width: usize) -> String {
    let mut out = String::new();
    let mut w = 0;
    for c in s.chars() {
        let cw = unicode_width::UnicodeWidthChar::width(c).unwrap_or(0);
        if w + cw > width {
            break;
        }
        w += cw;
        out.push(c);
    }
    out
}
