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
/// the samples. The samples in memory fed to a [`TrackingAccumulator`].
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
    let mut acc = TrackingAccumulator::new(times[0], times[n - 1], n, coordinate, max_lag)?;
    loop {
        for k in 0..n {
            acc.push(times[k], command[k], response[k])?;
        }
        if let Some(indicators) = acc.finish_pass()? {
            return Ok(indicators);
        }
    }
}

/// J1–J3 accumulated sample by sample, in memory independent of the number
/// of samples: the RMS integrals and peaks on the fly, the correlations of
/// J1 as one running sum per lag over a ring of the last `2L + 1` samples.
/// The arithmetic is that of the samples in memory, term for term, so the
/// indicators are bit-identical to [`tracking_indicators`] on the same samples.
///
/// Use: [`push`](TrackingAccumulator::push) every sample of the uniform grid
/// in order, then [`finish_pass`](TrackingAccumulator::finish_pass). For a
/// length the indicators come out of that one pass. For an angle the
/// circular correlations are **screened**: with the identity
/// `cos(p − c) = cos p cos c + sin p sin c` every lag costs multiply-adds of
/// precomputed sines and cosines instead of `N` cosines, and only the lags
/// whose screened value is within `2B` of the screened maximum, and their
/// neighbours, are evaluated exactly. `B` bounds `|screened − exact|`: the
/// rounding of `p − c` (`ε max|θ|` per term), a few ulps per term from the
/// products, and the summation error of a mean of `N` terms of modulus ≤ 1
/// (`N ε`, any summation order; Higham, *Accuracy and Stability of
/// Numerical Algorithms*, 2nd ed., Eq. 4.4). The argmax and its neighbours,
/// hence J1, are therefore those of the exact evaluation at every lag. Those
/// few lags are known only once every sample is in: `finish_pass` then
/// returns `None`, and the same samples are pushed once more (a
/// deterministic integration run again), summing their exact cosines.
#[derive(Debug, Clone)]
pub struct TrackingAccumulator {
    t0: f64,
    dt: f64,
    samples: usize,
    coordinate: Coordinate,
    lags: usize,
    /// Samples pushed in this pass.
    seen: usize,
    error: RmsPeak,
    command_norm: RmsPeak,
    /// The last `2L + 1` samples, at `index mod (2L + 1)`.
    ring_command: Vec<f64>,
    ring_response: Vec<f64>,
    /// `(cos, sin)` of the ring's responses (angles).
    ring_trig: Vec<(f64, f64)>,
    /// Per lag `−L..=L`: `(Σ c p, Σ c², Σ p², −)` for a length, the four
    /// partial sums of the screen for an angle.
    sums: Vec<[f64; 4]>,
    /// `max |x|` over both signals (the screen's rounding bound).
    largest: f64,
    /// The second pass of an angle.
    exact: Option<ExactPass>,
    /// The J2 and J3 of the first pass.
    errors: Option<(f64, f64)>,
}

/// The second pass of an angle's delay search: the lags evaluated exactly
/// (indices into `−L..=L`), with their running sums of `cos(p_{i+k} − c_i)`,
/// and the screened values of every lag.
type ExactPass = (Vec<(usize, f64)>, Vec<f64>);

/// `(RMS, max |·|)` of a uniform series: `RMS² = (1/T) ∫ v² dt` by the trapezoid rule.
#[derive(Debug, Clone, Default)]
struct RmsPeak {
    previous: Option<(f64, f64)>,
    integral: f64,
    peak: f64,
}

impl RmsPeak {
    fn push(&mut self, t: f64, v: f64) {
        if let Some((t_prev, v_prev)) = self.previous {
            self.integral += 0.5 * (t - t_prev) * (v_prev * v_prev + v * v);
        }
        self.peak = self.peak.max(v.abs());
        self.previous = Some((t, v));
    }

    fn rms(&self, span: f64) -> f64 {
        (self.integral / span).sqrt()
    }
}

