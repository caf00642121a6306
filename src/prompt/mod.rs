//! Prompt templates: the built-in set from `prompts/` (embedded at build time), overrides from
//! a directory, `{placeholder}` validation at load and rendering.
//!
//! A placeholder is `{name}` with `name` of lower-case letters, digits and `_`; `{{` and `}}`
//! render as single braces; any other brace (the JSON examples in prompts) is literal text.

mod registry;

pub use registry::{BUILTIN, TemplateSpec};

use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum PromptError {
    #[error("prompt {file}: the placeholder {{{placeholder}}} is required but missing")]
    Missing { file: String, placeholder: String },
    #[error(
        "prompt {file}: unknown placeholder {{{placeholder}}} (this prompt may use: {allowed})"
    )]
    Unknown {
        file: String,
        placeholder: String,
        allowed: String,
    },
    #[error("prompt {file}: cannot read: {detail}")]
    Read { file: String, detail: String },
    #[error("prompt override {file} does not match any prompt (known: {known})")]
    NoSuchPrompt { file: String, known: String },
    #[error("no prompt named {0}")]
    NotFound(String),
    #[error("prompt {file}: no value given for {{{placeholder}}}")]
    Unfilled { file: String, placeholder: String },
}

/// A rendered prompt and the template it came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Prompt {
    pub template: String,
    pub text: String,
}

/// The placeholders a template uses, in order of first appearance.
pub fn placeholders(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for (piece, _) in scan(text) {
        if let Piece::Placeholder(name) = piece
            && !out.contains(&name)
        {
            out.push(name);
        }
    }
    out
}

/// What the scanner finds in a template.
enum Piece {
    /// `{name}`.
    Placeholder(String),
    /// `{{` or `}}`, which render as one brace.
    Escaped(char),
}

/// Every placeholder and escaped brace, with its byte range.
fn scan(text: &str) -> Vec<(Piece, std::ops::Range<usize>)> {
    let bytes = text.as_bytes();
    let mut found = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if (bytes[i] == b'{' || bytes[i] == b'}') && bytes.get(i + 1) == Some(&bytes[i]) {
            found.push((Piece::Escaped(bytes[i] as char), i..i + 2));
            i += 2;
            continue;
        }
        if bytes[i] == b'{' {
            let mut j = i + 1;
            while j < bytes.len()
                && (bytes[j].is_ascii_lowercase() || bytes[j].is_ascii_digit() || bytes[j] == b'_')
            {
                j += 1;
            }
            if j > i + 1 && j < bytes.len() && bytes[j] == b'}' && bytes[i + 1].is_ascii_lowercase()
            {
                found.push((Piece::Placeholder(text[i + 1..j].to_string()), i..j + 1));
                i = j + 1;
                continue;
            }
        }
        i += 1;
    }
    found
}

/// Checks a template's text against its spec: every required placeholder present, no unknown.
pub fn validate(spec: &TemplateSpec, text: &str) -> Result<(), PromptError> {
    let used = placeholders(text);
    for p in &used {
        if !spec.required.contains(&p.as_str()) && !spec.optional.contains(&p.as_str()) {
            let mut allowed: Vec<&str> = spec.required.to_vec();
            allowed.extend(spec.optional);
            return Err(PromptError::Unknown {
                file: spec.file(),
                placeholder: p.clone(),
                allowed: allowed.join(", "),
            });
        }
    }
    for r in spec.required {
        if !used.iter().any(|u| u == r) {
            return Err(PromptError::Missing {
                file: spec.file(),
                placeholder: r.to_string(),
            });
        }
    }
    Ok(())
}

/// The prompts an episode uses: built-ins, with any overrides layered on top.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PromptSet {
    texts: BTreeMap<&'static str, String>,
    /// Names whose text came from an override (shown as "edited" in the playground).
    overridden: BTreeSet<&'static str>,
}

impl Default for PromptSet {
    fn default() -> Self {
        Self::builtin()
    }
}

impl PromptSet {
    /// The embedded prompts, as shipped.
    pub fn builtin() -> Self {
        PromptSet {
            texts: BUILTIN
                .iter()
                .map(|s| (s.name, s.text.to_string()))
                .collect(),
            overridden: BTreeSet::new(),
        }
    }

