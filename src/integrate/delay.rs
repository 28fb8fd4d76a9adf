//! Delay differential equations with one constant delay, by the method of steps.
//!
//! The equations are `y'(τ) = g(τ, y(τ)) + B y(τ − τd)`: an ordinary system `g`
//! (any [`System`]) plus a constant matrix `B` acting on the state delayed by
//! `τd > 0`, with the history `y(τ) = φ(τ)` for `τ ≤ τ0` given. The delayed
//! term is linear, which is how a delay enters a linear interface (the command
//! seen by the actuator `τd` late, a component of a state-space realisation),
//! and it keeps the tangent equations exact (below).
//!
//! **Method of steps** (Bellen & Zennaro, *Numerical Methods for Delay
//! Differential Equations*, 2003, §3.1–3.2). With every step no longer than
//! `τd`, the delayed argument `τ − τd` of every stage lies in the already
//! computed past, so on each step the DDE is the ODE `y' = g(τ, y) + B η(τ − τd)`
//! with `η` the stored solution: any of the crate's one-step methods integrates
//! it ([`make_stepper`]; its Jacobian is `∂g/∂y`, its explicit time derivative
//! `∂g/∂τ + B η'(τ − τd)`). The stored solution is each accepted step's own
//! **continuous extension** (the stepper's dense output), sampled at the 6
//! Chebyshev–Lobatto points of the step and kept as the interpolating
//! polynomial of degree 5 in Newton form: this reproduces exactly the dense
//! output of Dormand–Prince (degree 4) and of Rodas5P (degree 5), so the
//! stored history is the method's own. Segments older than `τ − τd` are
//! dropped after every step: memory is bounded by the number of steps in one
//! delay window, however long the run.
//!
//! **Breaking points.** At `τ0` the solution's derivative generally jumps
//! (`φ'(τ0⁻) ≠ y'(τ0⁺)`); the jump propagates to the `k`-th derivative at
//! `τ0 + k τd` (Bellen & Zennaro §4.1). Steps land on `τ0 + k τd` for
//! `k ≤` [`BREAKING_POINTS`], beyond which the jumps lie in derivatives
//! higher than any method here resolves.
//!
//! **Largest Lyapunov exponent** ([`delay_lambda1`]). Following Farmer
//! (*Chaotic attractors of an infinite-dimensional dynamical system*, Physica
//! D 4 (1982) 366–393), a perturbation `v` obeys the tangent DDE
//! `v' = J0(τ) v + B v(τ − τd)`, `J0 = ∂g/∂y` along the orbit, integrated
//! alongside the orbit as one DDE of twice the dimension. Every `Δτ` the
//! perturbation is renormalised: by linearity, scaling the **whole stored
//! tangent history** by the same factor as its present value gives the
//! tangent solution of the scaled initial function, so the growth factors
//! multiply exactly. The growth is measured by the Euclidean norm of the
//! present value `v(τ)` (Farmer measures the discretised history segment;
//! every norm gives the same exponent in the limit, this one with more
//! fluctuation per interval). `λ1 = (1/T) Σ ln(growth)`; its standard error from block means.

use super::{make_stepper, Solver, StepStats, Stepper, StepperOptions, Tolerances, Trajectory};
use crate::error::{Error, IntegrationError, Result};
use crate::system::System;
use serde::Serialize;

pub use crate::system::DelayCoupling;
use std::collections::VecDeque;
use std::sync::RwLock;

/// Breaking points `τ0 + k τd`, `k = 1 …`, on which steps land.
pub const BREAKING_POINTS: usize = 6;

/// Interpolation points per stored step: the polynomial has degree `NODES − 1`.
const NODES: usize = 6;

/// Chebyshev–Lobatto points on [0, 1], `θ_j = (1 − cos(jπ/5))/2`.
fn nodes() -> [f64; NODES] {
    let mut theta = [0.0; NODES];
    for (j, t) in theta.iter_mut().enumerate() {
        *t = 0.5 * (1.0 - (std::f64::consts::PI * j as f64 / (NODES - 1) as f64).cos());
    }
    theta
}

/// One accepted step's continuous extension: Newton coefficients, `NODES × n`.
#[derive(Debug, Clone)]
struct Segment {
    t0: f64,
    t1: f64,
    coefficients: Vec<f64>,
}

impl Segment {
    /// Component `c` and its first two time derivatives at `t` (extrapolated
    /// outside `[t0, t1]`), by Horner's scheme on the Newton form.
    fn derivatives(&self, theta_nodes: &[f64; NODES], n: usize, c: usize, t: f64) -> [f64; 3] {
        let h = self.t1 - self.t0;
        let theta = (t - self.t0) / h;
        let mut p = self.coefficients[(NODES - 1) * n + c];
        let (mut dp, mut ddp) = (0.0, 0.0);
        for k in (0..NODES - 1).rev() {
            let x = theta - theta_nodes[k];
            ddp = ddp * x + 2.0 * dp;
            dp = dp * x + p;
            p = p * x + self.coefficients[k * n + c];
        }
        [p, dp / h, ddp / (h * h)]
    }
}

/// `φ(τ)`, `φ'(τ)`, `φ''(τ)` written into three slices.
pub type HistoryFunction = Box<dyn Fn(f64, &mut [f64], &mut [f64], &mut [f64]) + Send + Sync>;

