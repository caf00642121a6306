//! The paint containers as colour swatches with their volumes and contents, the target, and
//! the tubes by label. Revealed: what each labelled tube really holds and what the containers
//! held at the start.

use crate::env::colour::{Mixture, Pigment, rgb_of};
use crate::env::paint::{ContainerView, PaintHidden, PaintView};
use crate::tui::app::App;
use crate::tui::text::wrap;
use crate::tui::theme::Meaning;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

fn swatch(app: &App, rgb: Option<[u8; 3]>, wide: usize) -> Span<'static> {
    match rgb {
        Some(c) => Span::styled(
            app.glyphs.swatch.repeat(wide),
            Style::default().fg(app.theme.swatch(c)),
        ),
        None => Span::styled(
            format!("{:<w$}", "(empty)", w = 2 * wide),
            app.theme.style(Meaning::Muted),
        ),
    }
}

fn contents(m: &Mixture) -> String {
    let parts: Vec<String> = Pigment::ALL
        .iter()
        .filter(|p| m.amount(**p) > 0)
        .map(|p| format!("{} {}", p.name(), m.amount(*p)))
        .collect();
    if parts.is_empty() {
        "nothing".to_string()
    } else {
        parts.join(", ")
    }
}

fn container_lines(app: &App, c: &ContainerView, capacity: u32) -> Vec<Line<'static>> {
    let t = &app.theme;
    let filled = (c.total.min(capacity) * 10)
        .checked_div(capacity)
        .unwrap_or(0) as usize;
    let (full, empty) = if app.glyphs.ascii {
        ("#", "-")
    } else {
        ("▮", "▯")
    };
    vec![
        Line::from(vec![
            Span::styled(format!("{:<2}", c.name), t.style(Meaning::Accent)),
            swatch(app, c.rgb, 4),
            Span::styled(
                format!("  {}", c.colour.unwrap_or("empty")),
                t.style(Meaning::Text),
            ),
        ]),
        Line::from(vec![
            Span::styled("  ", t.style(Meaning::Text)),
            Span::styled(full.repeat(filled), t.style(Meaning::Item)),
            Span::styled(empty.repeat(10 - filled), t.style(Meaning::Muted)),
            Span::styled(
                format!(" {}/{} ml: {}", c.total, capacity, contents(&c.amounts)),
                t.style(Meaning::Muted),
            ),
        ]),
    ]
}

pub fn draw(
    frame: &mut Frame,
    area: Rect,
    app: &App,
    view: &PaintView,
    hidden: Option<&PaintHidden>,
) {
    let t = &app.theme;
    let mut rows = vec![Line::from(vec![
        Span::styled("target ", t.style(Meaning::Muted)),
        swatch(app, view.target_rgb, 2),
        Span::styled(
            format!(
                " {} ml of {} in {}",
                view.target_ml,
                view.target_colour,
                view.target_container.name()
            ),
            t.style(Meaning::Goal),
        ),
    ])];
    rows.push(Line::default());
    for c in &view.containers {
        rows.extend(container_lines(app, c, view.capacity));
    }
    rows.push(Line::default());
    let mut tubes = vec![Span::styled("tubes ", t.style(Meaning::Muted))];
    for label in &view.tube_labels {
        tubes.push(swatch(app, rgb_of(label), 1));
        tubes.push(Span::styled(format!(" {label}  "), t.style(Meaning::Text)));
    }
    rows.push(Line::from(tubes));
    if let Some(h) = hidden {
        let swapped: Vec<String> = Pigment::ALL
            .iter()
            .zip(h.tube_holds.iter())
            .map(|(label, holds)| {
                if label == holds {
                    format!("{} is {}", label.name(), holds.name())
                } else {
                    format!("'{}' holds {}", label.name(), holds.name())
                }
            })
            .collect();
        rows.push(Line::from(Span::styled(
            format!("truth: tubes {}", swapped.join(", ")),
            t.style(Meaning::Reveal),
        )));
        rows.push(Line::from(Span::styled(
            format!(
                "truth: A began with {}, B with {}",
                contents(&h.initial[0]),
                contents(&h.initial[1])
            ),
            t.style(Meaning::Reveal),
        )));
    }
    frame.render_widget(Paragraph::new(wrap(&rows, area.width)), area);
}
