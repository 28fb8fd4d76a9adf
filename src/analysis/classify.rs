//! Periodic / chaotic classification from a stroboscopic section, and the
//! rotation number of a trajectory.
//!
//! The decision rule (see [`classify`]):
//! 1. **Periodic { n }** if the last `M` section points repeat with a period
//!    `n ≤ n_max` within a tolerance (smallest such `n`, angle-aware). A
//!    phase-locked orbit of a forced system then has all *state-space*
//!    exponents negative (the zero belongs to the time direction of the extended phase space, Section 4.2);
//!    whether the λ1 given agrees is recorded, not used to overrule the
//!    section.
//! 2. **Chaotic** if no period is found and `λ1 > k·stderr` and `λ1 > floor`.
//! 3. **Undetermined** otherwise: quasi-periodic motion, a period above
//!    `n_max`, an unconverged transient, or no (or an insignificant) λ1.

use serde::{Deserialize, Serialize};

use super::angle::periodic_distance;
use crate::error::{Error, Result};
use std::f64::consts::TAU;

/// Settings of [`detect_period`] and [`classify`]; see the field docs for the defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ClassifySettings {
    /// Largest period tried, in forcing periods. Default 32.
    pub n_max: usize,
    /// `M`: how many of the last section points must repeat. Default 64;
    /// a period `n` is only tested if at least `max(M', 2n)` comparisons are
    /// available, `M' = min(M, len − n)`, so every phase is seen twice.
    pub tail: usize,
    /// Largest distance between `x_k` and `x_{k−n}` (max-norm over the
    /// components, angles on the circle) still counted as a repeat. Default 1e-4.
    pub tolerance: f64,
    /// Components that are angles (period 2π). Default `[0]` (θ of `(θ, θ')`).
    pub angle_components: Vec<usize>,
    /// `k`: λ1 must exceed `k` standard errors to count as positive. Default 3.
    pub lambda_sigmas: f64,
    /// λ1 must also exceed this floor. Default 1e-3.
    pub lambda_floor: f64,
}

impl Default for ClassifySettings {
    fn default() -> Self {
        Self {
            n_max: 32,
            tail: 64,
            tolerance: 1e-4,
            angle_components: vec![0],
            lambda_sigmas: 3.0,
            lambda_floor: 1e-3,
        }
    }
}

/// An estimate of the top (state-space) Lyapunov exponent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LambdaEstimate {
    /// λ1.
    pub value: f64,
    /// Its standard error.
    pub stderr: f64,
}

/// The outcome: `{"regime": "periodic", "n": 3}`, `{"regime": "chaotic"}`,
/// `{"regime": "undetermined"}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "regime", rename_all = "snake_case")]
pub enum Regime {
    /// The section repeats with period `n` forcing periods.
    Periodic {
        /// The period.
        n: usize,
    },
    /// No period up to `n_max` and a significantly positive λ1.
    Chaotic,
    /// Neither.
    Undetermined,
}

impl Regime {
    /// The regime without its period.
    pub fn kind(self) -> RegimeKind {
        match self {
            Regime::Periodic { .. } => RegimeKind::Periodic,
            Regime::Chaotic => RegimeKind::Chaotic,
            Regime::Undetermined => RegimeKind::Undetermined,
        }
    }

    /// The period in forcing periods, if periodic.
    pub fn period(self) -> Option<usize> {
        match self {
            Regime::Periodic { n } => Some(n),
            _ => None,
        }
    }
}

/// What kind of orbit a system settled on, without the period: the
/// classification carried by every result from here up to the output layer.
/// Serialised (JSON, CSV, tables) as `"periodic"`, `"chaotic"`, `"undetermined"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RegimeKind {
    /// The section repeats.
    Periodic,
    /// No period found and a significantly positive λ1.
    Chaotic,
    /// Neither.
    Undetermined,
}

impl RegimeKind {
    /// The name used in JSON, CSV and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            RegimeKind::Periodic => "periodic",
            RegimeKind::Chaotic => "chaotic",
            RegimeKind::Undetermined => "undetermined",
        }
    }
}

