//! Text that reaches a person: outside text (models, bridges, traces, SSH clients, typed
//! actions) made inert before any terminal shows it, and short excerpts for messages.

pub mod sanitize;

pub use sanitize::{for_display, sanitize};

/// The first `max` characters of `text`, with an ellipsis when cut.
pub fn excerpt(text: &str, max: usize) -> String {
    let mut out: String = text.chars().take(max).collect();
    if text.chars().nth(max).is_some() {
        out.push('…');
    }
    out
}
