//! The paper's claims that are fractions of n points (Figs. 6, 15–17, 19),
//! each stated once as a band of the fraction, and the three-state judgement
//! of our fraction's 95 % Wilson interval against its band.
//!
//! The paper reads its fractions off scatter plots ("about half of all errors
//! are less than 0.2"); ours is `k` of `n` grid points, and a different grid,
//! solver or initial state moves `k`. So the fraction is judged by its Wilson
//! interval ([`wilson_interval`]), not by its point value:
//! *reproduced* if the interval lies inside the band, *consistent* if they
//! overlap otherwise, *differs* if they are disjoint.
//!
//! How the paper's words become a band (the rule is fixed here, before any
//! run is judged by it):
//!
//! | wording | band | why |
//! |---|---|---|
//! | "about x" | [x − 0.15, x + 0.15] | ±15 points keep the neighbouring thirds out: "about ½" = [0.35, 0.65] excludes ⅓ and ⅔, "about ⅔" = [0.517, 0.817] excludes ½, so the two claims stay distinct |
//! | "more than x" | [x, 1] | the words' own bound |
//! | "all" | [1, 1] | only k = n is compatible, and even then a finite n leaves the interval below 1: at best *consistent* |
//! | "most", "for the most part", a curve that "decreases" | [0.5, 1] | more than half; for a falling curve, more falls than rises between neighbouring points (the sign test's reading of a trend) |

use crate::analysis::wilson_interval;
use crate::output::report::Verdict;

/// Half-width of the band of "about x", in units of the fraction.
pub const ABOUT_HALF_WIDTH: f64 = 0.15;

/// A claimed fraction as a closed interval `[lo, hi]` of [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Band {
    /// "About x": `[x − 0.15, x + 0.15]` ([`ABOUT_HALF_WIDTH`]), clipped to [0, 1].
    pub const fn about(x: f64) -> Band {
        // `f64::max`/`min` are not `const` at the crate's MSRV.
        let (lo, hi) = (x - ABOUT_HALF_WIDTH, x + ABOUT_HALF_WIDTH);
        Band {
            lo: if lo < 0.0 { 0.0 } else { lo },
            hi: if hi > 1.0 { 1.0 } else { hi },
        }
    }

    /// "More than x": `[x, 1]`.
    pub const fn more_than(x: f64) -> Band {
        Band { lo: x, hi: 1.0 }
    }

    /// "All": `[1, 1]`.
    pub const ALL: Band = Band { lo: 1.0, hi: 1.0 };

    /// "Most" (more than half): `[0.5, 1]`.
    pub const MOST: Band = Band { lo: 0.5, hi: 1.0 };

    /// Judge `k` of `n` against the band by the fraction's 95 % Wilson interval
    /// `[a, b]`: [`Verdict::Reproduced`] if `[a, b] ⊆ [lo, hi]`,
    /// [`Verdict::Consistent`] if they overlap otherwise, [`Verdict::Differs`]
    /// if they are disjoint; [`Verdict::NotChecked`] without points (`n = 0`).
    pub fn judge(self, k: usize, n: usize) -> Fraction {
        let interval = wilson_interval(k, n);
        let [a, b] = interval;
        let verdict = if n == 0 {
            Verdict::NotChecked
        } else if self.lo <= a && b <= self.hi {
            Verdict::Reproduced
        } else if a <= self.hi && self.lo <= b {
            Verdict::Consistent
        } else {
            Verdict::Differs
        };
        Fraction {
            k,
            n,
            interval,
            verdict,
        }
    }

    /// The band in percent, e.g. `[35 %, 65 %]` or `[51.7 %, 81.7 %]`.
    pub fn describe(self) -> String {
        format!("[{}, {}]", percent(self.lo), percent(self.hi))
    }
}

/// A fraction claim of the paper: its words, our reading, and the band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperBand {
    /// Where the claim is (figure and measure).
    pub figure: &'static str,
    /// The paper's words (Section 4).
    pub wording: &'static str,
    /// The fraction as the report's "paper" column states it.
    pub reading: &'static str,
    /// The band of the fraction.
    pub band: Band,
}

impl PaperBand {
    /// The report's "paper" column: the reading and its band.
    pub fn paper(&self) -> String {
        format!("{}, band {}", self.reading, self.band.describe())
    }
}

