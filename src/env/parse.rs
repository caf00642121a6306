//! Lenient-in-form, strict-in-meaning action parsing shared by every family: case, extra
//! spaces, commas, brackets, a trailing period and surrounding quotes are accepted.

/// The answer to anything that does not parse.
pub fn invalid(text: &str) -> String {
    format!(
        "Invalid action: '{}'. Type 'Help' to list the available actions.",
        text.trim()
    )
}

/// Splits an action into lower-case words with the tolerated punctuation removed.
///
/// `"  'Move (1.0, -2)'. "` becomes `["move", "1.0", "-2"]`.
pub fn words(text: &str) -> Vec<String> {
    let mut t = text.trim();
    // Surrounding quotes and a trailing period, in any order, possibly repeated.
    loop {
        let before = t;
        t = t.trim();
        if let Some(s) = t.strip_suffix('.') {
            t = s;
        }
        for q in ['"', '\'', '`'] {
            if t.len() >= 2 && t.starts_with(q) && t.ends_with(q) {
                t = &t[1..t.len() - 1];
            }
        }
        if t == before {
            break;
        }
    }
    t.chars()
        .map(|c| match c {
            ',' | '(' | ')' | '[' | ']' | '{' | '}' => ' ',
            c => c.to_ascii_lowercase(),
        })
        .collect::<String>()
        .split_whitespace()
        .map(str::to_string)
        .collect()
}

/// A number as an agent writes it (`1`, `1.0`, `-0.5`, `+2`); rejects NaN and infinities.
pub fn number(word: &str) -> Option<f64> {
    let w = word.trim_end_matches('.');
    if w.is_empty()
        || !w
            .chars()
            .all(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+'))
    {
        return None;
    }
    w.parse::<f64>().ok().filter(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerated_forms() {
        assert_eq!(words("Move 1.0 0.0"), ["move", "1.0", "0.0"]);
        assert_eq!(words("  'MOVE (1.0, -2)'. "), ["move", "1.0", "-2"]);
        assert_eq!(words("\"check\""), ["check"]);
        assert_eq!(words("Move [1.0, 2.0]."), ["move", "1.0", "2.0"]);
        assert_eq!(
            words("pick up red from stack 1."),
            ["pick", "up", "red", "from", "stack", "1"]
        );
    }

    #[test]
    fn numbers() {
        assert_eq!(number("1"), Some(1.0));
        assert_eq!(number("-0.5"), Some(-0.5));
        assert_eq!(number("1e3"), None);
        assert_eq!(number("nan"), None);
        assert_eq!(number("abc"), None);
    }

    #[test]
    fn invalid_answer() {
        assert_eq!(
            invalid(" jump "),
            "Invalid action: 'jump'. Type 'Help' to list the available actions."
        );
    }
}

/// The runner's meta-actions: never sent to an environment, never a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Meta {
    /// `think: ...`, answered `OK.`
    Think,
    /// `End`: stops the current plan (ends the episode for step-by-step agents).
    End,
}

/// The answer the runner gives to `think:`.
pub const THINK_ANSWER: &str = "OK.";

/// Recognises a meta-action.
pub fn meta(text: &str) -> Option<Meta> {
    let t = text.trim();
    if t.get(..6).is_some_and(|p| p.eq_ignore_ascii_case("think:")) {
        return Some(Meta::Think);
    }
    (words(t) == ["end"]).then_some(Meta::End)
}

#[cfg(test)]
mod meta_tests {
    use super::*;

    #[test]
    fn recognises_meta_actions() {
        assert_eq!(meta("think: the offset is (1, 0)"), Some(Meta::Think));
        assert_eq!(meta("THINK: x"), Some(Meta::Think));
        assert_eq!(meta("End"), Some(Meta::End));
        assert_eq!(meta("end."), Some(Meta::End));
        assert_eq!(meta("end the task"), None);
        assert_eq!(meta("Check"), None);
    }
}