/// The initial function `φ` on `τ ≤ τ0`.
pub enum InitialHistory {
    /// `φ(τ) = y0` for every `τ ≤ τ0` (a rig at rest in its initial state).
    Constant(Vec<f64>),
    /// `φ(τ)`, `φ'(τ)` and `φ''(τ)`, written into the three slices.
    Function(HistoryFunction),
}

impl std::fmt::Debug for InitialHistory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InitialHistory::Constant(y) => f.debug_tuple("Constant").field(y).finish(),
            InitialHistory::Function(_) => f.write_str("Function(..)"),
        }
    }
}

/// The stored past of a DDE solution: the initial function before `τ0`, then
/// the accepted steps of the last delay window.
#[derive(Debug)]
struct History {
    n: usize,
    t0: f64,
    initial: InitialHistory,
    /// Per-component factors applied to an [`InitialHistory::Function`]
    /// by [`DelayRun::rescale`] (a constant history is scaled in place).
    initial_scale: Vec<f64>,
    segments: VecDeque<Segment>,
    theta: [f64; NODES],
}

impl History {
    /// Component `c` of the stored solution at `t` and its first two derivatives.
    fn component(&self, c: usize, t: f64) -> [f64; 3] {
        if t <= self.t0 || self.segments.is_empty() {
            return match &self.initial {
                InitialHistory::Constant(y) => [y[c], 0.0, 0.0],
                InitialHistory::Function(phi) => {
                    let mut d = vec![0.0; 3 * self.n];
                    let (y, rest) = d.split_at_mut(self.n);
                    let (dy, ddy) = rest.split_at_mut(self.n);
                    phi(t.min(self.t0), y, dy, ddy);
                    let k = self.initial_scale[c];
                    [y[c] * k, dy[c] * k, ddy[c] * k]
                }
            };
        }
        // The segment containing t: the first whose end is not before it
        // (the last one, extrapolated, for a t a rounding error past the end).
        let i = self
            .segments
            .partition_point(|s| s.t1 < t)
            .min(self.segments.len() - 1);
        self.segments[i].derivatives(&self.theta, self.n, c, t)
    }
}

/// `y' = g(τ, y) + B y(τ − τd) + B′ y′(τ − τd)` as a [`System`] a stepper
/// integrates step by step, its delayed terms read from the stored history
/// (see the module docs).
#[derive(Debug)]
pub struct DelayedSystem<S> {
    system: S,
    delay: f64,
    coupling: DelayCoupling,
    history: RwLock<History>,
}

impl<S: System> DelayedSystem<S> {
    /// The DDE with ordinary part `system`, delay `delay` and the delayed
    /// terms `coupling`, starting at `t0` after `initial`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a delay that is not positive and
    /// finite, an entry of `B` outside `n × n` or not finite, or a constant
    /// history of the wrong length.
    pub fn new(
        system: S,
        delay: f64,
        coupling: DelayCoupling,
        t0: f64,
        initial: InitialHistory,
    ) -> Result<Self> {
        let n = system.dim();
        if !(delay > 0.0 && delay.is_finite()) {
            return Err(Error::invalid(
                "delay",
                crate::models::registry::short(delay),
                "a positive finite number (the method of steps needs tau_d > 0)",
            ));
        }
        if let Some(&(r, c, b)) = coupling
            .value
            .iter()
            .chain(&coupling.derivative)
            .find(|&&(r, c, b)| r >= n || c >= n || !b.is_finite())
        {
            return Err(Error::invalid(
                "delay coupling",
                format!("({r}, {c}) = {b}"),
                format!("finite entries inside the {n} x {n} state"),
            ));
        }
        if let InitialHistory::Constant(y) = &initial {
            if y.len() != n {
                return Err(Error::invalid(
                    "initial history",
                    format!("{} values", y.len()),
                    format!("{n} values"),
                ));
            }
        }
        Ok(DelayedSystem {
            system,
            delay,
            coupling,
            history: RwLock::new(History {
                n,
                t0,
                initial,
                initial_scale: vec![1.0; n],
                segments: VecDeque::new(),
                theta: nodes(),
            }),
        })
    }

    /// The delay `τd`.
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// The ordinary part `g`.
    pub fn inner(&self) -> &S {
        &self.system
    }

    /// Component `c` of the stored solution (or the initial function) at `t`.
    pub fn history_component(&self, c: usize, t: f64) -> f64 {
        self.read().component(c, t)[0]
    }

    /// Steps stored (the last delay window's).
    pub fn stored_segments(&self) -> usize {
        self.read().segments.len()
    }

    fn read(&self) -> std::sync::RwLockReadGuard<'_, History> {
        self.history.read().unwrap_or_else(|e| e.into_inner())
    }

    fn write(&self) -> std::sync::RwLockWriteGuard<'_, History> {
        self.history.write().unwrap_or_else(|e| e.into_inner())
    }
}

