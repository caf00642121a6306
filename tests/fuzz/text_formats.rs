//! The small formats read from outside: theme TOML, prompt templates, SSE streams,
//! `Retry-After` and error bodies of HTTP answers, model specs, and chat-completion answers.

use crate::harness::{Edit, apply, cut, edits, fuzz, noisy, random_text};
use infoseeker::llm::failure::{classify_status, parse_retry_after};
use infoseeker::llm::openai::parse_completion;
use infoseeker::llm::spec::ModelSpec;
use infoseeker::llm::sse::SseDecoder;
use infoseeker::prompt::{self, PromptSet};
use infoseeker::tui::theme::{BUILTIN, Theme};
use proptest::prelude::*;
use serde_json::json;
use std::time::{Duration, SystemTime};

// ------------------------------------------------------------------ themes

/// Values a theme file may hold, right or wrong.
const THEME_VALUES: &[&str] = &[
    "\"#1e1e2e\"",
    "\"#fff\"",
    "\"#zzzzzz\"",
    "\"red\"",
    "\"lightblue\"",
    "\"default\"",
    "\"reset\"",
    "\"255\"",
    "\"-1\"",
    "1e999",
    "\"\"",
    "[\"bold\", \"dim\"]",
    "true",
    "{}",
    "\"\u{1b}[31m\"",
    "\"#12345\"",
    "\"#1234567\"",
    "\"rgb(1,2,3)\"",
];

#[derive(Clone, Debug)]
enum ThemeEdit {
    Chars(Vec<Edit>),
    /// Gives line `n`'s key a new value.
    Value(usize, usize),
    DropLine(usize),
    RepeatLine(usize),
}

fn theme_text() -> impl Strategy<Value = String> {
    let edit = proptest::prop_oneof![
        edits().prop_map(ThemeEdit::Chars),
        (any::<usize>(), 0..THEME_VALUES.len()).prop_map(|(l, v)| ThemeEdit::Value(l, v)),
        any::<usize>().prop_map(ThemeEdit::DropLine),
        any::<usize>().prop_map(ThemeEdit::RepeatLine),
    ];
    (0..BUILTIN.len(), proptest::collection::vec(edit, 0..4)).prop_map(|(i, edits)| {
        let mut lines: Vec<String> = BUILTIN[i].1.lines().map(str::to_string).collect();
        for e in edits {
            let n = lines.len().max(1);
            match e {
                ThemeEdit::Chars(e) => {
                    let joined = apply(&lines.join("\n"), &e);
                    lines = joined.lines().map(str::to_string).collect();
                }
                ThemeEdit::Value(l, v) if !lines.is_empty() => {
                    let line = &mut lines[l % n];
                    if let Some((key, _)) = line.split_once('=') {
                        *line = format!("{key}= {}", THEME_VALUES[v]);
                    }
                }
                ThemeEdit::DropLine(l) if !lines.is_empty() => {
                    lines.remove(l % n);
                }
                ThemeEdit::RepeatLine(l) if !lines.is_empty() => {
                    let line = lines[l % n].clone();
                    lines.insert(l % n, line);
                }
                _ => {}
            }
        }
        lines.join("\n")
    })
}

#[test]
fn theme_files_real_mutated_and_random() {
    for (name, text) in BUILTIN {
        assert!(Theme::parse(name, text).is_ok(), "{name}");
    }
    fuzz(
        "theme",
        0.5,
        proptest::prop_oneof![theme_text(), random_text()],
        |text| {
            if let Err(e) = Theme::parse("fuzz.toml", text) {
                prop_assert!(!e.to_string().is_empty());
            }
            Ok(())
        },
    );
}

// ------------------------------------------------------------------ prompts

