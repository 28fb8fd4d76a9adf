//! Drivers over a [`Stepper`]: integrate to a time, sample at given times.
//!
//! The driver owns the loop and the step budget; the stepper only knows how
//! to take one step and interpolate within it. Samples come from the
//! stepper's dense output, so requested times never constrain the step size
//! (SciPy's `solve_ivp(t_eval=…)` works the same way).

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

use super::{StepStats, Stepper};
use crate::error::IntegrationError;

/// Samples of a trajectory at requested times.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Sample times.
    pub t: Vec<f64>,
    /// States, row per sample, flattened (`dim` values each).
    pub y: Vec<f64>,
    /// State dimension.
    pub dim: usize,
    /// Work done by the call that produced the samples.
    pub stats: StepStats,
}

impl Trajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// State of sample `i` (`dim` values).
    ///
    /// # Panics
    /// If `i >= len()`.
    pub fn sample(&self, i: usize) -> &[f64] {
        &self.y[i * self.dim..(i + 1) * self.dim]
    }

    /// Component `j` of every sample, in time order.
    pub fn component(&self, j: usize) -> impl Iterator<Item = f64> + '_ {
        self.y.iter().skip(j).step_by(self.dim.max(1)).copied()
    }

    /// `(t_i, y_i)` pairs in time order.
    pub fn iter(&self) -> impl Iterator<Item = (f64, &[f64])> + '_ {
        self.t
            .iter()
            .copied()
            .zip(self.y.chunks_exact(self.dim.max(1)))
    }
}

/// Steps (accepted + rejected) recorded in `s`.
fn steps(s: &StepStats) -> u64 {
    s.accepted + s.rejected
}

/// Work done between two snapshots of a stepper's counters.
pub(crate) fn stats_since(now: StepStats, start: StepStats) -> StepStats {
    StepStats {
        accepted: now.accepted - start.accepted,
        rejected: now.rejected - start.rejected,
        rhs_evals: now.rhs_evals - start.rhs_evals,
        jacobian_evals: now.jacobian_evals - start.jacobian_evals,
        factorizations: now.factorizations - start.factorizations,
        linear_solves: now.linear_solves - start.linear_solves,
        matrix_functions: now.matrix_functions - start.matrix_functions,
    }
}

/// Steps (accepted + rejected) a run may take per unit of τ, on average over
/// its span: the paper's hybrid takes ≈ 36 per unit with Rodas5P and ≈ 900
/// with DP5, a Padé-10 delay or the RTHS benchmark actuator a few thousand;
/// a run that needs more than 10⁵ is resolving a time scale below 10⁻⁵ (a
/// forcing `Ω` near 10⁶, a diverging hybrid) and is stopped with
/// [`IntegrationError::TooManySteps`] or, early, [`IntegrationError::PaceBeyondBudget`].
pub const STEPS_PER_UNIT_TIME: f64 = 1e5;

/// The least budget of any driver call (for short spans, whose start-up
/// transient is a large share of the work).
pub const MIN_STEP_BUDGET: u64 = 1_000_000;

/// The largest velocity component ([`crate::System::velocity_indices`]) a run
/// may reach, `|θ′| ≤ 10⁶` in non-dimensional units (the range of the
/// parameters and initial states): a rotation at 10⁶ needs more than the
/// [`STEPS_PER_UNIT_TIME`] budget to resolve its turns (≈ 10 steps per turn
/// at the least, 1.6·10⁶ per unit of τ), so the bound stops only runs the
/// budget would stop later, with [`IntegrationError::VelocityBeyondBound`].
/// Positions are not bounded: rotating orbits are legitimate.
pub const VELOCITY_BOUND: f64 = 1e6;

/// The fewest steps a run may take per period of its forcing: the Nyquist
/// rate, below which the steps cannot represent the forcing at all (they
/// alias it). Runs that resolve it take far more (≈ 50–100 per period for
/// the order-5 methods at the paper's tolerance), so a span refused at this
/// rate would have spent its budget anyway, after hours instead of at once.
pub const MIN_STEPS_PER_FORCING_PERIOD: f64 = 2.0;

