//! Test problems with known solutions, and helpers, shared by every
//! integrator test: linear problems with closed-form flows, small nonlinear
//! ones with exact solutions, failing models, and the crate's real models
//! (the paper's hybrid and reference pendulums).

use super::adaptive::{Adaptive, Method};
use super::{Solver, StepperOptions, Tolerances};
use crate::linalg::mat_vec;
use crate::models::{HybridPendulum, Parameters, ReferencePendulum};
use crate::system::System;

/// Default settings with `rtol = atol = tol`.
pub fn options(tol: f64) -> StepperOptions {
    StepperOptions {
        tolerances: Tolerances {
            rtol: tol,
            atol: tol,
        },
        ..StepperOptions::default()
    }
}

/// Observed orders `log2(e(h) / e(h/2))` of errors at halving step sizes.
pub fn orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// `max_i |a_i − b_i|`.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// `steps` fixed steps of size `t_span / steps`, without error control.
///
/// # Panics
/// If a step fails.
pub fn fixed_steps<M: Method>(mut st: Adaptive<M>, t_span: f64, steps: usize) -> Adaptive<M> {
    let h = t_span / steps as f64;
    for _ in 0..steps {
        st.step_fixed(h).unwrap();
    }
    st
}

/// The paper's hybrid pendulum (paper Eqs. 24–25) at the baseline parameters and forcing `mu_bar`.
pub fn hybrid(mu_bar: f64) -> HybridPendulum {
    Parameters {
        mu_bar,
        ..Parameters::default()
    }
    .hybrid()
    .unwrap()
}

/// The paper's reference pendulum at the baseline parameters and forcing `mu_bar`.
pub fn reference(mu_bar: f64) -> ReferencePendulum {
    Parameters {
        mu_bar,
        ..Parameters::default()
    }
    .reference()
    .unwrap()
}

/// Implements the boilerplate of [`System`] for a test problem given by its
/// right-hand side and Jacobian (the other derivatives are the defaults).
macro_rules! problem {
    ($name:ident, $n:expr, |$t:ident, $y:ident, $f:ident| $rhs:block, |$tj:ident, $yj:ident, $j:ident| $jac:block) => {
        impl System for $name {
            fn dim(&self) -> usize {
                $n
            }
            fn rhs(&self, $t: f64, $y: &[f64], $f: &mut [f64]) $rhs
            fn jacobian(&self, $tj: f64, $yj: &[f64], $j: &mut [f64]) $jac
            fn state_names(&self) -> Vec<String> {
                (0..$n).map(|i| format!("y{i}")).collect()
            }
        }
    };
}

/// `y' = λ y`, solution `y0 e^{λ t}`.
pub struct Decay(pub f64);
impl System for Decay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, y: &[f64], f: &mut [f64]) {
        f[0] = self.0 * y[0];
    }
    fn jacobian(&self, _t: f64, _y: &[f64], j: &mut [f64]) {
        j[0] = self.0;
    }
    fn state_names(&self) -> Vec<String> {
        vec!["y".into()]
    }
}

/// Harmonic oscillator `y0' = y1, y1' = −y0`; from (0, 1): `(sin t, cos t)`.
pub struct Oscillator;
problem!(
    Oscillator,
    2,
    |_t, y, f| {
        f[0] = y[1];
        f[1] = -y[0];
    },
    |_t, _y, j| {
        j.copy_from_slice(&[0.0, 1.0, -1.0, 0.0]);
    }
);

/// `y' = NaN`: every step must fail with a typed error.
pub struct NanRhs;
problem!(
    NanRhs,
    1,
    |_t, _y, f| {
        f[0] = f64::NAN;
    },
    |_t, _y, j| {
        j[0] = 0.0;
    }
);

/// `y' = 1` up to `t = t_bad`, NaN after (a model that fails).
pub struct NanAfter(pub f64);
impl System for NanAfter {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, _y: &[f64], f: &mut [f64]) {
        f[0] = if t > self.0 { f64::NAN } else { 1.0 };
    }
    fn jacobian(&self, _t: f64, _y: &[f64], j: &mut [f64]) {
        j[0] = 0.0;
    }
    fn state_names(&self) -> Vec<String> {
        vec!["y".into()]
    }
}

/// `y' = cos t`, solution `y0 + sin t`.
pub struct Cosine;
problem!(
    Cosine,
    1,
    |t, _y, f| {
        f[0] = t.cos();
    },
    |_t, _y, j| {
        j[0] = 0.0;
    }
);

