//! The prompt editor: the project's own type around ratatui-textarea, so the widget can be
//! replaced in this one file. It edits one template and knows where its saved copy lives.

use super::theme::{Meaning, Theme};
use crate::text::sanitize;
use ratatui::Frame;
use ratatui::crossterm::event::{Event as TermEvent, KeyEvent};
use ratatui::layout::Rect;
use ratatui::style::Modifier;
use ratatui::widgets::{Block, Borders};
use ratatui_textarea::{CursorMove, TextArea, WrapMode};
use std::path::{Path, PathBuf};

/// One template being edited.
pub struct PromptEditor {
    area: TextArea<'static>,
    /// The template's name, `<agent>/<name>`.
    pub template: String,
    /// The trace index of the model call the edit re-runs from.
    pub from_event: usize,
    /// A line about the last save or validation error.
    pub message: Option<(String, Meaning)>,
}

impl std::fmt::Debug for PromptEditor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PromptEditor")
            .field("template", &self.template)
            .field("from_event", &self.from_event)
            .finish_non_exhaustive()
    }
}

impl PromptEditor {
    pub fn new(template: &str, text: &str, from_event: usize) -> Self {
        let lines: Vec<String> = sanitize(text).split('\n').map(str::to_string).collect();
        let mut area = TextArea::new(lines);
        area.set_wrap_mode(WrapMode::WordOrGlyph);
        area.set_max_histories(200);
        PromptEditor {
            area,
            template: template.to_string(),
            from_event,
            message: None,
        }
    }

    /// The text as edited.
    pub fn text(&self) -> String {
        self.area.lines().join("\n")
    }

    /// Replaces the whole text (reset to default).
    pub fn set_text(&mut self, text: &str) {
        let lines: Vec<String> = sanitize(text).split('\n').map(str::to_string).collect();
        let mut area = TextArea::new(lines);
        area.set_wrap_mode(WrapMode::WordOrGlyph);
        self.area = area;
    }

    /// A key the application did not claim.
    pub fn key(&mut self, key: KeyEvent) {
        self.area.input(TermEvent::Key(key));
    }

    /// Pasted text, inserted at the cursor.
    pub fn paste(&mut self, text: &str) {
        self.area.insert_str(sanitize(text));
    }

    pub fn draw(
        &mut self,
        frame: &mut Frame,
        area: Rect,
        theme: &Theme,
        border: ratatui::symbols::border::Set<'static>,
        title: String,
    ) {
        let block = Block::default()
            .borders(Borders::ALL)
            .border_set(border)
            .border_style(theme.style(Meaning::Accent))
            .title(title);
        self.area.set_block(block);
        self.area.set_style(theme.style(Meaning::Text));
        self.area.set_cursor_line_style(theme.style(Meaning::Text));
        self.area
            .set_cursor_style(theme.style(Meaning::Text).add_modifier(Modifier::REVERSED));
        frame.render_widget(&self.area, area);
    }
}

/// What a watcher is shown of someone's editor: plain data (the widget itself holds cells
/// that cannot be shared between threads).
#[derive(Clone, Debug, PartialEq)]
pub struct EditorView {
    pub template: String,
    pub text: String,
    pub from_event: usize,
    /// The cursor's (row, column) in characters.
    pub cursor: (usize, usize),
    pub message: Option<(String, Meaning)>,
}

impl PromptEditor {
    /// The editor as a watcher is shown it.
    pub fn view(&self) -> EditorView {
        let c = self.area.cursor();
        EditorView {
            template: self.template.clone(),
            text: self.text(),
            from_event: self.from_event,
            cursor: (c.0, c.1),
            message: self.message.clone(),
        }
    }

    /// An editor showing `v` (its text is already clean: it came from an editor).
    pub fn from_view(v: &EditorView) -> Self {
        let mut e = PromptEditor::new(&v.template, &v.text, v.from_event);
        let clamp = |n: usize| u16::try_from(n).unwrap_or(u16::MAX);
        e.area
            .move_cursor(CursorMove::Jump(clamp(v.cursor.0), clamp(v.cursor.1)));
        e.message.clone_from(&v.message);
        e
    }
}

/// Where saved prompt overrides live: `<config dir>/prompts/` (layered over the built-ins at
/// start, in the `<agent>/<name>.txt` layout of the repository's `prompts/`).
pub fn prompt_dir() -> Option<PathBuf> {
    crate::paths::prompt_overrides()
}

/// The file of one template's override under `dir`.
pub fn prompt_file(dir: &Path, template: &str) -> PathBuf {
    dir.join(format!("{template}.txt"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::crossterm::event::{KeyCode, KeyModifiers};

    #[test]
    fn typing_edits_the_text() {
        let mut e = PromptEditor::new("infoseeker/plan", "line one\nline two", 3);
        e.key(KeyEvent::new(KeyCode::Char('X'), KeyModifiers::NONE));
        assert_eq!(e.text(), "Xline one\nline two");
        e.paste("\x1b[31mp");
        assert_eq!(e.text(), "Xpline one\nline two");
        e.set_text("fresh");
        assert_eq!(e.text(), "fresh");
    }

    #[test]
    fn a_view_rebuilds_the_same_editor() {
        let mut e = PromptEditor::new("infoseeker/plan", "line one\nline two", 3);
        e.key(KeyEvent::new(KeyCode::Down, KeyModifiers::NONE));
        e.key(KeyEvent::new(KeyCode::Char('X'), KeyModifiers::NONE));
        e.message = Some(("saved".to_string(), Meaning::Success));
        let v = e.view();
        assert_eq!(v.cursor, (1, 1));
        let copy = PromptEditor::from_view(&v);
        assert_eq!(copy.view(), v);
        assert_eq!(copy.text(), "line one\nXline two");
    }

    #[test]
    fn prompt_files_follow_the_repository_layout() {
        let f = prompt_file(Path::new("/c/prompts"), "infoseeker/plan");
        assert_eq!(f, PathBuf::from("/c/prompts/infoseeker/plan.txt"));
    }
}
