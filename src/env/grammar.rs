//! Each family's action grammar as a regular expression, for structured output: a model
//! constrained by it can only plan actions the environment's parser accepts.

use super::{Family, TaskId};

/// The pattern (anchored, JSON-schema `pattern` syntax) of one action of `task`'s family.
pub fn action_pattern(task: TaskId) -> String {
    match task.family() {
        Family::Arm => {
            let num = r"-?[0-9](\.[0-9]{1,2})?";
            format!("^(Move {num} {num}|Check|Help)$")
        }
        Family::Nav => "^(forward|backward|left|right|pick up|drop|check|help)$".to_string(),
        Family::Paint => {
            let tube = "(red|yellow|blue|white|black)";
            format!("^(Add {tube} to (A|B)|Clean (A|B)|Check (A|B)|Help)$")
        }
        Family::StackSingle | Family::StackMultiple => {
            let names: Vec<&str> = super::stack::BlockColour::VOCABULARY
                .iter()
                .map(|c| c.name())
                .collect();
            let colour = format!("({})", names.join("|"));
            format!(
                "^(pick up {colour} from (stack [1-4]|inventory)|place {colour} (on stack [1-4]|in inventory)|check|check inventory|help)$"
            )
        }
        // A bridge's declared action set, else free text on one line.
        Family::Bridge => match task.bridged().and_then(|b| b.info().actions.as_deref()) {
            Some(actions) => {
                let alternatives: Vec<String> = actions.iter().map(|a| literal(a)).collect();
                format!("^({})$", alternatives.join("|"))
            }
            None => "^[^\\n]{1,200}$".to_string(),
        },
    }
}

/// `text` as a pattern that matches exactly it: every character with a meaning in a
/// pattern is escaped, and control characters are written as `\uXXXX`.
fn literal(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '\\' | '^' | '$' | '.' | '|' | '?' | '*' | '+' | '(' | ')' | '[' | ']' | '{' | '}' => {
                out.push('\\');
                out.push(c);
            }
            c if c.is_control() => out.push_str(&format!("\\u{:04x}", u32::from(c))),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::bridge::BridgedTask;

    /// A bridged task with `actions` declared; its bridge is never started.
    fn bridged(actions: Option<Vec<String>>) -> TaskId {
        TaskId::Bridged(BridgedTask::unstarted("b/t", 1, actions))
    }

    #[test]
    fn a_declared_action_set_is_matched_exactly_and_nothing_else() {
        let actions = [
            "turn left",
            "go (north).",
            "a|b",
            "x*y+z?",
            r"back\slash",
            "[1]{2}^$",
        ];
        let pattern = action_pattern(bridged(Some(
            actions.iter().map(|a| a.to_string()).collect(),
        )));
        let re = regex::Regex::new(&pattern).unwrap_or_else(|e| panic!("{pattern}: {e}"));
        for a in actions {
            assert!(re.is_match(a), "{a} against {pattern}");
        }
        for other in [
            "turn leftx",
            "go Xnorth).",
            "a",
            "b",
            "xy+z?",
            "1",
            "",
            "turn left\n",
        ] {
            assert!(!re.is_match(other), "{other:?} against {pattern}");
        }
    }

    #[test]
    fn without_a_declared_set_a_bridged_action_is_one_line() {
        let re =
            regex::Regex::new(&action_pattern(bridged(None))).unwrap_or_else(|e| panic!("{e}"));
        assert!(re.is_match("take the coin from the table"));
        assert!(!re.is_match("two\nlines"));
    }
}