impl std::fmt::Display for RegimeKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Result of [`detect_period`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeriodDetection {
    /// Smallest period found, if any.
    pub period: Option<usize>,
    /// `max_k |x_k − x_{k−n}|` over the tail for the period found, or the
    /// smallest such value over all `n` tried when none was found (how close
    /// the section came to repeating); `None` if no `n` could be tested.
    pub recurrence_distance: Option<f64>,
    /// The `n` attaining `recurrence_distance`.
    pub best_n: Option<usize>,
    /// Distinct points among the tail at the tolerance (greedy clustering,
    /// counted up to `tail`).
    pub distinct_points: usize,
    /// Section points given.
    pub section_points: usize,
    /// Comparisons made for the reported `n`.
    pub comparisons: usize,
}

/// Classification with the evidence it rests on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Classification {
    /// The outcome.
    #[serde(flatten)]
    pub regime: Regime,
    /// λ1 and its standard error, if given.
    pub lambda: Option<LambdaEstimate>,
    /// Whether λ1 agrees with the regime: `Some(false)` for a periodic
    /// section with a significantly positive λ1 (worth a look: transient,
    /// tolerance too loose); `None` without λ1 or when undetermined.
    pub lambda_agrees: Option<bool>,
    /// The period search.
    pub period_detection: PeriodDetection,
    /// The settings used.
    pub settings: ClassifySettings,
}

fn fail(reason: String) -> Error {
    Error::Analysis {
        analysis: "classification",
        reason,
    }
}

fn validate<P: AsRef<[f64]>>(section: &[P], settings: &ClassifySettings) -> Result<usize> {
    if section.len() < 2 {
        return Err(fail(format!(
            "need at least 2 section points, got {}",
            section.len()
        )));
    }
    let dim = section[0].as_ref().len();
    if dim == 0 {
        return Err(fail("section points have no components".into()));
    }
    for (k, p) in section.iter().enumerate() {
        let p = p.as_ref();
        if p.len() != dim {
            return Err(fail(format!(
                "section point {k} has {} components, expected {dim}",
                p.len()
            )));
        }
        if p.iter().any(|x| !x.is_finite()) {
            return Err(fail(format!("section point {k} is not finite: {p:?}")));
        }
    }
    if let Some(&c) = settings.angle_components.iter().find(|&&c| c >= dim) {
        return Err(Error::invalid(
            "angle_components",
            c,
            format!("component indices below the dimension {dim}"),
        ));
    }
    if settings.n_max == 0 || settings.tail == 0 {
        return Err(Error::invalid("n_max/tail", 0, "at least 1"));
    }
    if !(settings.tolerance.is_finite() && settings.tolerance > 0.0) {
        return Err(Error::invalid(
            "tolerance",
            settings.tolerance,
            "finite and > 0",
        ));
    }
    Ok(dim)
}

/// Max-norm distance of two section points, angle components on the circle.
pub(crate) fn distance(a: &[f64], b: &[f64], angles: &[usize]) -> f64 {
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(i, (x, y))| {
            if angles.contains(&i) {
                periodic_distance(*x, *y, TAU)
            } else {
                (x - y).abs()
            }
        })
        .fold(0.0, f64::max)
}

/// Smallest period `n ≤ n_max` with `|x_k − x_{k−n}| ≤ tolerance` for each of
/// the last `min(M, len − n)` section points `x_k` (max-norm, angle
/// components on the circle).
///
/// # Errors
/// [`Error::Analysis`] for fewer than 2 points, ragged or non-finite points;
/// [`Error::InvalidParameter`] for bad settings.
pub fn detect_period<P: AsRef<[f64]>>(
    section: &[P],
    settings: &ClassifySettings,
) -> Result<PeriodDetection> {
    validate(section, settings)?;
    let len = section.len();
    let angles = &settings.angle_components;
    let mut best: Option<(usize, f64, usize)> = None;
    let mut found = None;
    for n in 1..=settings.n_max.min(len - 1) {
        let comparisons = settings.tail.min(len - n);
        if comparisons < 2 * n {
            // Not every phase of the candidate period is seen twice.
            continue;
        }
        let worst = (len - comparisons..len)
            .map(|k| distance(section[k].as_ref(), section[k - n].as_ref(), angles))
            .fold(0.0, f64::max);
        if best.is_none_or(|(_, d, _)| worst < d) {
            best = Some((n, worst, comparisons));
        }
        if worst <= settings.tolerance {
            found = Some((n, worst, comparisons));
            break;
        }
    }
    let report = found.or(best);
    // Greedy clustering of the tail: a point joins the first representative
    // within the tolerance.
    let mut reps: Vec<&[f64]> = Vec::new();
    for p in &section[len - settings.tail.min(len)..] {
        let p = p.as_ref();
        if !reps
            .iter()
            .any(|r| distance(r, p, angles) <= settings.tolerance)
        {
            reps.push(p);
        }
    }
    Ok(PeriodDetection {
        period: found.map(|(n, _, _)| n),
        recurrence_distance: report.map(|(_, d, _)| d),
        best_n: report.map(|(n, _, _)| n),
        distinct_points: reps.len(),
        section_points: len,
        comparisons: report.map_or(0, |(_, _, c)| c),
    })
}