impl<S: System> System for DelayedSystem<S> {
    fn dim(&self) -> usize {
        self.system.dim()
    }
    fn rhs(&self, tau: f64, y: &[f64], dydt: &mut [f64]) {
        self.system.rhs(tau, y, dydt);
        let history = self.read();
        let s = tau - self.delay;
        for &(r, c, b) in &self.coupling.value {
            dydt[r] += b * history.component(c, s)[0];
        }
        for &(r, c, b) in &self.coupling.derivative {
            dydt[r] += b * history.component(c, s)[1];
        }
    }
    fn jacobian(&self, tau: f64, y: &[f64], jac: &mut [f64]) {
        self.system.jacobian(tau, y, jac);
    }
    fn time_derivative(&self, tau: f64, y: &[f64], dfdt: &mut [f64]) {
        self.system.time_derivative(tau, y, dfdt);
        let history = self.read();
        let s = tau - self.delay;
        for &(r, c, b) in &self.coupling.value {
            dfdt[r] += b * history.component(c, s)[1];
        }
        for &(r, c, b) in &self.coupling.derivative {
            dfdt[r] += b * history.component(c, s)[2];
        }
    }
    fn jacobian_directional(&self, tau: f64, y: &[f64], v: &[f64], dj: &mut [f64]) {
        self.system.jacobian_directional(tau, y, v, dj);
    }
    fn jacobian_time_derivative(&self, tau: f64, y: &[f64], djdt: &mut [f64]) {
        self.system.jacobian_time_derivative(tau, y, djdt);
    }
    fn linear_part(&self) -> Option<Vec<f64>> {
        self.system.linear_part()
    }
    fn constant_trace(&self) -> Option<f64> {
        self.system.constant_trace()
    }
    fn state_names(&self) -> Vec<String> {
        self.system.state_names()
    }
    fn angle_indices(&self) -> Vec<usize> {
        self.system.angle_indices()
    }
    fn velocity_indices(&self) -> Vec<usize> {
        self.system.velocity_indices()
    }
    fn forcing_period(&self) -> Option<f64> {
        self.system.forcing_period()
    }
}

/// A DDE solution advanced by the method of steps: a stepper over a
/// [`DelayedSystem`], storing each accepted step in the history.
pub struct DelayRun<'a, S: System> {
    system: &'a DelayedSystem<S>,
    solver: Solver,
    options: StepperOptions,
    stepper: Box<dyn Stepper + 'a>,
    /// Work of the steppers replaced by [`DelayRun::rescale`].
    earlier: StepStats,
    next_breaking_point: usize,
    scratch: Vec<f64>,
}

impl<'a, S: System> DelayRun<'a, S> {
    /// Start at the history's `τ0` from `y0`; the step is capped at `τd`.
    ///
    /// # Errors
    /// Invalid solver settings or initial state.
    pub fn new(
        system: &'a DelayedSystem<S>,
        solver: Solver,
        y0: &[f64],
        options: StepperOptions,
    ) -> Result<Self> {
        let options = StepperOptions {
            h_max: options.h_max.min(system.delay),
            ..options
        };
        let t0 = system.read().t0;
        let stepper = make_stepper(solver, system, t0, y0, &[], options)?;
        Ok(DelayRun {
            system,
            solver,
            options,
            stepper,
            earlier: StepStats::default(),
            next_breaking_point: 1,
            scratch: vec![0.0; y0.len()],
        })
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.stepper.t()
    }

    /// Current state.
    pub fn state(&self) -> &[f64] {
        self.stepper.state()
    }

    /// Work done so far.
    pub fn stats(&self) -> StepStats {
        let mut s = self.earlier;
        s += self.stepper.stats();
        s
    }

    /// One accepted step towards `t_limit` (landing on breaking points), then
    /// store it and drop what lies more than one delay behind.
    ///
    /// # Errors
    /// Any failure of the step.
    pub fn step(&mut self, t_limit: f64) -> Result<()> {
        let (t0, delay) = (self.system.read().t0, self.system.delay);
        let mut limit = t_limit;
        while self.next_breaking_point <= BREAKING_POINTS {
            let b = t0 + self.next_breaking_point as f64 * delay;
            // A step aimed at b may end a few ulps short of it (t + (b − t)
            // rounds): that breaking point is reached, not one more step away.
            let t = self.stepper.t();
            if b > t + 8.0 * f64::EPSILON * t.abs().max(1.0) {
                limit = limit.min(b);
                break;
            }
            self.next_breaking_point += 1;
        }
        self.stepper.step(limit)?;
        self.store_last_step();
        Ok(())
    }

    fn store_last_step(&mut self) {
        let (t_prev, t_now) = (self.stepper.t_prev(), self.stepper.t());
        let n = self.scratch.len();
        let theta = nodes();
        let mut coefficients = vec![0.0; NODES * n];
        for (j, &th) in theta.iter().enumerate() {
            if j + 1 == NODES {
                coefficients[j * n..(j + 1) * n].copy_from_slice(self.stepper.state());
            } else {
                self.stepper
                    .interpolate(t_prev + th * (t_now - t_prev), &mut self.scratch);
                coefficients[j * n..(j + 1) * n].copy_from_slice(&self.scratch);
            }
        }
        // Divided differences in place: row k becomes f[θ0, …, θk].
        for level in 1..NODES {
            for j in (level..NODES).rev() {
                let denominator = theta[j] - theta[j - level];
                for c in 0..n {
                    coefficients[j * n + c] =
                        (coefficients[j * n + c] - coefficients[(j - 1) * n + c]) / denominator;
                }
            }
        }
        let mut history = self.system.write();
        history.segments.push_back(Segment {
            t0: t_prev,
            t1: t_now,
            coefficients,
        });
        let oldest_needed = t_now - self.system.delay;
        while history.segments.len() > 1 && history.segments[0].t1 < oldest_needed {
            history.segments.pop_front();
        }
    }

