//! The status line (task, agent, model, attempt n/N, steps K/K_max, the spinner with elapsed
//! seconds while the model works, tokens so far, run state) and the footer of key hints.

use crate::trace::Event;
use crate::tui::app::{App, RunState};
use crate::tui::keymap;
use crate::tui::theme::Meaning;
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

struct Counts {
    attempt: u32,
    max_attempts: u32,
    steps: u32,
    max_steps: u32,
    tokens_in: u64,
    tokens_out: u64,
    tokens_estimated: bool,
}

fn counts(app: &App) -> Counts {
    let mut c = Counts {
        attempt: 0,
        max_attempts: 0,
        steps: 0,
        max_steps: 0,
        tokens_in: 0,
        tokens_out: 0,
        tokens_estimated: false,
    };
    for e in app.shown() {
        match e {
            Event::Header(h) => {
                c.max_attempts = h.max_attempts;
                c.max_steps = h.max_steps;
            }
            Event::Attempt { n } => c.attempt = *n,
            Event::Action { step, .. } => c.steps = *step,
            Event::Llm {
                response: Some(r), ..
            } => {
                c.tokens_in += r.usage.tokens_in;
                c.tokens_out += r.usage.tokens_out;
                c.tokens_estimated |= r.usage.estimated;
            }
            _ => {}
        }
    }
    c
}

pub fn draw(frame: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let c = counts(app);
    // Narrow screens get the short words.
    let narrow = area.width < 120;
    let bar = if app.glyphs.ascii { "|" } else { "│" };
    let sep = || {
        let s = if narrow {
            bar.to_string()
        } else {
            format!(" {bar} ")
        };
        Span::styled(s, t.style(Meaning::Border))
    };
    let (w_att, w_steps, w_model) = if narrow {
        ("att", "steps", "")
    } else {
        ("attempt", "steps", "model ")
    };
    let mut spans = vec![
        Span::styled(
            format!("{} #{}", app.setup.task, app.setup.instance),
            t.style(Meaning::Accent),
        ),
        sep(),
        Span::styled(app.setup.agent.as_str().to_string(), t.style(Meaning::Text)),
        sep(),
        Span::styled(
            format!(
                "{w_model}{}",
                short(
                    &app.setup.model,
                    if narrow { 14 } else { 40 },
                    app.glyphs.ellipsis
                )
            ),
            t.style(Meaning::Text),
        ),
        sep(),
        Span::styled(
            format!("{w_att} {}/{}", c.attempt, c.max_attempts),
            t.style(Meaning::Text),
        ),
        sep(),
        Span::styled(
            format!("{w_steps} {}/{}", c.steps, c.max_steps),
            t.style(Meaning::Text),
        ),
        sep(),
        Span::styled(
            format!(
                "tok {}{}/{}",
                if c.tokens_estimated { "~" } else { "" },
                c.tokens_in,
                c.tokens_out
            ),
            t.style(Meaning::Muted),
        ),
        sep(),
    ];
    if let (Some(w), Some(d)) = (&app.waiting, app.waited()) {
        let frames = app.glyphs.spinner;
        let i = (d.as_millis() / 100) as usize % frames.len().max(1);
        spans.push(Span::styled(
            format!(
                "{} {} {:.1}s",
                frames.get(i).copied().unwrap_or("*"),
                w.phase.as_str(),
                d.as_secs_f32()
            ),
            t.style(Meaning::Warning),
        ));
    } else {
        let (text, m) = match &app.state {
            RunState::Starting => ("starting".to_string(), Meaning::Muted),
            RunState::Running => ("running".to_string(), Meaning::Accent),
            RunState::Paused => ("paused".to_string(), Meaning::Warning),
            RunState::Finished(s) if s.success => ("success".to_string(), Meaning::Success),
            RunState::Finished(s) => (format!("ended: {}", s.stop.words()), Meaning::Failure),
            RunState::Failed(_) => ("error".to_string(), Meaning::Failure),
            RunState::Recorded => ("recorded trace".to_string(), Meaning::Muted),
        };
        spans.push(Span::styled(text, t.style(m)));
        if app.asked.is_some() {
            spans.push(Span::styled(
                format!(" {} your answer is awaited", app.glyphs.dot),
                t.style(Meaning::Warning),
            ));
        }
    }
    frame.render_widget(Paragraph::new(Line::from(spans)), area);
}

/// The footer: the message of the moment, or the current context's keys from the key table.
pub fn footer(frame: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    if let Some((msg, m)) = &app.message {
        let line = Line::from(Span::styled(
            crate::text::sanitize(msg).replace('\n', " "),
            t.style(*m),
        ));
        frame.render_widget(Paragraph::new(line), area);
        return;
    }
    let mut spans = Vec::new();
    let mut used = 0usize;
    let width = usize::from(area.width);
    for (key, word) in keymap::footer(app.context()) {
        let w = key.chars().count() + word.chars().count() + 2;
        if used + w > width {
            break;
        }
        used += w;
        spans.push(Span::styled(key, t.style(Meaning::Accent)));
        spans.push(Span::styled(format!(" {word}  "), t.style(Meaning::Muted)));
    }
    frame.render_widget(Paragraph::new(Line::from(spans)), area);
}

/// `s` cut to `max` characters, the cut marked.
fn short(s: &str, max: usize, ellipsis: &str) -> String {
    if s.chars().count() <= max {
        s.to_string()
    } else {
        let keep: String = s.chars().take(max.saturating_sub(1)).collect();
        format!("{keep}{ellipsis}")
    }
}
