//! Makes untrusted text (model output, prompts, traces) inert before it is drawn: terminal
//! control sequences (CSI, OSC including OSC 52, DCS/SOS/PM/APC strings, C1 controls) and C0
//! controls other than newline and tab are removed.

/// What the scanner is inside of.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Text,
    /// Just saw ESC.
    Escape,
    /// Inside a CSI sequence, until a final byte 0x40..=0x7E.
    Csi,
    /// Inside an OSC, DCS, SOS, PM or APC string, until BEL or ST.
    Str,
    /// Inside such a string, just saw ESC (ST is ESC `\`).
    StrEscape,
}

/// `text` with every terminal control sequence and control character removed, except `\n` and
/// `\t`. Carriage returns are dropped (a `\r\n` becomes `\n`, a lone `\r` a newline).
pub fn sanitize(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut mode = Mode::Text;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        let code = c as u32;
        mode = match mode {
            Mode::Text => match c {
                '\x1b' => Mode::Escape,
                '\u{9b}' => Mode::Csi,
                '\u{90}' | '\u{98}' | '\u{9d}' | '\u{9e}' | '\u{9f}' => Mode::Str,
                '\n' | '\t' => {
                    out.push(c);
                    Mode::Text
                }
                '\r' => {
                    if chars.peek() != Some(&'\n') {
                        out.push('\n');
                    }
                    Mode::Text
                }
                _ if code < 0x20 || code == 0x7f || (0x80..=0x9f).contains(&code) => Mode::Text,
                _ => {
                    out.push(c);
                    Mode::Text
                }
            },
            Mode::Escape => match c {
                '[' => Mode::Csi,
                ']' | 'P' | 'X' | '^' | '_' => Mode::Str,
                // A two-character escape (ESC 7, ESC c, ...): both characters go.
                _ => Mode::Text,
            },
            Mode::Csi => {
                if (0x40..=0x7e).contains(&code) {
                    Mode::Text
                } else {
                    Mode::Csi
                }
            }
            Mode::Str => match c {
                '\x07' | '\u{9c}' => Mode::Text,
                '\x1b' => Mode::StrEscape,
                _ => Mode::Str,
            },
            Mode::StrEscape => match c {
                '\\' => Mode::Text,
                '\x1b' => Mode::StrEscape,
                _ => Mode::Str,
            },
        };
    }
    out
}

/// Like [`sanitize`], then tabs become spaces to the next multiple of four (a tab cell has no
/// width in the drawing buffer).
pub fn for_display(text: &str) -> String {
    let clean = sanitize(text);
    if !clean.contains('\t') {
        return clean;
    }
    let mut out = String::with_capacity(clean.len() + 8);
    let mut col = 0usize;
    for c in clean.chars() {
        match c {
            '\t' => {
                let n = 4 - col % 4;
                out.extend(std::iter::repeat_n(' ', n));
                col += n;
            }
            '\n' => {
                out.push(c);
                col = 0;
            }
            _ => {
                out.push(c);
                col += 1;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_csi_colour_and_keeps_text() {
        assert_eq!(sanitize("a\x1b[31mred\x1b[0m b"), "ared b");
    }

    #[test]
    fn strips_osc52_clipboard_write_with_bel_and_st() {
        assert_eq!(sanitize("x\x1b]52;c;aGVsbG8=\x07y"), "xy");
        assert_eq!(sanitize("x\x1b]52;c;aGVsbG8=\x1b\\y"), "xy");
        assert_eq!(sanitize("x\x1b]0;title\x1b\\y"), "xy");
    }

    #[test]
    fn strips_dcs_and_c1() {
        assert_eq!(sanitize("a\x1bPq#0;1\x1b\\b"), "ab");
        assert_eq!(sanitize("a\u{9b}2Jb"), "ab");
        assert_eq!(sanitize("a\u{9d}52;c;x\u{9c}b"), "ab");
        assert_eq!(sanitize("a\u{85}b"), "ab");
    }

    #[test]
    fn keeps_newline_and_tab_drops_other_c0() {
        assert_eq!(sanitize("a\nb\tc\x07d\x08e\x00f\x7fg"), "a\nb\tcdefg");
        assert_eq!(sanitize("a\r\nb\rc"), "a\nb\nc");
    }

    #[test]
    fn unterminated_sequences_swallow_only_themselves() {
        assert_eq!(sanitize("ok\x1b]52;c;AAAA"), "ok");
        assert_eq!(sanitize("ok\x1b["), "ok");
        assert_eq!(sanitize("ok\x1b"), "ok");
    }

    #[test]
    fn unicode_survives() {
        assert_eq!(sanitize("✓ café ✗ 日本"), "✓ café ✗ 日本");
    }

    #[test]
    fn tabs_expand_for_display() {
        assert_eq!(for_display("a\tb\n\tc"), "a   b\n    c");
    }
}
