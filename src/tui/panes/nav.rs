//! The navigation grid: walls, robot, ball and goal, forward pointing up. Revealed: where
//! each command really drives the robot.

use crate::env::nav::{Cell, Dir, NavHidden, NavView};
use crate::tui::app::App;
use crate::tui::theme::Meaning;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

pub fn draw(frame: &mut Frame, area: Rect, app: &App, view: &NavView, hidden: Option<&NavHidden>) {
    let t = &app.theme;
    let g = &app.glyphs;
    let mut rows: Vec<Line<'static>> = Vec::new();
    let wall = |c: Cell| view.walls.contains(&c);
    for y in (0..view.height).rev() {
        let mut spans = vec![Span::styled(format!("{y:>2} "), t.style(Meaning::Muted))];
        for x in 0..view.width {
            let c = Cell::new(x, y);
            let (sym, m) = if c == view.robot {
                (if view.holding { "Ro" } else { "R " }, Meaning::Robot)
            } else if Some(c) == view.ball {
                (g.ball, Meaning::Item)
            } else if c == view.goal {
                (g.goal, Meaning::Goal)
            } else if wall(c) {
                (g.wall, Meaning::Obstacle)
            } else {
                (g.floor, Meaning::Muted)
            };
            // A cell is two columns wide; walls fill both.
            let cell = if m == Meaning::Obstacle {
                sym.repeat(2)
            } else {
                format!("{sym:<2}")
            };
            spans.push(Span::styled(cell, t.style(m)));
        }
        rows.push(Line::from(spans));
    }
    let mut axis = String::from("   ");
    for x in 0..view.width {
        axis.push_str(&format!("{:<2}", x % 100));
    }
    rows.push(Line::from(Span::styled(axis, t.style(Meaning::Muted))));
    rows.push(Line::from(vec![
        Span::styled("R", t.style(Meaning::Robot)),
        Span::styled(" robot  ", t.style(Meaning::Muted)),
        Span::styled(g.ball, t.style(Meaning::Item)),
        Span::styled(" ball  ", t.style(Meaning::Muted)),
        Span::styled(g.goal, t.style(Meaning::Goal)),
        Span::styled(" goal  ", t.style(Meaning::Muted)),
        Span::styled(
            if view.holding {
                "holding the ball"
            } else {
                "hand empty"
            },
            t.style(Meaning::Text),
        ),
    ]));
    if let Some(h) = hidden {
        let moved: Vec<String> = Dir::ALL
            .iter()
            .zip(h.mapping.iter())
            .map(|(cmd, real)| format!("{} {} {}", cmd.word(), g.arrow, real.word()))
            .collect();
        rows.push(Line::from(Span::styled(
            format!("truth: {}", moved.join(", ")),
            t.style(Meaning::Reveal),
        )));
    }
    frame.render_widget(Paragraph::new(rows), area);
}
