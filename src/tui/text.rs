//! Render units that know their width: styled lines wrapped to a width (so a resize reflows),
//! and a bordered text pane that shows the tail or a scrolled window of them.

use super::theme::{Meaning, Theme};
use crate::text::for_display;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph};
use unicode_width::UnicodeWidthChar;

/// A styled piece of untrusted text: control sequences go, tabs become spaces.
pub fn span(text: &str, style: Style) -> Span<'static> {
    Span::styled(for_display(text), style)
}

/// Splits styled lines on their embedded newlines (text from models has them).
fn split_newlines(line: &Line<'_>) -> Vec<Vec<(char, Style)>> {
    let mut rows = vec![Vec::new()];
    for s in &line.spans {
        let style = line.style.patch(s.style);
        for c in s.content.chars() {
            if c == '\n' {
                rows.push(Vec::new());
            } else if let Some(r) = rows.last_mut() {
                r.push((c, style));
            }
        }
    }
    rows
}

fn to_line(cells: &[(char, Style)]) -> Line<'static> {
    let mut spans: Vec<Span<'static>> = Vec::new();
    let mut cur = String::new();
    let mut cur_style: Option<Style> = None;
    for &(c, st) in cells {
        if cur_style != Some(st) {
            if let Some(s) = cur_style {
                spans.push(Span::styled(std::mem::take(&mut cur), s));
            }
            cur_style = Some(st);
        }
        cur.push(c);
    }
    if let Some(s) = cur_style {
        spans.push(Span::styled(cur, s));
    }
    Line::from(spans)
}

/// `lines` wrapped to `width` columns, at spaces where possible. The number of rows is the
/// height these lines need at that width.
pub fn wrap(lines: &[Line<'_>], width: u16) -> Vec<Line<'static>> {
    let width = usize::from(width);
    let mut out = Vec::new();
    if width == 0 {
        return out;
    }
    for line in lines {
        for cells in split_newlines(line) {
            if cells.is_empty() {
                out.push(Line::default());
                continue;
            }
            let mut row: Vec<(char, Style)> = Vec::new();
            let mut row_w = 0usize;
            let mut last_space: Option<usize> = None;
            for (c, st) in cells {
                let w = c.width().unwrap_or(0);
                if row_w + w > width && !row.is_empty() {
                    match last_space {
                        Some(sp) if sp > 0 => {
                            let carry: Vec<(char, Style)> = row.split_off(sp + 1);
                            row.pop();
                            out.push(to_line(&row));
                            row = carry;
                        }
                        _ => {
                            out.push(to_line(&row));
                            row.clear();
                        }
                    }
                    row_w = row.iter().map(|(c, _)| c.width().unwrap_or(0)).sum();
                    last_space = row.iter().rposition(|(c, _)| *c == ' ');
                    if c == ' ' && row.is_empty() {
                        continue;
                    }
                }
                if c == ' ' {
                    last_space = Some(row.len());
                }
                row.push((c, st));
                row_w += w;
            }
            out.push(to_line(&row));
        }
    }
    out
}

/// How a pane places its rows when they do not fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scroll {
    /// Show the last rows (live text).
    Tail,
    /// Skip this many rows from the top.
    Top(u16),
}

/// How a pane's frame looks.
#[derive(Clone, Copy)]
pub struct Look<'a> {
    pub theme: &'a Theme,
    pub border: ratatui::symbols::border::Set<'static>,
    pub focused: bool,
}

/// A bordered pane of wrapped lines.
pub fn pane(
    frame: &mut Frame,
    area: Rect,
    look: Look<'_>,
    title: &str,
    lines: &[Line<'_>],
    scroll: Scroll,
) {
    let Look {
        theme,
        border,
        focused,
    } = look;
    let block = Block::default()
        .borders(Borders::ALL)
        .border_set(border)
        .border_style(theme.style(if focused {
            Meaning::Accent
        } else {
            Meaning::Border
        }))
        .title(Span::styled(
            format!(" {title} "),
            theme.style(Meaning::Title),
        ));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    if inner.width == 0 || inner.height == 0 {
        return;
    }
    let h = usize::from(inner.height);
    let visible: Vec<Line<'static>> = match scroll {
        // Only the lines that reach the screen are wrapped, newest first.
        Scroll::Tail => {
            let mut rows: Vec<Line<'static>> = Vec::new();
            for line in lines.iter().rev() {
                let mut part = wrap(std::slice::from_ref(line), inner.width);
                part.append(&mut rows);
                rows = part;
                if rows.len() >= h {
                    break;
                }
            }
            let skip = rows.len().saturating_sub(h);
            rows.into_iter().skip(skip).collect()
        }
        Scroll::Top(n) => {
            let rows = wrap(lines, inner.width);
            let skip = usize::from(n).min(rows.len().saturating_sub(1));
            rows.into_iter().skip(skip).take(h).collect()
        }
    };
    frame.render_widget(Paragraph::new(visible), inner);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(lines: &[Line<'_>]) -> Vec<String> {
        lines
            .iter()
            .map(|l| l.spans.iter().map(|s| s.content.as_ref()).collect())
            .collect()
    }

    #[test]
    fn wraps_at_spaces_and_splits_long_words() {
        let l = vec![Line::from("the quick brown fox")];
        assert_eq!(plain(&wrap(&l, 10)), vec!["the quick", "brown fox"]);
        let l = vec![Line::from("abcdefghij")];
        assert_eq!(plain(&wrap(&l, 4)), vec!["abcd", "efgh", "ij"]);
    }

    #[test]
    fn height_follows_width_and_newlines_split() {
        let l = vec![Line::from("one two three four five six")];
        assert!(wrap(&l, 8).len() > wrap(&l, 30).len());
        let l = vec![Line::from(Span::raw("a\nb\n\nc"))];
        assert_eq!(plain(&wrap(&l, 5)), vec!["a", "b", "", "c"]);
        assert!(wrap(&l, 0).is_empty());
    }

    #[test]
    fn wide_characters_count_double() {
        let l = vec![Line::from("日本語テキスト")];
        let rows = wrap(&l, 4);
        assert_eq!(plain(&rows), vec!["日本", "語テ", "キス", "ト"]);
    }
}