/// Classifies a stroboscopic section (points every forcing period, angles
/// wrapped, transient dropped) by the rule in the module docs, using the top
/// *state-space* Lyapunov exponent `lambda` if given (not the time
/// direction's exact zero).
///
/// # Errors
/// As [`detect_period`]; [`Error::Analysis`] for a non-finite λ1 or a
/// negative or non-finite standard error.
pub fn classify<P: AsRef<[f64]>>(
    section: &[P],
    lambda: Option<LambdaEstimate>,
    settings: &ClassifySettings,
) -> Result<Classification> {
    if let Some(l) = lambda {
        if !(l.value.is_finite() && l.stderr.is_finite() && l.stderr >= 0.0) {
            return Err(fail(format!(
                "lambda must be finite with a finite stderr >= 0, got {} ± {}",
                l.value, l.stderr
            )));
        }
    }
    let detection = detect_period(section, settings)?;
    let positive = lambda
        .map(|l| l.value > settings.lambda_sigmas * l.stderr && l.value > settings.lambda_floor);
    let (regime, lambda_agrees) = match (detection.period, positive) {
        (Some(n), p) => (Regime::Periodic { n }, p.map(|p| !p)),
        (None, Some(true)) => (Regime::Chaotic, Some(true)),
        (None, _) => (Regime::Undetermined, None),
    };
    Ok(Classification {
        regime,
        lambda,
        lambda_agrees,
        period_detection: detection,
        settings: settings.clone(),
    })
}

/// Mean rotation of an angle over a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rotation {
    /// `⟨θ'⟩ = (θ(τ_end) − θ(τ_start)) / (τ_end − τ_start)`, signed (rad per unit τ).
    pub mean_angular_velocity: f64,
    /// Winding number: turns per forcing period, `⟨θ'⟩ / Ω` (signed).
    pub turns_per_forcing_period: f64,
    /// Net whole turns over the run, `(θ_end − θ_start) / 2π`.
    pub net_turns: f64,
    /// `τ_start`.
    pub tau_start: f64,
    /// `τ_end`.
    pub tau_end: f64,
    /// Forcing frequency `Ω` used.
    pub omega: f64,
    /// Largest jump between consecutive samples; near 2π suggests the input
    /// was wrapped, which makes the rotation meaningless.
    pub max_sample_jump: f64,
}

