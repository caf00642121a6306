//! The arm on a canvas: obstacle discs, the target, the links as they are and a ghost of the
//! pose the last command asked for. Revealed: the hidden offset, drawn from the commanded
//! point to where the arm really aimed, and the point to command to reach the target.

use crate::env::arm::{ArmHidden, ArmView};
use crate::env::fmt2;
use crate::tui::app::App;
use crate::tui::theme::Meaning;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;
use ratatui::widgets::canvas::{Canvas, Circle, Context, Line as CLine};

/// World bounds around everything drawn, widened to the area's shape (a cell is about twice
/// as tall as wide) so circles stay round.
fn bounds(view: &ArmView, hidden: Option<&ArmHidden>, area: Rect) -> ([f64; 2], [f64; 2]) {
    let mut pts: Vec<[f64; 2]> = view.joints.to_vec();
    pts.push([0.0, 0.0]);
    pts.push(view.target);
    pts.extend(view.commanded);
    if let Some(g) = view.ghost {
        pts.extend(g);
    }
    if let (Some(h), Some(c)) = (hidden, view.commanded) {
        pts.push([c[0] + h.offset[0], c[1] + h.offset[1]]);
    }
    let r = view.obstacle_radius.max(0.0);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in pts.iter().chain(&view.obstacles) {
        let pad = if view.obstacles.contains(p) { r } else { 0.0 };
        x0 = x0.min(p[0] - pad);
        x1 = x1.max(p[0] + pad);
        y0 = y0.min(p[1] - pad);
        y1 = y1.max(p[1] + pad);
    }
    if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) || x0 > x1 {
        return ([-1.0, 1.0], [-1.0, 1.0]);
    }
    let margin = 0.3;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (mut w, mut h) = (x1 - x0 + 2.0 * margin, y1 - y0 + 2.0 * margin);
    let shape = f64::from(area.width.max(1)) / (2.0 * f64::from(area.height.max(1)));
    if w / h < shape {
        w = h * shape;
    } else {
        h = w / shape;
    }
    ([cx - w / 2.0, cx + w / 2.0], [cy - h / 2.0, cy + h / 2.0])
}

