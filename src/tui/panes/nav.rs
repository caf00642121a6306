//! The nav family's drawing (waits for the family's view to land on main).

use crate::env::nav::{NavHidden, NavView};
use crate::tui::app::App;
use crate::tui::theme::Meaning;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::Span;
use ratatui::widgets::Paragraph;

pub fn draw(frame: &mut Frame, area: Rect, app: &App, view: &NavView, hidden: Option<&NavHidden>) {
    let _ = (view, hidden);
    frame.render_widget(
        Paragraph::new(Span::styled(
            "(drawing pending)",
            app.theme.style(Meaning::Muted),
        )),
        area,
    );
}
