//! The frame: panes side by side (or tabs on narrow terminals), the trajectory, the input line,
//! the status line and footer, the overlays, and the "terminal too small" screen.

use super::app::{App, Overlay, PANES};
use super::keymap::{self, BINDINGS, Context};
use super::panes::{environment, insights, plan, seeking, status, trajectory};
use super::text::{Look, Scroll, pane, span, wrap};
use super::theme::Meaning;
use crate::text::for_display;
use crate::trace::Event;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Clear, Paragraph, Tabs};

pub const MIN_WIDTH: u16 = 80;
pub const MIN_HEIGHT: u16 = 24;
/// Width from which the four panes sit side by side.
pub const FOUR_PANES: u16 = 160;
/// Width from which the environment sits beside one tabbed pane.
pub const TWO_PANES: u16 = 120;

pub fn draw(frame: &mut Frame, app: &mut App) {
    let area = frame.area();
    if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
        too_small(frame, area, app);
        return;
    }
    let input_rows: u16 = if app.accepts_input() || app.input_focus {
        if app.input.candidates.is_empty() {
            1
        } else {
            2
        }
    } else {
        0
    };
    let traj_rows = (area.height / 4).clamp(5, 14);
    let [panes_area, traj_area, input_area, status_area, footer_area] = Layout::vertical([
        Constraint::Min(6),
        Constraint::Length(traj_rows),
        Constraint::Length(input_rows),
        Constraint::Length(1),
        Constraint::Length(1),
    ])
    .areas(area);
    draw_panes(frame, panes_area, app);
    trajectory::draw(frame, traj_area, app);
    if input_rows > 0 {
        draw_input(frame, input_area, app);
    }
    status::draw(frame, status_area, app);
    status::footer(frame, footer_area, app);

    let over = Rect {
        height: panes_area.height + traj_area.height,
        ..panes_area
    };
    if app.asked.is_some() && matches!(app.overlay, Overlay::None) {
        draw_asked(frame, panes_area, app);
    }
    match &mut app.overlay {
        Overlay::None => {}
        Overlay::Help { scroll } => {
            let s = *scroll;
            draw_help(frame, centered(over, 90, 95), app, s);
        }
        Overlay::Picker(_) => draw_picker(frame, centered(over, 70, 80), app),
        Overlay::Raw { index, scroll } => {
            let (i, s) = (*index, *scroll);
            draw_raw(frame, centered(over, 95, 95), app, i, s);
        }
        Overlay::Editor(_) => draw_editor(frame, over, app),
    }
}

fn too_small(frame: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let lines = vec![
        Line::from(Span::styled(
            "terminal too small",
            t.style(Meaning::Failure),
        )),
        Line::from(Span::styled(
            format!(
                "need {MIN_WIDTH}x{MIN_HEIGHT}, have {}x{}",
                area.width, area.height
            ),
            t.style(Meaning::Text),
        )),
        Line::from(Span::styled("q quits", t.style(Meaning::Muted))),
    ];
    let rows = wrap(&lines, area.width);
    let h = (rows.len() as u16).min(area.height);
    let top = area.y + area.height.saturating_sub(h) / 2;
    let r = Rect {
        x: area.x,
        y: top,
        width: area.width,
        height: h,
    };
    frame.render_widget(
        Paragraph::new(rows).alignment(ratatui::layout::Alignment::Center),
        r,
    );
}

fn centered(area: Rect, pct_w: u16, pct_h: u16) -> Rect {
    let w = (u32::from(area.width) * u32::from(pct_w) / 100) as u16;
    let h = (u32::from(area.height) * u32::from(pct_h) / 100) as u16;
    Rect {
        x: area.x + (area.width - w) / 2,
        y: area.y + (area.height - h) / 2,
        width: w,
        height: h,
    }
}

fn draw_panes(frame: &mut Frame, area: Rect, app: &App) {
    let w = area.width;
    if w >= FOUR_PANES {
        let cols = Layout::horizontal([
            Constraint::Percentage(31),
            Constraint::Percentage(25),
            Constraint::Percentage(19),
            Constraint::Percentage(25),
        ])
        .split(area);
        for (i, r) in cols.iter().enumerate() {
            draw_pane(frame, *r, app, i, false);
        }
        return;
    }
    let [tabs_row, body] =
        Layout::vertical([Constraint::Length(1), Constraint::Min(0)]).areas(area);
    let tab = app.tab.min(PANES.len() - 1);
    if w >= TWO_PANES {
        let right = tab.max(1);
        draw_tabs(frame, tabs_row, app, right, 1);
        let [l, r] = Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)])
            .areas(body);
        draw_pane(frame, l, app, 0, false);
        draw_pane(frame, r, app, right, true);
    } else {
        draw_tabs(frame, tabs_row, app, tab, 0);
        draw_pane(frame, body, app, tab, true);
    }
}