/// The step budget of a call spanning `span` units of τ:
/// `min(max_steps, max(MIN_STEP_BUDGET, STEPS_PER_UNIT_TIME · |span|))`.
pub fn step_budget(max_steps: u64, span: f64) -> u64 {
    let scaled = (STEPS_PER_UNIT_TIME * span.abs()).ceil();
    let scaled = if scaled.is_finite() && scaled < u64::MAX as f64 {
        scaled as u64
    } else {
        u64::MAX
    };
    max_steps.min(MIN_STEP_BUDGET.max(scaled))
}

/// Stop a run whose velocity component passes [`VELOCITY_BOUND`].
///
/// # Errors
/// [`IntegrationError::VelocityBeyondBound`].
pub(crate) fn check_velocity(
    velocities: &[usize],
    state: &[f64],
    tau: f64,
    steps: u64,
) -> Result<(), IntegrationError> {
    for &i in velocities {
        let v = state.get(i).copied().unwrap_or(0.0);
        if v.is_finite() && v.abs() > VELOCITY_BOUND {
            return Err(IntegrationError::VelocityBeyondBound {
                tau,
                component: i,
                value: v,
                bound: VELOCITY_BOUND,
                steps,
            });
        }
    }
    Ok(())
}

/// Step budget of one driver call, counted from the stepper's state at the start.
pub(crate) struct Budget {
    start: u64,
    max_steps: u64,
    t_start: f64,
    velocities: Vec<usize>,
}

impl Budget {
    /// The budget of a call that is to reach `target`.
    ///
    /// # Errors
    /// [`IntegrationError::BeyondStabilityBudget`] (see [`ensure_reachable`]).
    pub(crate) fn new(stepper: &dyn Stepper, target: f64) -> Result<Self, IntegrationError> {
        ensure_reachable(stepper, target)?;
        Ok(Budget {
            start: steps(&stepper.stats()),
            max_steps: step_budget(stepper.max_steps(), target - stepper.t()),
            t_start: stepper.t(),
            velocities: stepper.velocity_indices().to_vec(),
        })
    }

    /// # Errors
    /// [`IntegrationError::TooManySteps`] once the budget is spent;
    /// [`IntegrationError::PaceBeyondBudget`] (see [`check_pace`]);
    /// [`IntegrationError::VelocityBeyondBound`] (see [`VELOCITY_BOUND`]).
    pub(crate) fn check(&self, stepper: &dyn Stepper, target: f64) -> Result<(), IntegrationError> {
        let taken = steps(&stepper.stats()) - self.start;
        check_velocity(&self.velocities, stepper.state(), stepper.t(), taken)?;
        check_pace(taken, self.max_steps, self.t_start, stepper.t(), target)?;
        if taken >= self.max_steps {
            return Err(IntegrationError::TooManySteps {
                tau: stepper.t(),
                target,
                max_steps: self.max_steps,
                state: stepper.state().to_vec(),
            });
        }
        Ok(())
    }
}

/// Steps after which [`check_pace`] extrapolates: 0.1 % of the budget, and at
/// least this many (so that a start-up transient does not count as the pace).
/// At the default budget of 10⁸ that is 10⁵ steps; the paper's hybrid takes
/// ≈ 36 per unit of τ with Rodas5P and ≈ 900 with DP5.
const PACE_MIN_STEPS: u64 = 10_000;

/// How many budgets a projected run may need before it is stopped early.
const PACE_LIMIT: f64 = 10.0;