    /// Advance to exactly `t_end`.
    ///
    /// # Errors
    /// Step failures; [`IntegrationError::TooManySteps`] beyond the step budget.
    pub fn advance_to(&mut self, t_end: f64) -> Result<()> {
        while self.stepper.t() < t_end {
            self.check_budget(t_end)?;
            self.step(t_end)?;
        }
        Ok(())
    }

    /// The run's budget over its whole span from the history's start to
    /// `target` ([`step_budget`](super::step_budget)), its pace
    /// ([`check_pace`](super::check_pace)) and its velocities
    /// ([`VELOCITY_BOUND`](super::VELOCITY_BOUND)).
    fn check_budget(&self, target: f64) -> Result<()> {
        let s = self.stats();
        let taken = s.accepted + s.rejected;
        let t0 = self.system.read().t0;
        let max_steps = super::step_budget(self.options.max_steps, target - t0);
        super::driver::check_velocity(
            self.stepper.velocity_indices(),
            self.stepper.state(),
            self.stepper.t(),
            taken,
        )?;
        super::check_pace(taken, max_steps, t0, self.stepper.t(), target)?;
        if taken >= max_steps {
            return Err(IntegrationError::TooManySteps {
                tau: self.stepper.t(),
                target,
                max_steps,
                state: self.stepper.state().to_vec(),
            }
            .into());
        }
        Ok(())
    }

    /// The states at the increasing `times ≥ t()` (row after row), by dense output.
    ///
    /// # Errors
    /// As [`DelayRun::advance_to`]; [`IntegrationError::InvalidSetting`] for
    /// times that go back.
    pub fn sample(&mut self, times: &[f64], out: &mut Vec<f64>) -> Result<()> {
        let Some(&last) = times.last() else {
            return Ok(());
        };
        let mut previous = self.stepper.t_prev();
        for &tr in times {
            if !(tr >= previous) || !tr.is_finite() {
                return Err(IntegrationError::InvalidSetting {
                    name: "times",
                    value: format!("{tr} after {previous}"),
                    expected: "finite increasing times, not before the current step",
                }
                .into());
            }
            previous = tr;
            while self.stepper.t() < tr {
                self.check_budget(last)?;
                self.step(last)?;
            }
            if tr == self.stepper.t() {
                out.extend_from_slice(self.stepper.state());
            } else {
                self.stepper.interpolate(tr, &mut self.scratch);
                out.extend_from_slice(&self.scratch);
            }
        }
        Ok(())
    }

    /// Multiply components `range` of the present state **and of the whole
    /// stored history** by `factor`, and restart the stepper from the scaled
    /// state (the next step size starts from the last one). For a component
    /// block that obeys a linear DDE on its own (a tangent), this is the
    /// solution of the scaled initial function.
    ///
    /// # Errors
    /// As [`make_stepper`].
    pub fn rescale(&mut self, range: std::ops::Range<usize>, factor: f64) -> Result<()> {
        let n = self.scratch.len();
        {
            let mut history = self.system.write();
            for segment in history.segments.iter_mut() {
                for row in segment.coefficients.chunks_mut(n) {
                    row[range.clone()].iter_mut().for_each(|x| *x *= factor);
                }
            }
            let History {
                initial,
                initial_scale,
                ..
            } = &mut *history;
            let scaled = match initial {
                InitialHistory::Constant(y) => &mut y[range.clone()],
                InitialHistory::Function(_) => &mut initial_scale[range.clone()],
            };
            scaled.iter_mut().for_each(|x| *x *= factor);
        }
        let mut y = self.stepper.state().to_vec();
        y[range].iter_mut().for_each(|x| *x *= factor);
        let (t, h_last) = (self.stepper.t(), self.stepper.t() - self.stepper.t_prev());
        let options = StepperOptions {
            h_init: (h_last > 0.0).then_some(h_last),
            ..self.options
        };
        self.earlier += self.stepper.stats();
        self.stepper = make_stepper(self.solver, self.system, t, &y, &[], options)?;
        Ok(())
    }
}

/// Integrate the DDE from the history's `τ0` and sample it at `times`.
///
/// # Errors
/// As [`DelayRun::new`] and [`DelayRun::sample`].
pub fn sample_delayed<S: System>(
    system: &DelayedSystem<S>,
    y0: &[f64],
    times: &[f64],
    solver: Solver,
    tolerances: Tolerances,
) -> Result<Trajectory> {
    let options = StepperOptions {
        tolerances,
        ..StepperOptions::default()
    };
    let mut run = DelayRun::new(system, solver, y0, options)?;
    let mut y = Vec::with_capacity(times.len() * y0.len());
    run.sample(times, &mut y)?;
    Ok(Trajectory {
        t: times.to_vec(),
        y,
        dim: y0.len(),
        stats: run.stats(),
    })
}