fn draw_tabs(frame: &mut Frame, area: Rect, app: &App, selected: usize, from: usize) {
    let t = &app.theme;
    let titles: Vec<Line<'static>> = PANES[from..]
        .iter()
        .enumerate()
        .map(|(i, p)| Line::from(format!("{} {p}", i + from + 1)))
        .collect();
    let tabs = Tabs::new(titles)
        .select(selected - from)
        .style(t.style(Meaning::Muted))
        .highlight_style(t.style(Meaning::Selection))
        .divider(if app.glyphs.ascii { "|" } else { "│" });
    frame.render_widget(tabs, area);
}

fn draw_pane(frame: &mut Frame, area: Rect, app: &App, which: usize, focused: bool) {
    let (t, b) = (&app.theme, app.glyphs.border);
    match which {
        0 => environment::draw(frame, area, app, focused),
        1 => pane(
            frame,
            area,
            Look {
                theme: t,
                border: b,
                focused,
            },
            PANES[1],
            &seeking::lines(app),
            Scroll::Tail,
        ),
        2 => {
            let belief = insights::belief_lines(app);
            let bh = (belief.len() as u16 + 2).min(area.height / 2);
            let [top, bottom] =
                Layout::vertical([Constraint::Min(0), Constraint::Length(bh)]).areas(area);
            pane(
                frame,
                top,
                Look {
                    theme: t,
                    border: b,
                    focused,
                },
                PANES[2],
                &insights::lines(app),
                Scroll::Tail,
            );
            pane(
                frame,
                bottom,
                Look {
                    theme: t,
                    border: b,
                    focused: false,
                },
                "Ideal observer",
                &belief,
                Scroll::Top(0),
            );
        }
        _ => pane(
            frame,
            area,
            Look {
                theme: t,
                border: b,
                focused,
            },
            PANES[3],
            &plan::lines(app),
            Scroll::Tail,
        ),
    }
}

fn draw_input(frame: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let label = if app.asked.is_some() {
        "answer> "
    } else {
        "action> "
    };
    let focused = app.input_focus && matches!(app.overlay, Overlay::None);
    let cursor = if focused { "_" } else { "" };
    let mut rows = vec![Line::from(vec![
        Span::styled(
            label,
            t.style(if focused {
                Meaning::Accent
            } else {
                Meaning::Muted
            }),
        ),
        span(&app.input.text, t.style(Meaning::Text)),
        Span::styled(cursor, t.style(Meaning::Accent)),
        Span::styled(
            if focused { "" } else { "   (i to type)" },
            t.style(Meaning::Muted),
        ),
    ])];
    if !app.input.candidates.is_empty() {
        rows.push(Line::from(Span::styled(
            format!("  {}", app.input.candidates.join("   ")),
            t.style(Meaning::Muted),
        )));
    }
    frame.render_widget(Paragraph::new(rows), area);
}

fn popup_block(app: &App, title: String) -> Block<'static> {
    Block::default()
        .borders(Borders::ALL)
        .border_set(app.glyphs.border)
        .border_style(app.theme.style(Meaning::Accent))
        .title(Span::styled(title, app.theme.style(Meaning::Title)))
}

fn draw_asked(frame: &mut Frame, area: Rect, app: &App) {
    let Some(prompt) = &app.asked else {
        return;
    };
    let lines = vec![Line::from(span(prompt, app.theme.style(Meaning::Text)))];
    frame.render_widget(Clear, area);
    pane(
        frame,
        area,
        Look {
            theme: &app.theme,
            border: app.glyphs.border,
            focused: true,
        },
        "You are the model: read the prompt, type the answer below",
        &lines,
        Scroll::Tail,
    );
}

/// The help overlay's lines, from the key table, for a pane `width` wide (descriptions wrap
/// under themselves, not under the keys).
pub fn help_lines(app: &App, width: u16) -> Vec<Line<'static>> {
    const KEYS: u16 = 18;
    let t = &app.theme;
    let mut out = Vec::new();
    for ctx in [
        Context::Main,
        Context::Input,
        Context::Editor,
        Context::Picker,
        Context::Raw,
        Context::Help,
        Context::Everywhere,
    ] {
        out.push(Line::from(Span::styled(
            ctx.title(),
            t.style(Meaning::Title),
        )));
        for b in BINDINGS.iter().filter(|b| b.context == ctx) {
            let text = wrap(
                &[Line::from(Span::styled(b.help, t.style(Meaning::Text)))],
                width.saturating_sub(KEYS).max(10),
            );
            for (i, row) in text.into_iter().enumerate() {
                let keys = if i == 0 {
                    keymap::keys_label(b)
                } else {
                    String::new()
                };
                let mut spans = vec![Span::styled(
                    format!("  {keys:<w$}", w = usize::from(KEYS) - 2),
                    t.style(Meaning::Accent),
                )];
                spans.extend(row.spans);
                out.push(Line::from(spans));
            }
        }
        out.push(Line::default());
    }
    out.push(Line::from(Span::styled(
        "Ctrl+Z suspends (fg resumes). Prompts you save go to your config directory.",
        t.style(Meaning::Muted),
    )));
    out
}