#[test]
fn prompt_templates_validate_and_render_agree() {
    // A template that validates renders with every value given; one that does not is
    // refused by `set`, and the built-in text stays in place.
    let n = prompt::BUILTIN.len();
    let text = (0..n).prop_flat_map(|i| {
        (
            Just(i),
            proptest::prop_oneof![
                3 => noisy(Just(prompt::BUILTIN[i].text.to_string())),
                1 => random_text(),
            ],
            "[^{}]{0,20}",
        )
    });
    fuzz("prompt", 0.5, text, |(i, text, value)| {
        let spec = &prompt::BUILTIN[*i];
        let names = prompt::placeholders(text);
        let all_there = names.iter().all(|p| text.contains(&format!("{{{p}}}")));
        prop_assert!(all_there);
        let valid = prompt::validate(spec, text).is_ok();
        let mut set = PromptSet::builtin();
        let name = spec.name;
        match set.set(name, text.clone()) {
            Ok(()) => {
                prop_assert!(valid);
                let vars: Vec<(&str, &str)> = spec
                    .required
                    .iter()
                    .chain(spec.optional)
                    .map(|p| (*p, value.as_str()))
                    .collect();
                let out = set
                    .render(name, &vars)
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                // Each placeholder (three bytes at least) becomes one value.
                prop_assert!(out.text.len() <= text.len() * (1 + value.len()));
            }
            Err(_) => {
                prop_assert!(!valid);
                prop_assert_eq!(set.text(name).unwrap(), spec.text);
            }
        }
        Ok(())
    });
}

// ------------------------------------------------------------------ SSE

#[test]
fn sse_streams_split_anywhere() {
    // Round trip: events (CRLF or LF, comments between) cut into pieces anywhere decode to
    // their data; random bytes in random pieces decode to something bounded.
    let payload = proptest::string::string_regex("[^\r\n]{0,40}").unwrap();
    let events = proptest::collection::vec((payload, any::<bool>(), any::<bool>()), 0..6);
    let cuts = proptest::collection::vec(any::<usize>(), 0..6);
    fuzz("sse/roundtrip", 1.0, (events, cuts), |(events, cuts)| {
        let mut stream = String::new();
        for (data, crlf, comment) in events {
            if *comment {
                stream.push_str(": keep-alive\n\n");
            }
            let end = if *crlf { "\r\n" } else { "\n" };
            stream.push_str(&format!("data: {data}{end}{end}"));
        }
        let bytes = stream.as_bytes();
        let mut points: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
        points.sort_unstable();
        let mut d = SseDecoder::default();
        let mut got = Vec::new();
        let mut last = 0;
        for p in points {
            got.extend(d.push(&bytes[last..p]));
            last = p;
        }
        got.extend(d.push(&bytes[last..]));
        got.extend(d.finish());
        let want: Vec<&String> = events.iter().map(|(d, _, _)| d).collect();
        prop_assert_eq!(got.iter().collect::<Vec<_>>(), want);
        Ok(())
    });
    let bytes = proptest::collection::vec(
        proptest::prop_oneof![
            any::<u8>(),
            proptest::sample::select(b"data: \r\n:".to_vec())
        ],
        0..400,
    );
    let cuts = proptest::collection::vec(any::<usize>(), 0..8);
    fuzz("sse/random", 1.0, (bytes, cuts), |(bytes, cuts)| {
        let mut d = SseDecoder::default();
        let mut out = 0usize;
        let mut last = 0;
        let mut points: Vec<usize> = cuts.iter().map(|c| cut(bytes, *c).len()).collect();
        points.sort_unstable();
        for p in points {
            out += d
                .push(&bytes[last..p])
                .iter()
                .map(String::len)
                .sum::<usize>();
            last = p;
        }
        out += d
            .push(&bytes[last..])
            .iter()
            .map(String::len)
            .sum::<usize>();
        out += d.finish().iter().map(String::len).sum::<usize>();
        // Invalid UTF-8 becomes U+FFFD (3 bytes) for each bad byte at most.
        prop_assert!(out <= 3 * bytes.len());
        Ok(())
    });
}

// ------------------------------------------------------------------ Retry-After

