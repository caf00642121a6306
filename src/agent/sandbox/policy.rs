//! What sandboxed code may not do, checked before and while it runs, and where a failure lies
//! among the `[Step N]` blocks of a solution.

/// Modules a solution may import: pure computation, nothing that reaches outside.
const ALLOWED_MODULES: &[&str] = &["math", "typing"];

/// Names that Monty leaves to the host to resolve and that the sandbox refuses to provide.
const FORBIDDEN_NAMES: &[&str] = &[
    "open",
    "eval",
    "exec",
    "compile",
    "__import__",
    "input",
    "breakpoint",
    "globals",
    "locals",
    "vars",
    "exit",
    "quit",
];

pub(super) fn is_forbidden_name(name: &str) -> bool {
    FORBIDDEN_NAMES.contains(&name)
}

/// The first import of a module outside the allow-list, as a message naming it and its line.
pub(super) fn forbidden_import(code: &str) -> Option<String> {
    for (index, line) in strip_strings_and_comments(code).lines().enumerate() {
        // `;` separates statements and `:` ends a header (`try: import os`); a segment that
        // begins with `import` can only be an import statement.
        for segment in line.split([';', ':']) {
            for module in imported_modules(segment.trim()) {
                let root = module.split('.').next().unwrap_or_default();
                if !ALLOWED_MODULES.contains(&root) {
                    return Some(format!(
                        "line {}: importing `{module}` is not allowed (allowed: {})",
                        index + 1,
                        ALLOWED_MODULES.join(", ")
                    ));
                }
            }
        }
    }
    None
}

/// Modules named by one statement: `import a.b as c, d` or `from a import b`.
fn imported_modules(statement: &str) -> Vec<String> {
    if let Some(rest) = statement.strip_prefix("import")
        && rest.starts_with(char::is_whitespace)
    {
        return rest
            .split(',')
            .filter_map(|part| part.split_whitespace().next())
            .map(str::to_owned)
            .collect();
    }
    if let Some(rest) = statement.strip_prefix("from")
        && rest.starts_with(char::is_whitespace)
    {
        let mut words = rest.split_whitespace();
        if let (Some(module), Some("import")) = (words.next(), words.next()) {
            return vec![module.to_owned()];
        }
    }
    Vec::new()
}

/// The code with the insides of string literals and comments removed, lines kept in place.
fn strip_strings_and_comments(code: &str) -> String {
    let chars: Vec<char> = code.chars().collect();
    let mut out = String::with_capacity(code.len());
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c == '#' {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
            continue;
        }
        if c != '"' && c != '\'' {
            out.push(c);
            i += 1;
            continue;
        }
        let triple = i + 2 < chars.len() && chars[i + 1] == c && chars[i + 2] == c;
        let quote_len = if triple { 3 } else { 1 };
        i += quote_len;
        while i < chars.len() {
            if chars[i] == '\\' {
                i += 2;
                continue;
            }
            if chars[i] == '\n' {
                out.push('\n');
                if !triple {
                    break;
                }
            }
            let closes = if triple {
                i + 2 < chars.len() && chars[i] == c && chars[i + 1] == c && chars[i + 2] == c
            } else {
                chars[i] == c
            };
            if closes {
                i += quote_len;
                break;
            }
            i += 1;
        }
        out.push_str("\"\"");
    }
    out
}

/// The step named in an assertion message: `"... [Step 3] ..."` gives 3.
pub(super) fn step_in_message(message: &str) -> Option<u32> {
    let lower = message.to_ascii_lowercase();
    lower.match_indices("[step").find_map(|(at, tag)| {
        let rest = lower[at + tag.len()..].trim_start();
        leading_number(rest)
    })
}

/// The `[Step N]` block that contains 1-based `line`: the nearest `# [Step N]` comment or
/// `if start_from <= N:` guard at or above it.
pub(super) fn step_at_line(code: &str, line: u32) -> Option<u32> {
    let upto = usize::try_from(line).ok()?;
    code.lines()
        .take(upto)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .find_map(|text| {
            let text = text.trim();
            if text.starts_with('#') {
                return step_in_message(text);
            }
            let guard = text.strip_prefix("if")?.trim_start();
            let rest = guard.strip_prefix("start_from")?.trim_start();
            let rest = rest.strip_prefix("<=")?.trim_start();
            leading_number(rest)
        })
}

fn leading_number(text: &str) -> Option<u32> {
    let digits: String = text.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imports_outside_the_allow_list_are_named_with_their_line() {
        assert_eq!(forbidden_import("import math\nx = 1"), None);
        assert_eq!(forbidden_import("from typing import List"), None);
        let message = forbidden_import("x = 1\nimport os.path as p, math").unwrap();
        assert!(message.starts_with("line 2:"), "{message}");
        assert!(message.contains("`os.path`"), "{message}");
        assert!(forbidden_import("try: import socket\nexcept: pass").is_some());
        assert!(forbidden_import("x = 1; from subprocess import run").is_some());
        assert!(forbidden_import("    from . import sibling").is_some());
    }

    #[test]
    fn import_words_inside_strings_and_comments_are_ignored() {
        let code = "s = 'import os'\n# import os\nt = \"\"\"\nimport socket\n\"\"\"\nu = 2";
        assert_eq!(forbidden_import(code), None);
        // The line count survives a multi-line string.
        let code = "t = '''a\nb'''\nimport os";
        assert!(forbidden_import(code).unwrap().starts_with("line 3:"));
    }

    #[test]
    fn steps_are_read_from_messages_and_from_enclosing_blocks() {
        assert_eq!(step_in_message("Error in [Step 3]: no cube"), Some(3));
        assert_eq!(step_in_message("[step  12] failed"), Some(12));
        assert_eq!(step_in_message("no step here"), None);
        let code = "def solution(agent, start_from=1):\n    # [Step 1] look\n    if start_from <= 1:\n        x = 1\n    if start_from <= 2:\n        assert False\n";
        assert_eq!(step_at_line(code, 4), Some(1));
        assert_eq!(step_at_line(code, 6), Some(2));
        assert_eq!(step_at_line(code, 1), None);
    }
}