/// Every fraction claim of the paper that the report judges, with the paper's
/// words (Section 4.1 for Fig. 6, Section 4.3 for Figs. 15–17, Section 4.4 for
/// Fig. 19) and the band its wording gives by the module's rule.
pub const PAPER_BANDS: [PaperBand; 6] = [
    PaperBand {
        figure: "Fig. 6, same type of reference and hybrid",
        wording:
            "for the most part, the reference and hybrid systems exhibit the same type of behavior",
        reading: "most μ̄",
        band: Band::MOST,
    },
    PaperBand {
        figure: "Fig. 15, err_λ1 < 0.2",
        wording: "about half of all errors are less than 0.2",
        reading: "≈ 50 %",
        band: Band::about(0.5),
    },
    PaperBand {
        figure: "Fig. 16, err_dL < 0.4",
        wording: "all of the errors are below 0.4",
        reading: "100 %",
        band: Band::ALL,
    },
    PaperBand {
        figure: "Fig. 16, err_dL < 0.2",
        wording: "a significant portion, more than nine-tenths, are less than 0.2",
        reading: "> 90 %",
        band: Band::more_than(0.9),
    },
    PaperBand {
        figure: "Fig. 17, err_ν < 0.2",
        wording: "about two-thirds of all points are below 0.2",
        reading: "≈ 67 %",
        band: Band::about(2.0 / 3.0),
    },
    PaperBand {
        figure: "Fig. 19, steps of E2h(1000) that fall as Ki rises",
        wording: "as K_i is increased, the hybrid L^2 error decreases for all three values of μ̄",
        reading: "most steps fall",
        band: Band::MOST,
    },
];

/// Fig. 6: the fraction of μ̄ where reference and hybrid have the same type.
pub const FIG06_SAME_TYPE: &PaperBand = &PAPER_BANDS[0];
/// Fig. 15: the fraction of err_λ1 below 0.2.
pub const FIG15_LAMBDA1: &PaperBand = &PAPER_BANDS[1];
/// Fig. 16: the fraction of err_dL below 0.4.
pub const FIG16_DL_04: &PaperBand = &PAPER_BANDS[2];
/// Fig. 16: the fraction of err_dL below 0.2.
pub const FIG16_DL_02: &PaperBand = &PAPER_BANDS[3];
/// Fig. 17: the fraction of err_ν below 0.2.
pub const FIG17_NU: &PaperBand = &PAPER_BANDS[4];
/// Fig. 19: the fraction of Ki steps at which E2h(1000) falls.
pub const FIG19_FALLS: &PaperBand = &PAPER_BANDS[5];

/// How the report explains the bands (below its verdict legend).
pub const BAND_RULES: &str = "A claim about a fraction of n points is judged by the fraction's 95 % Wilson score interval (Wilson 1927) against the paper's words read as a band of the fraction: “about x” is x ± 15 percentage points (so “about ½” and “about ⅔” exclude each other's centres), “more than x” is [x, 100 %], “all” is [100 %, 100 %] (a finite n can then be consistent at best), “most” and a curve that “decreases” are [50 %, 100 %] (more falls than rises).";

/// `k` of `n` judged against a band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fraction {
    /// Points that satisfy the claim.
    pub k: usize,
    /// Points counted.
    pub n: usize,
    /// The 95 % Wilson interval of `k / n`.
    pub interval: [f64; 2],
    /// The three-state verdict ([`Verdict::NotChecked`] if `n = 0`).
    pub verdict: Verdict,
}

impl Fraction {
    /// `k / n` in percent, rounded (0 without points).
    pub fn percent(&self) -> String {
        format!("{:.0} %", 100.0 * self.k as f64 / self.n.max(1) as f64)
    }

    /// The Wilson interval in whole percent, rounded outward so that the
    /// printed interval contains the computed one: `95 % Wilson [29 %, 68 %]`.
    pub fn interval(&self) -> String {
        // The small offset keeps an exact whole percent (e.g. 1.0) from being
        // pushed one point outward by the last bit of its product with 100.
        let lo = (100.0 * self.interval[0] + 1e-9).floor();
        let hi = (100.0 * self.interval[1] - 1e-9).ceil();
        format!("95 % Wilson [{lo:.0} %, {hi:.0} %]")
    }

    /// `48 % of 23 (95 % Wilson [29 %, 68 %])`.
    pub fn describe(&self) -> String {
        format!("{} of {} ({})", self.percent(), self.n, self.interval())
    }
}

/// Both parts of a claim must hold: the weaker verdict of the two, in the
/// order differs < not checked < consistent < reproduced.
pub fn both(a: Verdict, b: Verdict) -> Verdict {
    let rank = |v: Verdict| match v {
        Verdict::Differs => 0,
        Verdict::NotChecked => 1,
        Verdict::Consistent => 2,
        Verdict::Reproduced => 3,
    };
    if rank(a) <= rank(b) {
        a
    } else {
        b
    }
}