/// The orbit and one tangent vector, `(y, v)`, of `y' = g(τ, y)`:
/// `v' = J(τ, y) v`; with the delayed coupling doubled, the tangent DDE
/// `v' = J0 v + B v(τ − τd)` of the module docs.
///
/// Jacobian of the pair (exact, so that Rosenbrock methods keep their order):
/// `[[J, 0], [D J[v], J]]`, `D J[v] = Σ_k ∂J/∂y_k v_k`
/// ([`System::jacobian_directional`]; second derivatives commute).
#[derive(Debug)]
pub struct TangentPair<S> {
    system: S,
}

impl<S: System> TangentPair<S> {
    /// The pair for `system`.
    pub fn new(system: S) -> Self {
        TangentPair { system }
    }
}

impl<S: System> System for TangentPair<S> {
    fn dim(&self) -> usize {
        2 * self.system.dim()
    }
    fn rhs(&self, tau: f64, z: &[f64], dzdt: &mut [f64]) {
        let n = self.system.dim();
        let (y, v) = z.split_at(n);
        let (dy, dv) = dzdt.split_at_mut(n);
        self.system.rhs(tau, y, dy);
        let mut jac = vec![0.0; n * n];
        self.system.jacobian(tau, y, &mut jac);
        for i in 0..n {
            dv[i] = (0..n).map(|j| jac[i * n + j] * v[j]).sum();
        }
    }
    fn jacobian(&self, tau: f64, z: &[f64], out: &mut [f64]) {
        let n = self.system.dim();
        let m = 2 * n;
        let (y, v) = z.split_at(n);
        let (mut jac, mut dj) = (vec![0.0; n * n], vec![0.0; n * n]);
        self.system.jacobian(tau, y, &mut jac);
        self.system.jacobian_directional(tau, y, v, &mut dj);
        out.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..n {
            for j in 0..n {
                out[i * m + j] = jac[i * n + j];
                out[(n + i) * m + n + j] = jac[i * n + j];
                out[(n + i) * m + j] = dj[i * n + j];
            }
        }
    }
    fn time_derivative(&self, tau: f64, z: &[f64], dfdt: &mut [f64]) {
        let n = self.system.dim();
        let (y, v) = z.split_at(n);
        let (dy, dv) = dfdt.split_at_mut(n);
        self.system.time_derivative(tau, y, dy);
        let mut djdt = vec![0.0; n * n];
        self.system.jacobian_time_derivative(tau, y, &mut djdt);
        for i in 0..n {
            dv[i] = (0..n).map(|j| djdt[i * n + j] * v[j]).sum();
        }
    }
    fn linear_part(&self) -> Option<Vec<f64>> {
        // f = (L y + N(y), L v + (J − L) v): the block-diagonal L carries the stiffness.
        let l = self.system.linear_part()?;
        let n = self.system.dim();
        let m = 2 * n;
        let mut out = vec![0.0; m * m];
        for i in 0..n {
            for j in 0..n {
                out[i * m + j] = l[i * n + j];
                out[(n + i) * m + n + j] = l[i * n + j];
            }
        }
        Some(out)
    }
    fn forcing_period(&self) -> Option<f64> {
        self.system.forcing_period()
    }
}

/// Settings of [`delay_lambda1`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DelayLyapunovSettings {
    /// Integrator.
    pub solver: Solver,
    /// Tolerances (state and tangent).
    pub tolerances: Tolerances,
    /// Time before the exponent accumulates (the tangent is renormalised throughout).
    pub transient: f64,
    /// End of the run.
    pub t_end: f64,
    /// Renormalisation interval `Δτ`.
    pub renormalisation_interval: f64,
    /// Blocks for the standard error.
    pub blocks: usize,
}

impl Default for DelayLyapunovSettings {
    fn default() -> Self {
        DelayLyapunovSettings {
            solver: Solver::Stiff,
            tolerances: Tolerances::default(),
            transient: 500.0,
            t_end: 10_000.0,
            renormalisation_interval: 1.0,
            blocks: 20,
        }
    }
}

/// The largest Lyapunov exponent of a DDE, with its standard error.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelayLambda1 {
    /// `λ1`.
    pub value: f64,
    /// Standard error from the block means.
    pub stderr: f64,
    /// The blocks' estimates.
    pub blocks: Vec<f64>,
    /// The orbit's state at `t_end`.
    pub final_state: Vec<f64>,
    /// Work done.
    pub stats: StepStats,
}

/// `λ1` of `y' = g(τ, y) + B y(τ − τd) + B′ y′(τ − τd)` (history `y0` before `t0`) by the
/// tangent DDE (module docs), starting from the tangent `(1, …, 1)/√n` (its
/// history the same constant).
///
/// # Errors
/// [`Error::InvalidParameter`] for settings out of range (a run shorter than
/// `blocks` intervals after the transient); integration failures;
/// [`Error::Analysis`] if the tangent collapses to 0 or overflows.
pub fn delay_lambda1<S: System>(
    system: S,
    delay: f64,
    coupling: &DelayCoupling,
    t0: f64,
    y0: &[f64],
    settings: &DelayLyapunovSettings,
) -> Result<DelayLambda1> {
    delay_lambda1_with_progress(system, delay, coupling, t0, y0, settings, &mut |_| {})
}

