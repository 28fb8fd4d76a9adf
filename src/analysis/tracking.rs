//! Tracking indicators of real-time hybrid simulation (RTHS): how well the
//! physical piece follows the command sent to it.
//!
//! The RTHS benchmark (Silva, Gomez, Maghareh, Dyke & Spencer, *A benchmark
//! control problem for real-time hybrid simulation*, Mech. Syst. Signal Process.
//! 135 (2020) 106381, Section 5, "evaluation criteria") judges a transfer system
//! by three numbers computed from the command `x_c` (the computed piece's
//! displacement, the target) and the measured response `x_p` of the physical
//! piece:
//!
//! - **J1, tracking delay**: the time shift that maximises the cross-correlation
//!   of `x_c` and `x_p`, `J1 = argmax_s R(s)`, `R(s) = ⟨x_c(t) x_p(t + s)⟩_t`;
//!   positive when the response lags the command (`x_p(t) = x_c(t − d)` gives `J1 = d`);
//! - **J2, normalised RMS tracking error**: `J2 = 100 · RMS(x_p − x_c) / RMS(x_c)` (%);
//! - **J3, normalised peak tracking error**: `J3 = 100 · max|x_p − x_c| / max|x_c|` (%).
//!
//! Here, in the hybrid, the command is the computed piece's position (the
//! paper's θc, the Duffing model's x_c) and the response the physical piece's
//! (θp, x_p), both read through the model's [`SplitLayout`](crate::models::SplitLayout).
//!
//! **Discretisation.** The samples are the uniform grid of the L2 errors
//! (paper Eqs. 27 and 34, [`super::norms`]). The RMS values are the continuous
//! ones, `RMS(e)² = (1/T) ∫ e² dt`, by the trapezoid rule as in the L2 errors;
//! the benchmark's discrete `(1/N) Σ e_i²` differs from it only in the weights
//! of the two end samples (O(1/N)).
//!
//! J1 is the maximum of the *normalised* cross-correlation over a fixed
//! window of the command, `ρ(s) = Σ x_c(t_i) x_p(t_i + s) / √(Σ x_c² Σ x_p(t_i + s)²)`
//! (`i` over all but `L` samples at either end, `|s| ≤ L Δ`): by Cauchy–Schwarz
//! `ρ ≤ 1` with equality exactly at a pure delay, whatever the window. The
//! unnormalised mean over the overlap, the textbook `R(s)`, is biased by the
//! window's edges by `O(1/(ω² T))` (3·10⁻³ for a sine at ω = 1.3 over 40
//! periods, more than the delays of interest), which is why it is not used. J1 comes to sub-sample resolution by
//! **parabolic interpolation** of the correlation's peak: through the
//! correlations `R₋, R₀, R₊` at the best lag and its two neighbours the vertex
//! lies at `Δ (R₋ − R₊) / (2 (R₋ − 2R₀ + R₊))` from the best lag. For a sine of
//! frequency ω sampled at Δ over whole periods (`ρ = cos ω(s − d)`) the vertex is
//! `(Δ/2) cot(ωΔ/2) tan(ωδ)` for a true offset `δ` from the best lag, `|δ| ≤ Δ/2`:
//! a relative bias `≈ (ωδ)²/3 − (ωΔ)²/12`, 10⁻⁵ at the defaults (ω = 1, Δ = 0.01).
//!
//! **Angles.** For an angle coordinate the error is the smallest angular
//! distance and the normaliser uses the angle wrapped to (−π, π], as in the L2
//! errors; the correlation is the circular one, `R(s) = ⟨cos(θp(t + s) − θc(t))⟩`
//! (the correlation of the unit vectors `(cos θ, sin θ)`), so that a rotating
//! pendulum's unbounded angle does not swamp it.

use super::angle::{angle_difference, wrap_angle};
use crate::error::{Error, Result};
use crate::models::split::Coordinate;
use serde::Serialize;

/// The three RTHS tracking indicators (the benchmark's J1–J3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrackingIndicators {
    /// J1: the tracking delay (time units of the run), positive when the
    /// physical piece lags the command.
    pub j1_delay: f64,
    /// J2: the normalised RMS tracking error, in percent.
    pub j2_rms: f64,
    /// J3: the normalised peak tracking error, in percent.
    pub j3_peak: f64,
}

fn fail(reason: String) -> Error {
    Error::Analysis {
        analysis: "tracking indicators",
        reason,
    }
}

