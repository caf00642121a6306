//! The embedded model's chat template (ChatML, as the GGUF's `tokenizer.chat_template` says):
//! `<|im_start|>role\n...<|im_end|>\n` per message, a default system turn, then the opening of
//! the assistant's turn.

use crate::llm::{Message, Role};

/// The system turn the model's own template adds when the conversation has none.
pub const DEFAULT_SYSTEM: &str =
    "You are a helpful AI assistant named SmolLM, trained by Hugging Face";

fn role_name(role: Role) -> &'static str {
    match role {
        Role::System => "system",
        Role::User => "user",
        Role::Assistant => "assistant",
    }
}

/// Renders a conversation as the model expects it, ending where the assistant starts to speak.
pub fn render(messages: &[Message]) -> String {
    let mut out = String::new();
    if messages.first().is_none_or(|m| m.role != Role::System) {
        out.push_str("<|im_start|>system\n");
        out.push_str(DEFAULT_SYSTEM);
        out.push_str("<|im_end|>\n");
    }
    for m in messages {
        out.push_str("<|im_start|>");
        out.push_str(role_name(m.role));
        out.push('\n');
        out.push_str(&m.content);
        out.push_str("<|im_end|>\n");
    }
    out.push_str("<|im_start|>assistant\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adds_default_system_turn_and_generation_prompt() {
        let text = render(&[Message::user("Hi")]);
        assert_eq!(
            text,
            format!(
                "<|im_start|>system\n{DEFAULT_SYSTEM}<|im_end|>\n<|im_start|>user\nHi<|im_end|>\n<|im_start|>assistant\n"
            )
        );
    }

    #[test]
    fn keeps_a_given_system_turn() {
        let text = render(&[Message::system("Plan."), Message::user("Go")]);
        assert_eq!(
            text,
            "<|im_start|>system\nPlan.<|im_end|>\n<|im_start|>user\nGo<|im_end|>\n<|im_start|>assistant\n"
        );
    }
}
