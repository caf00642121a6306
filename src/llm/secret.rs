//! API keys as a type that cannot leak by accident: `Debug` and `Display` print a placeholder,
//! there is no `Serialize`, and `scrub` removes a key from any text built from a server's answer.

use std::fmt;

/// An API key. Only `expose` gives the text, for the one header that carries it.
#[derive(Clone, PartialEq, Eq)]
pub struct Secret(String);

impl Secret {
    pub fn new(key: impl Into<String>) -> Self {
        Secret(key.into())
    }

    /// A key from the environment variable `var`, when set and not blank.
    pub fn from_env(var: &str) -> Option<Self> {
        std::env::var(var)
            .ok()
            .map(|k| k.trim().to_string())
            .filter(|k| !k.is_empty())
            .map(Secret)
    }

    /// The key itself: only for building the request header.
    pub fn expose(&self) -> &str {
        &self.0
    }
}

impl fmt::Debug for Secret {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Secret(<redacted>)")
    }
}

impl fmt::Display for Secret {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("<redacted>")
    }
}

/// `text` with every occurrence of the key replaced (servers sometimes echo the key they got,
/// e.g. in "Incorrect API key provided: ..."). Keys shorter than 8 characters are left alone:
/// replacing them would mangle ordinary words and they are not real keys.
pub fn scrub(text: &str, key: Option<&Secret>) -> String {
    match key {
        Some(k) if k.0.len() >= 8 => text.replace(&k.0, "<redacted>"),
        _ => text.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_and_display_hide_the_key() {
        let k = Secret::new("sk-test-hidden-123456");
        assert!(!format!("{k:?}").contains("hidden"));
        assert!(!format!("{k}").contains("hidden"));
        assert_eq!(k.expose(), "sk-test-hidden-123456");
    }

    #[test]
    fn scrub_removes_an_echoed_key() {
        let k = Secret::new("sk-test-hidden-123456");
        let s = scrub(
            "Incorrect API key provided: sk-test-hidden-123456.",
            Some(&k),
        );
        assert_eq!(s, "Incorrect API key provided: <redacted>.");
        assert_eq!(scrub("no key here", None), "no key here");
    }
}
