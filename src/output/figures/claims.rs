//! The paper's published numbers beside ours, and its claims with verdicts
//! from our data (the report's tables).

use super::bands::{
    both, FIG06_SAME_TYPE, FIG15_LAMBDA1, FIG16_DL_02, FIG16_DL_04, FIG17_NU, FIG19_FALLS,
};
use super::draw::{e2_levels, error_figure, find_traj, fmt, theta0_label};
use super::{Measure, CASES, KI_CLASSIFIED, KI_STUDY, MU_1_114};
use crate::analysis::RegimeKind;
use crate::output::report::{Claim, NumberRow, Verdict};
use crate::study::compare::{ComparisonCase, SystemReport};
use crate::study::reproduce::{KiRow, Reproduction, SweepRow};

/// Fractions of the chaos error measures below the paper's thresholds.
#[derive(Debug, Clone, Copy, Default)]
pub struct ErrorFractions {
    /// Points where both are chaotic, with each measure available.
    pub count: [usize; 3],
    /// Below 0.2.
    pub below_02: [usize; 3],
    /// errdL below 0.4.
    pub dl_below_04: usize,
}

/// Counts of the chaos error measures (Figs. 15–17) below the paper's thresholds.
pub fn error_fractions(rep: &Reproduction) -> ErrorFractions {
    let mut frac = ErrorFractions::default();
    if rep.sweep_ki3.is_empty() {
        return frac;
    }
    for (k, measure, threshold) in [
        (0, Measure::Lambda1, 0.2),
        (1, Measure::Dimension, 0.4),
        (2, Measure::CorrelationExponent, 0.2),
    ] {
        let (_, n, below, below_t) = error_figure("", &rep.sweep_ki3, measure, threshold, "");
        frac.count[k] = n;
        frac.below_02[k] = below;
        if measure == Measure::Dimension {
            frac.dl_below_04 = below_t;
        }
    }
    frac
}

