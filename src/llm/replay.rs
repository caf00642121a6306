//! `replay:FILE`: answers the model calls of a recorded trace, in order, and stops with the
//! first difference when a request is not the one that was recorded.

use super::http::excerpt;
use super::{Llm, LlmError, Request, Response, TokenSink};
use crate::trace::{self, Event};
use async_trait::async_trait;
use std::path::Path;
use std::sync::Mutex;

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
    pub fn open(path: &Path) -> Result<Self, LlmError> {
        let events = trace::read(path).map_err(|e| LlmError::Config(e.to_string()))?;
        Ok(Self::from_events(
            format!("replay:{}", path.display()),
            &events,
        ))
    }

    /// The model calls among `events`, in order.
    pub fn from_events(name: String, events: &[Event]) -> Self {
        let calls = events
            .iter()
            .filter_map(|e| match e {
                Event::Llm {
                    request,
                    response,
                    error,
                    ..
                } => Some(Recorded {
                    request: request.clone(),
                    outcome: match (response, error) {
                        (Some(r), _) => Ok(r.clone()),
                        (None, e) => Err(e
                            .clone()
                            .unwrap_or_else(|| "no response was recorded".to_string())),
                    },
                }),
                _ => None,
            })
            .collect();
        ReplayLlm {
            name,
            calls,
            next: Mutex::new(0),
        }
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
