//! Pulls the `solution` function out of what a model wrote: from a code fence, from prose, or
//! as a bare body continuing a prompt that ended with the `def` line.

/// The signature a bare body is given.
const SIGNATURE: &str = "def solution(agent, start_from=1):";

/// The code to run, or `None` when the text holds no solution.
///
/// A fenced block that defines `solution` is taken whole (helpers and constants included),
/// without top-level calls of `solution` and `if __name__` blocks; otherwise a `def solution`
/// in the text is taken with its indented body; otherwise indented code at the start of the
/// text (or of its first fence) is taken as the body and given the signature.
pub fn extract_code(model_text: &str) -> Option<String> {
    let text = model_text.replace("\r\n", "\n");
    let blocks = fenced_blocks(&text);
    if let Some(block) = blocks.iter().find(|block| defines_solution(block)) {
        return Some(without_driver(block));
    }
    if let Some(function) = function_in_prose(&text) {
        return Some(function);
    }
    let body = match blocks.first() {
        Some(block) => indented(block),
        None => leading_indented_lines(&text)?,
    };
    let looks_like_code = ["agent.", "start_from", "assert"]
        .iter()
        .any(|word| body.contains(word));
    looks_like_code.then(|| format!("{SIGNATURE}\n{body}"))
}

fn defines_solution(code: &str) -> bool {
    code.lines()
        .any(|line| line.trim_start().starts_with("def solution("))
}

fn is_fence(line: &str) -> bool {
    line.trim_start().starts_with("```")
}

/// The contents of each ``` fence; an unclosed fence runs to the end of the text.
fn fenced_blocks(text: &str) -> Vec<String> {
    let mut blocks = Vec::new();
    let mut current: Option<Vec<&str>> = None;
    for line in text.lines() {
        if is_fence(line) {
            match current.take() {
                Some(lines) => blocks.push(lines.join("\n")),
                None => current = Some(Vec::new()),
            }
        } else if let Some(lines) = current.as_mut() {
            lines.push(line);
        }
    }
    if let Some(lines) = current {
        blocks.push(lines.join("\n"));
    }
    blocks
}

/// Leading spaces and tabs, in bytes (ASCII only, so slicing a line there is always safe).
fn indent_of(line: &str) -> usize {
    line.len() - line.trim_start_matches([' ', '\t']).len()
}

/// A module without the lines that would run `solution` on their own: the sandbox calls it.
fn without_driver(code: &str) -> String {
    let mut kept = Vec::new();
    let mut in_main_block = false;
    for line in code.lines() {
        let top_level = !line.trim().is_empty() && indent_of(line) == 0;
        if top_level {
            in_main_block = line.starts_with("if __name__");
            let calls_solution = line.contains("solution(") && !line.starts_with("def ");
            if in_main_block || calls_solution {
                continue;
            }
        } else if in_main_block {
            continue;
        }
        kept.push(line);
    }
    trim_trailing_blank(kept)
}

/// `def solution(...)` and its indented body, dedented, from text that may have prose around it.
fn function_in_prose(text: &str) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let start = lines
        .iter()
        .position(|line| line.trim_start().starts_with("def solution("))?;
    let def_indent = indent_of(lines[start]);
    let mut kept = vec![&lines[start][def_indent..]];
    for line in &lines[start + 1..] {
        if is_fence(line) {
            break;
        }
        if line.trim().is_empty() {
            kept.push("");
        } else if indent_of(line) > def_indent {
            kept.push(&line[def_indent..]);
        } else {
            break;
        }
    }
    Some(trim_trailing_blank(kept))
}

/// The indented lines that open `text`, up to the first line back at the margin.
fn leading_indented_lines(text: &str) -> Option<String> {
    let lines: Vec<&str> = text
        .lines()
        .skip_while(|line| line.trim().is_empty())
        .take_while(|line| line.trim().is_empty() || indent_of(line) > 0)
        .collect();
    if lines.is_empty() {
        return None;
    }
    Some(trim_trailing_blank(lines))
}

/// A fenced body, indented under the signature if it was written at the margin.
fn indented(block: &str) -> String {
    let at_margin = block
        .lines()
        .find(|line| !line.trim().is_empty())
        .is_some_and(|line| indent_of(line) == 0);
    let lines: Vec<String> = block
        .lines()
        .map(|line| {
            if at_margin && !line.trim().is_empty() {
                format!("    {line}")
            } else {
                line.to_owned()
            }
        })
        .collect();
    trim_trailing_blank(lines.iter().map(String::as_str).collect())
}

fn trim_trailing_blank(mut lines: Vec<&str>) -> String {
    while lines.last().is_some_and(|line| line.trim().is_empty()) {
        lines.pop();
    }
    let mut code = lines.join("\n");
    code.push('\n');
    code
}

#[cfg(test)]
mod tests {
    use super::*;

    const BODY: &str = "    # [Step 1] look around\n    if start_from <= 1:\n        obs = agent.check()\n        assert 'ok' in obs, '[Step 1] not ok'\n";

    #[test]
    fn a_fenced_solution_is_taken_without_its_driver() {
        let text = format!(
            "Here is my plan.\n```python\nLIMIT = 3\n\ndef solution(agent, start_from=1):\n{BODY}\nsolution(agent)\nif __name__ == '__main__':\n    solution(Agent())\n```\nGood luck."
        );
        let code = extract_code(&text).unwrap();
        assert_eq!(
            code,
            format!("LIMIT = 3\n\ndef solution(agent, start_from=1):\n{BODY}")
        );
    }

    #[test]
    fn a_solution_in_prose_is_cut_at_its_body() {
        let text = "I will do this:\n  def solution(agent, start_from=1):\n      # [Step 1]\n\n      agent.check()\n  That should work.\n";
        assert_eq!(
            extract_code(text).unwrap(),
            "def solution(agent, start_from=1):\n    # [Step 1]\n\n    agent.check()\n"
        );
    }

    #[test]
    fn a_bare_body_gets_the_signature() {
        let text = format!("{BODY}\nThis plan checks first.");
        assert_eq!(extract_code(&text).unwrap(), format!("{SIGNATURE}\n{BODY}"));
        // A body fenced at the margin is indented under the signature.
        let fenced = "```\nobs = agent.check()\nif 'x' in obs:\n    agent.add('red', 'A')\n```";
        assert_eq!(
            extract_code(fenced).unwrap(),
            format!(
                "{SIGNATURE}\n    obs = agent.check()\n    if 'x' in obs:\n        agent.add('red', 'A')\n"
            )
        );
    }

    #[test]
    fn prose_without_code_is_no_solution() {
        assert_eq!(extract_code("I am not sure what to do here."), None);
        assert_eq!(extract_code("   just some indented words\n"), None);
        assert_eq!(extract_code(""), None);
    }

    #[test]
    fn odd_whitespace_does_not_break_extraction() {
        let text = "  def solution(agent, start_from=1):\n\u{3000}\u{3000}agent.check()\r\n      agent.check()\n";
        let code = extract_code(text).unwrap();
        assert!(code.starts_with("def solution("), "{code}");
    }
}
