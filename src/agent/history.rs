//! The interaction history H as agents keep it and as prompts show it.

use super::ctx::Exchange;

/// Renders exchanges for a prompt, one action and its answer per pair of lines.
pub fn render(exchanges: &[Exchange]) -> String {
    if exchanges.is_empty() {
        return "No actions have been taken yet.".to_string();
    }
    let mut out = String::new();
    for (i, e) in exchanges.iter().enumerate() {
        out.push_str(&format!(
            "{}. Action: {}\n   Observation: {}\n",
            i + 1,
            e.action,
            e.observation
        ));
    }
    out
}

/// The prompt-file suffix of the task's family (`arm`, `nav`, `paint`, `stack`).
pub fn family_suffix(task: crate::env::TaskId) -> &'static str {
    use crate::env::Family;
    match task.family() {
        Family::Arm => "arm",
        Family::Nav => "nav",
        Family::Paint => "paint",
        Family::StackSingle | Family::StackMultiple => "stack",
        Family::Bridge => "bridge",
    }
}

/// The worked examples a bridged task's bridge gives, or an empty text when it gives none;
/// which of the two is said in the trace.
pub fn shown_examples(
    ctx: &mut super::ctx::Ctx,
    phase: crate::trace::Phase,
) -> Result<String, super::ctx::Stop> {
    let (text, note) = match ctx.brief().examples.clone() {
        Some(ex) if !ex.trim().is_empty() => (ex, "examples: the bridge's own"),
        _ => (
            String::new(),
            "zero-shot: the bridge gives no examples for this task",
        ),
    };
    ctx.note(phase, crate::trace::NoteKind::Info, note)?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_pairs_and_empty() {
        assert!(render(&[]).contains("No actions"));
        let e = Exchange {
            action: "Check".into(),
            observation: "ok".into(),
            ok: true,
            meta: false,
        };
        assert_eq!(render(&[e]), "1. Action: Check\n   Observation: ok\n");
    }
}