/// [`delay_lambda1`], reporting the fraction of the run done (transient
/// included) after every renormalisation.
///
/// # Errors
/// As [`delay_lambda1`].
pub fn delay_lambda1_with_progress<S: System>(
    system: S,
    delay: f64,
    coupling: &DelayCoupling,
    t0: f64,
    y0: &[f64],
    settings: &DelayLyapunovSettings,
    progress: &mut dyn FnMut(f64),
) -> Result<DelayLambda1> {
    let n = system.dim();
    let dt = settings.renormalisation_interval;
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(Error::invalid(
            "renormalisation_interval",
            crate::models::registry::short(dt),
            "a positive number",
        ));
    }
    let intervals = ((settings.t_end - t0 - settings.transient) / dt).floor();
    if !(settings.transient >= 0.0) || !(intervals >= settings.blocks.max(1) as f64) {
        return Err(Error::invalid(
            "t_end",
            crate::models::registry::short(settings.t_end),
            "at least transient + blocks x renormalisation interval",
        ));
    }
    let intervals = intervals as usize;
    let per_block = intervals / settings.blocks.max(1);
    let doubled = coupling.doubled(n);
    let v0 = 1.0 / (n as f64).sqrt();
    let mut z0 = y0.to_vec();
    z0.extend(std::iter::repeat_n(v0, n));
    let dde = DelayedSystem::new(
        TangentPair::new(system),
        delay,
        doubled,
        t0,
        InitialHistory::Constant(z0.clone()),
    )?;
    let options = StepperOptions {
        tolerances: settings.tolerances,
        ..StepperOptions::default()
    };
    let mut run = DelayRun::new(&dde, settings.solver, &z0, options)?;
    let renormalise = |run: &mut DelayRun<'_, TangentPair<S>>, t: f64| -> Result<f64> {
        run.advance_to(t)?;
        let norm = run.state()[n..].iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return Err(Error::Analysis {
                analysis: "delay Lyapunov exponent",
                reason: format!("the tangent norm is {norm} at tau = {t}"),
            });
        }
        run.rescale(n..2 * n, 1.0 / norm)?;
        Ok(norm.ln())
    };
    let mut t = t0;
    let transient_intervals = (settings.transient / dt).ceil() as usize;
    let total = (transient_intervals + settings.blocks.max(1) * per_block) as f64;
    for k in 1..=transient_intervals {
        t = t0 + k as f64 * dt;
        renormalise(&mut run, t)?;
        progress(k as f64 / total);
    }
    let start = t;
    let mut blocks = Vec::with_capacity(settings.blocks);
    for b in 0..settings.blocks.max(1) {
        let mut sum = 0.0;
        for k in 1..=per_block {
            t = start + (b * per_block + k) as f64 * dt;
            sum += renormalise(&mut run, t)?;
            progress((transient_intervals + b * per_block + k) as f64 / total);
        }
        blocks.push(sum / (per_block as f64 * dt));
    }
    let count = blocks.len() as f64;
    let value = blocks.iter().sum::<f64>() / count;
    let variance = if blocks.len() > 1 {
        blocks.iter().map(|b| (b - value).powi(2)).sum::<f64>() / (count - 1.0)
    } else {
        0.0
    };
    Ok(DelayLambda1 {
        value,
        stderr: (variance / count).sqrt(),
        blocks,
        final_state: run.state()[..n].to_vec(),
        stats: run.stats(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `y' = 0` (the ordinary part of a pure-delay equation).
    struct Zero(usize);

    impl System for Zero {
        fn dim(&self) -> usize {
            self.0
        }
        fn rhs(&self, _: f64, _: &[f64], d: &mut [f64]) {
            d.iter_mut().for_each(|x| *x = 0.0);
        }
        fn jacobian(&self, _: f64, _: &[f64], j: &mut [f64]) {
            j.iter_mut().for_each(|x| *x = 0.0);
        }
    }

    /// `x' = a x` (the ordinary part of `x' = a x + b x(t − τ)`).
    struct Linear(f64);

    impl System for Linear {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _: f64, y: &[f64], d: &mut [f64]) {
            d[0] = self.0 * y[0];
        }
        fn jacobian(&self, _: f64, _: &[f64], j: &mut [f64]) {
            j[0] = self.0;
        }
    }

    /// Polynomial `Σ c_k t^k` at `t`.
    fn eval(c: &[f64], t: f64) -> f64 {
        c.iter().rev().fold(0.0, |acc, &x| acc * t + x)
    }

    /// The exact solution of `y' = −y(t − 1)`, `y = 1` on `[−1, 0]`, by the
    /// method of steps done by hand on polynomials: on `[k − 1, k]`
    /// `y_k(t) = y_{k−1}(k − 1) − ∫_{k−1}^t y_{k−1}(s − 1) ds`.
    fn exact_pieces(count: usize) -> Vec<Vec<f64>> {
        let mut pieces = vec![vec![1.0]];
        for k in 1..=count {
            let previous = &pieces[k - 1];
            // q(s) = previous(s − 1), expanded by the binomial theorem.
            let mut shifted = vec![0.0; previous.len()];
            for (j, &c) in previous.iter().enumerate() {
                let mut binomial = 1.0;
                for i in 0..=j {
                    // C(j, i) (−1)^{j−i} s^i
                    shifted[i] += c * binomial * (-1.0_f64).powi((j - i) as i32);
                    binomial *= (j - i) as f64 / (i + 1) as f64;
                }
            }
            let mut integral = vec![0.0; shifted.len() + 1];
            for (i, &c) in shifted.iter().enumerate() {
                integral[i + 1] = c / (i + 1) as f64;
            }
            let a = (k - 1) as f64;
            let start = if k == 1 { 1.0 } else { eval(previous, a) };
            let mut piece: Vec<f64> = integral.iter().map(|c| -c).collect();
            piece[0] += start + eval(&integral, a);
            pieces.push(piece);
        }
        pieces
    }

    fn exact(pieces: &[Vec<f64>], t: f64) -> f64 {
        let k = (t.ceil() as usize).clamp(1, pieces.len() - 1);
        eval(&pieces[k], t)
    }

    #[test]
    fn the_pure_delay_equation_follows_its_piecewise_polynomial_solution() {
        let pieces = exact_pieces(5);
        // Hand check of the first two pieces: 1 − t on [0, 1]; 1 − t + (t − 1)²/2 on [1, 2].
        assert!((exact(&pieces, 0.5) - 0.5).abs() < 1e-15);
        assert!((exact(&pieces, 1.5) - (1.0 - 1.5 + 0.125)).abs() < 1e-15);
        let times: Vec<f64> = (0..=500).map(|k| k as f64 * 0.01).collect();
        let tolerances = Tolerances {
            rtol: 1e-12,
            atol: 1e-12,
        };
        for solver in [Solver::Dp5, Solver::Stiff] {
            let dde = DelayedSystem::new(
                Zero(1),
                1.0,
                DelayCoupling::value(vec![(0, 0, -1.0)]),
                0.0,
                InitialHistory::Constant(vec![1.0]),
            )
            .unwrap();
            let tr = sample_delayed(&dde, &[1.0], &times, solver, tolerances).unwrap();
            let worst = times
                .iter()
                .zip(&tr.y)
                .map(|(&t, &y)| (y - exact(&pieces, t)).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-9, "{solver}: max error {worst:e}");
        }
    }

    /// `y' = −y(t − π/2)` with the history `sin t` has the solution `sin t`
    /// (`−sin(t − π/2) = cos t`), smooth across `t = 0`.
    fn sine_dde() -> DelayedSystem<Zero> {
        DelayedSystem::new(
            Zero(1),
            std::f64::consts::FRAC_PI_2,
            DelayCoupling::value(vec![(0, 0, -1.0)]),
            0.0,
            InitialHistory::Function(Box::new(|t, y, dy, ddy| {
                y[0] = t.sin();
                dy[0] = t.cos();
                ddy[0] = -t.sin();
            })),
        )
        .unwrap()
    }

    #[test]
    fn a_sine_history_continues_as_the_sine_and_memory_stays_one_window() {
        let dde = sine_dde();
        let options = StepperOptions {
            tolerances: Tolerances {
                rtol: 1e-11,
                atol: 1e-11,
            },
            ..StepperOptions::default()
        };
        let mut run = DelayRun::new(&dde, Solver::Dp5, &[0.0], options).unwrap();
        let mut most = 0;
        let mut worst: f64 = 0.0;
        for k in 1..=400 {
            let t = 0.5 * k as f64;
            run.advance_to(t).unwrap();
            worst = worst.max((run.state()[0] - t.sin()).abs());
            most = most.max(dde.stored_segments());
        }
        let steps = run.stats().accepted as f64;
        // One window holds on average steps × (π/2)/200 of them; the store
        // never holds many more, however long the run.
        let per_window = steps * std::f64::consts::FRAC_PI_2 / 200.0;
        assert!(worst < 1e-8, "max error {worst:e}");
        assert!(
            (most as f64) < 1.5 * per_window + 3.0,
            "{most} stored, {per_window} per window"
        );
        assert!(steps > 50.0 * most as f64, "{most} stored of {steps}");
    }

    /// `y' = −y/2 − y(t − π/2) + y′(t − π/2)/2`, neutral, with the history
    /// `sin t`: the solution stays `sin t` (`−sin t/2 + cos t + sin t/2`), for the explicit and
    /// the Rosenbrock method (whose `∂f/∂τ` reads the history's second derivative).
    #[test]
    fn a_derivative_coupling_reads_the_historys_derivative() {
        for solver in [Solver::Dp5, Solver::Stiff] {
            let dde = DelayedSystem::new(
                Linear(-0.5),
                std::f64::consts::FRAC_PI_2,
                DelayCoupling {
                    value: vec![(0, 0, -1.0)],
                    derivative: vec![(0, 0, 0.5)],
                },
                0.0,
                InitialHistory::Function(Box::new(|t, y, dy, ddy| {
                    y[0] = t.sin();
                    dy[0] = t.cos();
                    ddy[0] = -t.sin();
                })),
            )
            .unwrap();
            let tolerances = Tolerances {
                rtol: 1e-11,
                atol: 1e-11,
            };
            let times: Vec<f64> = (0..=100).map(|k| 0.2 * k as f64).collect();
            let tr = sample_delayed(&dde, &[0.0], &times, solver, tolerances).unwrap();
            let worst = times
                .iter()
                .zip(&tr.y)
                .map(|(t, y)| (y - t.sin()).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-8, "{solver}: {worst:e}");
        }
    }

    /// Fixed steps `h = (π/2)/N` (loose tolerances, `h_max = h`) on the sine
    /// problem: the global error at `t = 10` falls like `h⁵`, the order of DP5
    /// with its continuous extension (order 4, so `O(h⁵)` locally) as the delayed value.
    #[test]
    fn the_method_of_steps_converges_with_the_methods_order() {
        let error = |steps_per_delay: f64| {
            let dde = sine_dde();
            let h = std::f64::consts::FRAC_PI_2 / steps_per_delay;
            let options = StepperOptions {
                tolerances: Tolerances {
                    rtol: 0.5,
                    atol: 0.5,
                },
                h_init: Some(h),
                h_max: h,
                ..StepperOptions::default()
            };
            let mut run = DelayRun::new(&dde, Solver::Dp5, &[0.0], options).unwrap();
            run.advance_to(10.0).unwrap();
            assert_eq!(run.stats().rejected, 0);
            (run.state()[0] - 10.0_f64.sin()).abs()
        };
        let (e1, e2, e3) = (error(8.0), error(16.0), error(32.0));
        let (p1, p2) = ((e1 / e2).log2(), (e2 / e3).log2());
        assert!(
            p1 > 4.5 && p2 > 4.5 && p2 < 5.6,
            "orders {p1}, {p2} ({e1:e}, {e2:e}, {e3:e})"
        );
    }

    /// The real root of `λ = a + b e^{−λτ}` by Newton's method.
    fn characteristic_root(a: f64, b: f64, tau: f64, mut lambda: f64) -> f64 {
        for _ in 0..50 {
            let f = lambda - a - b * (-lambda * tau).exp();
            let df = 1.0 + b * tau * (-lambda * tau).exp();
            lambda -= f / df;
        }
        lambda
    }

    /// `x' = a x + b x(t − τ)` with `b > 0`: the leading characteristic root
    /// is real, and the solution grows (or decays) at that rate.
    #[test]
    fn a_linear_delay_equation_grows_at_its_characteristic_root() {
        let (a, b, tau) = (-1.0, 1.5, 1.0);
        let lambda = characteristic_root(a, b, tau, 0.5);
        assert!((lambda - a - b * (-lambda * tau).exp()).abs() < 1e-14);
        let dde = DelayedSystem::new(
            Linear(a),
            tau,
            DelayCoupling::value(vec![(0, 0, b)]),
            0.0,
            InitialHistory::Constant(vec![1.0]),
        )
        .unwrap();
        let tolerances = Tolerances {
            rtol: 1e-11,
            atol: 1e-12,
        };
        let tr = sample_delayed(&dde, &[1.0], &[20.0, 30.0], Solver::Stiff, tolerances).unwrap();
        let rate = (tr.y[1] / tr.y[0]).ln() / 10.0;
        assert!((rate - lambda).abs() < 1e-8, "{rate} vs {lambda}");
    }

    /// λ1 of a linear DDE is its leading characteristic root, for a growing
    /// and a decaying one.
    #[test]
    fn the_tangent_dde_gives_the_leading_root_as_lambda1() {
        for (a, b, tau) in [(-1.0, 1.5, 1.0), (-2.0, 0.8, 0.5)] {
            let lambda = characteristic_root(a, b, tau, 0.0);
            let settings = DelayLyapunovSettings {
                transient: 20.0,
                t_end: 220.0,
                blocks: 10,
                tolerances: Tolerances {
                    rtol: 1e-9,
                    atol: 1e-9,
                },
                ..DelayLyapunovSettings::default()
            };
            let l = delay_lambda1(
                Linear(a),
                tau,
                &DelayCoupling::value(vec![(0, 0, b)]),
                0.0,
                &[1.0],
                &settings,
            )
            .unwrap();
            assert!((l.value - lambda).abs() < 1e-3, "{} vs {lambda}", l.value);
        }
    }

    /// The progress reported rises to 1 once per renormalisation, and
    /// reporting it changes nothing in the estimate.
    #[test]
    fn lambda1_progress_rises_to_one_and_leaves_the_estimate_unchanged() {
        let settings = DelayLyapunovSettings {
            transient: 5.0,
            t_end: 45.0,
            blocks: 4,
            ..DelayLyapunovSettings::default()
        };
        let coupling = DelayCoupling::value(vec![(0, 0, 1.5)]);
        let plain = delay_lambda1(Linear(-1.0), 1.0, &coupling, 0.0, &[1.0], &settings).unwrap();
        let mut fractions = Vec::new();
        let reported = delay_lambda1_with_progress(
            Linear(-1.0),
            1.0,
            &coupling,
            0.0,
            &[1.0],
            &settings,
            &mut |f| fractions.push(f),
        )
        .unwrap();
        assert_eq!(plain, reported);
        let intervals = (settings.t_end / settings.renormalisation_interval).round() as usize;
        assert_eq!(fractions.len(), intervals);
        assert!(fractions.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(fractions.last(), Some(&1.0));
    }
}
