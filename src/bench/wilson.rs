//! The Wilson score interval of a success rate (95% by default): unlike the normal
//! approximation it stays inside [0, 1] and is informative at 0 and n successes.

/// The two-sided 95% normal quantile.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The interval `(low, high)` for `successes` out of `n` at normal quantile `z`; `(0, 1)` when
/// `n` is 0 (nothing is known).
pub fn wilson(successes: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = successes.min(n) as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z / denom * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f64, f64), b: (f64, f64)) {
        assert!(
            (a.0 - b.0).abs() < 5e-5 && (a.1 - b.1).abs() < 5e-5,
            "{a:?} != {b:?}"
        );
    }

    // Reference values computed by hand from the closed form
    // (p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n), z = 1.96.
    #[test]
    fn matches_hand_computed_intervals() {
        // 45/50: p = 0.9.
        close(wilson(45, 50, 1.96), (0.78640, 0.95652));
        // 0/50: the upper bound is z²/(n + z²).
        close(wilson(0, 50, 1.96), (0.0, 0.07135));
        // 50/50 mirrors 0/50.
        close(wilson(50, 50, 1.96), (0.92865, 1.0));
        // 5/10: symmetric about one half.
        close(wilson(5, 10, 1.96), (0.23659, 0.76341));
        // 1/1.
        close(wilson(1, 1, 1.96), (0.20654, 1.0));
    }

    #[test]
    fn the_interval_holds_the_rate_and_narrows_with_n() {
        for n in 1..60u64 {
            for k in 0..=n {
                let (lo, hi) = wilson(k, n, Z95);
                let p = k as f64 / n as f64;
                assert!(lo <= p + 1e-12 && p <= hi + 1e-12, "{k}/{n}: {lo}..{hi}");
            }
        }
        let w = |n| {
            let (lo, hi) = wilson(n / 2, n, Z95);
            hi - lo
        };
        assert!(w(200) < w(50) && w(50) < w(10));
        assert_eq!(wilson(0, 0, Z95), (0.0, 1.0));
    }
}