/// Stop a run early whose pace so far, extrapolated linearly in τ, needs more
/// than [`PACE_LIMIT`] times its budget: such a run would end in
/// [`IntegrationError::TooManySteps`] anyway, after minutes instead of seconds
/// (a forcing frequency of 10⁶ over τ = 10⁴, say). Checked once at least 0.1 %
/// of the budget and [`PACE_MIN_STEPS`] steps are spent. A run stopped by it
/// could only have finished by covering more than ten times as much τ per
/// step for the rest of the way.
///
/// # Errors
/// [`IntegrationError::PaceBeyondBudget`].
pub(crate) fn check_pace(
    taken: u64,
    max_steps: u64,
    t_start: f64,
    t_now: f64,
    target: f64,
) -> Result<(), IntegrationError> {
    if taken < PACE_MIN_STEPS.max(max_steps / 1000) {
        return Ok(());
    }
    let done = (t_now - t_start).abs();
    let projected = taken as f64 * (target - t_start).abs() / done;
    if projected > PACE_LIMIT * max_steps as f64 {
        return Err(IntegrationError::PaceBeyondBudget {
            tau: t_now,
            target,
            taken,
            projected,
            max_steps,
        });
    }
    Ok(())
}

/// Refuse a span that the stepper's stability bound alone puts beyond its budget:
/// `|target − t| / stable_step_bound > max_steps`. DP5 on the hybrid with a
/// near-massless actuator would otherwise step for hours before failing.
///
/// Likewise a forcing whose period needs more steps than the budget
/// ([`MIN_STEPS_PER_FORCING_PERIOD`] per period): a forcing frequency of
/// 10⁶ over τ = 10⁴ would otherwise step for hours before its pace stops it.
///
/// # Errors
/// [`IntegrationError::BeyondStabilityBudget`], [`IntegrationError::ForcingBeyondBudget`].
pub fn ensure_reachable(stepper: &dyn Stepper, target: f64) -> Result<(), IntegrationError> {
    if let Some(period) = stepper.forcing_period().filter(|p| *p > 0.0) {
        let span = (target - stepper.t()).abs();
        let steps_needed = span / period * MIN_STEPS_PER_FORCING_PERIOD;
        let max_steps = step_budget(stepper.max_steps(), target - stepper.t());
        if steps_needed > max_steps as f64 {
            return Err(IntegrationError::ForcingBeyondBudget {
                tau: stepper.t(),
                target,
                period,
                steps_needed,
                max_steps,
            });
        }
    }
    let Some(step_bound) = stepper.stable_step_bound() else {
        return Ok(());
    };
    let steps_needed = (target - stepper.t()).abs() / step_bound;
    let max_steps = step_budget(stepper.max_steps(), target - stepper.t());
    if steps_needed > max_steps as f64 {
        return Err(IntegrationError::BeyondStabilityBudget {
            tau: stepper.t(),
            target,
            steps_needed,
            max_steps,
            step_bound,
        });
    }
    Ok(())
}

fn check_finite(name: &'static str, v: f64) -> Result<(), IntegrationError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(IntegrationError::InvalidSetting {
            name,
            value: v.to_string(),
            expected: "a finite number",
        })
    }
}

/// Advance `stepper` to exactly `t_end` (forward or backward).
///
/// # Errors
/// [`IntegrationError::TooManySteps`] if more than `stepper.max_steps()` steps
/// (accepted + rejected) are needed; any error of [`Stepper::step`];
/// [`IntegrationError::InvalidSetting`] for a non-finite `t_end`.
pub fn integrate_to(stepper: &mut dyn Stepper, t_end: f64) -> Result<(), IntegrationError> {
    check_finite("t_end", t_end)?;
    let budget = Budget::new(stepper, t_end)?;
    while stepper.t() != t_end {
        budget.check(stepper, t_end)?;
        stepper.step(t_end)?;
    }
    Ok(())
}

