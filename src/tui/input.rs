//! The one-line input of manual play: typing, completion from the environment's action forms,
//! and a history of sent lines.

use crate::text::sanitize;

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct InputLine {
    pub text: String,
    history: Vec<String>,
    /// Position while walking the history; `None` when editing a fresh line.
    walk: Option<usize>,
    /// Candidates shown after an ambiguous completion.
    pub candidates: Vec<String>,
}

/// The fixed words of an action form: `Move <x> <y>` completes to `Move `.
fn stem(form: &str) -> &str {
    match form.find('<') {
        Some(i) => &form[..i],
        None => form,
    }
}

fn common_prefix(a: &str, b: &str) -> usize {
    a.chars()
        .zip(b.chars())
        .take_while(|(x, y)| x.eq_ignore_ascii_case(y))
        .map(|(x, _)| x.len_utf8())
        .sum()
}

impl InputLine {
    pub fn push(&mut self, c: char) {
        if !c.is_control() {
            self.text.push(c);
        }
        self.candidates.clear();
    }

    /// Pasted text: control sequences removed, newlines become spaces.
    pub fn paste(&mut self, s: &str) {
        for c in sanitize(s).chars() {
            self.push(if c == '\n' || c == '\t' { ' ' } else { c });
        }
    }

    pub fn backspace(&mut self) {
        self.text.pop();
        self.candidates.clear();
    }

    /// Deletes the word before the cursor (Ctrl+W).
    pub fn delete_word(&mut self) {
        let t = self.text.trim_end().len();
        self.text.truncate(t);
        let cut = self.text.rfind(' ').map_or(0, |i| i + 1);
        self.text.truncate(cut);
    }

    pub fn clear(&mut self) {
        self.text.clear();
        self.candidates.clear();
        self.walk = None;
    }

    /// Takes the line for sending and remembers it.
    pub fn take(&mut self) -> String {
        let line = std::mem::take(&mut self.text);
        let line = line.trim().to_string();
        if !line.is_empty() && self.history.last() != Some(&line) {
            self.history.push(line.clone());
        }
        self.walk = None;
        self.candidates.clear();
        line
    }

    pub fn history(&self) -> &[String] {
        &self.history
    }

    pub fn history_prev(&mut self) {
        if self.history.is_empty() {
            return;
        }
        let i = match self.walk {
            None => self.history.len() - 1,
            Some(i) => i.saturating_sub(1),
        };
        self.walk = Some(i);
        self.text = self.history[i].clone();
    }

    pub fn history_next(&mut self) {
        match self.walk {
            Some(i) if i + 1 < self.history.len() => {
                self.walk = Some(i + 1);
                self.text = self.history[i + 1].clone();
            }
            _ => {
                self.walk = None;
                self.text.clear();
            }
        }
    }

    /// Completes the typed text against `forms`: one match fills its fixed words, several fill
    /// their common prefix and list themselves in `candidates`.
    pub fn complete(&mut self, forms: &[&str]) {
        let typed = self.text.to_ascii_lowercase();
        let matching: Vec<&str> = forms
            .iter()
            .copied()
            .filter(|f| {
                let s = stem(f).to_ascii_lowercase();
                s.starts_with(&typed) || typed.starts_with(s.trim_end())
            })
            .filter(|f| stem(f).len() >= self.text.len() || !f.contains('<'))
            .collect();
        match matching.as_slice() {
            [] => self.candidates.clear(),
            [one] => {
                self.text = stem(one).to_string();
                self.candidates.clear();
            }
            many => {
                let first = stem(many[0]);
                let n = many
                    .iter()
                    .map(|f| common_prefix(first, stem(f)))
                    .min()
                    .unwrap_or(0);
                if n > self.text.len() {
                    self.text = first[..n].to_string();
                }
                self.candidates = many.iter().map(|f| f.to_string()).collect();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FORMS: &[&str] = &["Move <x> <y>", "Check", "Clean <container>", "Help"];

    #[test]
    fn completes_one_form_to_its_fixed_words() {
        let mut i = InputLine::default();
        i.push('m');
        i.complete(FORMS);
        assert_eq!(i.text, "Move ");
        i.clear();
        i.push('h');
        i.complete(FORMS);
        assert_eq!(i.text, "Help");
    }

    #[test]
    fn ambiguous_completion_lists_candidates() {
        let mut i = InputLine::default();
        i.push('c');
        i.complete(FORMS);
        assert_eq!(i.text, "c");
        assert_eq!(i.candidates, vec!["Check", "Clean <container>"]);
        i.push('l');
        i.complete(FORMS);
        assert_eq!(i.text, "Clean ");
    }

    #[test]
    fn history_walks_back_and_forth() {
        let mut i = InputLine::default();
        for s in ["Check", "Move 1 2"] {
            i.paste(s);
            assert_eq!(i.take(), s);
        }
        i.history_prev();
        assert_eq!(i.text, "Move 1 2");
        i.history_prev();
        assert_eq!(i.text, "Check");
        i.history_next();
        assert_eq!(i.text, "Move 1 2");
        i.history_next();
        assert_eq!(i.text, "");
    }

    #[test]
    fn paste_is_sanitised_to_one_line() {
        let mut i = InputLine::default();
        i.paste("Move\x1b[2J 1\n2");
        assert_eq!(i.text, "Move 1 2");
        i.delete_word();
        assert_eq!(i.text, "Move 1 ");
    }
}