/// J1–J3 of a command `command` and a response `response` sampled at the
/// uniform `times`, with the delay searched over `|s| ≤ max_lag` (for a
/// periodically forced run, half the forcing period: the correlation of
/// periodic signals repeats with their period), and at most a quarter of
/// the samples.
///
/// # Errors
/// [`Error::Analysis`] for fewer than 3 samples, slices of different lengths,
/// a non-uniform or non-increasing grid, non-finite samples, a `max_lag`
/// shorter than one sampling interval, or a zero command (nothing to normalise by).
pub fn tracking_indicators(
    times: &[f64],
    command: &[f64],
    response: &[f64],
    coordinate: Coordinate,
    max_lag: f64,
) -> Result<TrackingIndicators> {
    let n = times.len();
    if n < 3 || command.len() != n || response.len() != n {
        return Err(fail(format!(
            "expected at least 3 samples and equal lengths, got {} times, {} command and {} response samples",
            n,
            command.len(),
            response.len()
        )));
    }
    let dt = (times[n - 1] - times[0]) / (n - 1) as f64;
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(fail(format!("times must increase, got step {dt}")));
    }
    if let Some(k) = (0..n).find(|&k| (times[k] - (times[0] + k as f64 * dt)).abs() > 1e-6 * dt) {
        return Err(fail(format!(
            "times must be uniform (step {dt}); sample {k} is at {}",
            times[k]
        )));
    }
    if let Some(k) = (0..n).find(|&k| !(command[k].is_finite() && response[k].is_finite())) {
        return Err(fail(format!("non-finite sample at tau = {}", times[k])));
    }
    let lags = ((max_lag / dt).floor() as usize).min((n - 1) / 4);
    if !(max_lag >= dt) || lags == 0 {
        return Err(fail(format!(
            "the delay search range {max_lag} must be at least one sampling interval {dt}"
        )));
    }
    let (error_rms, error_peak) = rms_and_peak(times, |k| match coordinate {
        Coordinate::Angle => angle_difference(response[k], command[k]),
        Coordinate::Length => response[k] - command[k],
    });
    let (command_rms, command_peak) = rms_and_peak(times, |k| match coordinate {
        Coordinate::Angle => wrap_angle(command[k]),
        Coordinate::Length => command[k],
    });
    if command_rms == 0.0 || command_peak == 0.0 {
        return Err(fail("the command is identically zero".into()));
    }
    Ok(TrackingIndicators {
        j1_delay: tracking_delay(command, response, coordinate, lags) * dt,
        j2_rms: 100.0 * error_rms / command_rms,
        j3_peak: 100.0 * error_peak / command_peak,
    })
}

/// `(RMS, max |·|)` of the samples `value(k)` at `times`: `RMS² = (1/T) ∫ v² dt`
/// by the trapezoid rule.
fn rms_and_peak(times: &[f64], value: impl Fn(usize) -> f64) -> (f64, f64) {
    let (mut integral, mut peak) = (0.0, 0.0_f64);
    let mut previous = value(0);
    peak = peak.max(previous.abs());
    for k in 1..times.len() {
        let v = value(k);
        integral += 0.5 * (times[k] - times[k - 1]) * (previous * previous + v * v);
        peak = peak.max(v.abs());
        previous = v;
    }
    let span = times[times.len() - 1] - times[0];
    ((integral / span).sqrt(), peak)
}

/// The lag, in samples and with a sub-sample fraction, that maximises the
/// normalised correlation over a fixed window of the command,
/// `ρ(k) = Σ_i c_i p_{i+k} / √(Σ_i c_i² Σ_i p_{i+k}²)`, `i ∈ [L, N − L)`,
/// for `|k| ≤ L = lags` (for angles the mean of `cos(p_{i+k} − c_i)`); see
/// the module docs for the interpolation.
fn tracking_delay(command: &[f64], response: &[f64], coordinate: Coordinate, lags: usize) -> f64 {
    let window = lags..command.len() - lags;
    let correlation = |k: isize| {
        let shifted = |i: usize| response[(i as isize + k) as usize];
        match coordinate {
            Coordinate::Angle => {
                let sum: f64 = window
                    .clone()
                    .map(|i| (shifted(i) - command[i]).cos())
                    .sum();
                sum / window.len() as f64
            }
            Coordinate::Length => {
                let (mut cp, mut cc, mut pp) = (0.0, 0.0, 0.0);
                for i in window.clone() {
                    let (c, p) = (command[i], shifted(i));
                    cp += c * p;
                    cc += c * c;
                    pp += p * p;
                }
                if cc == 0.0 || pp == 0.0 {
                    0.0
                } else {
                    cp / (cc * pp).sqrt()
                }
            }
        }
    };
    let lags = lags as isize;
    let values: Vec<f64> = match coordinate {
        Coordinate::Angle => screened_circular(command, response, lags, &correlation),
        Coordinate::Length => (-lags..=lags).map(correlation).collect(),
    };
    let best = values
        .iter()
        .enumerate()
        .fold(0, |b, (i, &v)| if v > values[b] { i } else { b });
    let lag = best as isize - lags;
    if best == 0 || best + 1 == values.len() {
        // The peak is on the edge of the range: no neighbour beyond it.
        return lag as f64;
    }
    let (minus, zero, plus) = (values[best - 1], values[best], values[best + 1]);
    let curvature = minus - 2.0 * zero + plus;
    if curvature < 0.0 {
        lag as f64 + 0.5 * (minus - plus) / curvature
    } else {
        lag as f64
    }
}

