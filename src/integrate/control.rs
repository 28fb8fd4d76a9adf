//! Error norm and step-size control shared by all adaptive steppers.
//!
//! Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4 (error norm, initial
//! step) and Hairer & Wanner, *Solving ODEs II*, §IV.8 / Gustafsson (PI control).

use super::Tolerances;

/// Safety factor on the optimal step-size ratio `‖err‖^{−1/(q+1)}`: aiming a
/// little below the predicted optimum makes the next step likely to be
/// accepted (Hairer I §II.4: `fac` = 0.8 or 0.9).
pub const SAFETY: f64 = 0.9;
/// Smallest allowed ratio `h_new / h` after a step (`facmin`): the error model
/// is unreliable far from the step it was fitted on, so one rejection shrinks
/// by at most 5×; it is also the shrink after a non-finite attempt.
pub const MIN_FACTOR: f64 = 0.2;
/// Largest allowed ratio `h_new / h` after a step (`facmax`, Hairer I §II.4):
/// growth by more than 10× at once would leave the region where the
/// asymptotic error model holds.
pub const MAX_FACTOR: f64 = 10.0;
/// Largest ratio right after a rejection (Hairer: no growth after a reject).
pub const MAX_FACTOR_AFTER_REJECT: f64 = 1.0;
/// Integral-gain exponent of the PI controller is `1/(q + 1) − 0.75 β`,
/// proportional-gain exponent `β = PI_BETA` (Hairer's DOPRI5 uses β = 0.04, α = 1/5 − 0.75 β).
pub const PI_BETA: f64 = 0.04;
/// Floor on an accepted error norm before it is raised to `−α`: a step whose
/// error is (numerically) zero would otherwise ask for an infinite step; with
/// the floor `‖err‖^{−α}` stays finite and the clamp to [`MAX_FACTOR`] decides.
pub const ERR_FLOOR: f64 = 1e-10;
/// The previous error norm the PI controller starts from and never goes below
/// (Hairer's DOPRI5 `facold = 1e-4`): the proportional term `‖err_prev‖^β`
/// then stays ≥ 1e-4^0.04 ≈ 0.69 and cannot stall the step.
pub const ERR_PREV_FLOOR: f64 = 1e-4;
/// A step within this factor of the remaining span is stretched to land on the
/// limit, so no sliver step of a few per cent is left (Hairer's codes: 1.01).
pub const STRETCH: f64 = 1.01;
/// Smallest step allowed, relative to `|τ|` (a few ulps of the time variable:
/// below that `τ + h == τ` and the integration cannot progress). Hairer's
/// DOPRI5 has a comparable `0.1 |h| ≤ ε |τ|` test. The floor is at least
/// `f64::MIN_POSITIVE`, so that it also ends the retries at `τ = 0`.
pub const H_MIN_RELATIVE: f64 = 16.0 * f64::EPSILON;

/// The step floor `max(16 ε |τ|, MIN_POSITIVE)` at time `tau` ([`H_MIN_RELATIVE`]).
#[inline]
pub fn h_min(tau: f64) -> f64 {
    (H_MIN_RELATIVE * tau.abs()).max(f64::MIN_POSITIVE)
}

/// RMS error norm, Hairer I Eq. (4.11):
/// `‖err‖ = sqrt( (1/n) Σ (err_i / (atol + rtol · min(max(|y_i|, |ŷ_i|), cap_i)))² )`.
///
/// Only the first `len` components are used (the tangent part can be excluded).
/// `caps` bounds the magnitude a relative tolerance is taken of (components
/// beyond `caps.len()` are unbounded). Steppers cap angles at π: on a rotating
/// orbit the unwrapped angle grows without bound (|θ| ≈ 2·10⁴ by τ = 10⁴ at two
/// turns per period), and a tolerance relative to it would loosen by |θ|/π.
#[inline]
pub fn error_norm(
    err: &[f64],
    y_old: &[f64],
    y_new: &[f64],
    tol: Tolerances,
    len: usize,
    caps: &[f64],
) -> f64 {
    if len == 0 {
        return 0.0;
    }
    let mut sum = 0.0;
    for i in 0..len {
        let e = scaled_error(err, y_old, y_new, tol, caps, i);
        sum += e * e;
    }
    (sum / len as f64).sqrt()
}

