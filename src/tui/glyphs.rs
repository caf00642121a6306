//! The symbols the playground draws, in Unicode and in plain ASCII (`--ascii`, or a locale
//! without UTF-8).

use ratatui::symbols::border;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Glyphs {
    pub ascii: bool,
    pub ok: &'static str,
    pub fail: &'static str,
    pub pending: &'static str,
    pub cursor: &'static str,
    pub spinner: &'static [&'static str],
    pub border: border::Set<'static>,
    pub robot: &'static str,
    pub ball: &'static str,
    pub goal: &'static str,
    pub wall: &'static str,
    pub floor: &'static str,
    pub hand: &'static str,
    pub swatch: &'static str,
    pub bullet: &'static str,
    pub arrow: &'static str,
    pub ellipsis: &'static str,
    /// Separates items in titles.
    pub dot: &'static str,
    /// A short horizontal rule.
    pub rule: &'static str,
}

const ASCII_BORDER: border::Set<'static> = border::Set {
    top_left: "+",
    top_right: "+",
    bottom_left: "+",
    bottom_right: "+",
    vertical_left: "|",
    vertical_right: "|",
    horizontal_top: "-",
    horizontal_bottom: "-",
};

impl Glyphs {
    /// The marks of a trace event's headline in this glyph set.
    pub fn marks(&self) -> crate::trace::Marks {
        crate::trace::Marks {
            ok: self.ok,
            fail: self.fail,
            arrow: self.arrow,
            dot: self.dot,
        }
    }

    pub const UNICODE: Glyphs = Glyphs {
        ascii: false,
        ok: "✓",
        fail: "✗",
        pending: "·",
        cursor: "▶",
        spinner: &["⠋", "⠙", "⠹", "⠸", "⠼", "⠴", "⠦", "⠧", "⠇", "⠏"],
        border: border::ROUNDED,
        robot: "R",
        ball: "●",
        goal: "◎",
        wall: "█",
        floor: "·",
        hand: "✋",
        swatch: "██",
        bullet: "•",
        arrow: "→",
        ellipsis: "…",
        dot: "·",
        rule: "──",
    };

    pub const ASCII: Glyphs = Glyphs {
        ascii: true,
        ok: "+",
        fail: "x",
        pending: ".",
        cursor: ">",
        spinner: &["|", "/", "-", "\\"],
        border: ASCII_BORDER,
        robot: "R",
        ball: "o",
        goal: "G",
        wall: "#",
        floor: ".",
        hand: "H",
        swatch: "##",
        bullet: "*",
        arrow: "->",
        ellipsis: "...",
        dot: "-",
        rule: "--",
    };

    /// ASCII when asked for, or when no locale variable names UTF-8.
    pub fn choose(force_ascii: bool, env: &dyn Fn(&str) -> Option<String>) -> Glyphs {
        if force_ascii || !utf8_locale(env) {
            Glyphs::ASCII
        } else {
            Glyphs::UNICODE
        }
    }
}

/// Whether the locale is UTF-8: the first of LC_ALL, LC_CTYPE, LANG that is set decides.
pub fn utf8_locale(env: &dyn Fn(&str) -> Option<String>) -> bool {
    ["LC_ALL", "LC_CTYPE", "LANG"]
        .into_iter()
        .find_map(|k| env(k).filter(|v| !v.is_empty()))
        .is_some_and(|v| {
            let v = v.to_ascii_lowercase();
            v.contains("utf-8") || v.contains("utf8")
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locale_decides_the_glyphs() {
        let utf = |k: &str| (k == "LANG").then(|| "en_US.UTF-8".to_string());
        let c = |k: &str| match k {
            "LC_ALL" => Some("C".to_string()),
            "LANG" => Some("en_US.UTF-8".to_string()),
            _ => None,
        };
        assert!(!Glyphs::choose(false, &utf).ascii);
        assert!(Glyphs::choose(true, &utf).ascii);
        assert!(Glyphs::choose(false, &c).ascii);
        assert!(Glyphs::choose(false, &|_| None).ascii);
    }

    #[test]
    fn ascii_glyphs_are_ascii() {
        let g = Glyphs::ASCII;
        let mut all = vec![
            g.ok, g.fail, g.pending, g.cursor, g.robot, g.ball, g.goal, g.wall, g.floor, g.hand,
            g.swatch, g.bullet, g.arrow, g.ellipsis, g.dot, g.rule,
        ];
        all.extend(g.spinner);
        all.extend([
            g.border.top_left,
            g.border.horizontal_top,
            g.border.vertical_left,
        ]);
        assert!(all.iter().all(|s| s.is_ascii()));
    }
}
