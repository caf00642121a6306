//! Prices per million tokens of well-known hosted models, so each call can report its cost.
//! Figures are list prices (standard tier, text) at the time of writing; unknown models cost
//! `None`, never a guess.

use super::Usage;

/// US dollars per million input and output tokens.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Price {
    pub input: f64,
    pub output: f64,
}

/// (model, input $/M, output $/M). gpt-4o and gemini-2.0-flash are the paper's models.
const PRICES: &[(&str, f64, f64)] = &[
    ("gpt-4o", 2.50, 10.00),
    ("gpt-4o-mini", 0.15, 0.60),
    ("gpt-4.1", 2.00, 8.00),
    ("gpt-4.1-mini", 0.40, 1.60),
    ("gpt-4.1-nano", 0.10, 0.40),
    ("o3-mini", 1.10, 4.40),
    ("o4-mini", 1.10, 4.40),
    ("gemini-2.0-flash", 0.10, 0.40),
    ("gemini-2.0-flash-lite", 0.075, 0.30),
    ("gemini-1.5-flash", 0.075, 0.30),
    ("gemini-1.5-pro", 1.25, 5.00),
    ("gemini-2.5-flash", 0.30, 2.50),
    ("gemini-2.5-pro", 1.25, 10.00),
];

/// The price of `model`: an exact name, or a known name followed by a dated or numbered
/// snapshot suffix (`gpt-4o-2024-08-06`, `gemini-2.0-flash-001`); `gpt-4o-mini` is not
/// `gpt-4o`.
pub fn price_of(model: &str) -> Option<Price> {
    PRICES
        .iter()
        .filter(|(name, _, _)| {
            model == *name
                || model
                    .strip_prefix(name)
                    .and_then(|rest| rest.strip_prefix('-'))
                    .is_some_and(|rest| rest.starts_with(|c: char| c.is_ascii_digit()))
        })
        .max_by_key(|(name, _, _)| name.len())
        .map(|&(_, input, output)| Price { input, output })
}

impl Price {
    pub fn cost(&self, usage: Usage) -> f64 {
        (usage.tokens_in as f64 * self.input + usage.tokens_out as f64 * self.output) / 1e6
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_models_and_snapshots_are_priced() {
        let u = Usage {
            tokens_in: 1_000_000,
            tokens_out: 1_000_000,
            estimated: false,
        };
        assert_eq!(price_of("gpt-4o").map(|p| p.cost(u)), Some(12.5));
        assert_eq!(price_of("gpt-4o-2024-08-06").map(|p| p.cost(u)), Some(12.5));
        assert_eq!(price_of("gpt-4o-mini").map(|p| p.input), Some(0.15));
        let flash = price_of("gemini-2.0-flash-001").map(|p| p.cost(u)).unwrap();
        assert!((flash - 0.5).abs() < 1e-12);
        assert_eq!(price_of("qwen2.5:7b"), None);
        assert_eq!(price_of("gpt-4oo"), None);
    }
}
