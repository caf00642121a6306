//! `replay:FILE`: answers the model calls of a recorded trace, in order, and stops with the
//! first difference when a request is not the one that was recorded.
//!
//! It reads only the trace's model calls (its lines of `"type": "llm"`, with their request,
//! response and error), so the model layer needs nothing of the trace format beyond them.

use super::{Llm, LlmError, Request, Response, TokenSink};
use crate::text::excerpt;
use async_trait::async_trait;
use serde::Deserialize;
use std::path::Path;
use std::sync::Mutex;

/// What this backend reads of a trace line; other fields and other kinds of line are ignored.
#[derive(Deserialize)]
struct Line {
    #[serde(rename = "type")]
    kind: String,
    #[serde(default)]
    request: Option<Request>,
    #[serde(default)]
    response: Option<Response>,
    #[serde(default)]
    error: Option<String>,
}

#[derive(Debug)]
struct Recorded {
    request: Request,
    outcome: Result<Response, String>,
}

/// Calls are answered in recording order; concurrent callers get them in arrival order.
#[derive(Debug)]
pub struct ReplayLlm {
    name: String,
    calls: Vec<Recorded>,
    next: Mutex<usize>,
}

impl ReplayLlm {
    /// The model calls of the trace at `path`. A last line cut short (a trace still being
    /// written) is ignored; any other line that is not JSON is an error naming it.
    pub fn open(path: &Path) -> Result<Self, LlmError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            LlmError::Config(format!("cannot read the trace {}: {e}", path.display()))
        })?;
        let lines: Vec<&str> = text.lines().collect();
        let mut calls = Vec::new();
        for (i, raw) in lines.iter().enumerate() {
            if raw.trim().is_empty() {
                continue;
            }
            let line: Line = match serde_json::from_str(raw) {
                Ok(l) => l,
                Err(_) if i + 1 == lines.len() && !raw.trim_end().ends_with('}') => break,
                Err(e) => {
                    return Err(LlmError::Config(format!(
                        "the trace {} is damaged at line {}: {e}",
                        path.display(),
                        i + 1
                    )));
                }
            };
            if line.kind != "llm" {
                continue;
            }
            let Some(request) = line.request else {
                return Err(LlmError::Config(format!(
                    "the trace {} has a model call without its request at line {}",
                    path.display(),
                    i + 1
                )));
            };
            calls.push(Recorded {
                request,
                outcome: match (line.response, line.error) {
                    (Some(r), _) => Ok(r),
                    (None, e) => Err(e.unwrap_or_else(|| "no response was recorded".to_string())),
                },
            });
        }
        Ok(ReplayLlm {
            name: format!("replay:{}", path.display()),
            calls,
            next: Mutex::new(0),
        })
    }

    /// How many recorded calls there are.
    pub fn len(&self) -> usize {
        self.calls.len()
    }

    pub fn is_empty(&self) -> bool {
        self.calls.is_empty()
    }
}

#[async_trait]
impl Llm for ReplayLlm {
    fn name(&self) -> String {
        self.name.clone()
    }

    async fn complete(
        &self,
        request: &Request,
        sink: Option<&TokenSink>,
    ) -> Result<Response, LlmError> {
        let i = {
            let mut next = self
                .next
                .lock()
                .map_err(|_| LlmError::Config("the replay position lock was poisoned".into()))?;
            let i = *next;
            *next += 1;
            i
        };
        let Some(rec) = self.calls.get(i) else {
            return Err(LlmError::ReplayDiverged(format!(
                "model call {} was not recorded (the trace holds {} calls)",
                i + 1,
                self.calls.len()
            )));
        };
        if let Some(diff) = first_difference(&rec.request, request) {
            return Err(LlmError::ReplayDiverged(format!(
                "model call {}: {diff}",
                i + 1
            )));
        }
        let r = rec.outcome.clone().map_err(LlmError::Replayed)?;
        if let Some(s) = sink {
            let _ = s.send(r.text.clone());
        }
        Ok(r)
    }
}