/// The circular correlations of [`tracking_delay`] at the lags `−L..=L`,
/// exact (`correlation(k)`, `N` cosines each) where the result depends on
/// them and `−∞` elsewhere: the lags are screened with the identity
/// `cos(p − c) = cos p cos c + sin p sin c` from `4N` precomputed sines and
/// cosines, and only the lags whose screened value is within `2B` of the
/// screened maximum, and their neighbours, are evaluated exactly. `B` bounds
/// `|screened − exact|`: the rounding of `p − c` (`ε max|θ|` per term), a few
/// ulps per term from the products, and the summation error of a mean of `N`
/// terms of modulus ≤ 1 (`N ε`, any summation order; Higham, *Accuracy and
/// Stability of Numerical Algorithms*, 2nd ed., Eq. 4.4). The argmax and its
/// neighbours, hence J1, are therefore those of the exact evaluation at every
/// lag, at `O(N L)` multiply-adds instead of `O(N L)` cosines.
fn screened_circular(
    command: &[f64],
    response: &[f64],
    lags: isize,
    correlation: &dyn Fn(isize) -> f64,
) -> Vec<f64> {
    let n = command.len();
    let window = lags as usize..n - lags as usize;
    let (cos_c, sin_c): (Vec<f64>, Vec<f64>) = command[window.clone()]
        .iter()
        .map(|c| (c.cos(), c.sin()))
        .unzip();
    let (cos_p, sin_p): (Vec<f64>, Vec<f64>) = response.iter().map(|p| (p.cos(), p.sin())).unzip();
    let len = window.len();
    let screened: Vec<f64> = (-lags..=lags)
        .map(|k| {
            let start = (window.start as isize + k) as usize;
            let (cp, sp) = (&cos_p[start..start + len], &sin_p[start..start + len]);
            // Four partial sums: the screen's rounding is bounded for any order.
            let mut acc = [0.0_f64; 4];
            for (j, ((a, b), (c, d))) in cos_c.iter().zip(&sin_c).zip(cp.iter().zip(sp)).enumerate()
            {
                acc[j % 4] += a * c + b * d;
            }
            (acc[0] + acc[1] + acc[2] + acc[3]) / len as f64
        })
        .collect();
    let largest = command
        .iter()
        .chain(response)
        .fold(0.0_f64, |m, x| m.max(x.abs()));
    let bound = 4.0 * f64::EPSILON * (largest + len as f64 + 8.0);
    let top = screened.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v));
    let mut values = vec![f64::NEG_INFINITY; screened.len()];
    let exact = |i: usize, values: &mut [f64]| {
        if values[i] == f64::NEG_INFINITY {
            values[i] = correlation(i as isize - lags);
        }
    };
    for i in (0..screened.len()).filter(|&i| screened[i] >= top - 2.0 * bound) {
        exact(i, &mut values);
    }
    let best = values
        .iter()
        .enumerate()
        .fold(0, |b, (i, &v)| if v > values[b] { i } else { b });
    for i in [best.wrapping_sub(1), best + 1] {
        if i < values.len() {
            exact(i, &mut values);
        }
    }
    values
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    fn grid(t_end: f64, dt: f64) -> Vec<f64> {
        let n = (t_end / dt).round() as usize;
        (0..=n).map(|k| t_end * k as f64 / n as f64).collect()
    }

    /// `x_c = A sin ωt`, `x_p = x_c(t − d)`: `x_p − x_c = −2A sin(ωd/2) cos(ωt − ωd/2)`,
    /// so J2 = J3 = 200 sin(ωd/2) % and J1 = d.
    #[test]
    fn a_delayed_sine_gives_its_delay_and_the_closed_form_errors() {
        let (amplitude, omega, dt) = (0.7, 1.3, 0.01);
        // Whole periods: the trapezoid rule is exact for the trigonometric means.
        let t_end = 40.0 * TAU / omega;
        let times = grid(t_end, dt);
        let step = times[1] - times[0];
        for d in [0.0, 0.0234, 0.05, 0.337, -0.0171] {
            let command: Vec<f64> = times
                .iter()
                .map(|t| amplitude * (omega * t).sin())
                .collect();
            let response: Vec<f64> = times
                .iter()
                .map(|t| amplitude * (omega * (t - d)).sin())
                .collect();
            let j =
                tracking_indicators(&times, &command, &response, Coordinate::Length, PI / omega)
                    .unwrap();
            let closed = 200.0 * (0.5 * omega * d).sin().abs();
            assert!(
                (j.j1_delay - d).abs() < 2e-6,
                "d = {d}: J1 = {}",
                j.j1_delay
            );
            assert!(
                (j.j2_rms - closed).abs() < 1e-6 * closed.max(1.0),
                "d = {d}: J2 {}",
                j.j2_rms
            );
            // Sampled maxima fall short of the true peaks by at most 1 − cos(ωΔ/2).
            let sampling = 1.0 - (0.5 * omega * step).cos();
            assert!(
                (j.j3_peak - closed).abs() <= 2.0 * sampling * closed + 1e-12,
                "d = {d}: J3 {} vs {closed}",
                j.j3_peak
            );
        }
    }

    /// A rotating angle `θc = Ωt + a sin t`, delayed: the circular correlation
    /// still finds the delay, and the error is measured modulo 2π.
    #[test]
    fn a_rotating_angle_is_tracked_modulo_two_pi() {
        let times = grid(200.0, 0.01);
        let d = 0.0377;
        let theta = |t: f64| 2.0 * t + 0.5 * t.sin();
        let command: Vec<f64> = times.iter().map(|&t| theta(t)).collect();
        let response: Vec<f64> = times.iter().map(|&t| theta(t - d) + TAU * 3.0).collect();
        let j = tracking_indicators(&times, &command, &response, Coordinate::Angle, 1.0).unwrap();
        assert!((j.j1_delay - d).abs() < 1e-4, "J1 = {}", j.j1_delay);
        // The error is ≈ −d θc′ ∈ [−2.5 d, −1.5 d], the wrapped command's RMS is about π/√3.
        assert!(
            j.j2_rms > 100.0 * 1.4 * d / PI && j.j2_rms < 100.0 * 2.6 * d / 1.5,
            "{}",
            j.j2_rms
        );
    }

    /// The screened search returns the lag of the exhaustive one (every lag
    /// evaluated by its `N` cosines) on a chaotic-looking rotating signal
    /// with near-ties far from the origin.
    #[test]
    fn the_screened_circular_search_equals_the_exhaustive_one() {
        let times = grid(300.0, 0.01);
        let theta = |t: f64| 1500.0 + 2.0 * t + 0.8 * (1.7 * t).sin() + 0.3 * (0.37 * t).cos();
        for d in [0.0, 0.013, 0.2, -0.05] {
            let command: Vec<f64> = times.iter().map(|&t| theta(t)).collect();
            let response: Vec<f64> = times.iter().map(|&t| theta(t - d)).collect();
            let lags = 157_usize;
            let window = lags..command.len() - lags;
            let exhaustive: Vec<f64> = (-(lags as isize)..=lags as isize)
                .map(|k| {
                    let sum: f64 = window
                        .clone()
                        .map(|i| (response[(i as isize + k) as usize] - command[i]).cos())
                        .sum();
                    sum / window.len() as f64
                })
                .collect();
            let best = exhaustive
                .iter()
                .enumerate()
                .fold(0, |b, (i, &v)| if v > exhaustive[b] { i } else { b });
            let (m, z, p) = (exhaustive[best - 1], exhaustive[best], exhaustive[best + 1]);
            let expected = best as f64 - lags as f64 + 0.5 * (m - p) / (m - 2.0 * z + p);
            let got = tracking_delay(&command, &response, Coordinate::Angle, lags);
            assert_eq!(
                got.to_bits(),
                expected.to_bits(),
                "d = {d}: {got} vs {expected}"
            );
        }
    }

    #[test]
    fn identical_signals_track_perfectly_and_bad_input_is_named() {
        let times = grid(10.0, 0.01);
        let x: Vec<f64> = times.iter().map(|t| t.sin()).collect();
        let j = tracking_indicators(&times, &x, &x, Coordinate::Length, 1.0).unwrap();
        // ρ(0) = 1 exactly; the parabola's neighbours differ by the edges of
        // the shifted windows, O(Δ²/T) here (1.6 periods only).
        assert!(j.j1_delay.abs() < 1e-5, "{}", j.j1_delay);
        assert_eq!((j.j2_rms, j.j3_peak), (0.0, 0.0));
        let zero = vec![0.0; times.len()];
        let e = tracking_indicators(&times, &zero, &x, Coordinate::Length, 1.0).unwrap_err();
        assert!(e.to_string().contains("identically zero"), "{e}");
        let mut uneven = times.clone();
        uneven[3] += 0.01;
        let e = tracking_indicators(&uneven, &x, &x, Coordinate::Length, 1.0).unwrap_err();
        assert!(e.to_string().contains("uniform"), "{e}");
        let e = tracking_indicators(&times, &x, &x, Coordinate::Length, 0.001).unwrap_err();
        assert!(e.to_string().contains("search range"), "{e}");
    }
}
