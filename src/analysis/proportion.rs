//! The spread of a fraction counted over a finite set of points: the Wilson
//! score interval of a binomial proportion.
//!
//! A claim such as "about half of the errors are below 0.2" is a fraction
//! `k / n` of the points of a grid; another grid (or another solver, or a
//! slightly different initial state) moves `k`. The interval says how far the
//! underlying proportion may lie from the observed one at 95 % confidence, so
//! the report can tell a fraction that is inside the paper's band from one that
//! only overlaps it.

/// The two-sided 95 % normal quantile, z = Φ⁻¹(0.975) = 1.959963984540054.
pub const WILSON_Z_95: f64 = 1.959963984540054;

/// The 95 % Wilson score interval `[lo, hi]` of the proportion behind
/// `successes` of `trials`.
///
/// With p̂ = k/n and z = [`WILSON_Z_95`] (Wilson 1927, J. Am. Stat. Assoc.
/// 22:209, Eq. 3; recommended over the Wald interval p̂ ± z√(p̂(1−p̂)/n) by
/// Brown, Cai & DasGupta 2001, Stat. Sci. 16:101, Eq. 4):
///
/// ```text
///            p̂ + z²/(2n)          z      ┌ p̂(1 − p̂)     z²  ┐½
///   centre = ───────────,  half = ─────── │ ──────── + ───── │
///             1 + z²/n            1 + z²/n └    n        4n²  ┘
/// ```
///
/// and `[lo, hi] = [centre − half, centre + half]`: the set of proportions p
/// for which the score test `|p̂ − p| ≤ z √(p(1−p)/n)` does not reject, i.e.
/// the roots of `(n + z²) p² − (2k + z²) p + k²/n = 0`. Unlike the Wald
/// interval it stays inside [0, 1] and is not empty at k = 0 or k = n: there
/// the algebra gives `lo = 0` (k = 0) and `hi = 1` (k = n) exactly, and those
/// ends are returned exactly rather than with the last bit of rounding.
///
/// `trials = 0` carries no information and gives the whole range `[0, 1]`;
/// `successes` above `trials` count as `trials`.
///
/// ```
/// use hybridsim::analysis::wilson_interval;
/// let [lo, hi] = wilson_interval(5, 10);
/// assert!((lo - 0.236_593).abs() < 1e-6 && (hi - 0.763_407).abs() < 1e-6);
/// ```
pub fn wilson_interval(successes: usize, trials: usize) -> [f64; 2] {
    if trials == 0 {
        return [0.0, 1.0];
    }
    let k = successes.min(trials);
    let n = trials as f64;
    let p = k as f64 / n;
    let z2 = WILSON_Z_95 * WILSON_Z_95;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = WILSON_Z_95 / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    let lo = if k == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let hi = if k == trials {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    [lo, hi]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed with z² = 3.841458820694124:
    /// k = 5, n = 10: 1 + z²/n = 1.3841458821, centre = (0.5 + 0.1920729410) /
    /// 1.3841458821 = 0.5, half = (z / 1.3841458821) √(0.025 + 0.0096036471) =
    /// 1.4160000 × 0.1860206 = 0.2634069, so [0.2365931, 0.7634069].
    #[test]
    fn wilson_interval_of_half_of_ten() {
        let [lo, hi] = wilson_interval(5, 10);
        assert!((lo - 0.236_593_090_5).abs() < 1e-9, "{lo}");
        assert!((hi - 0.763_406_909_5).abs() < 1e-9, "{hi}");
    }

    /// k = 0, n = 10: centre = half = (z²/20) / 1.3841458821 = 0.1920729410 /
    /// 1.3841458821 = 0.1387664, so [0, 0.2775328]; k = 10 mirrors it:
    /// [1 − 0.2775328, 1] = [0.7224672, 1].
    #[test]
    fn wilson_interval_at_none_and_all_of_ten() {
        let [lo, hi] = wilson_interval(0, 10);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.277_532_799_9).abs() < 1e-9, "{hi}");
        let [lo, hi] = wilson_interval(10, 10);
        assert!((lo - 0.722_467_200_1).abs() < 1e-9, "{lo}");
        assert_eq!(hi, 1.0, "the upper end of k = n is exactly 1");
    }

    /// k = 1, n = 3: the roots of (3 + z²) p² − (2 + z²) p + 1/3 = 0, i.e.
    /// 6.8414588 p² − 5.8414588 p + 0.3333333 = 0: p = (5.8414588 ∓
    /// √(34.1226410 − 9.1219451)) / 13.6829177 = (5.8414588 ∓ 5.0000696) /
    /// 13.6829177 = 0.0614919 and 0.7923404.
    #[test]
    fn wilson_interval_solves_the_score_quadratic() {
        let [lo, hi] = wilson_interval(1, 3);
        assert!((lo - 0.061_491_944_7).abs() < 1e-9, "{lo}");
        assert!((hi - 0.792_340_399_2).abs() < 1e-9, "{hi}");
        for (k, n) in [(0, 1), (3, 7), (39, 63), (62, 63), (500, 1000)] {
            let (kf, nf) = (k as f64, n as f64);
            let z2 = WILSON_Z_95 * WILSON_Z_95;
            let q = |p: f64| (nf + z2) * p * p - (2.0 * kf + z2) * p + kf * kf / nf;
            for end in wilson_interval(k, n) {
                assert!(
                    q(end).abs() < 1e-9 * nf,
                    "k = {k}, n = {n}: q({end}) = {}",
                    q(end)
                );
            }
        }
    }

    #[test]
    fn wilson_interval_holds_the_fraction_and_narrows_with_n() {
        let mut last = 1.0;
        for n in [4, 16, 64, 256, 1024] {
            let [lo, hi] = wilson_interval(n / 4, n);
            assert!(lo < 0.25 && 0.25 < hi, "n = {n}: [{lo}, {hi}]");
            // The width falls like 1/√n: a quarter of n gives half the width.
            assert!(hi - lo < last, "n = {n}");
            last = hi - lo;
        }
        let wide = wilson_interval(16, 64);
        let narrow = wilson_interval(64, 256);
        let ratio = (wide[1] - wide[0]) / (narrow[1] - narrow[0]);
        assert!((ratio - 2.0).abs() < 0.05, "{ratio}");
    }

    #[test]
    fn wilson_interval_without_points_is_the_whole_range() {
        assert_eq!(wilson_interval(0, 0), [0.0, 1.0]);
        assert_eq!(wilson_interval(3, 0), [0.0, 1.0]);
        assert_eq!(wilson_interval(12, 10), wilson_interval(10, 10));
    }
}