/// Draws a segment: Braille lines in Unicode mode, a row of `*` printed cell by cell in ASCII.
fn segment(
    ctx: &mut Context,
    a: [f64; 2],
    b: [f64; 2],
    style: Style,
    ascii: Option<(&'static str, f64)>,
) {
    match ascii {
        None => ctx.draw(&CLine {
            x1: a[0],
            y1: a[1],
            x2: b[0],
            y2: b[1],
            color: style.fg.unwrap_or_default(),
        }),
        Some((sym, cell)) => {
            let len = ((b[0] - a[0]).hypot(b[1] - a[1]) / cell).ceil().max(1.0) as usize;
            for i in 0..=len.min(400) {
                let t = i as f64 / len as f64;
                let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                ctx.print(p[0], p[1], Span::styled(sym, style));
            }
        }
    }
}

fn disc(ctx: &mut Context, c: [f64; 2], r: f64, style: Style, ascii: Option<f64>) {
    match ascii {
        None => ctx.draw(&Circle {
            x: c[0],
            y: c[1],
            radius: r,
            color: style.fg.unwrap_or_default(),
        }),
        Some(cell) => {
            let n = ((std::f64::consts::TAU * r / cell).ceil() as usize).clamp(8, 200);
            for i in 0..n {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                ctx.print(
                    c[0] + r * a.cos(),
                    c[1] + r * a.sin(),
                    Span::styled("o", style),
                );
            }
        }
    }
}

pub fn draw(frame: &mut Frame, area: Rect, app: &App, view: &ArmView, hidden: Option<&ArmHidden>) {
    let t = &app.theme;
    let g = &app.glyphs;
    let legend = legend_lines(app, view, hidden);
    let legend = crate::tui::text::wrap(&legend, area.width);
    let rows = (legend.len() as u16).min(area.height / 3);
    let [canvas_area, legend_area] =
        Layout::vertical([Constraint::Min(0), Constraint::Length(rows)]).areas(area);
    let (xb, yb) = bounds(view, hidden, canvas_area);
    let cell = ((xb[1] - xb[0]) / f64::from(canvas_area.width.max(1))).max(1e-6);
    let ascii = g.ascii;
    let s_robot = t.style(Meaning::Robot);
    let s_ghost = t.style(Meaning::Ghost);
    let s_obst = t.style(Meaning::Obstacle);
    let s_goal = t.style(Meaning::Goal);
    let s_reveal = t.style(Meaning::Reveal);
    let goal_mark = g.goal;
    let canvas = Canvas::default()
        .marker(Marker::Braille)
        .x_bounds(xb)
        .y_bounds(yb)
        .paint(move |ctx| {
            let a = |sym| if ascii { Some((sym, cell)) } else { None };
            for o in &view.obstacles {
                disc(ctx, *o, view.obstacle_radius, s_obst, ascii.then_some(cell));
            }
            ctx.layer();
            if let Some(gh) = view.ghost {
                segment(ctx, [0.0, 0.0], gh[0], s_ghost, a(":"));
                segment(ctx, gh[0], gh[1], s_ghost, a(":"));
                segment(ctx, gh[1], gh[2], s_ghost, a(":"));
            }
            ctx.layer();
            let j = view.joints;
            segment(ctx, [0.0, 0.0], j[0], s_robot, a("*"));
            segment(ctx, j[0], j[1], s_robot, a("*"));
            segment(ctx, j[1], j[2], s_robot, a("*"));
            ctx.layer();
            if let (Some(h), Some(c)) = (hidden, view.commanded) {
                let aimed = [c[0] + h.offset[0], c[1] + h.offset[1]];
                segment(ctx, c, aimed, s_reveal, a("~"));
                ctx.print(aimed[0], aimed[1], Span::styled("!", s_reveal));
            }
            if let Some(h) = hidden {
                let aim = [view.target[0] - h.offset[0], view.target[1] - h.offset[1]];
                ctx.print(aim[0], aim[1], Span::styled("+", s_reveal));
            }
            ctx.print(0.0, 0.0, Span::styled("O", s_robot));
            ctx.print(j[2][0], j[2][1], Span::styled("@", s_robot));
            if let Some(c) = view.commanded {
                ctx.print(c[0], c[1], Span::styled("x", s_ghost));
            }
            ctx.print(
                view.target[0],
                view.target[1],
                Span::styled(goal_mark, s_goal),
            );
        });
    frame.render_widget(canvas, canvas_area);
    frame.render_widget(Paragraph::new(legend), legend_area);
}

fn legend_lines(app: &App, view: &ArmView, hidden: Option<&ArmHidden>) -> Vec<Line<'static>> {
    let t = &app.theme;
    let (s_robot, s_ghost, s_goal) = (
        t.style(Meaning::Robot),
        t.style(Meaning::Ghost),
        t.style(Meaning::Goal),
    );
    let p = |v: [f64; 2]| format!("[{}, {}]", fmt2(v[0]), fmt2(v[1]));
    let mut rows = vec![Line::from(vec![
        Span::styled("@", s_robot),
        Span::styled(
            format!(" gripper {}  ", p(view.joints[2])),
            t.style(Meaning::Text),
        ),
        Span::styled(app.glyphs.goal, s_goal),
        Span::styled(
            format!(" target {}  ", p(view.target)),
            t.style(Meaning::Text),
        ),
        Span::styled("x", s_ghost),
        Span::styled(
            match view.commanded {
                Some(c) => format!(" commanded {} (ghost)", p(c)),
                None => " nothing commanded yet".to_string(),
            },
            t.style(Meaning::Muted),
        ),
    ])];
    if let Some(h) = hidden {
        let aim = [view.target[0] - h.offset[0], view.target[1] - h.offset[1]];
        rows.push(Line::from(Span::styled(
            format!(
                "truth: each Move lands {} off (!); aim at {} (+) to hit the target",
                p(h.offset),
                p(aim)
            ),
            t.style(Meaning::Reveal),
        )));
    }
    rows
}