/// `y' = y cos t`, solution `y0 e^{sin t}` (non-autonomous, variable coefficient).
pub struct ExpSin;
problem!(
    ExpSin,
    1,
    |t, y, f| {
        f[0] = y[0] * t.cos();
    },
    |t, _y, j| {
        j[0] = t.cos();
    }
);

/// `y' = y²`, solution `1/(1 − t)` from `y(0) = 1`: blows up at `t = 1`.
pub struct Square;
problem!(
    Square,
    1,
    |_t, y, f| {
        f[0] = y[0] * y[0];
    },
    |_t, y, j| {
        j[0] = 2.0 * y[0];
    }
);

/// Pendulum `θ'' = −sin θ` (nonlinear, for tangent checks).
pub struct Pendulum;
problem!(
    Pendulum,
    2,
    |_t, y, f| {
        f[0] = y[1];
        f[1] = -y[0].sin();
    },
    |_t, y, j| {
        j.copy_from_slice(&[0.0, 1.0, -y[0].cos(), 0.0]);
    }
);

/// Van der Pol `y1' = y2`, `y2' = μ (1 − y1²) y2 − y1`.
pub struct VanDerPol {
    /// Stiffness parameter `μ`.
    pub mu: f64,
}
impl System for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = self.mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
    fn jacobian(&self, _t: f64, y: &[f64], j: &mut [f64]) {
        j[0] = 0.0;
        j[1] = 1.0;
        j[2] = -2.0 * self.mu * y[0] * y[1] - 1.0;
        j[3] = self.mu * (1.0 - y[0] * y[0]);
    }
    fn state_names(&self) -> Vec<String> {
        vec!["y1".into(), "y2".into()]
    }
}

/// Hopf normal form `r' = r(1 − r²)`, `φ' = 1` in Cartesian coordinates:
/// nonlinear, non-stiff, `r(τ) = (1 + (1/r0² − 1) e^{−2τ})^{−1/2}`.
pub struct Hopf;

impl Hopf {
    /// The exact solution at `t` from `y0`.
    pub fn exact(t: f64, y0: &[f64]) -> [f64; 2] {
        let r0 = (y0[0] * y0[0] + y0[1] * y0[1]).sqrt();
        let phi0 = y0[1].atan2(y0[0]);
        let r = 1.0 / (1.0 + (1.0 / (r0 * r0) - 1.0) * (-2.0 * t).exp()).sqrt();
        [r * (phi0 + t).cos(), r * (phi0 + t).sin()]
    }
}

problem!(
    Hopf,
    2,
    |_t, y, d| {
        let s = 1.0 - y[0] * y[0] - y[1] * y[1];
        d[0] = y[0] * s - y[1];
        d[1] = y[1] * s + y[0];
    },
    |_t, y, j| {
        let s = 1.0 - y[0] * y[0] - y[1] * y[1];
        j[0] = s - 2.0 * y[0] * y[0];
        j[1] = -2.0 * y[0] * y[1] - 1.0;
        j[2] = -2.0 * y[0] * y[1] + 1.0;
        j[3] = s - 2.0 * y[1] * y[1];
    }
);

/// Prothero–Robinson `y' = λ (y − φ(τ)) + φ'(τ)`, solution `y = φ(τ)` from
/// `y(0) = φ(0)`, with `φ = sin` or `cos`; stiff for `λ ≪ 0` (λ = −2365 is as
/// stiff as the paper's hybrid pendulum). Non-autonomous, with exact `∂f/∂τ`,
/// and `L = λ` as the linear part.
pub struct ProtheroRobinson {
    /// The eigenvalue `λ`.
    pub lambda: f64,
    /// `φ = cos` instead of `sin`.
    cosine: bool,
}

impl ProtheroRobinson {
    /// `φ = sin`: `y' = λ (y − sin τ) + cos τ`, solution `sin τ` from 0.
    pub fn sine(lambda: f64) -> Self {
        ProtheroRobinson {
            lambda,
            cosine: false,
        }
    }

    /// `φ = cos`: `y' = λ (y − cos τ) − sin τ`, solution `cos τ` from 1.
    pub fn cosine(lambda: f64) -> Self {
        ProtheroRobinson {
            lambda,
            cosine: true,
        }
    }

    /// `(φ, φ', φ'')` at `t`.
    fn phi(&self, t: f64) -> (f64, f64, f64) {
        let (s, c) = (t.sin(), t.cos());
        if self.cosine {
            (c, -s, -c)
        } else {
            (s, c, -s)
        }
    }
}