fn draw_help(frame: &mut Frame, area: Rect, app: &App, scroll: u16) {
    frame.render_widget(Clear, area);
    pane(
        frame,
        area,
        Look {
            theme: &app.theme,
            border: app.glyphs.border,
            focused: true,
        },
        "Keys (? closes)",
        &help_lines(app, area.width.saturating_sub(2)),
        Scroll::Top(scroll),
    );
}

fn draw_picker(frame: &mut Frame, area: Rect, app: &App) {
    let Overlay::Picker(p) = &app.overlay else {
        return;
    };
    let t = &app.theme;
    frame.render_widget(Clear, area);
    let block = popup_block(app, format!(" {} (Enter picks) ", p.kind.title()));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let h = usize::from(inner.height);
    let first = (p.selected + 1).saturating_sub(h);
    let rows: Vec<Line<'static>> = p
        .items
        .iter()
        .enumerate()
        .skip(first)
        .take(h)
        .map(|(i, (v, d))| {
            let style = if i == p.selected {
                t.style(Meaning::Selection)
            } else {
                t.style(Meaning::Text)
            };
            let row = format!(
                "{} {v:<24} {d}",
                if i == p.selected {
                    app.glyphs.cursor
                } else {
                    " "
                }
            );
            Line::from(Span::styled(
                trajectory::truncate(&for_display(&row), usize::from(inner.width)),
                style,
            ))
        })
        .collect();
    frame.render_widget(Paragraph::new(rows), inner);
}

/// The raw request and response of the model call at `index`.
pub fn raw_lines(app: &App, index: usize) -> Vec<Line<'static>> {
    let t = &app.theme;
    let Some(Event::Llm {
        phase,
        attempt,
        template,
        request,
        response,
        error,
    }) = app.events.get(index)
    else {
        return vec![Line::from("not a model call")];
    };
    let mut out = vec![Line::from(Span::styled(
        format!(
            "event {index} {d} {} {d} attempt {attempt} {d} template {template}",
            phase.as_str(),
            d = app.glyphs.dot
        ),
        t.style(Meaning::Muted),
    ))];
    let opts = serde_json::json!({
        "temperature": request.temperature, "max_tokens": request.max_tokens,
        "seed": request.seed, "schema": request.schema.is_some(),
    });
    out.push(Line::from(span(
        &format!("options {opts}"),
        t.style(Meaning::Muted),
    )));
    for m in &request.messages {
        out.push(Line::from(Span::styled(
            format!("{r} request: {:?} {r}", m.role, r = app.glyphs.rule).to_lowercase(),
            t.style(Meaning::Title),
        )));
        out.push(Line::from(span(&m.content, t.style(Meaning::Text))));
    }
    match (response, error) {
        (Some(r), _) => {
            out.push(Line::from(Span::styled(
                format!(
                    "{r} response: {} ms, {}{} in / {} out{} {r}",
                    r.latency_ms,
                    if r.usage.estimated { "~" } else { "" },
                    r.usage.tokens_in,
                    r.usage.tokens_out,
                    if r.cached { ", cached" } else { "" },
                    r = app.glyphs.rule
                ),
                t.style(Meaning::Title),
            )));
            out.push(Line::from(span(&r.text, t.style(Meaning::Streaming))));
        }
        (None, e) => out.push(Line::from(span(
            &format!(
                "{r} error: {} {r}",
                e.clone().unwrap_or_default(),
                r = app.glyphs.rule
            ),
            t.style(Meaning::Failure),
        ))),
    }
    out
}

fn draw_raw(frame: &mut Frame, area: Rect, app: &App, index: usize, scroll: u16) {
    frame.render_widget(Clear, area);
    pane(
        frame,
        area,
        Look {
            theme: &app.theme,
            border: app.glyphs.border,
            focused: true,
        },
        "Raw model call (Up/Down scroll, q closes)",
        &raw_lines(app, index),
        Scroll::Top(scroll),
    );
}

fn draw_editor(frame: &mut Frame, area: Rect, app: &mut App) {
    frame.render_widget(Clear, area);
    let theme = app.theme.clone();
    let border = app.glyphs.border;
    let prompts_edited = |name: &str| app.prompts.is_overridden(name);
    let Overlay::Editor(ed) = &app.overlay else {
        return;
    };
    let edited = prompts_edited(&ed.template);
    let msg = ed.message.clone();
    let title = format!(
        " {} {}{d} re-runs from event {} {d} ^S save+rerun {d} ^R default {d} ^G close ",
        ed.template,
        if edited { "(edited) " } else { "" },
        ed.from_event,
        d = app.glyphs.dot
    );
    let [body, msg_row] = Layout::vertical([
        Constraint::Min(0),
        Constraint::Length(u16::from(msg.is_some())),
    ])
    .areas(area);
    if let Overlay::Editor(ed) = &mut app.overlay {
        ed.draw(frame, body, &theme, border, title);
    }
    if let Some((m, meaning)) = msg {
        frame.render_widget(
            Paragraph::new(Span::styled(
                for_display(&m).replace('\n', " "),
                theme.style(meaning),
            )),
            msg_row,
        );
    }
}
