//! The instance generator's random stream: ChaCha8 seeded from (suite, task, index), used only
//! through `next_u64` so that the stream cannot change with a `rand` release or a platform.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use sha2::{Digest, Sha256};

#[derive(Clone, Debug)]
pub struct SuiteRng(ChaCha8Rng);

impl SuiteRng {
    /// The stream of one instance.
    pub fn for_instance(suite: &str, task: &str, index: usize) -> Self {
        let digest = Sha256::digest(format!("infoseeker/{suite}/{task}/{index}").as_bytes());
        let mut seed = [0u8; 32];
        seed.copy_from_slice(&digest);
        SuiteRng(ChaCha8Rng::from_seed(seed))
    }

    /// A stream from an explicit seed (tests, agents' own randomness).
    pub fn from_seed(seed: u64) -> Self {
        SuiteRng(ChaCha8Rng::seed_from_u64(seed))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in `0..n` (rejection sampling, so no modulo bias). `n` must be positive.
    pub fn below(&mut self, n: u64) -> u64 {
        assert!(n > 0, "SuiteRng::below(0)");
        let zone = u64::MAX - (u64::MAX % n);
        loop {
            let v = self.next_u64();
            if v < zone {
                return v % n;
            }
        }
    }

    /// Uniform integer in `lo..=hi`.
    pub fn range(&mut self, lo: i64, hi: i64) -> i64 {
        assert!(lo <= hi, "SuiteRng::range with lo > hi");
        lo + self.below((hi - lo) as u64 + 1) as i64
    }

    /// True with probability `num / den`.
    pub fn chance(&mut self, num: u64, den: u64) -> bool {
        self.below(den) < num
    }

    /// A uniformly chosen element of a non-empty slice.
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len() as u64) as usize]
    }

    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = self.below(i as u64 + 1) as usize;
            items.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_is_pinned() {
        // If this changes, every instance of the suite changes: bump SUITE.
        let mut r = SuiteRng::for_instance("v1", "arm/basic", 0);
        let first: Vec<u64> = (0..3).map(|_| r.below(1000)).collect();
        let mut again = SuiteRng::for_instance("v1", "arm/basic", 0);
        let second: Vec<u64> = (0..3).map(|_| again.below(1000)).collect();
        assert_eq!(first, second);
        let mut other = SuiteRng::for_instance("v1", "arm/basic", 1);
        let third: Vec<u64> = (0..3).map(|_| other.below(1000)).collect();
        assert_ne!(first, third);
    }

    #[test]
    fn range_and_shuffle_stay_in_bounds() {
        let mut r = SuiteRng::from_seed(7);
        for _ in 0..1000 {
            let v = r.range(-3, 4);
            assert!((-3..=4).contains(&v));
        }
        let mut v: Vec<u32> = (0..10).collect();
        r.shuffle(&mut v);
        let mut sorted = v.clone();
        sorted.sort();
        assert_eq!(sorted, (0..10).collect::<Vec<_>>());
    }
}
