//! The server's log: one line per connection, authentication outcome, refusal and session,
//! to stderr or a file; never into a session's screen. Client-supplied text is made inert and
//! cut short before it is written.

use std::io::Write;
use std::sync::Mutex;

/// Where log lines go.
pub struct Log {
    out: Mutex<Box<dyn Write + Send>>,
}

impl std::fmt::Debug for Log {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Log")
    }
}

/// Text a client chose (a user name, `TERM`, an exec command) as one short inert line.
pub fn clean(text: &str) -> String {
    let inert = crate::text::sanitize(text).replace(['\n', '\t'], " ");
    crate::text::excerpt(&inert, 80)
}

impl Log {
    pub fn new(out: Box<dyn Write + Send>) -> Self {
        Log {
            out: Mutex::new(out),
        }
    }

    pub fn stderr() -> Self {
        Log::new(Box::new(std::io::stderr()))
    }

    /// Appends to `path` (created if needed).
    pub fn file(path: &std::path::Path) -> std::io::Result<Self> {
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)?;
        Ok(Log::new(Box::new(f)))
    }

    /// One line, stamped with the time. The caller cleans what the client supplied.
    pub fn line(&self, text: &str) {
        let stamp = crate::agent::runner::now_rfc3339();
        if let Ok(mut out) = self.out.lock() {
            let _ = writeln!(out, "{stamp} {text}");
            let _ = out.flush();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn client_text_loses_its_escapes_and_length() {
        assert_eq!(clean("al\x1b[31mice\nroot"), "alice root");
        assert_eq!(clean(&"x".repeat(200)).chars().count(), 81);
    }
}
