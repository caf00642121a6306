//! Colours named by meaning, loaded from `themes/*.toml` over built-in defaults, with
//! `NO_COLOR` (emphasis only), and the 256-colour fallback for RGB swatches.
//!
//! A theme file is `[colors]` with one entry per meaning: a colour (`"cyan"`, `"#ff8800"`,
//! `"7"`) for the foreground, or a table `{ fg, bg, bold, underline, reversed, dim }`. Meanings a
//! file leaves out keep the built-in default.

use ratatui::style::{Color, Modifier, Style};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// What a colour means on screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Meaning {
    Text,
    Muted,
    Accent,
    Title,
    Border,
    Selection,
    Success,
    Failure,
    Warning,
    /// The hidden truth drawn over the environment.
    Reveal,
    /// The robot, the arm's links, the hand.
    Robot,
    /// The commanded pose's ghost.
    Ghost,
    /// The goal, the arm's target.
    Goal,
    /// Walls and obstacles.
    Obstacle,
    /// The ball, blocks held.
    Item,
    /// The streaming model text.
    Streaming,
}

impl Meaning {
    pub const ALL: [Meaning; 16] = [
        Meaning::Text,
        Meaning::Muted,
        Meaning::Accent,
        Meaning::Title,
        Meaning::Border,
        Meaning::Selection,
        Meaning::Success,
        Meaning::Failure,
        Meaning::Warning,
        Meaning::Reveal,
        Meaning::Robot,
        Meaning::Ghost,
        Meaning::Goal,
        Meaning::Obstacle,
        Meaning::Item,
        Meaning::Streaming,
    ];