/// The published numbers beside ours (paper Sections 4.1–4.4).
pub fn numbers(rep: &Reproduction) -> Vec<NumberRow> {
    let mut rows = Vec::new();
    let paper = CASES
        .iter()
        .filter_map(|c| Some((c.case.mu_bar, c.case.k_i, c.errors?)));
    for (mu, k_i, p) in paper {
        let Some(row) = rep
            .comparisons
            .iter()
            .find(|c| (c.mu_bar - mu).abs() < 1e-9 && (c.k_i - k_i).abs() < 1e-9)
        else {
            continue;
        };
        match &row.result {
            Ok(c) => {
                let (r, h) = (&c.reference, &c.hybrid);
                let (e, sd) = (&c.errors, &c.errors_stderr);
                // Eqs. 31–33 hold only where both are chaotic: "—" otherwise.
                let ours = |v: Option<f64>, s: Option<f64>| match (v, s) {
                    (Some(v), Some(s)) => format!("{} ± {}", fmt(v), sig(s)),
                    (Some(v), None) => fmt(v),
                    (None, _) => "—".into(),
                };
                let note = format!(
                    "λ1 = {:.4} ± {:.4}, λ̂1 = {:.4} ± {:.4}; dL = {:.4}, d̂L = {:.4}; ν = {}, ν̂ = {}; τ to {}, transient {}, initial state θ0 = {:.6}, θ0′ = {:.6}",
                    r.exponents[0],
                    r.exponents_stderr[0],
                    h.exponents[0],
                    h.exponents_stderr[0],
                    r.lyapunov_dimension,
                    h.lyapunov_dimension,
                    r.correlation_exponent.map_or("–".into(), |v| format!("{v:.4}")),
                    h.correlation_exponent.map_or("–".into(), |v| format!("{v:.4}")),
                    c.settings.t_end,
                    c.settings.transient,
                    c.settings.initial.theta0,
                    c.settings.initial.omega0
                );
                let premise = if c.case == ComparisonCase::ChaoticChaotic {
                    String::new()
                } else {
                    format!("not both chaotic ({}): Eqs. 31–33 do not apply; ", c.case)
                };
                rows.push(NumberRow {
                    quantity: format!("err_λ1, μ̄ = {mu}, Ki = {k_i}"),
                    paper: fmt(p[0]),
                    ours: ours(e.lambda1, sd.lambda1),
                    note: format!("{premise}{note}"),
                });
                rows.push(NumberRow {
                    quantity: format!("err_dL, μ̄ = {mu}, Ki = {k_i}"),
                    paper: fmt(p[1]),
                    ours: ours(e.lyapunov_dimension, sd.lyapunov_dimension),
                    note: format!(
                        "dL = {:.4} ± {}, d̂L = {:.4} ± {} (first order, from the covariance of each run's block exponents)",
                        r.lyapunov_dimension,
                        sig(r.lyapunov_dimension_stderr),
                        h.lyapunov_dimension,
                        sig(h.lyapunov_dimension_stderr)
                    ),
                });
                let narrow: Vec<&str> = [("reference", r), ("hybrid", h)]
                    .into_iter()
                    .filter(|(_, s)| s.correlation_exponent_narrow_window)
                    .map(|(name, _)| name)
                    .collect();
                let range = |s: &SystemReport| {
                    s.correlation_exponent_window_range
                        .map_or("–".into(), |[lo, hi]| format!("{lo:.3}–{hi:.3}"))
                };
                rows.push(NumberRow {
                    quantity: format!("err_ν, μ̄ = {mu}, Ki = {k_i}"),
                    paper: fmt(p[2]),
                    ours: ours(e.correlation_exponent, sd.correlation_exponent),
                    note: format!(
                        "ν fit regions: reference and hybrid auto-selected (see results.json); uncertainties ±{} / ±{}; ν over all admissible windows {} / {}; err_ν's ± combines each uncertainty with half its window range{}",
                        opt(r.correlation_exponent_uncertainty),
                        opt(h.correlation_exponent_uncertainty),
                        range(r),
                        range(h),
                        if narrow.is_empty() {
                            String::new()
                        } else {
                            format!("; FLAGGED: the {} ν is fitted over a window narrower than a decade", narrow.join(" and "))
                        }
                    ),
                });
            }
            Err(e) => rows.push(NumberRow {
                quantity: format!("μ̄ = {mu}, Ki = {k_i}"),
                paper: format!("{p:?}"),
                ours: "failed".into(),
                note: e.to_string(),
            }),
        }
    }
    rows
}

fn opt(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.3}"))
}

/// A standard error: three decimals, or two significant digits below 1e-3.
fn sig(v: f64) -> String {
    if v.abs() < 1e-3 && v != 0.0 {
        format!("{v:.1e}")
    } else {
        format!("{v:.3}")
    }
}