impl System for ProtheroRobinson {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        let (phi, dphi, _) = self.phi(t);
        d[0] = self.lambda * (y[0] - phi) + dphi;
    }
    fn jacobian(&self, _t: f64, _y: &[f64], j: &mut [f64]) {
        j[0] = self.lambda;
    }
    fn time_derivative(&self, t: f64, _y: &[f64], d: &mut [f64]) {
        let (_, dphi, ddphi) = self.phi(t);
        d[0] = -self.lambda * dphi + ddphi;
    }
    fn jacobian_directional(&self, _t: f64, _y: &[f64], _v: &[f64], dj: &mut [f64]) {
        dj[0] = 0.0;
    }
    fn jacobian_time_derivative(&self, _t: f64, _y: &[f64], dj: &mut [f64]) {
        dj[0] = 0.0;
    }
    fn linear_part(&self) -> Option<Vec<f64>> {
        Some(vec![self.lambda])
    }
    fn state_names(&self) -> Vec<String> {
        vec!["y".into()]
    }
}

/// Stiff linear `y' = A y`, `A = S diag(λ1, λ2) S⁻¹`, `S = [[1, 1], [1, 2]]`:
/// `exp(Aτ) = S diag(e^{λ1 τ}, e^{λ2 τ}) S⁻¹` (non-normal, strongly coupled).
pub struct StiffLinear {
    /// First eigenvalue.
    pub l1: f64,
    /// Second eigenvalue.
    pub l2: f64,
}

impl StiffLinear {
    /// Row-major `S diag(g(λ1), g(λ2)) S⁻¹`, `S⁻¹ = [[2, −1], [−1, 1]]`.
    fn func(&self, g: impl Fn(f64) -> f64) -> [f64; 4] {
        let (a, b) = (g(self.l1), g(self.l2));
        [2.0 * a - b, -a + b, 2.0 * a - 2.0 * b, -a + 2.0 * b]
    }

    /// The propagator `exp(Aτ)`, row-major.
    pub fn expm(&self, t: f64) -> [f64; 4] {
        self.func(|l| (l * t).exp())
    }
}

impl System for StiffLinear {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
        let a = self.func(|l| l);
        mat_vec(2, &a, y, d);
    }
    fn jacobian(&self, _t: f64, _y: &[f64], j: &mut [f64]) {
        j.copy_from_slice(&self.func(|l| l));
    }
    fn time_derivative(&self, _t: f64, _y: &[f64], d: &mut [f64]) {
        d.iter_mut().for_each(|x| *x = 0.0);
    }
    fn jacobian_directional(&self, _t: f64, _y: &[f64], _v: &[f64], dj: &mut [f64]) {
        dj.iter_mut().for_each(|x| *x = 0.0);
    }
    fn jacobian_time_derivative(&self, _t: f64, _y: &[f64], dj: &mut [f64]) {
        dj.iter_mut().for_each(|x| *x = 0.0);
    }
    fn state_names(&self) -> Vec<String> {
        vec!["y1".into(), "y2".into()]
    }
}

/// Parametrically forced damped pendulum
/// `θ'' + c θ' + (1 + ε cos τ) sin θ = μ cos τ` — non-autonomous with a
/// time-dependent Jacobian; all second derivatives exact.
pub struct ForcedPendulum;

const C_DAMP: f64 = 0.3;
const EPS: f64 = 0.5;
const MU: f64 = 1.2;

impl System for ForcedPendulum {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = -C_DAMP * y[1] - (1.0 + EPS * t.cos()) * y[0].sin() + MU * t.cos();
    }
    fn jacobian(&self, t: f64, y: &[f64], j: &mut [f64]) {
        j[0] = 0.0;
        j[1] = 1.0;
        j[2] = -(1.0 + EPS * t.cos()) * y[0].cos();
        j[3] = -C_DAMP;
    }
    fn time_derivative(&self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = 0.0;
        d[1] = EPS * t.sin() * y[0].sin() - MU * t.sin();
    }
    fn jacobian_directional(&self, t: f64, y: &[f64], v: &[f64], dj: &mut [f64]) {
        dj.iter_mut().for_each(|x| *x = 0.0);
        dj[2] = (1.0 + EPS * t.cos()) * y[0].sin() * v[0];
    }
    fn jacobian_time_derivative(&self, t: f64, y: &[f64], dj: &mut [f64]) {
        dj.iter_mut().for_each(|x| *x = 0.0);
        dj[2] = EPS * t.sin() * y[0].cos();
    }
    fn state_names(&self) -> Vec<String> {
        vec!["theta".into(), "omega".into()]
    }
}