impl TrackingAccumulator {
    /// For `samples` samples on the uniform grid from `t0` to `t_last`, the
    /// delay searched over `|s| ≤ max_lag` and at most a quarter of the samples.
    ///
    /// # Errors
    /// [`Error::Analysis`] for fewer than 3 samples, a grid that does not
    /// increase, or a `max_lag` shorter than one sampling interval.
    pub fn new(
        t0: f64,
        t_last: f64,
        samples: usize,
        coordinate: Coordinate,
        max_lag: f64,
    ) -> Result<Self> {
        if samples < 3 {
            return Err(fail(format!(
                "expected at least 3 samples and equal lengths, got {samples} times, {samples} command and {samples} response samples"
            )));
        }
        let dt = (t_last - t0) / (samples - 1) as f64;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(fail(format!("times must increase, got step {dt}")));
        }
        let lags = ((max_lag / dt).floor() as usize).min((samples - 1) / 4);
        if !(max_lag >= dt) || lags == 0 {
            return Err(fail(format!(
                "the delay search range {max_lag} must be at least one sampling interval {dt}"
            )));
        }
        let width = 2 * lags + 1;
        Ok(TrackingAccumulator {
            t0,
            dt,
            samples,
            coordinate,
            lags,
            seen: 0,
            error: RmsPeak::default(),
            command_norm: RmsPeak::default(),
            ring_command: vec![0.0; width],
            ring_response: vec![0.0; width],
            ring_trig: vec![(0.0, 0.0); width],
            sums: vec![[0.0; 4]; width],
            largest: 0.0,
            exact: None,
            errors: None,
        })
    }

    /// The next sample `(t, command, response)` of the grid.
    ///
    /// # Errors
    /// [`Error::Analysis`] for a time off the uniform grid, a non-finite
    /// sample, or more samples than announced.
    pub fn push(&mut self, t: f64, command: f64, response: f64) -> Result<()> {
        let k = self.seen;
        if k >= self.samples {
            return Err(fail(format!(
                "more than the {} samples announced",
                self.samples
            )));
        }
        if (t - (self.t0 + k as f64 * self.dt)).abs() > 1e-6 * self.dt {
            return Err(fail(format!(
                "times must be uniform (step {}); sample {k} is at {t}",
                self.dt
            )));
        }
        if !(command.is_finite() && response.is_finite()) {
            return Err(fail(format!("non-finite sample at tau = {t}")));
        }
        self.seen += 1;
        let width = 2 * self.lags + 1;
        let slot = k % width;
        self.ring_command[slot] = command;
        self.ring_response[slot] = response;
        if self.exact.is_none() {
            let (e, c) = match self.coordinate {
                Coordinate::Angle => (angle_difference(response, command), wrap_angle(command)),
                Coordinate::Length => (response - command, command),
            };
            self.error.push(t, e);
            self.command_norm.push(t, c);
            if self.coordinate == Coordinate::Angle {
                self.ring_trig[slot] = (response.cos(), response.sin());
                self.largest = self.largest.max(command.abs()).max(response.abs());
            }
        }
        // The window's sample i = k − L, once the ring holds i − L ..= i + L.
        if k < 2 * self.lags {
            return Ok(());
        }
        let i = k - self.lags;
        let oldest = (k + 1) % width;
        let c = self.ring_command[i % width];
        let at = |lag: usize| (oldest + lag) % width;
        match (&mut self.exact, self.coordinate) {
            (Some((lags, _)), _) => {
                for (lag, sum) in lags.iter_mut() {
                    *sum += (self.ring_response[at(*lag)] - c).cos();
                }
            }
            (None, Coordinate::Length) => {
                for (lag, s) in self.sums.iter_mut().enumerate() {
                    let p = self.ring_response[at(lag)];
                    s[0] += c * p;
                    s[1] += c * c;
                    s[2] += p * p;
                }
            }
            (None, Coordinate::Angle) => {
                // Four partial sums, as the screen's rounding bound assumes.
                let (a, b) = (c.cos(), c.sin());
                let part = (i - self.lags) % 4;
                for (lag, s) in self.sums.iter_mut().enumerate() {
                    let (cp, sp) = self.ring_trig[at(lag)];
                    s[part] += a * cp + b * sp;
                }
            }
        }
        Ok(())
    }

    /// Close a pass over the samples: the indicators, or `None` when the
    /// same samples must be pushed once more (an angle's exact correlations).
    ///
    /// # Errors
    /// [`Error::Analysis`] for fewer samples than announced, or a zero
    /// command (nothing to normalise by).
    pub fn finish_pass(&mut self) -> Result<Option<TrackingIndicators>> {
        if self.seen != self.samples {
            return Err(fail(format!(
                "expected {} samples, got {}",
                self.samples, self.seen
            )));
        }
        self.seen = 0;
        let window = (self.samples - 2 * self.lags) as f64;
        if self.errors.is_none() {
            let span = self.span();
            let (error_rms, error_peak) = (self.error.rms(span), self.error.peak);
            let (command_rms, command_peak) = (self.command_norm.rms(span), self.command_norm.peak);
            if command_rms == 0.0 || command_peak == 0.0 {
                return Err(fail("the command is identically zero".into()));
            }
            self.errors = Some((
                100.0 * error_rms / command_rms,
                100.0 * error_peak / command_peak,
            ));
            if self.coordinate == Coordinate::Length {
                let values: Vec<f64> = self
                    .sums
                    .iter()
                    .map(|&[cp, cc, pp, _]| {
                        if cc == 0.0 || pp == 0.0 {
                            0.0
                        } else {
                            cp / (cc * pp).sqrt()
                        }
                    })
                    .collect();
                return Ok(Some(self.indicators(&values)));
            }
            // The screen: the lags within 2B of its maximum and each one's
            // neighbours, evaluated exactly in a second pass (the best of
            // them is known only then).
            let screened: Vec<f64> = self
                .sums
                .iter()
                .map(|acc| (acc[0] + acc[1] + acc[2] + acc[3]) / window)
                .collect();
            let bound = 4.0 * f64::EPSILON * (self.largest + window + 8.0);
            let top = screened.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v));
            let mut wanted = vec![false; screened.len()];
            for i in (0..screened.len()).filter(|&i| screened[i] >= top - 2.0 * bound) {
                for j in [i.wrapping_sub(1), i, i + 1] {
                    if j < wanted.len() {
                        wanted[j] = true;
                    }
                }
            }
            let exact = (0..wanted.len())
                .filter(|&i| wanted[i])
                .map(|i| (i, 0.0))
                .collect();
            self.exact = Some((exact, screened));
            return Ok(None);
        }
        let Some((exact, screened)) = self.exact.take() else {
            return Err(fail("no pass left to finish".into()));
        };
        let bound = 4.0 * f64::EPSILON * (self.largest + window + 8.0);
        let top = screened.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v));
        let value = |i: usize| {
            exact
                .iter()
                .find(|(lag, _)| *lag == i)
                .map_or(f64::NEG_INFINITY, |(_, sum)| sum / window)
        };
        let mut values = vec![f64::NEG_INFINITY; screened.len()];
        for i in (0..screened.len()).filter(|&i| screened[i] >= top - 2.0 * bound) {
            values[i] = value(i);
        }
        let best = best_index(&values);
        for i in [best.wrapping_sub(1), best + 1] {
            if i < values.len() && values[i] == f64::NEG_INFINITY {
                values[i] = value(i);
            }
        }
        Ok(Some(self.indicators(&values)))
    }

    fn span(&self) -> f64 {
        self.error
            .previous
            .map_or(0.0, |(t_last, _)| t_last - self.t0)
    }

    fn indicators(&self, values: &[f64]) -> TrackingIndicators {
        let (j2_rms, j3_peak) = self.errors.unwrap_or((f64::NAN, f64::NAN));
        TrackingIndicators {
            j1_delay: peak_lag(values, self.lags) * self.dt,
            j2_rms,
            j3_peak,
        }
    }
}

/// The first index of the largest value.
fn best_index(values: &[f64]) -> usize {
    values
        .iter()
        .enumerate()
        .fold(0, |b, (i, &v)| if v > values[b] { i } else { b })
}

/// The lag, in samples and with a sub-sample fraction, of the largest of the
/// correlations `values` at the lags `−L..=L` (see the module docs for the
/// interpolation).
fn peak_lag(values: &[f64], lags: usize) -> f64 {
    let best = best_index(values);
    let lag = best as isize - lags as isize;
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
            // max_lag = 157.5 Δ: the search covers the same 157 lags.
            let got = tracking_indicators(&times, &command, &response, Coordinate::Angle, 1.575)
                .unwrap()
                .j1_delay;
            let dt = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
            let expected = expected * dt;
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