fn now() -> SystemTime {
    SystemTime::UNIX_EPOCH + Duration::from_secs(1_800_000_000)
}

#[test]
fn retry_after_in_every_form() {
    let value = proptest::prop_oneof![
        any::<u64>().prop_map(|n| n.to_string()),
        any::<f64>().prop_map(|f| f.to_string()),
        any::<f64>().prop_map(|f| format!("{f:e}")),
        (0u64..1 << 36)
            .prop_map(|s| httpdate::fmt_http_date(SystemTime::UNIX_EPOCH + Duration::from_secs(s))),
        random_text(),
    ];
    fuzz("retry-after/random", 1.0, noisy(value), |v| {
        let _ = parse_retry_after(v, now());
        Ok(())
    });
    fuzz(
        "retry-after/roundtrip",
        0.5,
        (any::<u64>(), 0u64..1 << 32),
        |(secs, ahead)| {
            prop_assert_eq!(
                parse_retry_after(&secs.to_string(), now()),
                Some(Duration::from_secs(*secs))
            );
            let at = httpdate::fmt_http_date(now() + Duration::from_secs(*ahead));
            prop_assert_eq!(
                parse_retry_after(&format!(" {at} "), now()),
                Some(Duration::from_secs(*ahead))
            );
            Ok(())
        },
    );
}

#[test]
fn error_bodies_of_every_provider() {
    // OpenAI's, Gemini's (with its retryDelay) and Ollama's error bodies, mutated.
    let delay = proptest::prop_oneof![
        any::<f64>().prop_map(|f| format!("{f}s")),
        any::<u64>().prop_map(|n| format!("{n}s")),
        random_text(),
    ];
    let body = (delay, random_text()).prop_map(|(d, m)| {
        [
            json!({"error": {"code": 429, "status": "RESOURCE_EXHAUSTED", "message": m,
                "details": [{"@type": "type.googleapis.com/google.rpc.RetryInfo", "retryDelay": d}]}}),
            json!({"error": {"message": m, "type": "insufficient_quota", "code": d}}),
            json!({"error": m}),
        ]
        .map(|v| v.to_string())
    });
    let status = proptest::prop_oneof![Just(429u16), Just(400), Just(500), any::<u16>()];
    fuzz(
        "http-errors",
        1.0,
        (status, body, 0..3usize, edits()),
        |(status, bodies, which, e)| {
            let text = apply(&bodies[*which], e);
            let err = classify_status("fuzz", *status, None, &text);
            prop_assert!(err.to_string().len() <= 2048 + text.len());
            Ok(())
        },
    );
}

// ------------------------------------------------------------------ model specs and answers

#[test]
fn model_specs() {
    let valid = proptest::sample::select(vec![
        "openai:gpt-4o",
        "ollama:qwen2.5:7b?schema=none",
        "openai-compat:http://127.0.0.1:8080/v1#qwen?schema=json_object",
        "openai-compat:https://user:pw@host/v1/#m?schema=llama&schema=openai",
        "gemini:gemini-2.0-flash",
        "replay:trace.jsonl",
        "local",
    ])
    .prop_map(str::to_string);
    fuzz(
        "model-spec",
        1.0,
        proptest::prop_oneof![noisy(valid), random_text()],
        |s| {
            let _ = ModelSpec::parse(s);
            Ok(())
        },
    );
}

#[test]
fn chat_completion_answers() {
    let answer = (random_text(), any::<u32>(), any::<f64>(), edits()).prop_map(|(t, n, f, e)| {
        let v = json!({"choices": [{"message": {"content": t, "refusal": null},
            "finish_reason": "stop"}], "usage": {"prompt_tokens": n, "completion_tokens": f}});
        apply(&v.to_string(), &e)
    });
    fuzz("chat-answer", 1.0, answer, |text| {
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(text) {
            let _ = parse_completion("fuzz", &v, None);
        }
        Ok(())
    });
}