/// Sample the state at the monotone `times` (all on the same side of
/// `stepper.t()`, in the direction of integration), by dense output.
///
/// The stepper steps freely towards the last time, which it reaches exactly.
/// A requested time equal to a step endpoint returns the endpoint state
/// itself, not the interpolant. Equal consecutive times are allowed.
///
/// # Errors
/// [`IntegrationError::InvalidSetting`] if `times` are not finite, not
/// monotone, or start behind `stepper.t()`; [`IntegrationError::TooManySteps`]
/// and any error of [`Stepper::step`].
pub fn sample_at(stepper: &mut dyn Stepper, times: &[f64]) -> Result<Trajectory, IntegrationError> {
    Ok(sample_at_interruptible(stepper, times, None)?.unwrap_or_default())
}

/// [`sample_at`] that checks `interrupt` before every step and returns
/// `Ok(None)` once it is set (the stepper is left where it stopped).
///
/// # Errors
/// As [`sample_at`].
pub fn sample_at_interruptible(
    stepper: &mut dyn Stepper,
    times: &[f64],
    interrupt: Option<&AtomicBool>,
) -> Result<Option<Trajectory>, IntegrationError> {
    sample_at_observed(stepper, times, interrupt, &mut |_, _| {
        ControlFlow::Continue(())
    })
}

/// [`sample_at_interruptible`] that shows each sample `(t, y)` to `observe`
/// as soon as it is taken; [`ControlFlow::Break`] ends the run there, and the
/// trajectory returned holds the samples up to and including that one.
///
/// The steps taken do not depend on the observer (the stepper still steps
/// towards the last time), so every sample before a stop is bit-identical to
/// the same sample of an uninterrupted run.
///
/// # Errors
/// As [`sample_at`].
pub fn sample_at_observed(
    stepper: &mut dyn Stepper,
    times: &[f64],
    interrupt: Option<&AtomicBool>,
    observe: &mut dyn FnMut(f64, &[f64]) -> ControlFlow<()>,
) -> Result<Option<Trajectory>, IntegrationError> {
    let n = stepper.dim();
    let start_stats = stepper.stats();
    let t0 = stepper.t();
    let mut out = Trajectory {
        t: Vec::with_capacity(times.len()),
        y: Vec::with_capacity(times.len() * n),
        dim: n,
        stats: StepStats::default(),
    };
    let Some(&t_last) = times.last() else {
        return Ok(Some(out));
    };
    let direction = (t_last - t0).signum();
    let mut previous = t0;
    for &tr in times {
        check_finite("times", tr)?;
        let behind = if t_last == t0 {
            tr != t0
        } else {
            (tr - previous) * direction < 0.0
        };
        if behind {
            return Err(IntegrationError::InvalidSetting {
                name: "times",
                value: format!("{tr} after {previous} (integration from {t0} to {t_last})"),
                expected: "times monotone in the direction of integration, starting at or after the current time",
            });
        }
        previous = tr;
    }
    let budget = Budget::new(stepper, t_last)?;
    let mut y = vec![0.0; n];
    for &tr in times {
        while (tr - stepper.t()) * direction > 0.0 {
            if interrupt.is_some_and(|f| f.load(Ordering::Relaxed)) {
                return Ok(None);
            }
            budget.check(stepper, t_last)?;
            stepper.step(t_last)?;
        }
        out.t.push(tr);
        let sample = if tr == stepper.t() {
            stepper.state()
        } else {
            stepper.interpolate(tr, &mut y);
            &y
        };
        out.y.extend_from_slice(sample);
        if observe(tr, sample).is_break() {
            break;
        }
    }
    out.stats = stats_since(stepper.stats(), start_stats);
    Ok(Some(out))
}

