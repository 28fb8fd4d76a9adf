//! Error norm and step-size control shared by all adaptive steppers.
//!
//! Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4 (error norm, initial
//! step) and Hairer & Wanner, *Solving ODEs II*, §IV.8 / Gustafsson (PI control).

use super::{StepperOptions, Tolerances};
use crate::error::IntegrationError;

/// Safety factor on the optimal step-size ratio.
pub const SAFETY: f64 = 0.9;
/// Smallest allowed ratio `h_new / h` after a step.
pub const MIN_FACTOR: f64 = 0.2;
/// Largest allowed ratio `h_new / h` after a step.
pub const MAX_FACTOR: f64 = 10.0;
/// Largest ratio right after a rejection (Hairer: no growth after a reject).
pub const MAX_FACTOR_AFTER_REJECT: f64 = 1.0;
/// Integral-gain exponent of the PI controller is `ALPHA_SCALE / (q + 1)`,
/// proportional-gain exponent `PI_BETA` (Hairer's DOPRI5 uses β = 0.04, α = 1/5 − 0.75 β).
pub const PI_BETA: f64 = 0.04;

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
        let mut magnitude = y_old[i].abs().max(y_new[i].abs());
        if let Some(&cap) = caps.get(i) {
            magnitude = magnitude.min(cap);
        }
        let e = err[i] / (tol.atol + tol.rtol * magnitude);
        sum += e * e;
    }
    (sum / len as f64).sqrt()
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
            err_prev: 1e-4,
            rejected_last: false,
        }
    }

    /// Decide on a step of size `h` whose scaled error norm is `err`.
    pub fn decide(&mut self, h: f64, err: f64) -> StepDecision {
        if err <= 1.0 {
            let err = err.max(1e-10);
            let mut factor = SAFETY * err.powf(-self.alpha) * self.err_prev.powf(self.beta);
            let max = if self.rejected_last {
                MAX_FACTOR_AFTER_REJECT
            } else {
                MAX_FACTOR
            };
            factor = factor.clamp(MIN_FACTOR, max);
            self.err_prev = err.max(1e-4);
            self.rejected_last = false;
            StepDecision {
                accept: true,
                h_next: h * factor,
            }
        } else {
            // Rejected: integral control only, never grow.
            let factor = if err.is_finite() {
                (SAFETY * err.powf(-self.alpha)).clamp(MIN_FACTOR, 1.0)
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

/// Smallest step allowed, relative to `|τ|` (a few ulps of the time variable:
/// below that `τ + h == τ` and the integration cannot progress).
pub const H_MIN_RELATIVE: f64 = 16.0 * f64::EPSILON;

/// A one-step method with an embedded error estimate, as [`adaptive_step`] drives it.
pub(crate) trait Adaptive {
    /// Current time.
    fn time(&self) -> f64;
    /// Prepare the step start (`f`, Jacobian, …), once per accepted step.
    fn prepare_step_start(&mut self) -> Result<(), IntegrationError>;
    /// Hairer's starting step for `direction`, with the right-hand side at the start
    /// (one extra evaluation, counted by the implementor).
    fn starting_step(&mut self, direction: f64, h_max: f64) -> f64;
    /// The step size to try for a proposed `h_abs`, at most `h_abs` (a method may
    /// restrict steps to a grid), and the grid level, if any.
    fn admissible_step(&self, h_abs: f64) -> (f64, Option<i64>) {
        (h_abs, None)
    }
    /// Attempt a step of signed size `h` (`level`: from [`Adaptive::admissible_step`], `None`
    /// for a step cut to land on the limit); the scaled error norm, non-finite if the
    /// attempt is.
    fn try_step(&mut self, h: f64, level: Option<i64>) -> Result<f64, IntegrationError>;
    /// Make the attempt the current step, ending exactly at `t_new`.
    fn accept_step(&mut self, t_new: f64, h: f64);
    /// Count a rejected attempt.
    fn count_rejection(&mut self);
    /// The current state (without tangent columns), for error reports.
    fn current_state(&self) -> &[f64];
    /// `NonFiniteState` at the current state.
    fn non_finite_error(&self) -> IntegrationError {
        IntegrationError::NonFiniteState {
            tau: self.time(),
            state: self.current_state().to_vec(),
        }
    }
    /// `StepSizeTooSmall` at the current state.
    fn step_too_small_error(&self, h: f64, h_min: f64) -> IntegrationError {
        IntegrationError::StepSizeTooSmall {
            tau: self.time(),
            h,
            h_min,
            state: self.current_state().to_vec(),
        }
    }
}

/// Step-size state kept between the steps of an [`Adaptive`] method.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepSizes {
    /// Magnitude of the next step to try (0 until chosen).
    pub h_abs: f64,
    /// Direction `h_abs` was chosen for (+1 or −1).
    pub direction: f64,
    controller: PiController,
    error_order: u32,
}

impl StepSizes {
    /// Fresh state for an error estimate of order `error_order`.
    pub fn new(error_order: u32) -> Self {
        StepSizes {
            h_abs: 0.0,
            direction: 1.0,
            controller: PiController::new(error_order, PI_BETA),
            error_order,
        }
    }
}

/// One accepted step of `method` towards `t_limit` (a no-op if `t_limit` is the
/// current time): PI control, rejected attempts retried smaller, the last step
/// stretched by up to 1 % to land on `t_limit` rather than leave a sliver.
///
/// # Errors
/// - [`IntegrationError::InvalidSetting`]: `t_limit` is NaN;
/// - what [`Adaptive::prepare_step_start`] and [`Adaptive::try_step`] return;
/// - [`IntegrationError::NonFiniteState`]: attempts stay non-finite down to the step floor;
/// - [`IntegrationError::StepSizeTooSmall`]: `|h| < 16 ε |τ|`.
pub(crate) fn adaptive_step<A: Adaptive>(
    method: &mut A,
    sizes: &mut StepSizes,
    options: &StepperOptions,
    t_limit: f64,
) -> Result<(), IntegrationError> {
    if t_limit.is_nan() {
        return Err(IntegrationError::InvalidSetting {
            name: "t_limit",
            value: t_limit.to_string(),
            expected: "a number",
        });
    }
    let t = method.time();
    if t_limit == t {
        return Ok(());
    }
    let direction = (t_limit - t).signum();
    method.prepare_step_start()?;
    if sizes.h_abs == 0.0 || direction != sizes.direction {
        sizes.h_abs = match options.h_init {
            Some(h) => h.min(options.h_max),
            None => method.starting_step(direction, options.h_max),
        };
        sizes.direction = direction;
        sizes.controller = PiController::new(sizes.error_order, PI_BETA);
    }
    let h_min = H_MIN_RELATIVE * t.abs() + f64::MIN_POSITIVE;
    let mut non_finite = false;
    loop {
        let remaining = (t_limit - t).abs();
        let proposed = sizes.h_abs.min(options.h_max);
        let last = 1.01 * proposed >= remaining;
        let (h_abs, level) = if last {
            (remaining, None)
        } else {
            method.admissible_step(proposed)
        };
        if !last && h_abs < h_min {
            return Err(if non_finite {
                method.non_finite_error()
            } else {
                method.step_too_small_error(direction * h_abs, h_min)
            });
        }
        let h = direction * h_abs;
        let err = method.try_step(h, level)?;
        let decision = sizes.controller.decide(h_abs, err);
        if decision.accept {
            method.accept_step(if last { t_limit } else { t + h }, h);
            sizes.h_abs = decision.h_next;
            return Ok(());
        }
        method.count_rejection();
        if err.is_finite() {
            sizes.h_abs = decision.h_next;
        } else {
            non_finite = true;
            sizes.h_abs = h_abs * MIN_FACTOR;
        }
        if last && sizes.h_abs < h_min {
            // Even the remaining sliver failed and cannot be split further.
            return Err(if non_finite {
                method.non_finite_error()
            } else {
                method.step_too_small_error(direction * sizes.h_abs, h_min)
            });
        }
    }
}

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
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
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
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / (p as f64 + 1.0))
    };
    let h = (100.0 * h0).min(h1).min(h_max);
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