/// The paper's claims (Sections 4.1–4.4) with verdicts from our data.
pub fn claims(rep: &Reproduction, frac: &ErrorFractions) -> Vec<Claim> {
    let mut out = Vec::new();
    if !rep.sweep_ki3.is_empty() {
        let n = rep.sweep_ki3.len();
        let same = rep.sweep_ki3.iter().filter(|r| matches!((&r.reference, &r.hybrid), (Ok(a), Ok(b)) if a.classification == b.classification)).count();
        // "For the most part ... the same type" is a fraction judged by its
        // band; "a few instances when one system is periodic and the other is
        // chaotic" asks that mismatches exist at all, a count.
        let most = FIG06_SAME_TYPE.band.judge(same, n);
        let few = if same < n {
            Verdict::Reproduced
        } else {
            Verdict::Differs
        };
        out.push(Claim {
            claim: "Fig. 6: reference and hybrid have the same type for most μ̄, with a few mismatches".into(),
            paper: format!("same type for {}; a few mismatches (at least one)", FIG06_SAME_TYPE.paper()),
            ours: format!(
                "same type at {same} of {n} μ̄ ({}, {}); mismatches at {} μ̄",
                most.percent(),
                most.interval(),
                n - same
            ),
            verdict: both(most.verdict, few),
            reason: "classification from the section of each point's run (periodic if it repeats, chaotic if λ1 > 3σ)".into(),
        });
        let lambda1 = FIG15_LAMBDA1.band.judge(frac.below_02[0], frac.count[0]);
        out.push(Claim {
            claim: "Fig. 15: about half of err_λ1 < 0.2 where both chaotic".into(),
            paper: FIG15_LAMBDA1.paper(),
            ours: lambda1.describe(),
            verdict: lambda1.verdict,
            reason:
                "λ1 per point from a run to the sweep horizon; its standard error enters err_λ1"
                    .into(),
        });
        let dl_04 = FIG16_DL_04.band.judge(frac.dl_below_04, frac.count[1]);
        let dl_02 = FIG16_DL_02.band.judge(frac.below_02[1], frac.count[1]);
        out.push(Claim {
            claim: "Fig. 16: all err_dL < 0.4 and more than 90 % < 0.2".into(),
            paper: format!(
                "< 0.4: {}; < 0.2: {}",
                FIG16_DL_04.paper(),
                FIG16_DL_02.paper()
            ),
            ours: format!(
                "< 0.4: {} ({}); < 0.2: {} ({}) (of {})",
                dl_04.percent(),
                dl_04.interval(),
                dl_02.percent(),
                dl_02.interval(),
                frac.count[1]
            ),
            verdict: both(dl_04.verdict, dl_02.verdict),
            reason: format!(
                "both parts must hold: < 0.4 {}, < 0.2 {}",
                dl_04.verdict.as_str(),
                dl_02.verdict.as_str()
            ),
        });
        let nu = FIG17_NU.band.judge(frac.below_02[2], frac.count[2]);
        out.push(Claim {
            claim: "Fig. 17: about two thirds of err_ν < 0.2".into(),
            paper: FIG17_NU.paper(),
            ours: nu.describe(),
            verdict: nu.verdict,
            reason: "ν from sections to τ = 10⁴ (or the run's section horizon) with an automatic scaling region".into(),
        });
    }
    if !rep.sweep_ki10.is_empty() && !rep.sweep_ki3.is_empty() {
        let mismatch = |rows: &[SweepRow]| -> (usize, f64) {
            let mut m = 0;
            let mut dev = 0.0;
            let mut n = 0;
            for r in rows {
                if let (Ok(a), Ok(b)) = (&r.reference, &r.hybrid) {
                    if a.classification != b.classification {
                        m += 1;
                    }
                    dev += (a.exponents[0].max(0.0) - b.exponents[0].max(0.0)).abs();
                    n += 1;
                }
            }
            (m, dev / n.max(1) as f64)
        };
        let (m3, d3) = mismatch(&rep.sweep_ki3);
        let (m10, d10) = mismatch(&rep.sweep_ki10);
        out.push(Claim {
            claim: "Fig. 18: with Ki = 10 the hybrid λ1 matches the reference far better".into(),
            paper: "better match at Ki = 10".into(),
            ours: format!(
                "type mismatches {m3} → {m10}; mean |λ1 − λ̂1| {d3:.4} → {d10:.4} (extended λ1)"
            ),
            verdict: if m10 < m3 && d10 < d3 {
                Verdict::Reproduced
            } else {
                Verdict::Differs
            },
            reason: String::new(),
        });
    }
    if let Some(t) = find_traj(rep, MU_1_114.mu_bar) {
        let e2 = t.e2_series(rep.settings.parameters.l_c);
        let last = e2.last().map_or(f64::NAN, |p| p.1);
        let n = t.tau.len();
        let k0 = (0.8 * n as f64) as usize;
        let dt = t.tau[n - 1] - t.tau[k0];
        let wr = (t.reference[n - 1][0] - t.reference[k0][0]) / dt;
        let wh = (t.hybrid[n - 1][0] - t.hybrid[k0][0]) / dt;
        let opposite = wr * wh < 0.0 && wr.abs() > 0.1 && wh.abs() > 0.1;
        out.push(Claim {
            claim: "μ̄ = 1.114: hybrid rotates opposite to the reference, E2 → ≈ 1.3".into(),
            paper: "opposite rotation, E2 ≈ 1.3".into(),
            ours: format!("⟨θ′⟩ reference {wr:+.3}, hybrid {wh:+.3}; E2({}) = {last:.3}", t.tau[n - 1]),
            verdict: if opposite && (1.0..1.6).contains(&last) { Verdict::Reproduced } else { Verdict::Differs },
            reason: format!(
                "depends on the initial state (coexisting attractors); this run starts at θ0 = {:.6}, θ0′ = {:.6} — see the basin map",
                t.initial.theta0, t.initial.omega0
            ),
        });
    }
    if !rep.ki.is_empty() {
        for mu in KI_STUDY.iter().map(|c| c.mu_bar) {
            let rows: Vec<(f64, f64)> = rep
                .ki
                .iter()
                .filter(|r| (r.mu_bar - mu).abs() < 1e-9)
                .filter_map(|r| Some((r.k_i, *r.e2h.as_ref().ok()?)))
                .collect();
            if rows.len() < 2 {
                continue;
            }
            let falls = rows.windows(2).filter(|w| w[1].1 < w[0].1).count();
            let total = rows.len() - 1;
            // A falling curve: more of its steps fall than rise (the band), and
            // it ends below where it starts (a comparison of two values).
            let steps = FIG19_FALLS.band.judge(falls, total);
            let lower = if rows[rows.len() - 1].1 < rows[0].1 {
                Verdict::Reproduced
            } else {
                Verdict::Differs
            };
            out.push(Claim {
                claim: format!("Fig. 19: E2h(1000) falls as Ki rises (μ̄ = {mu})"),
                paper: format!("decreasing: {}; last below first", FIG19_FALLS.paper()),
                ours: format!(
                    "{falls} of {total} steps decrease ({}, {}); E2h {:.4} → {:.4}",
                    steps.percent(),
                    steps.interval(),
                    rows[0].1,
                    rows[rows.len() - 1].1
                ),
                verdict: both(steps.verdict, lower),
                reason: String::new(),
            });
        }
        let rows: Vec<(f64, f64)> = rep
            .ki
            .iter()
            .filter(|r| (r.mu_bar - KI_CLASSIFIED.mu_bar).abs() < 1e-9)
            .filter_map(|r| Some((r.k_i, r.hybrid_classification?)))
            .map(|(k, c)| (k, if c == RegimeKind::Periodic { 1.0 } else { 0.0 }))
            .collect();
        if let Some(first) = rows.iter().find(|r| r.0 > 3.0 && r.1 == 1.0) {
            out.push(Claim {
                claim: "μ̄ = 3.0: the hybrid turns periodic near Ki ≈ 4".into(),
                paper: "Ki ≈ 4".into(),
                ours: format!("first periodic Ki above 3 on the grid: {}", first.0),
                verdict: if (3.0..=5.0).contains(&first.0) {
                    Verdict::Reproduced
                } else {
                    Verdict::Differs
                },
                reason: "classification of the hybrid at each Ki of the grid".into(),
            });
        }
        // Fig. 20's μ̄ = 1.114 series: from each of its initial states if computed,
        // else the Ki study's own (from `initial_1114`).
        let e2_of = |rows: &[KiRow]| -> Vec<f64> {
            rows.iter()
                .filter_map(|r| r.e2.as_ref().ok().copied())
                .collect()
        };
        let series: Vec<(String, Vec<f64>)> = if rep.ki_initial_states.is_empty() {
            let rows: Vec<KiRow> = rep
                .ki
                .iter()
                .filter(|r| (r.mu_bar - MU_1_114.mu_bar).abs() < 1e-9)
                .cloned()
                .collect();
            vec![(theta0_label(rep.settings.initial_1114.theta0), e2_of(&rows))]
        } else {
            rep.ki_initial_states
                .iter()
                .filter(|x| (x.mu_bar - MU_1_114.mu_bar).abs() < 1e-9)
                .map(|x| (theta0_label(x.initial.theta0), e2_of(&x.rows)))
                .collect()
        };
        let counted: Vec<(String, bool, usize)> = series
            .iter()
            .filter(|(_, v)| v.len() > 2)
            .map(|(name, v)| {
                let (monotone, distinct) = e2_levels(v);
                (name.clone(), monotone, distinct)
            })
            .collect();
        if !counted.is_empty() {
            let three: Vec<&str> = counted
                .iter()
                .filter(|(_, monotone, distinct)| !monotone && *distinct == 3)
                .map(|(name, _, _)| name.as_str())
                .collect();
            let each: Vec<String> = counted
                .iter()
                .map(|(name, monotone, distinct)| {
                    format!(
                        "{name}: {}monotone, {distinct} level(s)",
                        if *monotone { "" } else { "not " }
                    )
                })
                .collect();
            out.push(Claim {
                claim: "Fig. 20: E2(1000) is not monotone in Ki; for μ̄ = 1.114 it jumps between three levels".into(),
                paper: "not monotone; three levels at μ̄ = 1.114".into(),
                ours: format!(
                    "μ̄ = 1.114 from rest at {}; three levels {}",
                    each.join(", "),
                    if three.is_empty() {
                        "from none of these initial states".to_string()
                    } else {
                        format!("from {}", three.join(" and "))
                    }
                ),
                verdict: if three.is_empty() { Verdict::Differs } else { Verdict::Reproduced },
                reason: "levels counted by gaps between sorted E2 values above 15 % of the largest; the count depends on the initial state (coexisting attractors, see the basin map), which the paper does not give".into(),
            });
        }
    }
    // By Ki, then both periodic, both chaotic, mixed.
    let group = |r: (RegimeKind, RegimeKind)| match r {
        (RegimeKind::Periodic, RegimeKind::Periodic) => 0,
        (RegimeKind::Chaotic, RegimeKind::Chaotic) => 1,
        _ => 2,
    };
    let mut cases = CASES.to_vec();
    cases.sort_by(|a, b| {
        a.case
            .k_i
            .total_cmp(&b.case.k_i)
            .then(group(a.regimes).cmp(&group(b.regimes)))
    });
    for (mu, k_i, expect_r, expect_h) in cases
        .iter()
        .map(|c| (c.case.mu_bar, c.case.k_i, c.regimes.0, c.regimes.1))
    {
        if let Some(c) = rep.comparison(mu, k_i) {
            let ok = c.reference.classification == expect_r && c.hybrid.classification == expect_h;
            let describe = |r: &crate::study::compare::SystemReport| {
                format!(
                    "{}{} (λ1 = {:.4} ± {:.4})",
                    r.classification,
                    r.period.map_or(String::new(), |n| format!(", n = {n}")),
                    r.exponents[0],
                    r.exponents_stderr[0]
                )
            };
            out.push(Claim {
                claim: format!("μ̄ = {mu}, Ki = {k_i}: reference {expect_r}, hybrid {expect_h}"),
                paper: format!("reference {expect_r}, hybrid {expect_h}"),
                ours: format!(
                    "reference {}, hybrid {}",
                    describe(&c.reference),
                    describe(&c.hybrid)
                ),
                verdict: if ok {
                    Verdict::Reproduced
                } else {
                    Verdict::Differs
                },
                reason: format!(
                    "full comparison, τ to {}, transient {}, initial θ0 = {:.6}, θ0′ = {:.6}",
                    c.settings.t_end,
                    c.settings.transient,
                    c.settings.initial.theta0,
                    c.settings.initial.omega0
                ),
            });
        }
    }
    out
}
