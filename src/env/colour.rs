//! The paint colour table, in one place: the five pigments, the named colours with their
//! recipes and swatch RGB values, and the colour of any mixture of pigments.

use serde::{Deserialize, Serialize};
use std::fmt;

/// One of the five pigments a tube can hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pigment {
    Red,
    Yellow,
    Blue,
    White,
    Black,
}

impl Pigment {
    /// The pigments in the order of the tubes: red, yellow, blue, white, black.
    pub const ALL: [Pigment; 5] = [
        Pigment::Red,
        Pigment::Yellow,
        Pigment::Blue,
        Pigment::White,
        Pigment::Black,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Pigment::Red => "red",
            Pigment::Yellow => "yellow",
            Pigment::Blue => "blue",
            Pigment::White => "white",
            Pigment::Black => "black",
        }
    }

    /// Position in [`Pigment::ALL`] and in a [`Mixture`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The pigment of a lower-case name (`"red"`), if it is one.
    pub fn from_name(name: &str) -> Option<Pigment> {
        Pigment::ALL.into_iter().find(|p| p.name() == name)
    }
}

impl fmt::Display for Pigment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Millilitres of each pigment, indexed by [`Pigment::index`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Mixture(pub [u32; 5]);

impl Mixture {
    pub const EMPTY: Mixture = Mixture([0; 5]);

    /// `ml` millilitres of one pigment.
    pub fn of(pigment: Pigment, ml: u32) -> Mixture {
        let mut m = Mixture::EMPTY;
        m.0[pigment.index()] = ml;
        m
    }

    pub fn amount(&self, pigment: Pigment) -> u32 {
        self.0[pigment.index()]
    }

    pub fn add(&mut self, pigment: Pigment, ml: u32) {
        self.0[pigment.index()] += ml;
    }

    pub fn total(&self) -> u32 {
        self.0.iter().sum()
    }

    pub fn is_empty(&self) -> bool {
        self.total() == 0
    }

    /// Every amount multiplied by `k`.
    pub fn scaled(&self, k: u32) -> Mixture {
        Mixture(self.0.map(|a| a * k))
    }

    /// The amounts divided by their greatest common divisor (the ratio in lowest terms).
    pub fn reduced(&self) -> Mixture {
        let g = self.0.iter().fold(0, |g, &a| gcd(g, a));
        if g == 0 {
            return *self;
        }
        Mixture(self.0.map(|a| a / g))
    }

    /// Whether every amount is at least the other's.
    pub fn covers(&self, other: &Mixture) -> bool {
        self.0.iter().zip(other.0.iter()).all(|(a, b)| a >= b)
    }

    /// The name of the mixture's colour, `None` when it is empty.
    pub fn colour(&self) -> Option<&'static str> {
        if self.is_empty() {
            return None;
        }
        let ratio = self.reduced();
        Some(
            COLOURS
                .iter()
                .find(|c| c.recipe == ratio)
                .map_or(MUDDY.name, |c| c.name),
        )
    }
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// A colour with a name: its recipe (pigment ratio in lowest terms) and its swatch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NamedColour {
    pub name: &'static str,
    pub recipe: Mixture,
    pub rgb: [u8; 3],
}

const fn recipe(red: u32, yellow: u32, blue: u32, white: u32, black: u32) -> Mixture {
    Mixture([red, yellow, blue, white, black])
}