/// A fraction as a percentage with at most one decimal: `35 %`, `51.7 %`.
fn percent(x: f64) -> String {
    let s = format!("{:.1}", 100.0 * x);
    format!("{} %", s.strip_suffix(".0").unwrap_or(&s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_follow_the_wording_rule() {
        let half = FIG15_LAMBDA1.band;
        assert!((half.lo - 0.35).abs() < 1e-12 && (half.hi - 0.65).abs() < 1e-12);
        let two_thirds = FIG17_NU.band;
        assert!((two_thirds.lo - (2.0 / 3.0 - 0.15)).abs() < 1e-12);
        assert!((two_thirds.hi - (2.0 / 3.0 + 0.15)).abs() < 1e-12);
        // The two "about" claims stay distinct: neither band holds the other's centre
        // nor its neighbouring third.
        for (band, others) in [
            (half, [1.0 / 3.0, 2.0 / 3.0]),
            (two_thirds, [0.5, 5.0 / 6.0]),
        ] {
            for x in others {
                assert!(x < band.lo || band.hi < x, "{x} in {band:?}");
            }
        }
        assert_eq!(FIG16_DL_04.band, Band { lo: 1.0, hi: 1.0 });
        assert_eq!(FIG16_DL_02.band, Band { lo: 0.9, hi: 1.0 });
        assert_eq!(FIG06_SAME_TYPE.band, Band { lo: 0.5, hi: 1.0 });
        assert_eq!(FIG19_FALLS.band, Band::MOST);
        assert_eq!(Band::about(0.9), Band { lo: 0.75, hi: 1.0 }, "clipped at 1");
        for p in PAPER_BANDS {
            assert!(0.0 <= p.band.lo && p.band.lo <= p.band.hi && p.band.hi <= 1.0);
        }
    }

    /// k = 5 of n = 10 has the Wilson interval [0.2366, 0.7634] (see
    /// `analysis::proportion`): inside [0.2, 0.8], overlapping [0.35, 0.65]
    /// without lying inside it, disjoint from [0.8, 1].
    #[test]
    fn judgement_has_three_states() {
        let band = |lo, hi| Band { lo, hi };
        assert_eq!(band(0.2, 0.8).judge(5, 10).verdict, Verdict::Reproduced);
        assert_eq!(Band::about(0.5).judge(5, 10).verdict, Verdict::Consistent);
        assert_eq!(band(0.7, 0.75).judge(5, 10).verdict, Verdict::Consistent);
        assert_eq!(band(0.8, 1.0).judge(5, 10).verdict, Verdict::Differs);
        assert_eq!(band(0.0, 0.2).judge(5, 10).verdict, Verdict::Differs);
        // Just inside and just outside the ends of [0.236593, 0.763407].
        assert_eq!(
            band(0.2365, 0.7635).judge(5, 10).verdict,
            Verdict::Reproduced
        );
        assert_eq!(
            band(0.2366, 0.7635).judge(5, 10).verdict,
            Verdict::Consistent
        );
        assert_eq!(
            band(0.2365, 0.7634).judge(5, 10).verdict,
            Verdict::Consistent
        );
        assert_eq!(band(0.7633, 0.9).judge(5, 10).verdict, Verdict::Consistent);
        assert_eq!(band(0.7635, 0.9).judge(5, 10).verdict, Verdict::Differs);
    }

    /// "All": k = n = 10 gives [0.7225, 1], which touches [1, 1] (consistent);
    /// any k < n has an upper end below 1 (9 of 10: 0.9821), so it differs.
    /// "More than 90 %": 60 of 63 gives [0.8691, 0.9837], which overlaps
    /// [0.9, 1]; 630 of 650 gives [0.9530, 0.9800], inside it.
    #[test]
    fn all_and_more_than_bands_on_hand_computed_fractions() {
        assert_eq!(Band::ALL.judge(10, 10).verdict, Verdict::Consistent);
        assert_eq!(Band::ALL.judge(9, 10).verdict, Verdict::Differs);
        let ninety = Band::more_than(0.9);
        assert_eq!(ninety.judge(60, 63).verdict, Verdict::Consistent);
        assert_eq!(ninety.judge(630, 650).verdict, Verdict::Reproduced);
        // 50 of 63 = 79 %: [0.6783, 0.8752], wholly below 0.9.
        assert_eq!(ninety.judge(50, 63).verdict, Verdict::Differs);
        assert_eq!(Band::MOST.judge(0, 0).verdict, Verdict::NotChecked);
    }

    #[test]
    fn fractions_print_with_their_interval_rounded_outward() {
        // 11 of 23 = 47.8 %: [0.2924, 0.6704] by the formula.
        let f = Band::about(0.5).judge(11, 23);
        assert_eq!(f.describe(), "48 % of 23 (95 % Wilson [29 %, 68 %])");
        assert_eq!(
            Band::ALL.judge(10, 10).describe(),
            "100 % of 10 (95 % Wilson [72 %, 100 %])"
        );
        assert_eq!(
            Band::ALL.judge(0, 10).describe(),
            "0 % of 10 (95 % Wilson [0 %, 28 %])"
        );
        assert_eq!(FIG17_NU.paper(), "≈ 67 %, band [51.7 %, 81.7 %]");
        assert_eq!(FIG15_LAMBDA1.paper(), "≈ 50 %, band [35 %, 65 %]");
        assert_eq!(FIG16_DL_04.band.describe(), "[100 %, 100 %]");
    }

    #[test]
    fn both_parts_take_the_weaker_verdict() {
        use Verdict::*;
        assert_eq!(both(Reproduced, Reproduced), Reproduced);
        assert_eq!(both(Reproduced, Consistent), Consistent);
        assert_eq!(both(Consistent, Reproduced), Consistent);
        assert_eq!(both(Consistent, Differs), Differs);
        assert_eq!(both(Reproduced, NotChecked), NotChecked);
        assert_eq!(both(NotChecked, Differs), Differs);
    }
}
