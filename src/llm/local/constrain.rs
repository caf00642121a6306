//! Constrained decoding from a JSON schema with llguidance: the schema is tightened for a tiny
//! model (no free whitespace, bounded strings and arrays), compiled once per request, and asked
//! before every token which tokens may come next.

use super::tokenizer::GgufTokenizer;
use llguidance::api::TopLevelGrammar;
use llguidance::{Constraint, ParserFactory};
use serde_json::{Value, json};
use std::sync::Arc;
use toktrie::{SimpleVob, TokEnv};

/// Longest free-text string the model may write where the schema sets no bound.
pub const DEFAULT_MAX_STRING: u64 = 400;
/// Most items an array may have where the schema sets no bound.
pub const DEFAULT_MAX_ITEMS: u64 = 40;

#[derive(Debug, thiserror::Error)]
#[error("the JSON schema cannot be used for constrained decoding: {0}")]
pub struct SchemaError(pub String);

/// Compiles schemas against the model's vocabulary.
pub struct Constrainer {
    factory: ParserFactory,
}

impl Constrainer {
    pub fn new(tokenizer: &GgufTokenizer) -> Result<Self, SchemaError> {
        let env: TokEnv = Arc::new(tokenizer.clone());
        let mut factory =
            ParserFactory::new_simple(&env).map_err(|e| SchemaError(e.to_string()))?;
        factory.quiet();
        Ok(Constrainer { factory })
    }

    /// A fresh constraint for one answer that must follow `schema`.
    pub fn start(&self, schema: &Value) -> Result<TokenConstraint, SchemaError> {
        let grammar = TopLevelGrammar::from_json_schema(prepare_schema(schema));
        let parser = self
            .factory
            .create_parser(grammar)
            .map_err(|e| SchemaError(e.to_string()))?;
        Ok(TokenConstraint {
            inner: Constraint::new(parser),
        })
    }
}

/// What the grammar allows next.
pub enum Next {
    /// Only these tokens.
    Tokens(SimpleVob),
    /// The answer is complete.
    Done,
}

/// The state of one constrained answer.
pub struct TokenConstraint {
    inner: Constraint,
}

impl TokenConstraint {
    /// The allowed set for the next token.
    pub fn allowed_next(&mut self) -> Result<Next, SchemaError> {
        let step = self
            .inner
            .compute_mask()
            .map_err(|e| SchemaError(e.to_string()))?;
        if step.is_stop() {
            return Ok(Next::Done);
        }
        match &step.sample_mask {
            Some(mask) => Ok(Next::Tokens(mask.clone())),
            None => Ok(Next::Done),
        }
    }

    /// Records the token chosen; true when the grammar is now complete.
    pub fn accept(&mut self, token: u32) -> Result<bool, SchemaError> {
        let r = self
            .inner
            .commit_token(Some(token))
            .map_err(|e| SchemaError(e.to_string()))?;
        Ok(r.stop)
    }
}

/// The schema as the decoder uses it: compact separators with one space, no optional
/// whitespace, lenient about unknown keywords, and every free string and array bounded.
pub fn prepare_schema(schema: &Value) -> Value {
    let mut s = schema.clone();
    bound(&mut s);
    if let Value::Object(map) = &mut s {
        map.entry("x-guidance").or_insert_with(|| {
            json!({
                "whitespace_flexible": false,
                "item_separator": ", ",
                "key_separator": ": ",
                "lenient": true
            })
        });
    }
    s
}

/// Adds `maxLength` to free strings, `maxItems` to arrays and `additionalProperties: false`
/// to objects with listed properties, recursively (where the schema says nothing).
fn bound(v: &mut Value) {
    match v {
        Value::Object(map) => {
            let is = |map: &serde_json::Map<String, Value>, t: &str| match map.get("type") {
                Some(Value::String(s)) => s == t,
                Some(Value::Array(a)) => a.iter().any(|x| x == t),
                _ => false,
            };
            let free_string = is(map, "string")
                && !["maxLength", "pattern", "enum", "const", "format"]
                    .iter()
                    .any(|k| map.contains_key(*k));
            if free_string {
                map.insert("maxLength".into(), json!(DEFAULT_MAX_STRING));
            }
            if is(map, "object")
                && map.contains_key("properties")
                && !map.contains_key("additionalProperties")
            {
                map.insert("additionalProperties".into(), json!(false));
            }
            if is(map, "array") && !map.contains_key("maxItems") {
                map.insert("maxItems".into(), json!(DEFAULT_MAX_ITEMS));
            }
            for (k, child) in map.iter_mut() {
                if k != "enum" && k != "const" && k != "x-guidance" {
                    bound(child);
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(bound),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_free_strings_and_arrays_only() {
        let s = json!({
            "type": "object",
            "properties": {
                "Reasoning": {"type": "string"},
                "Plan": {"type": "array", "items": {"type": "string", "pattern": "^Check$"}},
                "Kind": {"type": "string", "enum": ["a", "b"]}
            }
        });
        let p = prepare_schema(&s);
        assert_eq!(
            p["properties"]["Reasoning"]["maxLength"],
            json!(DEFAULT_MAX_STRING)
        );
        assert_eq!(
            p["properties"]["Plan"]["maxItems"],
            json!(DEFAULT_MAX_ITEMS)
        );
        assert!(p["properties"]["Plan"]["items"].get("maxLength").is_none());
        assert!(p["properties"]["Kind"].get("maxLength").is_none());
        assert_eq!(p["x-guidance"]["whitespace_flexible"], json!(false));
        assert_eq!(p["additionalProperties"], json!(false));
    }

    #[test]
    fn keeps_given_bounds_and_options() {
        let s = json!({"type": "string", "maxLength": 5, "x-guidance": {"lenient": false}});
        let p = prepare_schema(&s);
        assert_eq!(p["maxLength"], json!(5));
        assert_eq!(p["x-guidance"], json!({"lenient": false}));
    }
}
