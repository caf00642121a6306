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
        // A bridge's actions are free text on one line.
        Family::Bridge => "^[^\\n]{1,200}$".to_string(),
    }
}
