//! The trait every dynamical system implements.
//!
//! A system is the right-hand side of an ODE `y' = f(τ, y)` together with its
//! analytic Jacobian `J = ∂f/∂y`. Integrators and analyses are generic over it.
//! Matrices are dense, **row-major**, `n × n` slices (`jac[i * n + j] = ∂f_i/∂y_j`).

/// A continuous-time dynamical system `y' = f(τ, y)` with analytic Jacobian.
///
/// The second-derivative hooks (`jacobian_directional`, `jacobian_time_derivative`)
/// are what a Rosenbrock method needs to integrate the variational equations
/// `Y' = J(τ, y) Y` together with the state while factoring only an `n × n`
/// matrix; their defaults are central finite differences of the Jacobian and
/// every model of this crate overrides them with the exact expressions.
pub trait System: Sync {
    /// State dimension `n`.
    fn dim(&self) -> usize;

    /// Right-hand side: `dydt = f(τ, y)`.
    fn rhs(&self, tau: f64, y: &[f64], dydt: &mut [f64]);

    /// Jacobian `jac = ∂f/∂y (τ, y)`, row-major `n × n`.
    fn jacobian(&self, tau: f64, y: &[f64], jac: &mut [f64]);

    /// Explicit time derivative `∂f/∂τ (τ, y)`.
    ///
    /// Default: central difference with step `1e-6 (1 + |τ|)`.
    fn time_derivative(&self, tau: f64, y: &[f64], dfdt: &mut [f64]) {
        let n = self.dim();
        let h = 1e-6 * (1.0 + tau.abs());
        let mut fm = vec![0.0; n];
        self.rhs(tau + h, y, dfdt);
        self.rhs(tau - h, y, &mut fm);
        for (d, m) in dfdt.iter_mut().zip(&fm) {
            *d = (*d - m) / (2.0 * h);
        }
    }

    /// Directional derivative of the Jacobian along `v`:
    /// `dj = Σ_k (∂J/∂y_k) v_k = d/dε J(τ, y + ε v) |_{ε=0}`, row-major `n × n`.
    ///
    /// Default: central difference of [`System::jacobian`].
    fn jacobian_directional(&self, tau: f64, y: &[f64], v: &[f64], dj: &mut [f64]) {
        let n = self.dim();
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 {
            dj.iter_mut().for_each(|x| *x = 0.0);
            return;
        }
        let eps = 1e-6 / norm;
        let yp: Vec<f64> = y.iter().zip(v).map(|(a, b)| a + eps * b).collect();
        let ym: Vec<f64> = y.iter().zip(v).map(|(a, b)| a - eps * b).collect();
        let mut jm = vec![0.0; n * n];
        self.jacobian(tau, &yp, dj);
        self.jacobian(tau, &ym, &mut jm);
        for (d, m) in dj.iter_mut().zip(&jm) {
            *d = (*d - m) / (2.0 * eps);
        }
    }

    /// Explicit time derivative of the Jacobian, `∂J/∂τ`, row-major `n × n`.
    ///
    /// Default: central difference of [`System::jacobian`].
    fn jacobian_time_derivative(&self, tau: f64, y: &[f64], djdt: &mut [f64]) {
        let n = self.dim();
        let h = 1e-6 * (1.0 + tau.abs());
        let mut jm = vec![0.0; n * n];
        self.jacobian(tau + h, y, djdt);
        self.jacobian(tau - h, y, &mut jm);
        for (d, m) in djdt.iter_mut().zip(&jm) {
            *d = (*d - m) / (2.0 * h);
        }
    }

    /// A constant matrix `L` (row-major `n × n`) that carries the stiffness:
    /// `f(τ, y) = L y + N(τ, y)` with `N` non-stiff. Exponential integrators
    /// treat `L y` exactly and only `N` explicitly.
    ///
    /// Default `None`: such an integrator then freezes the Jacobian at the
    /// initial state, which is right for a system whose stiff part is linear.
    fn linear_part(&self) -> Option<Vec<f64>> {
        None
    }

    /// `tr J`, if it is the same at every `(τ, y)` (a constant rate of phase-space
    /// volume contraction, Liouville). Lyapunov analyses then integrate it exactly
    /// instead of by quadrature on the dense output.
    fn constant_trace(&self) -> Option<f64> {
        None
    }

    /// Names of the state variables, in order (used for CSV/JSON columns).
    ///
    /// Default: `x0, x1, …, x(n−1)`; only output uses them.
    fn state_names(&self) -> Vec<String> {
        (0..self.dim()).map(|i| format!("x{i}")).collect()
    }

    /// Indices of the components that are angles (wrapped to (−π, π] in
    /// Poincaré sections and compared by smallest angular distance).
    fn angle_indices(&self) -> Vec<usize> {
        Vec::new()
    }

    /// Indices of the components that are velocities (the rates of the
    /// positions, angles or lengths): the drivers stop a run whose velocity
    /// passes [`VELOCITY_BOUND`](crate::integrate::VELOCITY_BOUND). Positions
    /// are never bounded (a rotating pendulum's angle grows without end).
    fn velocity_indices(&self) -> Vec<usize> {
        Vec::new()
    }

    /// Period of the explicit time dependence, if the system is periodically
    /// forced (`2π/Ω`). Such a system's extended phase space has one extra,
    /// exactly zero, Lyapunov exponent (the time direction).
    fn forcing_period(&self) -> Option<f64> {
        None
    }
}

