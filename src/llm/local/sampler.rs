//! Picking the next token from the logits: greedy, or seeded sampling at a temperature, over
//! the tokens an optional allowed-set leaves open (everything else counts as −∞).

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use toktrie::SimpleVob;

/// Greedy when `temperature` is absent or not above zero; otherwise softmax sampling driven by
/// a ChaCha8 stream from `seed`.
pub struct Sampler {
    temperature: Option<f32>,
    rng: ChaCha8Rng,
}

impl Sampler {
    pub fn new(temperature: Option<f32>, seed: u64) -> Self {
        Sampler {
            temperature: temperature.filter(|t| *t > 0.0 && t.is_finite()),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The next token; `None` only when the allowed set is empty.
    pub fn sample(&mut self, logits: &[f32], allowed: Option<&SimpleVob>) -> Option<u32> {
        let open = |i: usize| allowed.is_none_or(|a| a.is_allowed(i as u32));
        let best = logits
            .iter()
            .enumerate()
            .filter(|(i, l)| open(*i) && !l.is_nan())
            .fold(None::<(usize, f32)>, |acc, (i, &l)| match acc {
                Some((_, b)) if b >= l => acc,
                _ => Some((i, l)),
            })?;
        let Some(t) = self.temperature else {
            return Some(best.0 as u32);
        };
        let max = best.1;
        let weights: Vec<(usize, f32)> = logits
            .iter()
            .enumerate()
            .filter(|(i, l)| open(*i) && !l.is_nan())
            .map(|(i, &l)| (i, ((l - max) / t).exp()))
            .filter(|(_, w)| *w > 0.0)
            .collect();
        let total: f32 = weights.iter().map(|(_, w)| w).sum();
        // A uniform number in [0, 1) from the top 24 bits.
        let u = (self.rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32;
        let mut target = u * total;
        for &(i, w) in &weights {
            if target < w {
                return Some(i as u32);
            }
            target -= w;
        }
        Some(weights.last().map_or(best.0, |(i, _)| *i) as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_takes_the_largest_allowed() {
        let logits = [0.1, 3.0, 2.0, -1.0];
        let mut s = Sampler::new(None, 0);
        assert_eq!(s.sample(&logits, None), Some(1));
        let mut allowed = SimpleVob::alloc(4);
        allowed.allow_token(2);
        allowed.allow_token(3);
        assert_eq!(s.sample(&logits, Some(&allowed)), Some(2));
        let none = SimpleVob::alloc(4);
        assert_eq!(s.sample(&logits, Some(&none)), None);
    }

    #[test]
    fn seeded_sampling_repeats_and_respects_the_mask() {
        let logits: Vec<f32> = (0..50).map(|i| (i % 7) as f32 * 0.3).collect();
        let draw = |seed| {
            let mut s = Sampler::new(Some(1.0), seed);
            (0..20).map(|_| s.sample(&logits, None)).collect::<Vec<_>>()
        };
        assert_eq!(draw(7), draw(7));
        assert_ne!(draw(7), draw(8));
        let mut allowed = SimpleVob::alloc(50);
        allowed.allow_token(3);
        allowed.allow_token(40);
        let mut s = Sampler::new(Some(2.0), 1);
        for _ in 0..50 {
            let t = s.sample(&logits, Some(&allowed));
            assert!(matches!(t, Some(3) | Some(40)), "{t:?}");
        }
    }
}