/// Uniform grid `t0 + i·dt` (towards `t_end`, forward or backward) for
/// `i = 0, 1, …` while not past `t_end`.
///
/// Each time is computed as `t0 ± i·dt`, not accumulated. When `t_end − t0`
/// is a whole number of steps (to `1e-9·dt`), the last time is `t_end` exactly.
///
/// # Errors
/// [`IntegrationError::InvalidSetting`] if `dt` is not positive and finite, the
/// ends are not finite, or the grid would exceed 10⁹ points.
pub fn uniform_times(t0: f64, t_end: f64, dt: f64) -> Result<Vec<f64>, IntegrationError> {
    check_finite("t0", t0)?;
    check_finite("t_end", t_end)?;
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(IntegrationError::InvalidSetting {
            name: "dt",
            value: dt.to_string(),
            expected: "a positive finite number",
        });
    }
    let span = t_end - t0;
    let intervals = span.abs() / dt;
    if intervals > 1e9 {
        return Err(IntegrationError::InvalidSetting {
            name: "dt",
            value: dt.to_string(),
            expected: "at most 1e9 grid points",
        });
    }
    let count = (intervals + 1e-9).floor() as usize;
    let direction = span.signum();
    let mut times: Vec<f64> = (0..=count)
        .map(|i| t0 + direction * (i as f64 * dt))
        .collect();
    if let Some(last) = times.last_mut() {
        if (*last - t_end).abs() <= 1e-9 * dt {
            *last = t_end;
        }
    }
    Ok(times)
}