/// The first difference between a recorded request and a new one, in words, or `None` when
/// they are equal.
pub fn first_difference(recorded: &Request, now: &Request) -> Option<String> {
    for (i, (a, b)) in recorded.messages.iter().zip(&now.messages).enumerate() {
        if a.role != b.role {
            return Some(format!(
                "message {} has role {:?} in the recording, {:?} now",
                i + 1,
                a.role,
                b.role
            ));
        }
        if a.content != b.content {
            return Some(format!(
                "message {} ({:?}) differs {}",
                i + 1,
                a.role,
                text_difference(&a.content, &b.content)
            ));
        }
    }
    if recorded.messages.len() != now.messages.len() {
        return Some(format!(
            "the recording has {} messages, the request now has {}",
            recorded.messages.len(),
            now.messages.len()
        ));
    }
    let option = |name: &str, a: String, b: String| {
        (a != b).then(|| format!("option {name} is {a} in the recording, {b} now"))
    };
    option(
        "temperature",
        format!("{:?}", recorded.temperature),
        format!("{:?}", now.temperature),
    )
    .or_else(|| {
        option(
            "max_tokens",
            format!("{:?}", recorded.max_tokens),
            format!("{:?}", now.max_tokens),
        )
    })
    .or_else(|| {
        option(
            "seed",
            format!("{:?}", recorded.seed),
            format!("{:?}", now.seed),
        )
    })
    .or_else(|| {
        option(
            "stop",
            format!("{:?}", recorded.stop),
            format!("{:?}", now.stop),
        )
    })
    .or_else(|| {
        let show = |s: &Option<serde_json::Value>| {
            s.as_ref()
                .map_or("none".to_string(), |v| excerpt(&v.to_string(), 60))
        };
        option("schema", show(&recorded.schema), show(&now.schema))
    })
}

/// "at character N: recorded «…», now «…»" with a little context either side.
fn text_difference(a: &str, b: &str) -> String {
    let at = a
        .chars()
        .zip(b.chars())
        .position(|(x, y)| x != y)
        .unwrap_or_else(|| a.chars().count().min(b.chars().count()));
    let around = |s: &str| {
        let start = at.saturating_sub(20);
        let piece: String = s.chars().skip(start).take(50).collect();
        let lead = if start > 0 { "…" } else { "" };
        let tail = if s.chars().count() > start + 50 {
            "…"
        } else {
            ""
        };
        format!("«{lead}{piece}{tail}»")
    };
    format!(
        "at character {}: recorded {}, now {}",
        at + 1,
        around(a),
        around(b)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::llm::Message;

    #[tokio::test]
    async fn the_model_calls_of_a_trace_are_answered_in_order_and_a_cut_last_line_is_ignored() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jsonl");
        let call = |text: &str, answer: &str| {
            serde_json::json!({"type": "llm", "phase": "plan", "attempt": 1, "template": "t",
                "request": Request::user(text), "response": Response { text: answer.into(),
                ..Response::default() }})
            .to_string()
        };
        let lines = [
            r#"{"type":"header","task":"arm/basic"}"#.to_string(),
            call("a", "A"),
            r#"{"type":"attempt","n":1}"#.to_string(),
            call("b", "B"),
            r#"{"type":"llm","phase":"plan""#.to_string(),
        ];
        std::fs::write(&path, lines.join("\n")).unwrap();
        let llm = ReplayLlm::open(&path).unwrap();
        assert_eq!(llm.len(), 2);
        assert_eq!(
            llm.complete(&Request::user("a"), None).await.unwrap().text,
            "A"
        );
        let err = llm.complete(&Request::user("c"), None).await.unwrap_err();
        assert!(matches!(err, LlmError::ReplayDiverged(_)), "{err}");
        std::fs::write(
            &path,
            [lines[1].as_str(), "not json", lines[3].as_str()].join("\n"),
        )
        .unwrap();
        let err = ReplayLlm::open(&path).unwrap_err().to_string();
        assert!(err.contains("line 2"), "{err}");
    }

    #[test]
    fn differences_name_the_message_and_show_both_sides() {
        let rec = Request {
            messages: vec![
                Message::system("rules"),
                Message::user("Move 1.0 0.0 then check"),
            ],
            ..Request::default()
        };
        let mut now = rec.clone();
        assert_eq!(first_difference(&rec, &now), None);
        now.messages[1].content = "Move 2.0 0.0 then check".into();
        let d = first_difference(&rec, &now).unwrap();
        assert!(d.contains("message 2"), "{d}");
        assert!(d.contains("character 6"), "{d}");
        assert!(d.contains("«Move 1.0") && d.contains("«Move 2.0"), "{d}");
        let mut now = rec.clone();
        now.temperature = Some(0.5);
        let d = first_difference(&rec, &now).unwrap();
        assert!(d.contains("temperature") && d.contains("Some(0.5)"), "{d}");
        let mut now = rec.clone();
        now.messages.push(Message::user("more"));
        assert!(first_difference(&rec, &now).unwrap().contains("2 messages"));
    }
}
