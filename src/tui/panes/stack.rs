//! The block stacks (bottom at the bottom), the hand, the inventory and the targets.
//! Revealed: what the inventory really held at the start.

use crate::env::colour::rgb_of;
use crate::env::stack::{BlockColour, StackHidden, StackView};
use crate::tui::app::App;
use crate::tui::text::wrap;
use crate::tui::theme::Meaning;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

/// Colours of blocks the paint table does not name.
fn block_rgb(b: BlockColour) -> [u8; 3] {
    rgb_of(b.name()).unwrap_or(match b {
        BlockColour::Red => [220, 40, 40],
        BlockColour::Blue => [40, 80, 220],
        BlockColour::Green => [40, 170, 60],
        BlockColour::Yellow => [240, 220, 40],
        BlockColour::Orange => [245, 140, 30],
        BlockColour::Purple => [140, 60, 180],
        BlockColour::White => [245, 245, 245],
        BlockColour::Black => [20, 20, 20],
        BlockColour::Pink => [245, 150, 190],
        BlockColour::Brown => [130, 80, 40],
    })
}

const COL: usize = 10;

fn block(app: &App, b: BlockColour) -> Vec<Span<'static>> {
    vec![
        Span::styled(
            app.glyphs.swatch.to_string(),
            Style::default().fg(app.theme.swatch(block_rgb(b))),
        ),
        Span::styled(
            format!("{:<w$}", format!(" {}", b.name()), w = COL - 2),
            app.theme.style(Meaning::Text),
        ),
    ]
}

fn blank() -> Span<'static> {
    Span::raw(" ".repeat(COL))
}

fn names(blocks: &[BlockColour]) -> String {
    blocks
        .iter()
        .map(|b| b.name())
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn draw(
    frame: &mut Frame,
    area: Rect,
    app: &App,
    view: &StackView,
    hidden: Option<&StackHidden>,
) {
    let t = &app.theme;
    let height = view.stacks.iter().map(Vec::len).max().unwrap_or(0);
    let mut rows: Vec<Line<'static>> = Vec::new();
    // Columns side by side while they fit; the rest wrap as text below.
    let per_row = (usize::from(area.width) / COL).max(1);
    for group in view.stacks.chunks(per_row).enumerate() {
        let (g, stacks) = group;
        for level in (0..height).rev() {
            let mut spans = Vec::new();
            for s in stacks {
                match s.get(level) {
                    Some(b) => spans.extend(block(app, *b)),
                    None => spans.push(blank()),
                }
            }
            rows.push(Line::from(spans));
        }
        let floor = if app.glyphs.ascii { "-" } else { "─" };
        let mut base = Vec::new();
        let mut label = Vec::new();
        for i in 0..stacks.len() {
            base.push(Span::styled(
                format!("{} ", floor.repeat(COL - 1)),
                t.style(Meaning::Muted),
            ));
            label.push(Span::styled(
                format!("{:<COL$}", format!("stack {}", g * per_row + i + 1)),
                t.style(Meaning::Muted),
            ));
        }
        rows.push(Line::from(base));
        rows.push(Line::from(label));
    }
    let mut hand = vec![Span::styled("hand ", t.style(Meaning::Muted))];
    match view.hand {
        Some(b) => hand.extend(block(app, b)),
        None => hand.push(Span::styled("empty     ", t.style(Meaning::Muted))),
    }
    hand.push(Span::styled("  inventory ", t.style(Meaning::Muted)));
    match (view.inventory_shown, view.inventory) {
        (true, Some(b)) => hand.extend(block(app, b)),
        (true, None) => hand.push(Span::styled("empty", t.style(Meaning::Text))),
        (false, _) => hand.push(Span::styled("not told", t.style(Meaning::Warning))),
    }
    rows.push(Line::from(hand));
    for target in &view.targets {
        rows.push(Line::from(vec![
            Span::styled(
                format!("goal stack {}: ", target.stack),
                t.style(Meaning::Muted),
            ),
            Span::styled(
                format!("{} (bottom to top)", names(&target.blocks)),
                t.style(Meaning::Goal),
            ),
        ]));
    }
    if let Some(h) = hidden {
        rows.push(Line::from(Span::styled(
            format!(
                "truth: the inventory held {} at the start{}",
                h.inventory.map_or("nothing", BlockColour::name),
                match view.inventory {
                    Some(b) => format!(", holds {} now", b.name()),
                    None => ", is empty now".to_string(),
                }
            ),
            t.style(Meaning::Reveal),
        )));
    }
    frame.render_widget(Paragraph::new(wrap(&rows, area.width)), area);
}