    fn spec(name: &str) -> Result<&'static TemplateSpec, PromptError> {
        BUILTIN
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| PromptError::NotFound(name.to_string()))
    }

    /// Replaces one prompt's text after validating it.
    pub fn set(&mut self, name: &str, text: String) -> Result<(), PromptError> {
        let spec = Self::spec(name)?;
        validate(spec, &text)?;
        self.texts.insert(spec.name, text);
        self.overridden.insert(spec.name);
        Ok(())
    }

    /// Back to the shipped text.
    pub fn reset(&mut self, name: &str) -> Result<(), PromptError> {
        let spec = Self::spec(name)?;
        self.texts.insert(spec.name, spec.text.to_string());
        self.overridden.remove(spec.name);
        Ok(())
    }

    pub fn is_overridden(&self, name: &str) -> bool {
        self.overridden.contains(name)
    }

    /// Layers every `<agent>/<name>.txt` found under `dir` over this set. A file that matches
    /// no prompt is an error (a typo would otherwise be silently ignored).
    pub fn overlay_dir(&mut self, dir: &Path) -> Result<(), PromptError> {
        let mut files = Vec::new();
        collect_txt(dir, dir, &mut files)?;
        files.sort();
        for (rel, path) in files {
            let name = rel.trim_end_matches(".txt").to_string();
            if Self::spec(&name).is_err() {
                return Err(PromptError::NoSuchPrompt {
                    file: path.display().to_string(),
                    known: BUILTIN
                        .iter()
                        .map(|s| s.name)
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
            let text = std::fs::read_to_string(&path).map_err(|e| PromptError::Read {
                file: path.display().to_string(),
                detail: e.to_string(),
            })?;
            self.set(&name, text).map_err(|e| match e {
                PromptError::Missing { placeholder, .. } => PromptError::Missing {
                    file: path.display().to_string(),
                    placeholder,
                },
                PromptError::Unknown {
                    placeholder,
                    allowed,
                    ..
                } => PromptError::Unknown {
                    file: path.display().to_string(),
                    placeholder,
                    allowed,
                },
                other => other,
            })?;
        }
        Ok(())
    }

    /// The current text of a prompt.
    pub fn text(&self, name: &str) -> Result<&str, PromptError> {
        self.texts
            .get(name)
            .map(String::as_str)
            .ok_or_else(|| PromptError::NotFound(name.to_string()))
    }

    /// Renders a prompt; every placeholder it uses must have a value.
    pub fn render(&self, name: &str, vars: &[(&str, &str)]) -> Result<Prompt, PromptError> {
        let text = self.text(name)?;
        let mut out = String::with_capacity(text.len() + 256);
        let mut last = 0;
        for (piece, range) in scan(text) {
            out.push_str(&text[last..range.start]);
            match piece {
                Piece::Escaped(c) => out.push(c),
                Piece::Placeholder(p) => {
                    let Some((_, value)) = vars.iter().find(|(k, _)| *k == p) else {
                        return Err(PromptError::Unfilled {
                            file: format!("{name}.txt"),
                            placeholder: p,
                        });
                    };
                    out.push_str(value);
                }
            }
            last = range.end;
        }
        out.push_str(&text[last..]);
        Ok(Prompt {
            template: name.to_string(),
            text: out,
        })
    }

    /// Short hashes of every prompt's text, for trace headers.
    pub fn hashes(&self) -> BTreeMap<String, String> {
        self.texts
            .iter()
            .map(|(k, v)| {
                (
                    k.to_string(),
                    hex::encode(&Sha256::digest(v.as_bytes())[..6]),
                )
            })
            .collect()
    }

    /// Names of every prompt.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.texts.keys().copied()
    }
}

fn collect_txt(
    root: &Path,
    dir: &Path,
    out: &mut Vec<(String, PathBuf)>,
) -> Result<(), PromptError> {
    let read_err = |e: std::io::Error| PromptError::Read {
        file: dir.display().to_string(),
        detail: e.to_string(),
    };
    for entry in std::fs::read_dir(dir).map_err(read_err)? {
        let path = entry.map_err(read_err)?.path();
        if path.is_dir() {
            collect_txt(root, &path, out)?;
        } else if path.extension().is_some_and(|e| e == "txt") {
            let rel = path
                .strip_prefix(root)
                .map(|r| r.to_string_lossy().replace('\\', "/"))
                .unwrap_or_default();
            out.push((rel, path));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_braces_are_literal() {
        let t = "Answer as JSON:\n{\n  \"Reasoning\": \"...\"\n}\nGoal: {goal} {{x}} {Goal}";
        assert_eq!(placeholders(t), ["goal"]);
    }

    #[test]
    fn every_builtin_prompt_is_valid() {
        for spec in BUILTIN {
            validate(spec, spec.text).unwrap_or_else(|e| panic!("{e}"));
        }
    }

    #[test]
    fn overrides_are_validated_with_file_names() {
        let dir = tempfile::tempdir().unwrap();
        let name = BUILTIN[0].name;
        let path = dir.path().join(format!("{name}.txt"));
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, "nothing here {bogus}").unwrap();
        let err = PromptSet::builtin().overlay_dir(dir.path()).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("bogus") && msg.contains(&path.display().to_string()),
            "{msg}"
        );

        std::fs::write(dir.path().join("nosuch.txt"), "x").unwrap();
        std::fs::remove_file(&path).unwrap();
        let err = PromptSet::builtin().overlay_dir(dir.path()).unwrap_err();
        assert!(matches!(err, PromptError::NoSuchPrompt { .. }));
    }

    #[test]
    fn render_fills_and_rejects_unfilled() {
        let mut set = PromptSet::builtin();
        let spec = &BUILTIN[0];
        let mut text = String::from("Goal first: ");
        for p in spec.required {
            text.push_str(&format!("[{{{p}}}]"));
        }
        set.set(spec.name, text).unwrap();
        let vars: Vec<(&str, &str)> = spec.required.iter().map(|p| (*p, "V")).collect();
        let out = set.render(spec.name, &vars).unwrap();
        assert_eq!(
            out.text,
            format!("Goal first: {}", "[V]".repeat(spec.required.len()))
        );
        assert!(set.render(spec.name, &[]).is_err());
        assert!(set.is_overridden(spec.name));
        set.reset(spec.name).unwrap();
        assert!(!set.is_overridden(spec.name));
    }
}

#[cfg(test)]
mod escape_tests {
    use super::*;

    #[test]
    fn doubled_braces_render_single() {
        let mut set = PromptSet::builtin();
        let spec = BUILTIN
            .iter()
            .find(|s| s.required.is_empty() && s.optional.is_empty())
            .unwrap();
        set.set(spec.name, "f'{{observation}}' and {\"k\": 1}".to_string())
            .unwrap();
        assert_eq!(
            set.render(spec.name, &[]).unwrap().text,
            "f'{observation}' and {\"k\": 1}"
        );
    }
}