/// Rotation (winding) number of a trajectory from *unwrapped* angle samples:
/// `⟨θ'⟩ = (θ(τ_end) − θ(τ_start)) / (τ_end − τ_start)`, and in turns per
/// forcing period `⟨θ'⟩·(2π/Ω)/(2π) = ⟨θ'⟩/Ω`. Positive is the direction of
/// increasing θ; a phase-locked oscillation gives ≈ 0, a period-n rotation
/// `m/n`.
///
/// # Errors
/// [`Error::Analysis`] for fewer than 2 samples, mismatched lengths,
/// non-finite values or `τ_end ≤ τ_start`; [`Error::InvalidParameter`] for
/// `Ω ≤ 0`.
pub fn rotation(tau: &[f64], theta_unwrapped: &[f64], omega: f64) -> Result<Rotation> {
    if !(omega.is_finite() && omega > 0.0) {
        return Err(Error::invalid("omega", omega, "finite and > 0"));
    }
    if tau.len() != theta_unwrapped.len() || tau.len() < 2 {
        return Err(Error::Analysis {
            analysis: "rotation",
            reason: format!(
                "need matching tau and theta with at least 2 samples, got {} and {}",
                tau.len(),
                theta_unwrapped.len()
            ),
        });
    }
    if tau.iter().chain(theta_unwrapped).any(|x| !x.is_finite()) {
        return Err(Error::Analysis {
            analysis: "rotation",
            reason: "non-finite sample".into(),
        });
    }
    let (t0, t1) = (tau[0], tau[tau.len() - 1]);
    if t1 <= t0 {
        return Err(Error::Analysis {
            analysis: "rotation",
            reason: format!("tau_end = {t1} must exceed tau_start = {t0}"),
        });
    }
    let dtheta = theta_unwrapped[theta_unwrapped.len() - 1] - theta_unwrapped[0];
    let w = dtheta / (t1 - t0);
    let max_sample_jump = theta_unwrapped
        .windows(2)
        .map(|p| (p[1] - p[0]).abs())
        .fold(0.0, f64::max);
    Ok(Rotation {
        mean_angular_velocity: w,
        turns_per_forcing_period: w / omega,
        net_turns: dtheta / TAU,
        tau_start: t0,
        tau_end: t1,
        omega,
        max_sample_jump,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::angle::wrap_angle;
    use std::f64::consts::PI;

    /// Small xorshift64* generator so the tests need no RNG crate.
    struct XorShift(u64);
    impl XorShift {
        fn next_f64(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn periodic_section(period: &[[f64; 2]], len: usize, noise: f64) -> Vec<[f64; 2]> {
        let mut rng = XorShift(7);
        (0..len)
            .map(|k| {
                let p = period[k % period.len()];
                [
                    wrap_angle(p[0] + noise * (rng.next_f64() - 0.5)),
                    p[1] + noise * (rng.next_f64() - 0.5),
                ]
            })
            .collect()
    }

    #[test]
    fn period_one() {
        let s = periodic_section(&[[0.3, -1.2]], 200, 1e-7);
        let c = classify(&s, None, &ClassifySettings::default()).unwrap();
        assert_eq!(c.regime, Regime::Periodic { n: 1 });
        assert_eq!(c.period_detection.distinct_points, 1);
        assert!(c.period_detection.recurrence_distance.unwrap() < 1e-6);
    }

    #[test]
    fn period_three_across_the_branch_cut() {
        // One point sits on ±π: angle-aware distances must see it as one point.
        let s: Vec<[f64; 2]> = (0..300)
            .map(|k| match k % 3 {
                0 => [if k % 2 == 0 { PI - 1e-7 } else { -PI + 1e-7 }, 0.5],
                1 => [1.0, -0.7],
                _ => [-2.0, 2.1],
            })
            .collect();
        let lambda = LambdaEstimate {
            value: -0.15,
            stderr: 0.01,
        };
        let c = classify(&s, Some(lambda), &ClassifySettings::default()).unwrap();
        assert_eq!(c.regime, Regime::Periodic { n: 3 });
        assert_eq!(c.period_detection.distinct_points, 3);
        assert_eq!(c.lambda_agrees, Some(true));
        let json = serde_json::to_value(&c).unwrap();
        assert_eq!(json["regime"], "periodic");
        assert_eq!(json["n"], 3);
    }

    #[test]
    fn transient_before_the_tail_is_ignored() {
        let mut s: Vec<[f64; 2]> = (0..50).map(|k| [0.01 * k as f64, 1.0]).collect();
        s.extend(periodic_section(&[[0.1, 0.2], [0.4, -0.3]], 100, 0.0));
        let d = detect_period(&s, &ClassifySettings::default()).unwrap();
        assert_eq!(d.period, Some(2));
    }

    #[test]
    fn random_cloud_is_not_periodic() {
        let mut rng = XorShift(12345);
        let s: Vec<[f64; 2]> = (0..1000)
            .map(|_| [wrap_angle(7.0 * rng.next_f64()), 4.0 * rng.next_f64() - 2.0])
            .collect();
        let settings = ClassifySettings::default();
        let without = classify(&s, None, &settings).unwrap();
        assert_eq!(without.regime, Regime::Undetermined);
        assert_eq!(without.period_detection.period, None);
        assert_eq!(without.period_detection.distinct_points, settings.tail);
        let chaotic = LambdaEstimate {
            value: 0.12,
            stderr: 0.01,
        };
        assert_eq!(
            classify(&s, Some(chaotic), &settings).unwrap().regime,
            Regime::Chaotic
        );
        // λ1 within 3 standard errors of 0: not enough.
        let weak = LambdaEstimate {
            value: 0.02,
            stderr: 0.01,
        };
        let c = classify(&s, Some(weak), &settings).unwrap();
        assert_eq!(c.regime, Regime::Undetermined);
        assert_eq!(serde_json::to_value(&c).unwrap()["regime"], "undetermined");
    }

    #[test]
    fn periodic_section_with_positive_lambda_is_flagged() {
        let s = periodic_section(&[[0.3, -1.2], [1.0, 0.0]], 200, 0.0);
        let l = LambdaEstimate {
            value: 0.5,
            stderr: 0.01,
        };
        let c = classify(&s, Some(l), &ClassifySettings::default()).unwrap();
        assert_eq!(c.regime, Regime::Periodic { n: 2 });
        assert_eq!(c.lambda_agrees, Some(false));
    }

    #[test]
    fn short_sections_and_bad_input() {
        let s = periodic_section(&[[0.3, -1.2], [1.0, 0.0]], 3, 0.0);
        // Too short to see period 2 twice; period 1 fails.
        assert_eq!(
            detect_period(&s, &ClassifySettings::default())
                .unwrap()
                .period,
            None
        );
        assert!(detect_period(&s[..1], &ClassifySettings::default()).is_err());
        let bad = [[0.0, f64::NAN], [0.0, 0.0]];
        assert!(detect_period(&bad, &ClassifySettings::default()).is_err());
        let ragged = [vec![0.0, 1.0], vec![0.0]];
        assert!(detect_period(&ragged, &ClassifySettings::default()).is_err());
    }

    #[test]
    fn rotation_of_a_linear_angle() {
        let omega = 1.0;
        for n in [1usize, 2, 3] {
            let tau: Vec<f64> = (0..=10_000).map(|k| k as f64 * 0.1).collect();
            let th: Vec<f64> = tau.iter().map(|t| t * omega / n as f64).collect();
            let r = rotation(&tau, &th, omega).unwrap();
            assert!((r.mean_angular_velocity - omega / n as f64).abs() < 1e-12);
            assert!((r.turns_per_forcing_period - 1.0 / n as f64).abs() < 1e-12);
            let back: Vec<f64> = th.iter().map(|x| -x).collect();
            let r = rotation(&tau, &back, omega).unwrap();
            assert!((r.turns_per_forcing_period + 1.0 / n as f64).abs() < 1e-12);
        }
        let omega = 2.0;
        let tau: Vec<f64> = (0..=100).map(f64::from).collect();
        let th: Vec<f64> = tau.iter().map(|t| t * omega / 3.0).collect();
        let r = rotation(&tau, &th, omega).unwrap();
        assert!((r.turns_per_forcing_period - 1.0 / 3.0).abs() < 1e-12);
        assert!(rotation(&tau, &th, 0.0).is_err());
        assert!(rotation(&tau[..1], &th[..1], 1.0).is_err());
    }

    #[test]
    fn regime_kinds_serialise_as_the_json_strings_and_read_back() {
        for (regime, name) in [
            (Regime::Periodic { n: 2 }, "periodic"),
            (Regime::Chaotic, "chaotic"),
            (Regime::Undetermined, "undetermined"),
        ] {
            let k = regime.kind();
            assert_eq!(serde_json::to_value(k).unwrap(), name);
            assert_eq!(k.to_string(), name);
            let back: RegimeKind = serde_json::from_str(&format!("\"{name}\"")).unwrap();
            assert_eq!(back, k);
        }
        assert_eq!(Regime::Periodic { n: 2 }.period(), Some(2));
        assert_eq!(Regime::Chaotic.period(), None);
        assert!(serde_json::from_str::<RegimeKind>("\"Chaotic\"").is_err());
    }
}
