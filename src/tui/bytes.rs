//! Keys from the raw bytes a remote terminal sends (an SSH channel): UTF-8 text, control
//! characters, the CSI and SS3 sequences of xterm-like terminals and bracketed paste, decoded
//! into the same events the local terminal's reader produces.

use super::event::AppEvent;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

const ESC: u8 = 0x1b;
const PASTE_START: &[u8] = b"\x1b[200~";
const PASTE_END: &[u8] = b"\x1b[201~";
/// A paste longer than this is cut (one person's keyboard never sends more at once).
const PASTE_LIMIT: usize = 1 << 20;

/// The decoder keeps what a chunk ended in the middle of (a sequence, a UTF-8 character, a
/// paste) until the next chunk.
#[derive(Debug, Default)]
pub struct ByteInput {
    pending: Vec<u8>,
    paste: Option<Vec<u8>>,
}

fn key(code: KeyCode, modifiers: KeyModifiers) -> KeyEvent {
    KeyEvent::new(code, modifiers)
}

/// The modifiers of xterm's `1;m` parameter: m - 1 is a bit set of shift, alt, ctrl.
fn modifiers_of(param: u32) -> KeyModifiers {
    let bits = param.saturating_sub(1);
    let mut m = KeyModifiers::NONE;
    if bits & 1 != 0 {
        m |= KeyModifiers::SHIFT;
    }
    if bits & 2 != 0 {
        m |= KeyModifiers::ALT;
    }
    if bits & 4 != 0 {
        m |= KeyModifiers::CONTROL;
    }
    m
}

/// One byte that is not part of a sequence.
fn single(b: u8) -> Option<KeyEvent> {
    let none = KeyModifiers::NONE;
    Some(match b {
        b'\r' | b'\n' => key(KeyCode::Enter, none),
        b'\t' => key(KeyCode::Tab, none),
        0x7f | 0x08 => key(KeyCode::Backspace, none),
        0 => key(KeyCode::Char(' '), KeyModifiers::CONTROL),
        1..=26 => key(KeyCode::Char((b - 1 + b'a') as char), KeyModifiers::CONTROL),
        ESC => key(KeyCode::Esc, none),
        _ => return None,
    })
}

/// The key of a CSI sequence's final byte and parameters.
fn csi(params: &[u8], fin: u8) -> Option<KeyEvent> {
    let text = std::str::from_utf8(params).ok()?;
    let nums: Vec<u32> = text.split(';').map(|p| p.parse().unwrap_or(1)).collect();
    let mods = nums
        .get(1)
        .copied()
        .map_or(KeyModifiers::NONE, modifiers_of);
    let code = match fin {
        b'A' => KeyCode::Up,
        b'B' => KeyCode::Down,
        b'C' => KeyCode::Right,
        b'D' => KeyCode::Left,
        b'H' => KeyCode::Home,
        b'F' => KeyCode::End,
        b'Z' => return Some(key(KeyCode::BackTab, KeyModifiers::SHIFT)),
        b'P' => KeyCode::F(1),
        b'Q' => KeyCode::F(2),
        b'R' => KeyCode::F(3),
        b'S' => KeyCode::F(4),
        b'~' => match nums.first().copied().unwrap_or(0) {
            1 | 7 => KeyCode::Home,
            2 => KeyCode::Insert,
            3 => KeyCode::Delete,
            4 | 8 => KeyCode::End,
            5 => KeyCode::PageUp,
            6 => KeyCode::PageDown,
            n @ 11..=15 => KeyCode::F((n - 10) as u8),
            n @ 17..=21 => KeyCode::F((n - 11) as u8),
            n @ 23..=24 => KeyCode::F((n - 12) as u8),
            _ => return None,
        },
        _ => return None,
    };
    Some(key(code, mods))
}