#[test]
fn the_problems_derivatives_match_finite_differences() {
    use crate::system::checks;
    let y = [0.3, -0.7];
    for (name, err) in [
        ("Hopf", checks::jacobian_fd_error(&Hopf, 0.4, &y)),
        (
            "VanDerPol",
            checks::jacobian_fd_error(&VanDerPol { mu: 3.0 }, 0.4, &y),
        ),
        (
            "ForcedPendulum",
            checks::jacobian_fd_error(&ForcedPendulum, 0.4, &y),
        ),
        (
            "ForcedPendulum second derivatives",
            checks::second_derivative_fd_error(&ForcedPendulum, 0.4, &y, &[0.2, -0.5]),
        ),
        (
            "StiffLinear",
            checks::jacobian_fd_error(&StiffLinear { l1: -1.0, l2: -3.0 }, 0.4, &y),
        ),
    ] {
        assert!(err < 1e-6, "{name}: {err:e}");
    }
    for pr in [ProtheroRobinson::sine(-3.0), ProtheroRobinson::cosine(-3.0)] {
        assert!(checks::second_derivative_fd_error(&pr, 0.4, &[0.1], &[1.0]) < 1e-6);
        // The solution solves the equation: y' = φ' on y = φ.
        let (phi, dphi, _) = pr.phi(0.4);
        let mut d = [0.0];
        pr.rhs(0.4, &[phi], &mut d);
        assert!((d[0] - dphi).abs() < 1e-15);
    }
}

/// `y0' = −y0`, `y1' = y1²`: from `(1, 1)` the second component blows up at
/// `t = 1` (`y1 = 1/(1 − t)`) while the first decays.
pub struct DecayAndSquare;
problem!(
    DecayAndSquare,
    2,
    |_t, y, f| {
        f[0] = -y[0];
        f[1] = y[1] * y[1];
    },
    |_t, y, j| {
        j.copy_from_slice(&[-1.0, 0.0, 0.0, 2.0 * y[1]]);
    }
);

/// `y0' = −y0`, `y1' = 1` up to `t = t_bad`, NaN after: the second
/// component of the model fails.
pub struct DecayAndNanAfter(pub f64);
impl System for DecayAndNanAfter {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], f: &mut [f64]) {
        f[0] = -y[0];
        f[1] = if t > self.0 { f64::NAN } else { 1.0 };
    }
    fn jacobian(&self, _t: f64, _y: &[f64], j: &mut [f64]) {
        j.copy_from_slice(&[-1.0, 0.0, 0.0, 0.0]);
    }
    fn state_names(&self) -> Vec<String> {
        vec!["y0".into(), "y1".into()]
    }
}

/// Largest error over all components at τ = 0, 0.5, … ≤ `t_end`, by
/// `solver` at `tol`, against Rodas5P at 1e-13 (a quick subset of
/// `examples/tolerance_proportionality.rs`, whose full grid is in
/// `bench/RESULTS-solvers.md`).
pub fn sampled_error<S: System>(solver: Solver, sys: &S, y0: &[f64], tol: f64, t_end: f64) -> f64 {
    use crate::integrate::{make_stepper, sample_at, uniform_times};
    let times = uniform_times(0.0, t_end, 0.5).unwrap();
    let run = |solver: Solver, tol: f64| {
        let mut st = make_stepper(solver, sys, 0.0, y0, &[], options(tol)).unwrap();
        sample_at(st.as_mut(), &times).unwrap()
    };
    let (a, b) = (run(solver, tol), run(Solver::Stiff, 1e-13));
    (0..a.len())
        .map(|i| max_abs_diff(a.sample(i), b.sample(i)))
        .fold(0.0, f64::max)
}

/// Assert the sampled error of `solver` (see [`sampled_error`]) below ten
/// tolerances on the hybrid pendulum from the rigid rest state, cases
/// `(μ̄, tol, τ_end)`, and on the hybrid Duffing oscillator from zero, cases
/// `(F, tol, τ_end)`.
pub fn assert_within_ten_tolerances(
    solver: Solver,
    pendulum: &[(f64, f64, f64)],
    duffing: &[(f64, f64, f64)],
) {
    for &(mu_bar, tol, t_end) in pendulum {
        let sys = hybrid(mu_bar);
        let err = sampled_error(solver, &sys, &sys.initial_state(0.0, 0.0), tol, t_end);
        assert!(
            err < 10.0 * tol,
            "{solver:?}, pendulum μ̄ = {mu_bar}, tol {tol}: error {err}"
        );
    }
    for &(force, tol, t_end) in duffing {
        let sys = crate::models::DuffingParameters {
            force,
            ..Default::default()
        }
        .hybrid()
        .unwrap();
        let err = sampled_error(solver, &sys, &vec![0.0; sys.dim()], tol, t_end);
        assert!(
            err < 10.0 * tol,
            "{solver:?}, Duffing F = {force}, tol {tol}: error {err}"
        );
    }
}