/// [`error_norm`] for a state of dimension `N` known at compile time, whose
/// `caps` are the `N` of [`angle_caps`]: the first `N` components (the state)
/// with their caps, then any tangent components up to `len ≥ N` uncapped,
/// summed in the same order, so the result has the same bits.
#[inline(always)]
pub(crate) fn error_norm_sized<const N: usize>(
    err: &[f64],
    y_old: &[f64],
    y_new: &[f64],
    tol: Tolerances,
    len: usize,
    caps: &[f64],
) -> f64 {
    debug_assert!(len >= N && caps.len() == N);
    let (e, a, b, caps) = (&err[..N], &y_old[..N], &y_new[..N], &caps[..N]);
    let mut sum = 0.0;
    for i in 0..N {
        let magnitude = a[i].abs().max(b[i].abs()).min(caps[i]);
        let s = e[i] / (tol.atol + tol.rtol * magnitude);
        sum += s * s;
    }
    let (e, a, b) = (&err[N..len], &y_old[N..len], &y_new[N..len]);
    for ((ei, ai), bi) in e.iter().zip(a).zip(b) {
        let magnitude = ai.abs().max(bi.abs());
        let s = ei / (tol.atol + tol.rtol * magnitude);
        sum += s * s;
    }
    (sum / len as f64).sqrt()
}

/// Component `i` of the error in tolerance units,
/// `err_i / (atol + rtol · min(max(|y_i|, |ŷ_i|), cap_i))` (one term of [`error_norm`]).
#[inline]
fn scaled_error(
    err: &[f64],
    y_old: &[f64],
    y_new: &[f64],
    tol: Tolerances,
    caps: &[f64],
    i: usize,
) -> f64 {
    let mut magnitude = y_old[i].abs().max(y_new[i].abs());
    if let Some(&cap) = caps.get(i) {
        magnitude = magnitude.min(cap);
    }
    err[i] / (tol.atol + tol.rtol * magnitude)
}

/// The component with the largest term of [`error_norm`] and that term's
/// magnitude in tolerance units (for error reports: which component kept a
/// step from being accepted). `None` for `len == 0`.
pub fn dominant_error(
    err: &[f64],
    y_old: &[f64],
    y_new: &[f64],
    tol: Tolerances,
    len: usize,
    caps: &[f64],
) -> Option<(usize, f64)> {
    (0..len)
        .map(|i| (i, scaled_error(err, y_old, y_new, tol, caps, i).abs()))
        .fold(None, |best, (i, e)| match best {
            Some((_, b)) if !(e > b) => best,
            _ => Some((i, e)),
        })
}

/// Magnitude caps for [`error_norm`]: π for the system's angle components, unbounded otherwise.
pub fn angle_caps<S: crate::system::System>(system: &S) -> Vec<f64> {
    let mut caps = vec![f64::INFINITY; system.dim()];
    for a in system.angle_indices() {
        if a < caps.len() {
            caps[a] = std::f64::consts::PI;
        }
    }
    caps
}

/// PI step-size controller for an embedded pair whose error estimate is of order `q`
/// (local error `O(h^{q+1})`).
///
/// `h_new = h · SAFETY · ‖err‖^{-α} · ‖err_prev‖^{β}`, clamped to
/// `[MIN_FACTOR, MAX_FACTOR]`; a step is accepted when `‖err‖ ≤ 1`.
#[derive(Debug, Clone, Copy)]
pub struct PiController {
    alpha: f64,
    beta: f64,
    err_prev: f64,
    rejected_last: bool,
}

/// Decision of the controller on one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepDecision {
    /// Whether the step is accepted.
    pub accept: bool,
    /// Step size to try next.
    pub h_next: f64,
}

impl PiController {
    /// Controller for an error estimate of order `q`, with proportional gain `beta`
    /// (0 gives the classical integral controller).
    pub fn new(q: u32, beta: f64) -> Self {
        PiController {
            alpha: 1.0 / (q as f64 + 1.0) - 0.75 * beta,
            beta,
            err_prev: ERR_PREV_FLOOR,
            rejected_last: false,
        }
    }

    /// Decide on a step of size `h` whose scaled error norm is `err`.
    pub fn decide(&mut self, h: f64, err: f64) -> StepDecision {
        if err <= 1.0 {
            let err = err.max(ERR_FLOOR);
            let mut factor = SAFETY * err.powf(-self.alpha) * self.err_prev.powf(self.beta);
            let max = if self.rejected_last {
                MAX_FACTOR_AFTER_REJECT
            } else {
                MAX_FACTOR
            };
            factor = factor.clamp(MIN_FACTOR, max);
            self.err_prev = err.max(ERR_PREV_FLOOR);
            self.rejected_last = false;
            StepDecision {
                accept: true,
                h_next: h * factor,
            }
        } else {
            // Rejected: integral control only, never grow.
            let factor = if err.is_finite() {
                (SAFETY * err.powf(-self.alpha)).clamp(MIN_FACTOR, MAX_FACTOR_AFTER_REJECT)
            } else {
                MIN_FACTOR
            };
            self.rejected_last = true;
            StepDecision {
                accept: false,
                h_next: h * factor,
            }
        }
    }
}