/// The key of an SS3 sequence (`ESC O x`: arrows in application mode, F1 to F4).
fn ss3(b: u8) -> Option<KeyEvent> {
    let code = match b {
        b'A' => KeyCode::Up,
        b'B' => KeyCode::Down,
        b'C' => KeyCode::Right,
        b'D' => KeyCode::Left,
        b'H' => KeyCode::Home,
        b'F' => KeyCode::End,
        b'P' => KeyCode::F(1),
        b'Q' => KeyCode::F(2),
        b'R' => KeyCode::F(3),
        b'S' => KeyCode::F(4),
        b'M' => KeyCode::Enter,
        _ => return None,
    };
    Some(key(code, KeyModifiers::NONE))
}

/// What the front of `buf` holds.
enum Parsed {
    /// A key (or nothing, for a sequence that means nothing here) and its length.
    Done(Option<KeyEvent>, usize),
    /// The start of a paste: its marker's length.
    PasteStart(usize),
    /// Too short to tell: wait for more bytes.
    Incomplete,
}

fn parse_one(buf: &[u8], more_may_follow: bool) -> Parsed {
    let b = buf[0];
    if b == ESC {
        if buf.len() == 1 {
            // A lone Escape at the end of what arrived is the Escape key: terminals send a
            // sequence in one write, so its rest does not come later.
            return Parsed::Done(single(ESC), 1);
        }
        match buf[1] {
            b'[' => {
                if buf.starts_with(PASTE_START) {
                    return Parsed::PasteStart(PASTE_START.len());
                }
                // Parameters are 0x30..=0x3f, intermediates 0x20..=0x2f, the final 0x40..=0x7e.
                for (i, &c) in buf.iter().enumerate().skip(2) {
                    if (0x40..=0x7e).contains(&c) {
                        return Parsed::Done(csi(&buf[2..i], c), i + 1);
                    }
                    if !(0x20..=0x3f).contains(&c) {
                        return Parsed::Done(None, i);
                    }
                }
                if more_may_follow && buf.len() < 32 {
                    Parsed::Incomplete
                } else {
                    Parsed::Done(None, buf.len())
                }
            }
            b'O' => match buf.get(2) {
                Some(&c) => Parsed::Done(ss3(c), 3),
                None => Parsed::Done(Some(key(KeyCode::Char('O'), KeyModifiers::ALT)), 2),
            },
            _ => {
                // Escape then a key: that key with Alt.
                match parse_one(&buf[1..], more_may_follow) {
                    Parsed::Done(Some(mut k), n) => {
                        k.modifiers |= KeyModifiers::ALT;
                        Parsed::Done(Some(k), n + 1)
                    }
                    Parsed::Done(None, n) => Parsed::Done(None, n + 1),
                    other => other,
                }
            }
        }
    } else if b < 0x80 {
        match b {
            0x20..=0x7e => {
                let c = b as char;
                let m = if c.is_ascii_uppercase() {
                    KeyModifiers::SHIFT
                } else {
                    KeyModifiers::NONE
                };
                Parsed::Done(Some(key(KeyCode::Char(c), m)), 1)
            }
            _ => Parsed::Done(single(b), 1),
        }
    } else {
        let len = match b {
            0xc0..=0xdf => 2,
            0xe0..=0xef => 3,
            0xf0..=0xf7 => 4,
            _ => return Parsed::Done(None, 1),
        };
        if buf.len() < len {
            return if more_may_follow {
                Parsed::Incomplete
            } else {
                Parsed::Done(None, buf.len())
            };
        }
        match std::str::from_utf8(&buf[..len])
            .ok()
            .and_then(|s| s.chars().next())
        {
            Some(c) if !c.is_control() => {
                Parsed::Done(Some(key(KeyCode::Char(c), KeyModifiers::NONE)), len)
            }
            _ => Parsed::Done(None, 1),
        }
    }
}