/// Stroboscopic times `τ_k = t0 + 2πk/Ω`, `k = 0, …, periods` (the paper's
/// Poincaré section, paper Section 4.2).
///
/// # Errors
/// [`IntegrationError::InvalidSetting`] if `omega` is not positive and finite
/// or `t0` is not finite.
pub fn stroboscopic_times(
    t0: f64,
    omega: f64,
    periods: usize,
) -> Result<Vec<f64>, IntegrationError> {
    check_finite("t0", t0)?;
    if !(omega > 0.0 && omega.is_finite()) {
        return Err(IntegrationError::InvalidSetting {
            name: "omega",
            value: omega.to_string(),
            expected: "a positive finite number",
        });
    }
    Ok((0..=periods)
        .map(|k| t0 + std::f64::consts::TAU * k as f64 / omega)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::explicit_rk::Dopri5;
    use crate::integrate::test_problems::{options, Cosine, Oscillator};
    use crate::integrate::StepperOptions;
    use crate::system::System;

    #[test]
    fn integrate_to_lands_exactly_forward_and_backward() {
        let mut s = Dopri5::new(Oscillator, 0.0, &[0.0, 1.0], &[], options(1e-9)).unwrap();
        integrate_to(&mut s, 10.0).unwrap();
        assert_eq!(s.t(), 10.0);
        assert!((s.state()[0] - 10f64.sin()).abs() < 1e-8);
        integrate_to(&mut s, -3.0).unwrap();
        assert_eq!(s.t(), -3.0);
        assert!((s.state()[0] - (-3f64).sin()).abs() < 1e-8);
        // Already there: nothing to do.
        let before = s.stats();
        integrate_to(&mut s, -3.0).unwrap();
        assert_eq!(before, s.stats());
    }

    #[test]
    fn the_step_budget_grows_with_the_span_between_its_floor_and_its_cap() {
        assert_eq!(step_budget(100_000_000, 0.5), MIN_STEP_BUDGET);
        assert_eq!(step_budget(100_000_000, -100.0), 10_000_000);
        assert_eq!(step_budget(100_000_000, 1e4), 100_000_000);
        assert_eq!(step_budget(10, 1e4), 10);
        assert_eq!(step_budget(u64::MAX, f64::INFINITY), u64::MAX);
    }

    /// `θ′ = a` (a uniform rotation) from 0: the velocity bound stops the
    /// run only when `|a|` is past it, and never bounds the position.
    struct Spin(f64);

    impl System for Spin {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[1];
            d[1] = self.0;
        }
        fn jacobian(&self, _t: f64, _y: &[f64], j: &mut [f64]) {
            j.copy_from_slice(&[0.0, 1.0, 0.0, 0.0]);
        }
        fn velocity_indices(&self) -> Vec<usize> {
            vec![1]
        }
    }

    #[test]
    fn the_velocity_bound_stops_a_runaway_and_leaves_positions_free() {
        // Accelerating at 1e6: |θ′| passes 1e6 just after τ = 1.
        let mut s = Dopri5::new(Spin(1e6), 0.0, &[0.0, 0.0], &[], options(1e-9)).unwrap();
        match integrate_to(&mut s, 10.0) {
            Err(IntegrationError::VelocityBeyondBound {
                tau,
                component,
                value,
                bound,
                steps,
            }) => {
                assert_eq!((component, bound), (1, VELOCITY_BOUND));
                assert!(value > VELOCITY_BOUND && (value - 1e6 * tau).abs() < 1e-3 * value);
                assert!(tau > 1.0 && tau < 1.5, "{tau}");
                assert_eq!(steps, s.stats().accepted + s.stats().rejected);
            }
            other => panic!("expected VelocityBeyondBound, got {other:?}"),
        }
        // A rotation at θ′ = 1e5 to τ = 100: θ = 1e7 rad, no bound on it.
        let mut s = Dopri5::new(Spin(0.0), 0.0, &[0.0, 1e5], &[], options(1e-9)).unwrap();
        integrate_to(&mut s, 100.0).unwrap();
        assert!((s.state()[0] - 1e7).abs() < 1e-3, "{}", s.state()[0]);
    }

    #[test]
    fn integrate_to_enforces_the_step_budget() {
        let opts = StepperOptions {
            max_steps: 10,
            ..options(1e-9)
        };
        let mut s = Dopri5::new(Oscillator, 0.0, &[0.0, 1.0], &[], opts).unwrap();
        match integrate_to(&mut s, 100.0) {
            Err(IntegrationError::TooManySteps {
                max_steps, target, ..
            }) => {
                assert_eq!((max_steps, target), (10, 100.0));
                assert_eq!(s.stats().accepted + s.stats().rejected, 10);
            }
            other => panic!("expected TooManySteps, got {other:?}"),
        }
    }

    /// `y' = cos(ω t)`: the step follows the forcing period, so the work grows like ω.
    struct FastForcing(f64);

    impl System for FastForcing {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, t: f64, _: &[f64], f: &mut [f64]) {
            f[0] = (self.0 * t).cos();
        }
        fn jacobian(&self, _: f64, _: &[f64], j: &mut [f64]) {
            j[0] = 0.0;
        }
        fn state_names(&self) -> Vec<String> {
            vec!["y".into()]
        }
    }

    #[test]
    fn a_pace_far_beyond_the_budget_stops_the_run_early() {
        let opts = StepperOptions {
            max_steps: 100_000,
            ..options(1e-9)
        };
        // ω = 1e5 over τ = 1e3: 1.6e7 forcing periods at ≈ 5.5 steps each, 8.8e7
        // steps wanted against a budget of 1e5; stopped at 10⁴ steps.
        let mut s = Dopri5::new(FastForcing(1e5), 0.0, &[0.0], &[], opts).unwrap();
        match integrate_to(&mut s, 1e3) {
            Err(IntegrationError::PaceBeyondBudget {
                taken, projected, ..
            }) => {
                assert_eq!(taken, PACE_MIN_STEPS);
                assert!(projected > 5e7 && projected < 2e8, "{projected:e}");
            }
            other => panic!("expected PaceBeyondBudget, got {other:?}"),
        }
        // A run needing a few budgets is not projected away: it spends the
        // budget and fails as before (ω = 300 wants ≈ 4e5 steps to τ = 1e3).
        let mut s = Dopri5::new(FastForcing(300.0), 0.0, &[0.0], &[], opts).unwrap();
        let err = integrate_to(&mut s, 1e3).unwrap_err();
        assert!(
            matches!(err, IntegrationError::TooManySteps { .. }),
            "{err}"
        );
        // One that fits finishes, and exactly: y = sin(ω t)/ω.
        let mut s = Dopri5::new(FastForcing(10.0), 0.0, &[0.0], &[], opts).unwrap();
        integrate_to(&mut s, 100.0).unwrap();
        assert!((s.state()[0] - (1000f64).sin() / 10.0).abs() < 1e-7);
    }

    #[test]
    fn sample_at_hits_requested_times_exactly() {
        let times = uniform_times(0.0, 10.0, 0.1).unwrap();
        assert_eq!(times.len(), 101);
        assert_eq!(*times.last().unwrap(), 10.0);
        let mut s = Dopri5::new(Oscillator, 0.0, &[0.0, 1.0], &[], options(1e-10)).unwrap();
        let traj = sample_at(&mut s, &times).unwrap();
        assert_eq!(traj.t, times);
        assert_eq!(traj.len(), 101);
        assert_eq!(traj.dim, 2);
        assert_eq!(s.t(), 10.0);
        assert_eq!(traj.sample(100), s.state());
        assert_eq!(traj.sample(0), &[0.0, 1.0]);
        for (t, y) in traj.iter() {
            assert!((y[0] - t.sin()).abs() < 1e-9 && (y[1] - t.cos()).abs() < 1e-9);
        }
        assert_eq!(traj.component(1).count(), 101);
        assert_eq!(traj.stats, s.stats());
    }

    #[test]
    fn sample_at_a_step_endpoint_returns_the_endpoint_value() {
        // Record the step endpoints of one run, then sample a twin run exactly there.
        let mut a = Dopri5::new(Oscillator, 0.0, &[0.0, 1.0], &[], options(1e-7)).unwrap();
        let mut ends = Vec::new();
        let mut states = Vec::new();
        while a.t() < 5.0 {
            a.step(5.0).unwrap();
            ends.push(a.t());
            states.extend_from_slice(a.state());
        }
        let mut b = Dopri5::new(Oscillator, 0.0, &[0.0, 1.0], &[], options(1e-7)).unwrap();
        let traj = sample_at(&mut b, &ends).unwrap();
        assert_eq!(
            traj.y, states,
            "endpoint samples must be bit-identical to the steps"
        );
    }

    #[test]
    fn sample_at_backward_and_with_repeated_times() {
        let times = [0.0, -0.5, -0.5, -2.0, -7.25];
        let mut s = Dopri5::new(Cosine, 0.0, &[0.0], &[], options(1e-10)).unwrap();
        let traj = sample_at(&mut s, &times).unwrap();
        assert_eq!(s.t(), -7.25);
        for (t, y) in traj.iter() {
            assert!(
                (y[0] - t.sin()).abs() < 1e-9,
                "t {t}: {} vs {}",
                y[0],
                t.sin()
            );
        }
    }

    #[test]
    fn sample_at_rejects_non_monotone_times() {
        let mut s = Dopri5::new(Cosine, 0.0, &[0.0], &[], options(1e-8)).unwrap();
        assert!(matches!(
            sample_at(&mut s, &[0.0, 2.0, 1.0, 3.0]),
            Err(IntegrationError::InvalidSetting { name: "times", .. })
        ));
        assert!(sample_at(&mut s, &[-1.0, 1.0]).is_err());
        assert!(sample_at(&mut s, &[]).unwrap().is_empty());
    }

    #[test]
    fn grids() {
        let g = uniform_times(1.0, 0.0, 0.25).unwrap();
        assert_eq!(g, vec![1.0, 0.75, 0.5, 0.25, 0.0]);
        let g = uniform_times(0.0, 1.0, 0.3).unwrap();
        assert_eq!(g.len(), 4);
        assert!((g[3] - 0.9).abs() < 1e-15);
        assert!(uniform_times(0.0, 1.0, 0.0).is_err());
        let s = stroboscopic_times(0.0, 1.0, 1591).unwrap();
        assert_eq!(s.len(), 1592);
        assert_eq!(s[1], std::f64::consts::TAU);
        assert!((s[1591] - 1591.0 * std::f64::consts::TAU).abs() < 1e-12);
        assert!(stroboscopic_times(0.0, -1.0, 3).is_err());
    }
}