    pub fn key(self) -> &'static str {
        match self {
            Meaning::Text => "text",
            Meaning::Muted => "muted",
            Meaning::Accent => "accent",
            Meaning::Title => "title",
            Meaning::Border => "border",
            Meaning::Selection => "selection",
            Meaning::Success => "success",
            Meaning::Failure => "failure",
            Meaning::Warning => "warning",
            Meaning::Reveal => "reveal",
            Meaning::Robot => "robot",
            Meaning::Ghost => "ghost",
            Meaning::Goal => "goal",
            Meaning::Obstacle => "obstacle",
            Meaning::Item => "item",
            Meaning::Streaming => "streaming",
        }
    }

    /// The emphasis this meaning keeps when colours are off (`NO_COLOR`, the mono theme).
    fn emphasis(self) -> Modifier {
        match self {
            Meaning::Selection => Modifier::REVERSED,
            Meaning::Accent | Meaning::Title | Meaning::Success | Meaning::Robot => Modifier::BOLD,
            Meaning::Failure => Modifier::BOLD | Modifier::UNDERLINED,
            Meaning::Warning | Meaning::Reveal | Meaning::Goal => Modifier::UNDERLINED,
            Meaning::Muted | Meaning::Ghost => Modifier::DIM,
            _ => Modifier::empty(),
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ThemeError {
    #[error("theme {source_name}: {detail}")]
    Parse { source_name: String, detail: String },
    #[error("theme {source_name}: unknown meaning '{key}' (known: {known})")]
    UnknownMeaning {
        source_name: String,
        key: String,
        known: String,
    },
    #[error("theme {source_name}: '{value}' is not a colour (a name like cyan, #rrggbb or 0-255)")]
    BadColour { source_name: String, value: String },
    #[error(
        "no theme named '{name}' (built in: {}; or a .toml path)",
        BUILTIN.map(|(n, _)| n).join(", ")
    )]
    NotFound { name: String },
    #[error("cannot read theme {path}: {detail}")]
    Read { path: String, detail: String },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ThemeFile {
    #[serde(default)]
    #[allow(dead_code)] // documented in the file, not used for drawing
    name: Option<String>,
    #[serde(default)]
    colors: BTreeMap<String, StyleSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum StyleSpec {
    Fg(String),
    Full(FullSpec),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FullSpec {
    fg: Option<String>,
    bg: Option<String>,
    #[serde(default)]
    bold: bool,
    #[serde(default)]
    underline: bool,
    #[serde(default)]
    reversed: bool,
    #[serde(default)]
    dim: bool,
}

/// The built-in themes, by name.
pub const BUILTIN: [(&str, &str); 4] = [
    ("dark", include_str!("../../themes/dark.toml")),
    ("light", include_str!("../../themes/light.toml")),
    (
        "high-contrast",
        include_str!("../../themes/high-contrast.toml"),
    ),
    ("mono", include_str!("../../themes/mono.toml")),
];

/// The styles of every meaning, and how RGB swatches are drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct Theme {
    styles: BTreeMap<Meaning, Style>,
    /// Every colour is the terminal's default (NO_COLOR).
    pub no_color: bool,
    /// The terminal takes 24-bit colour (COLORTERM=truecolor or 24bit).
    pub truecolor: bool,
}

/// The default styles: the shipped `dark` theme, which names every meaning. It always parses
/// (a test holds it to that); should it not, everything is drawn in the terminal's default
/// colours rather than not at all.
fn defaults() -> BTreeMap<Meaning, Style> {
    styles_of("dark", BUILTIN[0].1, BTreeMap::new()).unwrap_or_default()
}

fn parse_colour(s: &str) -> Option<Color> {
    let s = s.trim().to_ascii_lowercase();
    if let Ok(n) = s.parse::<u8>() {
        return Some(Color::Indexed(n));
    }
    if s == "default" {
        return Some(Color::Reset);
    }
    s.parse::<Color>().ok()
}

impl Theme {
    /// The default theme (16 ANSI colours), honouring the environment's NO_COLOR and COLORTERM.
    pub fn from_env_default() -> Self {
        Theme::from_env(&|k| std::env::var(k).ok())
    }

    /// The default theme under the environment `env` gives.
    pub fn from_env(env: &dyn Fn(&str) -> Option<String>) -> Self {
        let mut t = Theme {
            styles: defaults(),
            no_color: false,
            truecolor: false,
        };
        t.apply_env(env);
        t
    }

    /// A theme by built-in name or file path, layered over the defaults, then the environment.
    pub fn load(name: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Self, ThemeError> {
        let text = match BUILTIN.iter().find(|(n, _)| *n == name) {
            Some((_, text)) => text.to_string(),
            None => {
                let path = Path::new(name);
                if path.extension().is_some_and(|e| e == "toml") || path.exists() {
                    std::fs::read_to_string(path).map_err(|e| ThemeError::Read {
                        path: name.to_string(),
                        detail: e.to_string(),
                    })?
                } else {
                    return Err(ThemeError::NotFound {
                        name: name.to_string(),
                    });
                }
            }
        };
        let mut t = Theme::parse(name, &text)?;
        t.apply_env(env);
        Ok(t)
    }

    /// A theme from TOML text over the built-in defaults (no environment applied).
    pub fn parse(source_name: &str, text: &str) -> Result<Self, ThemeError> {
        Ok(Theme {
            styles: styles_of(source_name, text, defaults())?,
            no_color: false,
            truecolor: false,
        })
    }

    /// Applies `NO_COLOR` (any non-empty value), `TERM=dumb` (a terminal without colour)
    /// and `COLORTERM`.
    pub fn apply_env(&mut self, env: &dyn Fn(&str) -> Option<String>) {
        if env("NO_COLOR").is_some_and(|v| !v.is_empty())
            || env("TERM").is_some_and(|v| v == "dumb")
        {
            self.no_color = true;
        }
        self.truecolor = env("COLORTERM").is_some_and(|v| {
            let v = v.to_ascii_lowercase();
            v.contains("truecolor") || v.contains("24bit")
        });
    }

    /// The style for a meaning. Without colour: the terminal default plus the meaning's emphasis.
    pub fn style(&self, m: Meaning) -> Style {
        if self.no_color {
            return Style::default().add_modifier(m.emphasis());
        }
        self.styles.get(&m).copied().unwrap_or_default()
    }

    /// The colour to paint an RGB swatch with: exact on truecolor terminals, the nearest of the
    /// 256-colour palette otherwise, the terminal default without colour.
    pub fn swatch(&self, rgb: [u8; 3]) -> Color {
        if self.no_color {
            Color::Reset
        } else if self.truecolor {
            Color::Rgb(rgb[0], rgb[1], rgb[2])
        } else {
            Color::Indexed(nearest_256(rgb))
        }
    }
}

/// The styles a theme file gives, layered over `styles`.
fn styles_of(
    source_name: &str,
    text: &str,
    mut styles: BTreeMap<Meaning, Style>,
) -> Result<BTreeMap<Meaning, Style>, ThemeError> {
    let file: ThemeFile = toml::from_str(text).map_err(|e| ThemeError::Parse {
        source_name: source_name.to_string(),
        detail: e.message().to_string(),
    })?;
    for (key, spec) in file.colors {
        let Some(meaning) = Meaning::ALL.into_iter().find(|m| m.key() == key) else {
            return Err(ThemeError::UnknownMeaning {
                source_name: source_name.to_string(),
                key,
                known: Meaning::ALL.map(|m| m.key()).join(", "),
            });
        };
        let colour = |v: &str| {
            parse_colour(v).ok_or_else(|| ThemeError::BadColour {
                source_name: source_name.to_string(),
                value: v.to_string(),
            })
        };
        let style = match spec {
            StyleSpec::Fg(c) => Style::default().fg(colour(&c)?),
            StyleSpec::Full(f) => {
                let mut s = Style::default();
                if let Some(c) = &f.fg {
                    s = s.fg(colour(c)?);
                }
                if let Some(c) = &f.bg {
                    s = s.bg(colour(c)?);
                }
                for (on, m) in [
                    (f.bold, Modifier::BOLD),
                    (f.underline, Modifier::UNDERLINED),
                    (f.reversed, Modifier::REVERSED),
                    (f.dim, Modifier::DIM),
                ] {
                    if on {
                        s = s.add_modifier(m);
                    }
                }
                s
            }
        };
        styles.insert(meaning, style);
    }
    Ok(styles)
}

/// The xterm 256-colour index nearest to `rgb` (the 6×6×6 cube or the grey ramp).
pub fn nearest_256(rgb: [u8; 3]) -> u8 {
    const LEVELS: [u8; 6] = [0, 95, 135, 175, 215, 255];
    let cube_index = |v: u8| -> usize {
        LEVELS
            .iter()
            .enumerate()
            .min_by_key(|(_, l)| (i32::from(**l) - i32::from(v)).abs())
            .map_or(0, |(i, _)| i)
    };
    let (r, g, b) = (cube_index(rgb[0]), cube_index(rgb[1]), cube_index(rgb[2]));
    let cube = [LEVELS[r], LEVELS[g], LEVELS[b]];
    let dist = |c: [u8; 3]| -> i32 {
        (0..3)
            .map(|i| {
                let d = i32::from(c[i]) - i32::from(rgb[i]);
                d * d
            })
            .sum()
    };
    let avg = (u32::from(rgb[0]) + u32::from(rgb[1]) + u32::from(rgb[2])) / 3;
    let grey_step = (avg.saturating_sub(8) / 10).min(23) as u8;
    let grey_level = 8 + 10 * grey_step;
    let cube_code = 16 + 36 * r as u8 + 6 * g as u8 + b as u8;
    if dist([grey_level; 3]) < dist(cube) {
        232 + grey_step
    } else {
        cube_code
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_theme_is_the_shipped_dark_file_and_names_every_meaning() {
        let file: ThemeFile = toml::from_str(BUILTIN[0].1).unwrap();
        for m in Meaning::ALL {
            assert!(
                file.colors.contains_key(m.key()),
                "dark.toml lacks {}",
                m.key()
            );
        }
        let d = defaults();
        assert_eq!(d.len(), Meaning::ALL.len());
        assert_eq!(
            d[&Meaning::Accent],
            Style::default()
                .fg(Color::Cyan)
                .add_modifier(Modifier::BOLD)
        );
        assert_eq!(Theme::load("dark", &|_| None).unwrap().styles, d);
    }

    fn no_env(_: &str) -> Option<String> {
        None
    }

    #[test]
    fn every_builtin_theme_parses() {
        for (name, _) in BUILTIN {
            assert!(Theme::load(name, &no_env).is_ok(), "{name}");
        }
    }

    #[test]
    fn partial_theme_keeps_defaults() {
        let t =
            Theme::parse("t", "[colors]\naccent = \"magenta\"\n").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(t.style(Meaning::Accent).fg, Some(Color::Magenta));
        assert_eq!(t.style(Meaning::Success).fg, Some(Color::Green));
    }

    #[test]
    fn table_entries_and_indexed_colours() {
        let t = Theme::parse(
            "t",
            "[colors]\nselection = { fg = \"#000000\", bg = \"214\", bold = true }\n",
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let s = t.style(Meaning::Selection);
        assert_eq!(s.bg, Some(Color::Indexed(214)));
        assert_eq!(s.fg, Some(Color::Rgb(0, 0, 0)));
        assert!(s.add_modifier.contains(Modifier::BOLD));
    }

    #[test]
    fn invalid_themes_are_named_errors() {
        assert!(matches!(
            Theme::parse("t", "[colors]\nacent = \"red\"\n"),
            Err(ThemeError::UnknownMeaning { .. })
        ));
        assert!(matches!(
            Theme::parse("t", "[colors]\naccent = \"reddish\"\n"),
            Err(ThemeError::BadColour { .. })
        ));
        assert!(matches!(
            Theme::parse("t", "[colors\n"),
            Err(ThemeError::Parse { .. })
        ));
        assert!(matches!(
            Theme::load("nope", &no_env),
            Err(ThemeError::NotFound { .. })
        ));
    }

    #[test]
    fn default_theme_uses_only_the_16_ansi_colours() {
        let t = Theme::load("dark", &no_env).unwrap_or_else(|e| panic!("{e}"));
        for m in Meaning::ALL {
            let s = t.style(m);
            for c in [s.fg, s.bg].into_iter().flatten() {
                assert!(
                    !matches!(c, Color::Rgb(..) | Color::Indexed(_)),
                    "{m:?} uses {c:?}"
                );
            }
        }
    }

    #[test]
    fn no_color_drops_every_colour_keeps_emphasis() {
        let env = |k: &str| (k == "NO_COLOR").then(|| "1".to_string());
        let t = Theme::load("dark", &env).unwrap_or_else(|e| panic!("{e}"));
        for m in Meaning::ALL {
            let s = t.style(m);
            assert_eq!((s.fg, s.bg), (None, None), "{m:?}");
        }
        assert!(
            t.style(Meaning::Selection)
                .add_modifier
                .contains(Modifier::REVERSED)
        );
        assert_eq!(t.swatch([200, 10, 10]), Color::Reset);
    }

    #[test]
    fn a_dumb_terminal_gets_no_colour() {
        let dumb = |k: &str| (k == "TERM").then(|| "dumb".to_string());
        let t = Theme::load("dark", &dumb).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(t.style(Meaning::Selection).fg, None);
        let xterm = |k: &str| (k == "TERM").then(|| "xterm-256color".to_string());
        let t = Theme::load("dark", &xterm).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(t.style(Meaning::Selection).fg, Some(Color::Black));
    }

    #[test]
    fn swatches_fall_back_to_256_unless_truecolor() {
        let t = Theme::load("dark", &no_env).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(t.swatch([255, 0, 0]), Color::Indexed(196));
        let tc = |k: &str| (k == "COLORTERM").then(|| "truecolor".to_string());
        let t = Theme::load("dark", &tc).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(t.swatch([1, 2, 3]), Color::Rgb(1, 2, 3));
    }

    #[test]
    fn nearest_256_picks_greys_and_cube() {
        assert_eq!(nearest_256([0, 0, 0]), 16);
        assert_eq!(nearest_256([255, 255, 255]), 231);
        assert_eq!(nearest_256([128, 128, 128]), 244);
        assert_eq!(nearest_256([0, 0, 255]), 21);
    }
}