/// Norms `‖y0‖`, `‖f0‖` (tolerance units) below which the starting-step
/// estimate `0.01 ‖y0‖/‖f0‖` is meaningless (Hairer I §II.4, step (b)).
const START_NEGLIGIBLE: f64 = 1e-5;
/// The first trial step when `‖y0‖` or `‖f0‖` is negligible, and the smallest
/// second guess when the solution is flat (Hairer I §II.4, steps (b), (e)).
const START_FALLBACK: f64 = 1e-6;
/// The fraction of the tolerance the first explicit Euler step may change
/// `y` by: `h0 = 0.01 ‖y0‖/‖f0‖` and `h1^{p+1} max(‖f0‖, ‖f'‖) = 0.01`
/// (Hairer I §II.4, steps (b), (e)).
const START_FRACTION: f64 = 0.01;
/// `max(‖f0‖, ‖f'‖)` at or below which the solution counts as flat and the
/// second guess is `max(START_FALLBACK, h0 · 1e-3)` (Hairer I §II.4, step (e)).
const START_FLAT: f64 = 1e-15;
/// Factor by which the second guess may shrink `h0` when the solution is flat
/// (Hairer I §II.4, step (e)).
const START_FLAT_SHRINK: f64 = 1e-3;
/// The starting step is at most this multiple of the first guess `h0`
/// (Hairer I §II.4, step (f)).
const START_GROWTH: f64 = 100.0;