impl<S: System + ?Sized> System for &S {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn rhs(&self, tau: f64, y: &[f64], dydt: &mut [f64]) {
        (**self).rhs(tau, y, dydt)
    }
    fn jacobian(&self, tau: f64, y: &[f64], jac: &mut [f64]) {
        (**self).jacobian(tau, y, jac)
    }
    fn time_derivative(&self, tau: f64, y: &[f64], dfdt: &mut [f64]) {
        (**self).time_derivative(tau, y, dfdt)
    }
    fn jacobian_directional(&self, tau: f64, y: &[f64], v: &[f64], dj: &mut [f64]) {
        (**self).jacobian_directional(tau, y, v, dj)
    }
    fn jacobian_time_derivative(&self, tau: f64, y: &[f64], djdt: &mut [f64]) {
        (**self).jacobian_time_derivative(tau, y, djdt)
    }
    fn linear_part(&self) -> Option<Vec<f64>> {
        (**self).linear_part()
    }
    fn constant_trace(&self) -> Option<f64> {
        (**self).constant_trace()
    }
    fn state_names(&self) -> Vec<String> {
        (**self).state_names()
    }
    fn angle_indices(&self) -> Vec<usize> {
        (**self).angle_indices()
    }
    fn velocity_indices(&self) -> Vec<usize> {
        (**self).velocity_indices()
    }
    fn forcing_period(&self) -> Option<f64> {
        (**self).forcing_period()
    }
}

/// Test helpers shared by the models' unit tests: finite-difference checks of
/// the analytic derivatives.
#[cfg(test)]
pub(crate) mod checks {
    use super::System;

    /// Maximum absolute difference between the analytic Jacobian and a central
    /// finite difference of the right-hand side, scaled by `1 + |J_ij|`.
    pub fn jacobian_fd_error<S: System>(sys: &S, tau: f64, y: &[f64]) -> f64 {
        let n = sys.dim();
        let mut jac = vec![0.0; n * n];
        sys.jacobian(tau, y, &mut jac);
        let mut worst: f64 = 0.0;
        for k in 0..n {
            let h = 1e-6 * (1.0 + y[k].abs());
            let mut yp = y.to_vec();
            let mut ym = y.to_vec();
            yp[k] += h;
            ym[k] -= h;
            let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
            sys.rhs(tau, &yp, &mut fp);
            sys.rhs(tau, &ym, &mut fm);
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                worst = worst.max((fd - jac[i * n + k]).abs() / (1.0 + jac[i * n + k].abs()));
            }
        }
        worst
    }

    /// `|tr J(τ, y) − constant_trace|` (the claim of [`System::constant_trace`]).
    pub fn constant_trace_error<S: System>(sys: &S, tau: f64, y: &[f64]) -> f64 {
        let n = sys.dim();
        let mut jac = vec![0.0; n * n];
        sys.jacobian(tau, y, &mut jac);
        let trace: f64 = (0..n).map(|i| jac[i * n + i]).sum();
        (trace - sys.constant_trace().expect("a constant trace")).abs()
    }

    /// Maximum scaled difference between an analytic override of
    /// `jacobian_directional` / `time_derivative` and finite differences.
    pub fn second_derivative_fd_error<S: System>(sys: &S, tau: f64, y: &[f64], v: &[f64]) -> f64 {
        let n = sys.dim();
        let mut dj = vec![0.0; n * n];
        sys.jacobian_directional(tau, y, v, &mut dj);
        let eps = 1e-6;
        let yp: Vec<f64> = y.iter().zip(v).map(|(a, b)| a + eps * b).collect();
        let ym: Vec<f64> = y.iter().zip(v).map(|(a, b)| a - eps * b).collect();
        let (mut jp, mut jm) = (vec![0.0; n * n], vec![0.0; n * n]);
        sys.jacobian(tau, &yp, &mut jp);
        sys.jacobian(tau, &ym, &mut jm);
        let mut worst: f64 = 0.0;
        for i in 0..n * n {
            let fd = (jp[i] - jm[i]) / (2.0 * eps);
            worst = worst.max((fd - dj[i]).abs() / (1.0 + dj[i].abs()));
        }
        let (mut ft, mut fp, mut fm) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        sys.time_derivative(tau, y, &mut ft);
        let h = 1e-6;
        sys.rhs(tau + h, y, &mut fp);
        sys.rhs(tau - h, y, &mut fm);
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            worst = worst.max((fd - ft[i]).abs() / (1.0 + ft[i].abs()));
        }
        worst
    }
}

/// The delayed terms `B y(τ − τd) + B′ y′(τ − τd)`, each matrix by its
/// non-zero entries `(row, column, value)`.
///
/// `B′` reads the stored solution's derivative (an equation of neutral
/// type). Its columns must be components whose derivative is continuous at
/// `τ0` (it is for any component whose derivative is itself a continuous
/// function of the state and of the delayed terms); otherwise the jump at
/// `τ0` recurs undamped at every `τ0 + k τd`, and only the first
/// breaking points are landed on (`integrate::delay::BREAKING_POINTS`).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct DelayCoupling {
    /// Entries of `B`.
    pub value: Vec<(usize, usize, f64)>,
    /// Entries of `B′`.
    pub derivative: Vec<(usize, usize, f64)>,
}

impl DelayCoupling {
    /// `B` alone (a retarded equation).
    pub fn value(entries: Vec<(usize, usize, f64)>) -> Self {
        DelayCoupling {
            value: entries,
            derivative: Vec::new(),
        }
    }

    /// The same coupling on both halves of a state `(y, v)` of size `2n`.
    pub(crate) fn doubled(&self, n: usize) -> Self {
        let double = |e: &[(usize, usize, f64)]| {
            e.iter()
                .flat_map(|&(r, c, b)| [(r, c, b), (n + r, n + c, b)])
                .collect()
        };
        DelayCoupling {
            value: double(&self.value),
            derivative: double(&self.derivative),
        }
    }
}
