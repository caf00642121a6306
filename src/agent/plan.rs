//! Model text to plans: the first complete JSON object in the text (code fences, prose around
//! it and a stray trailing comma tolerated), then the keys of the paper's prompts.

use serde_json::Value;

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum PlanError {
    #[error("no JSON object in the model's answer")]
    NoJson,
    #[error("the JSON object is not valid: {0}")]
    BadJson(String),
    #[error("the JSON object has no \"{0}\" list")]
    MissingKey(&'static str),
    #[error("\"{key}\" must be a list of action strings")]
    NotActions { key: &'static str },
}

/// An information-seeking step: its goal and its actions.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SeekStep {
    pub goal: String,
    pub actions: Vec<String>,
}

/// A parsed seeking plan (`Reasoning`, `Steps`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SeekPlan {
    pub reasoning: String,
    pub steps: Vec<SeekStep>,
}

impl SeekPlan {
    pub fn actions(&self) -> Vec<String> {
        self.steps
            .iter()
            .flat_map(|s| s.actions.iter().cloned())
            .collect()
    }
}

/// A parsed task plan (`Reasoning`, and `Solution Plan` or `Full Plan`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskPlan {
    pub reasoning: String,
    pub actions: Vec<String>,
}

/// The byte range of the first complete, balanced `{...}` in `text` (strings respected).
fn first_object(text: &str) -> Option<&str> {
    let bytes = text.as_bytes();
    let mut start = 0;
    while let Some(off) = text[start..].find('{') {
        let s = start + off;
        let (mut depth, mut in_str, mut esc) = (0i32, false, false);
        for (i, &b) in bytes.iter().enumerate().skip(s) {
            if in_str {
                match b {
                    _ if esc => esc = false,
                    b'\\' => esc = true,
                    b'"' => in_str = false,
                    _ => {}
                }
                continue;
            }
            match b {
                b'"' => in_str = true,
                b'{' => depth += 1,
                b'}' => {
                    depth -= 1;
                    if depth == 0 {
                        return Some(&text[s..=i]);
                    }
                }
                _ => {}
            }
        }
        start = s + 1;
    }
    None
}

/// Removes commas that stand right before a closing bracket or brace (outside strings).
fn drop_trailing_commas(json: &str) -> String {
    let chars: Vec<char> = json.chars().collect();
    let mut out = String::with_capacity(json.len());
    let (mut in_str, mut esc) = (false, false);
    for (i, &c) in chars.iter().enumerate() {
        if in_str {
            out.push(c);
            match c {
                _ if esc => esc = false,
                '\\' => esc = true,
                '"' => in_str = false,
                _ => {}
            }
            continue;
        }
        if c == '"' {
            in_str = true;
        }
        if c == ',' {
            let next = chars[i + 1..].iter().find(|c| !c.is_whitespace());
            if matches!(next, Some(']') | Some('}')) {
                continue;
            }
        }
        out.push(c);
    }
    out
}

/// The first JSON object in model text.
pub fn first_json(text: &str) -> Result<Value, PlanError> {
    let obj = first_object(text).ok_or(PlanError::NoJson)?;
    match serde_json::from_str::<Value>(obj) {
        Ok(v) => Ok(v),
        Err(_) => serde_json::from_str::<Value>(&drop_trailing_commas(obj))
            .map_err(|e| PlanError::BadJson(e.to_string())),
    }
}

/// Looks a key up ignoring case, spaces and underscores (`"Action Plan"`, `"action_plan"`).
fn get<'a>(v: &'a Value, key: &str) -> Option<&'a Value> {
    let norm = |s: &str| {
        s.chars()
            .filter(|c| c.is_alphanumeric())
            .collect::<String>()
            .to_lowercase()
    };
    let want = norm(key);
    v.as_object()?
        .iter()
        .find(|(k, _)| norm(k) == want)
        .map(|(_, v)| v)
}

fn text_of(v: Option<&Value>) -> String {
    match v {
        Some(Value::String(s)) => s.clone(),
        Some(Value::Null) | None => String::new(),
        Some(other) => other.to_string(),
    }
}

/// Normalises one planned action: trims, drops list numbering (`1. `, `- `) and quotes.
pub fn normalise_action(a: &str) -> String {
    let mut s = a.trim();
    if let Some(rest) = s.strip_prefix("- ").or_else(|| s.strip_prefix("* ")) {
        s = rest.trim();
    }
    let digits = s.chars().take_while(|c| c.is_ascii_digit()).count();
    if digits > 0 {
        let rest = &s[digits..];
        if let Some(r) = rest.strip_prefix(". ").or_else(|| rest.strip_prefix(") ")) {
            s = r.trim();
        }
    }
    s.to_string()
}

fn actions(v: &Value, key: &'static str) -> Result<Vec<String>, PlanError> {
    let list = v.as_array().ok_or(PlanError::NotActions { key })?;
    list.iter()
        .map(|a| match a {
            Value::String(s) => Ok(normalise_action(s)),
            _ => Err(PlanError::NotActions { key }),
        })
        .filter(|a| !matches!(a, Ok(s) if s.is_empty()))
        .collect()
}