/// Initial step size, Hairer I §II.4 ("Starting step size"), for a method of order `p`.
///
/// `f0 = f(t0, y0)`; `eval(t, y, out)` evaluates the right-hand side once more
/// (the caller counts it). Returns a positive step (the caller applies the direction).
// The arguments are the algorithm's inputs as Hairer states them; a struct would only rename them.
#[allow(clippy::too_many_arguments)]
pub fn initial_step(
    t0: f64,
    y0: &[f64],
    f0: &[f64],
    direction: f64,
    p: u32,
    tol: Tolerances,
    h_max: f64,
    mut eval: impl FnMut(f64, &[f64], &mut [f64]),
) -> f64 {
    let n = y0.len();
    let scale = |i: usize| tol.atol + tol.rtol * y0[i].abs();
    // A very stiff system (an actuator pole at −1e80, say) has |f| so large
    // that the sum of squares overflows, and `(0.01 / ∞)^(1/(p+1))` would
    // return h = 0; then the sum is redone scaled by the largest entry. (Only
    // then: the plain sum keeps every ordinary run bit-identical.)
    let rms = |v: &[f64]| -> f64 {
        let scaled = |i: usize, x: f64, by: f64| x / scale(i) / by;
        let sum_of_squares = |by: f64| -> f64 {
            v.iter()
                .enumerate()
                .map(|(i, &x)| scaled(i, x, by).powi(2))
                .sum()
        };
        let plain = sum_of_squares(1.0);
        if plain.is_finite() {
            return (plain / n as f64).sqrt();
        }
        let big = v
            .iter()
            .enumerate()
            .map(|(i, &x)| scaled(i, x, 1.0).abs())
            .fold(0.0, f64::max);
        if big == 0.0 || !big.is_finite() {
            return big;
        }
        big * (sum_of_squares(big) / n as f64).sqrt()
    };
    let d0 = rms(y0);
    let d1 = rms(f0);
    let h0 = if d0 < START_NEGLIGIBLE || d1 < START_NEGLIGIBLE {
        START_FALLBACK
    } else {
        START_FRACTION * d0 / d1
    };
    let h0 = h0.min(h_max);
    let y1: Vec<f64> = y0
        .iter()
        .zip(f0)
        .map(|(y, f)| y + direction * h0 * f)
        .collect();
    let mut f1 = vec![0.0; n];
    eval(t0 + direction * h0, &y1, &mut f1);
    let diff: Vec<f64> = f1.iter().zip(f0).map(|(a, b)| a - b).collect();
    let d2 = rms(&diff) / h0;
    let h1 = if d1.max(d2) <= START_FLAT {
        (h0 * START_FLAT_SHRINK).max(START_FALLBACK)
    } else {
        (START_FRACTION / d1.max(d2)).powf(1.0 / (p as f64 + 1.0))
    };
    let h = (START_GROWTH * h0).min(h1).min(h_max);
    // An infinite d2 (an overflowing rhs) still leaves h0 as a usable guess.
    if h > 0.0 {
        h
    } else {
        h0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sized_norm_matches<const N: usize>(k: usize, tangent_in_norm: bool) {
        let m = N * (1 + k);
        let v = |s: f64| -> Vec<f64> {
            (0..m)
                .map(|i| s * ((i * 7 + 3) % 11) as f64 - 2.0)
                .collect()
        };
        let (err, old, new) = (v(1e-8), v(0.7), v(-1.3));
        let mut caps = vec![f64::INFINITY; N];
        caps[0] = std::f64::consts::PI;
        let tol = Tolerances {
            rtol: 1e-6,
            atol: 1e-9,
        };
        let len = if tangent_in_norm { m } else { N };
        let runtime = error_norm(&err, &old, &new, tol, len, &caps);
        let sized = error_norm_sized::<N>(&err, &old, &new, tol, len, &caps);
        assert_eq!(
            sized.to_bits(),
            runtime.to_bits(),
            "N = {N}, k = {k}, len = {len}"
        );
    }

    #[test]
    fn sized_error_norm_gives_the_runtime_bits() {
        for k in [0, 1, 3] {
            for tangent in [true, false] {
                sized_norm_matches::<1>(k, tangent);
                sized_norm_matches::<5>(k, tangent);
                sized_norm_matches::<11>(k, tangent);
                sized_norm_matches::<16>(k, tangent);
            }
        }
    }

    #[test]
    fn initial_step_is_positive_when_the_rhs_sum_of_squares_overflows() {
        // y' = −1e80 (y − 1e80): |f| ≈ 1e160 at y = 0, so Σ (f/atol)² overflows.
        let tol = Tolerances {
            rtol: 1e-7,
            atol: 1e-7,
        };
        let lambda = -1e80;
        let rhs = |_: f64, y: &[f64], out: &mut [f64]| out[0] = lambda * (y[0] - 1e80);
        let mut f0 = [0.0];
        rhs(0.0, &[0.0], &mut f0);
        let h = initial_step(0.0, &[0.0], &f0, 1.0, 5, tol, 1.0, rhs);
        assert!(h > 0.0 && h.is_finite(), "{h}");
        // Unchanged for an ordinary problem: for y' = 1 from 0, d0 = 0 gives
        // h0 = 1e-6 and d2 = 0, so h = min(100 h0, (0.01 / d1)^(1/6)) = 1e-4.
        let h = initial_step(0.0, &[0.0], &[1.0], 1.0, 5, tol, 1.0, |_, _, o| o[0] = 1.0);
        assert!((h - 1e-4).abs() < 1e-18, "{h}");
    }

    #[test]
    fn error_norm_is_rms_in_tolerance_units() {
        let tol = Tolerances {
            rtol: 0.0 + 1e-3,
            atol: 1e-3,
        };
        // y = 0: scale = atol; err = atol in every component -> norm 1.
        let e = error_norm(&[1e-3, 1e-3], &[0.0, 0.0], &[0.0, 0.0], tol, 2, &[]);
        assert!((e - 1.0).abs() < 1e-12);
    }

    #[test]
    fn capped_components_use_the_cap_as_their_magnitude() {
        let tol = Tolerances {
            rtol: 1e-3,
            atol: 1e-9,
        };
        // |y| = 1e4 but capped at π: the scale is atol + rtol·π, not rtol·1e4.
        let e = error_norm(
            &[1e-3 * std::f64::consts::PI],
            &[1e4],
            &[1e4],
            tol,
            1,
            &[std::f64::consts::PI],
        );
        assert!((e - 1.0).abs() < 1e-5, "{e}");
        let uncapped = error_norm(&[1e-3 * std::f64::consts::PI], &[1e4], &[1e4], tol, 1, &[]);
        assert!(uncapped < 1e-3);
    }

    #[test]
    fn controller_rejects_large_errors_and_shrinks() {
        let mut c = PiController::new(4, PI_BETA);
        let d = c.decide(0.1, 4.0);
        assert!(!d.accept && d.h_next < 0.1 && d.h_next >= 0.1 * MIN_FACTOR);
        // No growth right after a rejection.
        let d = c.decide(d.h_next, 1e-6);
        assert!(d.accept);
    }

    #[test]
    fn controller_grows_small_errors_within_bounds() {
        let mut c = PiController::new(4, 0.0);
        let d = c.decide(0.1, 1e-12);
        assert!(d.accept && (d.h_next - 0.1 * MAX_FACTOR).abs() < 1e-12);
    }
}