/// Every colour a mixture can be named, pure pigments first. A mixture whose ratio is not here
/// is [`MUDDY`].
pub const COLOURS: [NamedColour; 16] = [
    NamedColour {
        name: "red",
        recipe: recipe(1, 0, 0, 0, 0),
        rgb: [220, 38, 38],
    },
    NamedColour {
        name: "yellow",
        recipe: recipe(0, 1, 0, 0, 0),
        rgb: [250, 204, 21],
    },
    NamedColour {
        name: "blue",
        recipe: recipe(0, 0, 1, 0, 0),
        rgb: [37, 99, 235],
    },
    NamedColour {
        name: "white",
        recipe: recipe(0, 0, 0, 1, 0),
        rgb: [248, 248, 248],
    },
    NamedColour {
        name: "black",
        recipe: recipe(0, 0, 0, 0, 1),
        rgb: [24, 24, 24],
    },
    NamedColour {
        name: "purple",
        recipe: recipe(1, 0, 1, 0, 0),
        rgb: [128, 40, 160],
    },
    NamedColour {
        name: "green",
        recipe: recipe(0, 1, 1, 0, 0),
        rgb: [34, 150, 70],
    },
    NamedColour {
        name: "orange",
        recipe: recipe(1, 1, 0, 0, 0),
        rgb: [245, 140, 20],
    },
    NamedColour {
        name: "pink",
        recipe: recipe(1, 0, 0, 1, 0),
        rgb: [244, 160, 190],
    },
    NamedColour {
        name: "light blue",
        recipe: recipe(0, 0, 1, 1, 0),
        rgb: [150, 200, 245],
    },
    NamedColour {
        name: "grey",
        recipe: recipe(0, 0, 0, 1, 1),
        rgb: [128, 128, 128],
    },
    NamedColour {
        name: "seagreen",
        recipe: recipe(0, 1, 0, 0, 1),
        rgb: [46, 139, 87],
    },
    NamedColour {
        name: "maroon",
        recipe: recipe(1, 0, 0, 0, 1),
        rgb: [128, 20, 30],
    },
    NamedColour {
        name: "navy",
        recipe: recipe(0, 0, 1, 0, 1),
        rgb: [20, 30, 110],
    },
    NamedColour {
        name: "cream",
        recipe: recipe(0, 1, 0, 1, 0),
        rgb: [255, 245, 200],
    },
    NamedColour {
        name: "brown",
        recipe: recipe(1, 1, 1, 0, 0),
        rgb: [130, 80, 40],
    },
];

/// Any mixture whose ratio has no name. Its recipe is empty: it cannot be a target.
pub const MUDDY: NamedColour = NamedColour {
    name: "muddy",
    recipe: Mixture::EMPTY,
    rgb: [110, 96, 70],
};

/// The named colour (or `muddy`) called `name`.
pub fn named(name: &str) -> Option<&'static NamedColour> {
    COLOURS
        .iter()
        .chain(std::iter::once(&MUDDY))
        .find(|c| c.name == name)
}

/// The recipe of a named colour: its pigment ratio in lowest terms (`None` for muddy or an
/// unknown name).
pub fn recipe_of(name: &str) -> Option<Mixture> {
    COLOURS.iter().find(|c| c.name == name).map(|c| c.recipe)
}

/// The swatch of a colour name, `muddy` included.
pub fn rgb_of(name: &str) -> Option<[u8; 3]> {
    named(name).map(|c| c.rgb)
}

/// The nearest colour of the xterm 256-colour palette (for terminals without truecolor).
pub fn ansi256(rgb: [u8; 3]) -> u8 {
    let [r, g, b] = rgb;
    if r == g && g == b {
        // The 24-step grey ramp 232..=255 covers 8..=238; the cube ends cover the rest.
        return match r {
            0..=3 => 16,
            248..=255 => 231,
            v => 232 + ((u16::from(v).saturating_sub(8)) / 10).min(23) as u8,
        };
    }
    let level = |v: u8| -> u8 {
        // Cube levels are 0, 95, 135, 175, 215, 255.
        if v < 48 {
            0
        } else if v < 115 {
            1
        } else {
            ((u16::from(v) - 35) / 40) as u8
        }
    };
    16 + 36 * level(r) + 6 * level(g) + level(b)
}

/// The table as the domain description states it, one line per named colour.
pub fn table_text() -> String {
    let mut out = String::new();
    for c in &COLOURS {
        let parts: Vec<String> = Pigment::ALL
            .into_iter()
            .filter(|p| c.recipe.amount(*p) > 0)
            .map(|p| p.name().to_string())
            .collect();
        let line = if parts.len() == 1 {
            format!("- {}: {} alone, in any amount\n", c.name, parts[0])
        } else {
            let ratio = vec!["1"; parts.len()].join(":");
            format!("- {}: {} in the ratio {ratio}\n", c.name, join_and(&parts))
        };
        out.push_str(&line);
    }
    out.push_str(&format!("- {}: any other mixture\n", MUDDY.name));
    out
}