/// Parses a seeking plan: `{"Reasoning": ..., "Steps": [{"Goal": ..., "Action Plan": [...]}]}`.
pub fn parse_seek(text: &str) -> Result<SeekPlan, PlanError> {
    let v = first_json(text)?;
    let steps = get(&v, "Steps").ok_or(PlanError::MissingKey("Steps"))?;
    let steps = steps
        .as_array()
        .ok_or(PlanError::NotActions { key: "Steps" })?
        .iter()
        .map(|s| {
            let acts = get(s, "Action Plan").ok_or(PlanError::MissingKey("Action Plan"))?;
            Ok(SeekStep {
                goal: text_of(get(s, "Goal")),
                actions: actions(acts, "Action Plan")?,
            })
        })
        .collect::<Result<Vec<_>, PlanError>>()?;
    Ok(SeekPlan {
        reasoning: text_of(get(&v, "Reasoning")),
        steps,
    })
}

/// Parses a task plan under `key` (`Solution Plan` or `Full Plan`).
pub fn parse_task(text: &str, key: &'static str) -> Result<TaskPlan, PlanError> {
    let v = first_json(text)?;
    let list = get(&v, key).ok_or(PlanError::MissingKey(key))?;
    Ok(TaskPlan {
        reasoning: text_of(get(&v, "Reasoning")),
        actions: actions(list, key)?,
    })
}

/// The JSON schema of a seeking plan, with each action matching `action_pattern`.
pub fn seek_schema(action_pattern: &str) -> Value {
    serde_json::json!({
        "type": "object",
        "properties": {
            "Reasoning": {"type": "string", "maxLength": 600},
            "Steps": {
                "type": "array", "minItems": 1, "maxItems": 6,
                "items": {
                    "type": "object",
                    "properties": {
                        "Goal": {"type": "string", "maxLength": 200},
                        "Action Plan": {"type": "array", "minItems": 1, "maxItems": 12,
                            "items": {"type": "string", "pattern": action_pattern}}
                    },
                    "required": ["Goal", "Action Plan"],
                    "additionalProperties": false
                }
            }
        },
        "required": ["Reasoning", "Steps"],
        "additionalProperties": false
    })
}

/// The JSON schema of a task plan under `key`.
pub fn task_schema(key: &str, action_pattern: &str) -> Value {
    serde_json::json!({
        "type": "object",
        "properties": {
            "Reasoning": {"type": "string", "maxLength": 600},
            key: {"type": "array", "minItems": 1, "maxItems": 40,
                "items": {"type": "string", "pattern": action_pattern}}
        },
        "required": ["Reasoning", key],
        "additionalProperties": false
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fenced_json_with_prose_and_trailing_comma() {
        let text = "Sure! Here is my plan:\n```json\n{\n \"Reasoning\": \"test {braces} in text\",\n \"Solution Plan\": [\"Move 1.0 0.0\", \"Check\",]\n}\n```\nGood luck.";
        let p = parse_task(text, "Solution Plan").unwrap();
        assert_eq!(p.actions, ["Move 1.0 0.0", "Check"]);
        assert_eq!(p.reasoning, "test {braces} in text");
    }

    #[test]
    fn seek_steps_and_key_spelling() {
        let text = r#"{"reasoning": "r", "steps": [{"goal": "g1", "action_plan": ["1. Check", "- Move 2 0"]}, {"Goal": "g2", "Action Plan": []}]}"#;
        let p = parse_seek(text).unwrap();
        assert_eq!(p.steps.len(), 2);
        assert_eq!(p.actions(), ["Check", "Move 2 0"]);
    }

    #[test]
    fn failures_are_typed() {
        assert_eq!(
            parse_task("no json here", "Full Plan"),
            Err(PlanError::NoJson)
        );
        assert_eq!(
            parse_task("{\"Reasoning\": \"x\"}", "Full Plan"),
            Err(PlanError::MissingKey("Full Plan"))
        );
        assert!(matches!(
            parse_task("{\"Full Plan\": [1, 2]}", "Full Plan"),
            Err(PlanError::NotActions { .. })
        ));
        assert!(matches!(
            parse_task("{\"Full Plan\": [\"a\" \"b\"]}", "Full Plan"),
            Err(PlanError::BadJson(_))
        ));
        assert_eq!(
            parse_task("{ unbalanced", "Full Plan"),
            Err(PlanError::NoJson)
        );
    }

    #[test]
    fn schemas_are_objects_with_the_paper_keys() {
        let s = seek_schema("^Check$");
        assert_eq!(s["required"], serde_json::json!(["Reasoning", "Steps"]));
        let t = task_schema("Full Plan", "^Check$");
        assert!(t["properties"]["Full Plan"]["items"]["pattern"] == "^Check$");
    }
}