impl ByteInput {
    /// The events in `bytes`, given what earlier chunks left unfinished.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<AppEvent> {
        self.pending.extend_from_slice(bytes);
        let buf = std::mem::take(&mut self.pending);
        let mut out = Vec::new();
        let mut at = 0;
        while at < buf.len() {
            if let Some(paste) = &mut self.paste {
                let rest = &buf[at..];
                match find(rest, PASTE_END) {
                    Some(end) => {
                        paste.extend_from_slice(&rest[..end]);
                        at += end + PASTE_END.len();
                        let text = String::from_utf8_lossy(paste).into_owned();
                        self.paste = None;
                        out.push(AppEvent::Paste(
                            text.replace("\r\n", "\n").replace('\r', "\n"),
                        ));
                    }
                    None => {
                        // Keep a tail that may be the start of the end marker.
                        let keep = (PASTE_END.len() - 1).min(rest.len());
                        let cut = rest.len() - keep;
                        if paste.len() < PASTE_LIMIT {
                            paste.extend_from_slice(&rest[..cut]);
                        }
                        self.pending.extend_from_slice(&rest[cut..]);
                        return out;
                    }
                }
                continue;
            }
            match parse_one(&buf[at..], true) {
                Parsed::Done(ev, n) => {
                    out.extend(ev.map(AppEvent::Key));
                    at += n.max(1);
                }
                Parsed::PasteStart(n) => {
                    self.paste = Some(Vec::new());
                    at += n;
                }
                Parsed::Incomplete => {
                    self.pending.extend_from_slice(&buf[at..]);
                    return out;
                }
            }
        }
        out
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(input: &mut ByteInput, bytes: &[u8]) -> Vec<(KeyCode, KeyModifiers)> {
        input
            .feed(bytes)
            .into_iter()
            .map(|e| match e {
                AppEvent::Key(k) => (k.code, k.modifiers),
                other => panic!("not a key: {other:?}"),
            })
            .collect()
    }

    #[test]
    fn text_control_keys_and_sequences_decode() {
        let mut i = ByteInput::default();
        let none = KeyModifiers::NONE;
        assert_eq!(
            keys(&mut i, b"sR\r\x03\x7f\t"),
            [
                (KeyCode::Char('s'), none),
                (KeyCode::Char('R'), KeyModifiers::SHIFT),
                (KeyCode::Enter, none),
                (KeyCode::Char('c'), KeyModifiers::CONTROL),
                (KeyCode::Backspace, none),
                (KeyCode::Tab, none),
            ]
        );
        assert_eq!(
            keys(&mut i, b"\x1b[A\x1bOB\x1b[5~\x1b[1;5C\x1b[Z\x1b"),
            [
                (KeyCode::Up, none),
                (KeyCode::Down, none),
                (KeyCode::PageUp, none),
                (KeyCode::Right, KeyModifiers::CONTROL),
                (KeyCode::BackTab, KeyModifiers::SHIFT),
                (KeyCode::Esc, none),
            ]
        );
        assert_eq!(
            keys(&mut i, b"\x1bx"),
            [(KeyCode::Char('x'), KeyModifiers::ALT)]
        );
        assert_eq!(keys(&mut i, "é".as_bytes()), [(KeyCode::Char('é'), none)]);
    }

    #[test]
    fn a_sequence_or_character_split_across_chunks_waits_for_its_rest() {
        let mut i = ByteInput::default();
        assert!(i.feed(b"\x1b[1;").is_empty());
        assert_eq!(keys(&mut i, b"2D"), [(KeyCode::Left, KeyModifiers::SHIFT)]);
        let e = "é".as_bytes();
        assert!(i.feed(&e[..1]).is_empty());
        assert_eq!(
            keys(&mut i, &e[1..]),
            [(KeyCode::Char('é'), KeyModifiers::NONE)]
        );
    }

    #[test]
    fn a_bracketed_paste_is_one_event_even_across_chunks() {
        let mut i = ByteInput::default();
        assert!(i.feed(b"\x1b[200~move 1\r").is_empty());
        assert!(i.feed(b"move 2\x1b[20").is_empty());
        let out = i.feed(b"1~q");
        assert!(matches!(&out[0], AppEvent::Paste(s) if s == "move 1\nmove 2"));
        assert!(matches!(&out[1], AppEvent::Key(k) if k.code == KeyCode::Char('q')));
    }

    #[test]
    fn garbage_never_panics_and_unknown_sequences_are_dropped() {
        let mut i = ByteInput::default();
        assert!(i.feed(b"\x1b[999~\x1b[?1;2c").is_empty());
        for b in 0..=255u8 {
            let _ = i.feed(&[b, b'[', 0xff, ESC]);
        }
    }
}