fn join_and(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Pigment::*;

    fn mix(parts: &[(Pigment, u32)]) -> Mixture {
        let mut m = Mixture::EMPTY;
        for &(p, ml) in parts {
            m.add(p, ml);
        }
        m
    }

    #[test]
    fn pure_pigments_keep_their_name_in_any_amount() {
        for p in Pigment::ALL {
            for ml in 1..=10 {
                assert_eq!(Mixture::of(p, ml).colour(), Some(p.name()));
            }
        }
    }

    #[test]
    fn every_named_mixture() {
        let cases: [(&[(Pigment, u32)], &str); 11] = [
            (&[(Red, 1), (Blue, 1)], "purple"),
            (&[(Blue, 1), (Yellow, 1)], "green"),
            (&[(Red, 1), (Yellow, 1)], "orange"),
            (&[(Red, 1), (White, 1)], "pink"),
            (&[(Blue, 1), (White, 1)], "light blue"),
            (&[(Black, 1), (White, 1)], "grey"),
            (&[(Yellow, 1), (Black, 1)], "seagreen"),
            (&[(Red, 1), (Black, 1)], "maroon"),
            (&[(Blue, 1), (Black, 1)], "navy"),
            (&[(Yellow, 1), (White, 1)], "cream"),
            (&[(Red, 1), (Yellow, 1), (Blue, 1)], "brown"),
        ];
        for (parts, name) in cases {
            assert_eq!(mix(parts).colour(), Some(name), "{parts:?}");
            // Scaled ratios reduce to the same colour.
            for k in 2..=3 {
                let scaled: Vec<(Pigment, u32)> = parts.iter().map(|&(p, a)| (p, a * k)).collect();
                assert_eq!(mix(&scaled).colour(), Some(name), "{scaled:?}");
            }
        }
    }

    #[test]
    fn every_other_pair_and_ratio_is_muddy() {
        assert_eq!(mix(&[(Red, 2), (Blue, 1)]).colour(), Some("muddy"));
        assert_eq!(
            mix(&[(Red, 2), (Blue, 2), (White, 1)]).colour(),
            Some("muddy")
        );
        assert_eq!(
            mix(&[(Red, 1), (Yellow, 1), (White, 1)]).colour(),
            Some("muddy")
        );
        assert_eq!(
            mix(&[(Red, 1), (Yellow, 1), (Blue, 1), (Black, 1)]).colour(),
            Some("muddy")
        );
        assert_eq!(
            mix(&[(Red, 2), (Yellow, 2), (Blue, 2)]).colour(),
            Some("brown")
        );
        assert_eq!(
            mix(&[(Red, 2), (Yellow, 2), (Blue, 1)]).colour(),
            Some("muddy")
        );
        // All ten 1:1 pairs are named; the only three-pigment name is brown.
        let mut named_pairs = 0;
        for (i, a) in Pigment::ALL.into_iter().enumerate() {
            for b in Pigment::ALL.into_iter().skip(i + 1) {
                let c = mix(&[(a, 1), (b, 1)]).colour();
                assert_ne!(c, Some("muddy"), "{a}+{b}");
                named_pairs += 1;
            }
        }
        assert_eq!(named_pairs, 10);
    }

    #[test]
    fn empty_has_no_colour() {
        assert_eq!(Mixture::EMPTY.colour(), None);
    }

    #[test]
    fn recipes_and_swatches() {
        assert_eq!(recipe_of("purple"), Some(mix(&[(Red, 1), (Blue, 1)])));
        assert_eq!(recipe_of("brown").map(|r| r.total()), Some(3));
        assert_eq!(recipe_of("red"), Some(Mixture::of(Red, 1)));
        assert_eq!(recipe_of("muddy"), None);
        assert_eq!(recipe_of("magenta"), None);
        assert_eq!(rgb_of("muddy"), Some(MUDDY.rgb));
        for c in &COLOURS {
            assert_eq!(
                c.recipe,
                c.recipe.reduced(),
                "{} is in lowest terms",
                c.name
            );
            assert_eq!(c.recipe.colour(), Some(c.name));
            assert!(rgb_of(c.name).is_some());
        }
        let mut rgbs: Vec<[u8; 3]> = COLOURS.iter().map(|c| c.rgb).collect();
        rgbs.sort();
        rgbs.dedup();
        assert_eq!(rgbs.len(), COLOURS.len(), "swatches are distinct");
    }

    #[test]
    fn ansi_fallback_lands_in_palette_regions() {
        assert_eq!(ansi256([0, 0, 0]), 16);
        assert_eq!(ansi256([255, 255, 255]), 231);
        assert_eq!(ansi256([255, 0, 0]), 196);
        assert_eq!(ansi256([0, 0, 255]), 21);
        assert!((232..=255).contains(&ansi256([128, 128, 128])));
    }

    #[test]
    fn table_text_names_every_colour() {
        let t = table_text();
        for c in &COLOURS {
            assert!(t.contains(&format!("- {}:", c.name)), "{}", c.name);
        }
        assert!(t.contains("- brown: red, yellow and blue in the ratio 1:1:1"));
        assert!(t.contains("- seagreen: yellow and black in the ratio 1:1"));
        assert!(t.contains("- muddy: any other mixture"));
    }
}
