//! Linearly implicit Rosenbrock (ROW) engine for any [`RosenbrockTableau`],
//! and [`Rodas5P`].
//!
//! One step of size `h` from `(τ0, y0)` with `W = I/(hγ) − J(τ0, y0)` solves,
//! for `i = 1..s`,
//!
//! ```text
//! W u_i = f(τ0 + c_i h, y0 + Σ_{j<i} a_ij u_j) + Σ_{j<i} (C_ij/h) u_j + h d_i ∂f/∂τ(τ0, y0)
//! y1 = y0 + Σ b_i u_i,     err = Σ e_i u_i
//! ```
//!
//! (Hairer & Wanner, *Solving ODEs II*, §IV.7, transformed formulation; the
//! coefficients are data, see [`rosenbrock_tableau`](super::rosenbrock_tableau)).
//! The Jacobian enters the method itself, so unlike a Newton-based implicit
//! method it must be the exact Jacobian for the order to hold. Step-size
//! control is the shared loop [`Adaptive`].
//!
//! # Tangent columns
//! The variational equations `Y' = J(τ, y) Y` are integrated by applying the
//! *same* Rosenbrock method to the augmented system `z = (y, Y)`,
//! `f_aug = (f, J Y)`, whose Jacobian is block lower triangular,
//!
//! ```text
//! J_aug = [ J  0     ]      D v = (Σ_k ∂J/∂y_k v_k) Y   (System::jacobian_directional)
//!         [ D  I ⊗ J ]      ∂f_aug/∂τ = (f_τ, J_τ Y)    (System::jacobian_time_derivative)
//! ```
//!
//! so `W_aug u = r` is solved by block forward substitution with the one `n × n`
//! LU of `W`: `W u^y = r^y`, then `W u^{Y_c} = r^{Y_c} + D_c u^y` for each column.
//! The tangent is thus exactly the derivative of the discrete flow map `y0 ↦ y1`
//! (the Rosenbrock step is differentiated exactly, not approximated), at the
//! cost per step of one LU of size `n` and `s (1 + k)` triangular solves.

use super::adaptive::{Adaptive, Landing, Method, Start};
use super::rosenbrock_sized::{self as sized, head};
use super::rosenbrock_tableau::{RosenbrockTableau, MAX_STAGES, RODAS5P};
use super::{StepStats, StepperOptions};
use crate::error::IntegrationError;
use crate::linalg::{mat_vec, Lu};
use crate::system::System;

/// A Rosenbrock method for any [`RosenbrockTableau`]: stages, trial step,
/// error estimate and dense output ([`Method`] for the step loop
/// [`Adaptive`]), optionally carrying `k` tangent columns.
pub struct Rosenbrock<S: System> {
    system: S,
    tableau: &'static RosenbrockTableau,
    /// State dimension.
    n: usize,
    /// Tangent columns.
    k: usize,
    /// Augmented state `(y, Y)`, length `n (1 + k)`; `Y` column-major.
    z: Vec<f64>,
    /// Augmented state at the start of the last step (dense output, error reports).
    z_prev: Vec<f64>,
    /// Dense-output vectors `K_1, K_2, K_3` of the last step (`3 n`).
    dense: Vec<f64>,
    /// Whether `f0, jac0, dfdt0, djdt0` belong to the current `(t, y)`.
    start_valid: bool,
    f0: Vec<f64>,
    jac0: Vec<f64>,
    dfdt0: Vec<f64>,
    djdt0: Vec<f64>,
    /// Whether the kernels compiled for dimension `n` run the steps
    /// ([`crate::integrate::sized_kernels`]).
    sized: bool,
    /// Whether the tableau is [`RODAS5P`] (its coefficients are compiled into the sized kernels).
    rodas5p: bool,
    work: Workspace,
}

/// Buffers of one step attempt, allocated once.
struct Workspace {
    w: Vec<f64>,
    lu: Lu,
    scratch: Vec<f64>,
    /// Stage increments, `stages × n(1+k)`.
    u: Vec<f64>,
    /// Stage argument `z0 + Σ a_ij u_j`.
    z_stage: Vec<f64>,
    f_stage: Vec<f64>,
    jac_stage: Vec<f64>,
    /// `D` for the current stage plus `h d_i J_τ` (both act on `Y0`).
    dj: Vec<f64>,
    rhs: Vec<f64>,
    z_new: Vec<f64>,
    err: Vec<f64>,
}

/// Rodas5P: L-stable, stiffly accurate Rosenbrock method of order 5(4) with
/// order-4 dense output ([`RODAS5P`] on [`Rosenbrock`]).
///
/// Step sizes are set by accuracy, not stability: on the paper's hybrid
/// pendulum (eigenvalue ≈ −2365 of the interface mode) the step is governed by
/// the slow pendulum dynamics, where Dormand–Prince is capped at `|hλ| ≲ 3.3`.
///
/// Per attempted step: one Jacobian at the step start (reused when the step is
/// rejected), one LU of `I/(hγ) − J`, 7 new right-hand sides (8 on the first
/// attempt of a step), `8 (1 + k)` triangular solves; with `k > 0` also the
/// Jacobian at each stage point (for `J(τ_i, y_i) Y_i`) and one
/// [`System::jacobian_directional`] per stage.
///
/// Reference: Hairer & Wanner, *Solving ODEs II*, §IV.7; G. Steinebach,
/// BIT 63, 27 (2023) (the Rodas5P coefficients).
pub type Rodas5P<S> = Adaptive<Rosenbrock<S>>;

impl<S: System> Adaptive<Rosenbrock<S>> {
    /// Rodas5P stepper for `system` at `(t0, y0)` with tangent columns
    /// `tangent0` (`n × k` column-major, empty for none).
    ///
    /// # Errors
    /// [`IntegrationError::InvalidSetting`] for invalid tolerances, step
    /// settings or mismatched lengths.
    pub fn new(
        system: S,
        t0: f64,
        y0: &[f64],
        tangent0: &[f64],
        options: StepperOptions,
    ) -> Result<Self, IntegrationError> {
        Self::with_tableau(&RODAS5P, system, t0, y0, tangent0, options)
    }

    /// Stepper for the Rosenbrock `tableau` on `system` at `(t0, y0)` with
    /// tangent columns `tangent0` (`n × k` column-major, empty for none).
    ///
    /// # Errors
    /// [`IntegrationError::InvalidSetting`] for invalid tolerances, step
    /// settings, mismatched lengths or a tableau with no or more than
    /// [`MAX_STAGES`] stages.
    pub fn with_tableau(
        tableau: &'static RosenbrockTableau,
        system: S,
        t0: f64,
        y0: &[f64],
        tangent0: &[f64],
        options: StepperOptions,
    ) -> Result<Self, IntegrationError> {
        let (start, z) = Start::new(&system, t0, y0, tangent0, options)?;
        let (n, k) = (start.n, start.k);
        if tableau.stages == 0 || tableau.stages > MAX_STAGES {
            return Err(IntegrationError::InvalidSetting {
                name: "tableau",
                value: format!("{} stages", tableau.stages),
                expected: "between 1 and MAX_STAGES stages",
            });
        }
        let m = z.len();
        let method = Rosenbrock {
            system,
            tableau,
            n,
            k,
            z_prev: z.clone(),
            z,
            dense: vec![0.0; tableau.dense.len() * n],
            start_valid: false,
            f0: vec![0.0; n],
            jac0: vec![0.0; n * n],
            dfdt0: vec![0.0; n],
            djdt0: vec![0.0; if k > 0 { n * n } else { 0 }],
            sized: start.sized,
            rodas5p: *tableau == RODAS5P,
            work: Workspace {
                w: vec![0.0; n * n],
                lu: Lu::new(n),
                scratch: vec![0.0; n],
                u: vec![0.0; tableau.stages * m],
                z_stage: vec![0.0; m],
                f_stage: vec![0.0; n],
                jac_stage: vec![0.0; n * n],
                dj: vec![0.0; n * n],
                rhs: vec![0.0; m],
                z_new: vec![0.0; m],
                err: vec![0.0; m],
            },
        };
        Ok(Adaptive::from_method(method, start, Landing::KeepProposal))
    }
}

impl<S: System> Rosenbrock<S> {
    /// The tableau being stepped.
    pub fn tableau(&self) -> &'static RosenbrockTableau {
        self.tableau
    }

    /// Whether the steps run on the kernels compiled for this dimension
    /// (`n ≤` [`MAX_SIZED_DIM`](crate::integrate::MAX_SIZED_DIM) and
    /// [`sized_kernels`](crate::integrate::sized_kernels) when the stepper was built).
    pub fn uses_sized_kernels(&self) -> bool {
        self.sized
    }

    /// The stages of a step of signed size `h` on runtime-sized slices (any `n`).
    fn attempt_runtime(
        &mut self,
        t0: f64,
        h: f64,
        stats: &mut StepStats,
    ) -> Result<bool, IntegrationError> {
        let (n, k) = (self.n, self.k);
        let m = n * (1 + k);
        let tab = self.tableau;
        let Workspace {
            w,
            lu,
            scratch,
            u,
            z_stage,
            f_stage,
            jac_stage,
            dj,
            rhs,
            z_new,
            err,
        } = &mut self.work;
        let z0 = &self.z;
        let y0 = &z0[..n];

        let inv_hg = 1.0 / (h * tab.gamma);
        for (wi, ji) in w.iter_mut().zip(&self.jac0) {
            *wi = -ji;
        }
        for i in 0..n {
            w[i * n + i] += inv_hg;
        }
        stats.factorizations += 1;
        if !lu.factor(w) {
            return Err(IntegrationError::LinearSolveFailed {
                tau: t0,
                h,
                state: y0.to_vec(),
            });
        }

        for i in 0..tab.stages {
            // Stage argument z0 + Σ a_ij u_j (state and tangent alike).
            z_stage.copy_from_slice(z0);
            for j in 0..i {
                let a = tab.a[i][j];
                if a != 0.0 {
                    let uj = &u[j * m..(j + 1) * m];
                    for (zs, x) in z_stage.iter_mut().zip(uj) {
                        *zs += a * x;
                    }
                }
            }
            // c_i = 1 exactly for the stiffly accurate stages: land on τ0 + h.
            let ti = if tab.nodes[i] == 1.0 {
                t0 + h
            } else {
                t0 + tab.nodes[i] * h
            };
            let dh = tab.time_weights[i] * h;

            // rhs = f_aug(τ_i, z_i) + Σ (C_ij/h) u_j + h d_i ∂f_aug/∂τ, state part.
            let f_i: &[f64] = if i == 0 {
                &self.f0
            } else {
                self.system.rhs(ti, &z_stage[..n], f_stage);
                stats.rhs_evals += 1;
                f_stage
            };
            for r in 0..n {
                rhs[r] = f_i[r] + dh * self.dfdt0[r];
            }
            // Tangent part: J(τ_i, y_i) Y_i + h d_i J_τ Y0 (+ D u^y below).
            if k > 0 {
                let j_i: &[f64] = if i == 0 {
                    &self.jac0
                } else {
                    self.system.jacobian(ti, &z_stage[..n], jac_stage);
                    stats.jacobian_evals += 1;
                    jac_stage
                };
                for c in 0..k {
                    let cols = (1 + c) * n..(2 + c) * n;
                    mat_vec(n, j_i, &z_stage[cols.clone()], &mut rhs[cols]);
                }
            }
            for j in 0..i {
                let cij = tab.c_coupling[i][j] / h;
                if cij != 0.0 {
                    let uj = &u[j * m..(j + 1) * m];
                    for (r, x) in rhs.iter_mut().zip(uj) {
                        *r += cij * x;
                    }
                }
            }

            let ui = &mut u[i * m..(i + 1) * m];
            ui[..n].copy_from_slice(&rhs[..n]);
            lu.solve_in_place(&mut ui[..n], scratch);
            if k > 0 {
                // Block row of J_aug below the state: W u^{Y_c} = r^{Y_c} + D_c u^y,
                // D_c u^y = (Σ_l ∂J/∂y_l u^y_l) Y0_c, evaluated at the step start.
                self.system.jacobian_directional(t0, y0, &ui[..n], dj);
                if dh != 0.0 {
                    for (d, jt) in dj.iter_mut().zip(&self.djdt0) {
                        *d += dh * jt;
                    }
                }
                for c in 0..k {
                    let cols = (1 + c) * n..(2 + c) * n;
                    mat_vec(n, dj, &z0[cols.clone()], &mut ui[cols.clone()]);
                    for (x, r) in ui[cols.clone()].iter_mut().zip(&rhs[cols.clone()]) {
                        *x += r;
                    }
                    lu.solve_in_place(&mut ui[cols], scratch);
                }
            }
            stats.linear_solves += 1 + k as u64;
        }

        z_new.copy_from_slice(z0);
        err.iter_mut().for_each(|e| *e = 0.0);
        for i in 0..tab.stages {
            let ui = &u[i * m..(i + 1) * m];
            let (b, e) = (tab.b[i], tab.e[i]);
            if b != 0.0 {
                for (zn, x) in z_new.iter_mut().zip(ui) {
                    *zn += b * x;
                }
            }
            if e != 0.0 {
                for (er, x) in err.iter_mut().zip(ui) {
                    *er += e * x;
                }
            }
        }
        Ok(true)
    }

    /// [`Method::accept`] on runtime-sized slices (any `n`).
    fn accept_runtime(&mut self) {
        let n = self.n;
        let m = self.z.len();
        let tab = self.tableau;
        self.z_prev.copy_from_slice(&self.z);
        for (r, row) in tab.dense.iter().enumerate() {
            let kr = &mut self.dense[r * n..(r + 1) * n];
            kr.iter_mut().for_each(|x| *x = 0.0);
            for (j, &hj) in row.iter().enumerate().take(tab.stages) {
                let uj = &self.work.u[j * m..j * m + n];
                for (x, v) in kr.iter_mut().zip(uj) {
                    *x += hj * v;
                }
            }
        }
        self.z.copy_from_slice(&self.work.z_new);
        self.start_valid = false;
    }
    /// [`Method::attempt`] on the kernels compiled for dimension `n`
    /// ([`rosenbrock_sized`](super::rosenbrock_sized)); `None` if there is none.
    fn attempt_sized(
        &mut self,
        t0: f64,
        h: f64,
        stats: &mut StepStats,
    ) -> Option<Result<bool, IntegrationError>> {
        let start = sized::StepStart {
            system: &self.system,
            tableau: self.tableau,
            k: self.k,
            z0: &self.z,
            f0: &self.f0,
            jac0: &self.jac0,
            dfdt0: &self.dfdt0,
            djdt0: &self.djdt0,
        };
        let w = &mut self.work;
        let mut out = sized::StepBuffers {
            u: &mut w.u,
            f_stage: &mut w.f_stage,
            jac_stage: &mut w.jac_stage,
            dj: &mut w.dj,
            z_stage: &mut w.z_stage,
            rhs: &mut w.rhs,
            z_new: &mut w.z_new,
            err: &mut w.err,
        };
        sized::attempt(self.n, self.rodas5p, &start, &mut out, t0, h, stats)
    }

    /// [`Method::accept`] on the kernels compiled for dimension `n`; `false`
    /// (nothing done) if there is none.
    fn accept_sized(&mut self) -> bool {
        // The current state becomes the step start without a copy (`z_prev`
        // is overwritten from `z_new` next).
        std::mem::swap(&mut self.z_prev, &mut self.z);
        let w = &self.work;
        let done = sized::accept(
            self.n,
            self.rodas5p,
            self.tableau,
            &w.u,
            &mut self.dense,
            &w.z_new,
            &mut self.z,
        );
        if !done {
            std::mem::swap(&mut self.z_prev, &mut self.z);
            return false;
        }
        self.start_valid = false;
        true
    }

    /// [`Method::interpolate`] for a state dimension `N` known at compile time.
    fn interpolate_sized<const N: usize>(&self, t_prev: f64, t_now: f64, t: f64, out: &mut [f64]) {
        let h = t_now - t_prev;
        if h == 0.0 {
            out[..N].copy_from_slice(&self.z[..N]);
            return;
        }
        let theta = (t - t_prev) / h;
        let theta1 = 1.0 - theta;
        let (k1, k2, k3): ([f64; N], [f64; N], [f64; N]) = (
            head(&self.dense),
            head(&self.dense[N..]),
            head(&self.dense[2 * N..]),
        );
        let (y0, y1): ([f64; N], [f64; N]) = (head(&self.z_prev), head(&self.z));
        let out = &mut out[..N];
        for i in 0..N {
            let poly = k1[i] + theta * (k2[i] + theta * k3[i]);
            out[i] = theta1 * y0[i] + theta * (y1[i] + theta1 * poly);
        }
    }
}

impl<S: System> Method for Rosenbrock<S> {
    fn augmented(&self) -> &[f64] {
        &self.z
    }
    fn error_order(&self) -> u32 {
        self.tableau.error_order
    }
    /// The embedded order (4 for Rodas5P).
    fn starting_step_order(&self) -> u32 {
        self.tableau.error_order
    }
    fn rhs(&self, tau: f64, y: &[f64], out: &mut [f64]) {
        self.system.rhs(tau, y, out);
    }

    /// Evaluate `f, J, ∂f/∂τ` (and `∂J/∂τ` with tangents) at the step start,
    /// once per accepted step: a rejected attempt reuses them.
    fn prepare(&mut self, tau: f64, stats: &mut StepStats) -> Result<(), IntegrationError> {
        if self.start_valid {
            return Ok(());
        }
        let y = &self.z[..self.n];
        self.system.rhs(tau, y, &mut self.f0);
        self.system.jacobian(tau, y, &mut self.jac0);
        self.system.time_derivative(tau, y, &mut self.dfdt0);
        if self.k > 0 {
            self.system
                .jacobian_time_derivative(tau, y, &mut self.djdt0);
        }
        stats.rhs_evals += 1;
        stats.jacobian_evals += 1;
        if self.sized {
            // One pass without early exits (vectorised) for the usual, finite case.
            let finite = |v: &[f64]| v.iter().fold(true, |ok, x| ok & x.is_finite());
            if finite(&self.f0) & finite(&self.dfdt0) & finite(&self.jac0) & finite(&self.djdt0) {
                self.start_valid = true;
                return Ok(());
            }
        }
        // (what, first non-finite entry, whether entries are state components)
        let first_bad = |v: &[f64]| v.iter().position(|x| !x.is_finite());
        let bad = [
            ("f(τ, y)", first_bad(&self.f0), true),
            ("∂f/∂τ", first_bad(&self.dfdt0), true),
            ("the Jacobian ∂f/∂y", first_bad(&self.jac0), false),
            ("∂J/∂τ", first_bad(&self.djdt0), false),
        ]
        .into_iter()
        .find_map(|(name, i, by_component)| i.map(|i| (name, i, by_component)));
        if let Some((name, i, by_component)) = bad {
            let n = self.n;
            return Err(IntegrationError::NonFiniteState {
                tau,
                what: if by_component {
                    format!("{name} at the step start is not finite")
                } else {
                    format!(
                        "{name} at the step start is not finite, entry ({}, {})",
                        i / n,
                        i % n
                    )
                },
                component: by_component.then_some(i),
                state: y.to_vec(),
            });
        }
        self.start_valid = true;
        Ok(())
    }

    fn start_derivative(&self) -> &[f64] {
        &self.f0
    }

    /// Compute the stages of a step of signed size `h` into the workspace
    /// (`z_new`, `err`, `u`).
    ///
    /// # Errors
    /// [`IntegrationError::LinearSolveFailed`] if `I/(hγ) − J` is singular.
    fn attempt(
        &mut self,
        t0: f64,
        h: f64,
        _level: Option<i64>,
        stats: &mut StepStats,
    ) -> Result<bool, IntegrationError> {
        if self.sized {
            if let Some(result) = self.attempt_sized(t0, h, stats) {
                return result;
            }
        }
        self.attempt_runtime(t0, h, stats)
    }

    fn trial(&self) -> (&[f64], &[f64]) {
        (&self.work.z_new, &self.work.err)
    }

    fn last_step(&self) -> (&[f64], &[f64]) {
        (&self.z_prev, &self.work.err)
    }

    /// Make the attempted step the current one, with its dense-output vectors
    /// `K_r = Σ_j H_rj u_j`.
    fn accept(&mut self, _h: f64) {
        if self.sized && self.accept_sized() {
            return;
        }
        self.accept_runtime()
    }

    fn set_tangent(&mut self, tangent: &[f64]) {
        self.z[self.n..].copy_from_slice(tangent);
    }

    /// Order-4 continuous extension of the state (Rodas5P):
    /// `y(θ) = (1 − θ) y0 + θ (y1 + (1 − θ)(K_1 + θ (K_2 + θ K_3)))`, `θ = (τ − τ0)/h`.
    fn interpolate(&self, t_prev: f64, t_now: f64, t: f64, out: &mut [f64]) {
        if self.sized {
            macro_rules! sized {
                ($($n:literal)*) => {
                    match self.n {
                        $($n => return self.interpolate_sized::<$n>(t_prev, t_now, t, out),)*
                        _ => {}
                    }
                };
            }
            sized!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
        }
        let n = self.n;
        let h = t_now - t_prev;
        if h == 0.0 {
            out[..n].copy_from_slice(&self.z[..n]);
            return;
        }
        let theta = (t - t_prev) / h;
        let theta1 = 1.0 - theta;
        let (k1, rest) = self.dense.split_at(n);
        let (k2, k3) = rest.split_at(n);
        for i in 0..n {
            let poly = k1[i] + theta * (k2[i] + theta * k3[i]);
            out[i] = theta1 * self.z_prev[i] + theta * (self.z[i] + theta1 * poly);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::test_problems::*;
    use crate::integrate::{Stepper, Tolerances};

    // ---------------------------------------------------------------- helpers

    /// Step until `t_end` exactly (the drivers are not used here on purpose).
    fn run(st: &mut impl Stepper, t_end: f64) {
        let mut guard = 0u64;
        while st.t() != t_end {
            st.step(t_end).expect("integration failed");
            guard += 1;
            assert!(guard < 10_000_000, "runaway");
        }
    }

    fn fixed_run<S: System>(sys: S, y0: &[f64], t_end: f64, steps: usize) -> Vec<f64> {
        let st = Rodas5P::new(sys, 0.0, y0, &[], options(1e-6)).unwrap();
        fixed_steps(st, t_end, steps).state().to_vec()
    }

    // ---------------------------------------------------------------- order

    #[test]
    fn global_order_is_5_on_nonlinear_problem() {
        let y0 = [0.5, 0.0];
        let t_end = 2.0;
        let exact = Hopf::exact(t_end, &y0);
        let errs: Vec<f64> = [8, 16, 32, 64]
            .iter()
            .map(|&s| max_abs_diff(&fixed_run(Hopf, &y0, t_end, s), &exact))
            .collect();
        let p = orders(&errs);
        eprintln!("Hopf global errors {errs:?}, orders {p:?}");
        assert!(p.iter().all(|&q| (4.6..5.7).contains(&q)), "orders {p:?}");
    }

    #[test]
    fn global_order_is_5_on_non_autonomous_problem() {
        // y' = −(y − sin τ) + cos τ, y = sin τ: exercises the ∂f/∂τ terms
        // (dropping them gives order 1).
        let t_end = 3.0;
        let errs: Vec<f64> = [8, 16, 32, 64]
            .iter()
            .map(|&s| {
                let y = fixed_run(ProtheroRobinson::sine(-1.0), &[0.0], t_end, s);
                (y[0] - t_end.sin()).abs()
            })
            .collect();
        let p = orders(&errs);
        eprintln!("non-autonomous global errors {errs:?}, orders {p:?}");
        assert!(p.iter().all(|&q| (4.6..5.7).contains(&q)), "orders {p:?}");
    }

    #[test]
    fn local_orders_of_solution_embedded_and_dense_output() {
        // One step from the exact value: local error O(h^{p+1}).
        let y0 = [0.5, 0.0];
        let mut main = Vec::new();
        let mut embedded = Vec::new();
        let mut dense = Vec::new();
        for &h in &[0.1, 0.05, 0.025, 0.0125] {
            let mut st = Rodas5P::new(Hopf, 0.0, &y0, &[], options(1e-6)).unwrap();
            st.step_fixed(h).unwrap();
            let exact = Hopf::exact(h, &y0);
            main.push(max_abs_diff(st.state(), &exact));
            let emb: Vec<f64> = st
                .state()
                .iter()
                .zip(st.method().trial().1)
                .map(|(y, e)| y - e)
                .collect();
            embedded.push(max_abs_diff(&emb, &exact));
            let mut mid = [0.0; 2];
            st.interpolate(0.5 * h, &mut mid);
            dense.push(max_abs_diff(&mid, &Hopf::exact(0.5 * h, &y0)));
        }
        let (pm, pe, pd) = (orders(&main), orders(&embedded), orders(&dense));
        eprintln!("local orders: main {pm:?}, embedded {pe:?}, dense {pd:?}");
        assert!(pm.iter().all(|&q| (5.5..6.8).contains(&q)), "main {pm:?}");
        assert!(
            pe.iter().all(|&q| (4.6..5.9).contains(&q)),
            "embedded {pe:?}"
        );
        assert!(pd.iter().all(|&q| (4.5..5.8).contains(&q)), "dense {pd:?}");
    }

    #[test]
    fn dense_output_matches_endpoints() {
        let mut st = Rodas5P::new(Hopf, 0.0, &[0.5, 0.0], &[], options(1e-8)).unwrap();
        st.step(1.0).unwrap();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        st.interpolate(st.t_prev(), &mut a);
        st.interpolate(st.t(), &mut b);
        assert!(max_abs_diff(&a, &[0.5, 0.0]) < 1e-15);
        assert!(max_abs_diff(&b, st.state()) < 1e-15);
    }

    // ---------------------------------------------------------------- adaptive accuracy

    /// Error of an adaptive run in units of the tolerance, forward and backward.
    #[test]
    fn error_in_tolerance_units_forward_and_backward() {
        for &tol in &[1e-5, 1e-7, 1e-9] {
            for &t_end in &[5.0, -5.0] {
                let y0 = [0.5, 0.0];
                let mut st = Rodas5P::new(Hopf, 0.0, &y0, &[], options(tol)).unwrap();
                run(&mut st, t_end);
                let err = max_abs_diff(st.state(), &Hopf::exact(t_end, &y0));
                let s = st.stats();
                eprintln!(
                    "tol {tol:e} t_end {t_end}: error/tol = {:.3}, steps {} + {} rejected",
                    err / tol,
                    s.accepted,
                    s.rejected
                );
                assert!(
                    err / tol < 10.0,
                    "error {err:e} at tol {tol:e}, t_end {t_end}"
                );
                // Sampling the dense output in a backward step works too.
                let mut mid = [0.0; 2];
                let tm = 0.5 * (st.t() + st.t_prev());
                st.interpolate(tm, &mut mid);
                assert!(max_abs_diff(&mid, &Hopf::exact(tm, &y0)) / tol < 10.0);
            }
        }
    }

    #[test]
    fn prothero_robinson_stiff_is_accurate_with_few_steps() {
        let tol = 1e-6;
        let sys = ProtheroRobinson::sine(-1e6);
        let mut st = Rodas5P::new(sys, 0.0, &[0.0], &[], options(tol)).unwrap();
        let t_end = 10.0;
        run(&mut st, t_end);
        let err = (st.state()[0] - t_end.sin()).abs();
        let s = st.stats();
        eprintln!(
            "Prothero-Robinson λ=-1e6: error/tol = {:.3}, stats {s:?}",
            err / tol
        );
        assert!(err / tol < 5.0, "error {err:e}");
        // Accuracy-limited: a step of O(0.1) on a period-2π solution.
        assert!(s.accepted + s.rejected < 300, "{s:?}");
    }

    #[test]
    fn stiff_linear_system_matches_matrix_exponential() {
        let tol = 1e-7;
        let sys = StiffLinear { l1: -1.0, l2: -1e4 };
        let e = sys.expm(3.0);
        let y0 = [1.0, 0.5];
        let mut exact = [0.0; 2];
        mat_vec(2, &e, &y0, &mut exact);
        let mut st = Rodas5P::new(sys, 0.0, &y0, &[], options(tol)).unwrap();
        run(&mut st, 3.0);
        let err = max_abs_diff(st.state(), &exact);
        let s = st.stats();
        eprintln!("stiff linear: error/tol = {:.3}, stats {s:?}", err / tol);
        assert!(err / tol < 5.0, "error {err:e}");
        assert!(s.accepted + s.rejected < 200, "{s:?}");
    }

    #[test]
    fn van_der_pol_mu_1000_one_period() {
        // Period ≈ (3 − 2 ln 2) μ ≈ 1614 for μ = 1000.
        let mut st = Rodas5P::new(
            VanDerPol { mu: 1000.0 },
            0.0,
            &[2.0, 0.0],
            &[],
            options(1e-6),
        )
        .unwrap();
        run(&mut st, 1700.0);
        let s = st.stats();
        eprintln!(
            "Van der Pol μ=1000 to τ=1700: y = {:?}, stats {s:?}",
            st.state()
        );
        assert!(s.accepted + s.rejected < 3000, "{s:?}");
        // One step start → one Jacobian: rejections reuse it.
        assert_eq!(s.jacobian_evals, s.accepted);
        assert_eq!(s.factorizations, s.accepted + s.rejected);
        // Back near the start of the cycle (y1 close to ±2 on the slow branch).
        assert!(st.state()[0].abs() > 1.5 && st.state()[0].abs() < 2.01);
    }

    // ---------------------------------------------------------------- tangent

    #[test]
    fn tangent_of_linear_system_is_matrix_exponential() {
        let sys = StiffLinear {
            l1: -0.5,
            l2: -2000.0,
        };
        let t_end = 2.0;
        let e = sys.expm(t_end);
        // Y0 = I, column-major.
        let mut st = Rodas5P::new(
            &sys,
            0.0,
            &[1.0, -1.0],
            &[1.0, 0.0, 0.0, 1.0],
            options(1e-8),
        )
        .unwrap();
        run(&mut st, t_end);
        let y = st.tangent();
        // Column-major tangent vs row-major exponential.
        let worst = (0..2)
            .flat_map(|c| (0..2).map(move |i| (c, i)))
            .map(|(c, i)| (y[c * 2 + i] - e[i * 2 + c]).abs())
            .fold(0.0, f64::max);
        eprintln!("tangent vs exp(Aτ): {worst:e}, stats {:?}", st.stats());
        assert!(worst < 1e-7, "{worst:e}");
    }

    #[test]
    fn tangent_matches_finite_difference_of_flow_map() {
        let y0 = [0.3, -0.2];
        let t_end = 6.0;
        let tight = options(1e-11);
        let flow = |y: &[f64]| {
            let mut st = Rodas5P::new(ForcedPendulum, 0.0, y, &[], tight).unwrap();
            run(&mut st, t_end);
            st.state().to_vec()
        };
        let mut st = Rodas5P::new(ForcedPendulum, 0.0, &y0, &[1.0, 0.0, 0.0, 1.0], tight).unwrap();
        run(&mut st, t_end);
        let y = st.tangent().to_vec();
        let d = 1e-5;
        let mut worst: f64 = 0.0;
        for c in 0..2 {
            let (mut yp, mut ym) = (y0, y0);
            yp[c] += d;
            ym[c] -= d;
            let (fp, fm) = (flow(&yp), flow(&ym));
            for i in 0..2 {
                let fd = (fp[i] - fm[i]) / (2.0 * d);
                worst = worst.max((fd - y[c * 2 + i]).abs() / (1.0 + fd.abs()));
            }
        }
        eprintln!("tangent vs FD of flow: {worst:e}");
        assert!(worst < 1e-6, "{worst:e}");
    }

    #[test]
    fn tangent_is_exact_derivative_of_one_discrete_step() {
        // The augmented method differentiates the Rosenbrock step exactly:
        // a fixed step of the tangent equals the FD of the fixed-step map to
        // FD accuracy, independent of h (no O(h^p) discrepancy).
        let y0 = [1.0, 0.4];
        let h = 0.7;
        let step_map = |y: &[f64]| {
            let mut st = Rodas5P::new(ForcedPendulum, 0.3, y, &[], options(1e-6)).unwrap();
            st.step_fixed(h).unwrap();
            st.state().to_vec()
        };
        let mut st = Rodas5P::new(
            ForcedPendulum,
            0.3,
            &y0,
            &[1.0, 0.0, 0.0, 1.0],
            options(1e-6),
        )
        .unwrap();
        st.step_fixed(h).unwrap();
        let d = 1e-6;
        let mut worst: f64 = 0.0;
        for c in 0..2 {
            let (mut yp, mut ym) = (y0, y0);
            yp[c] += d;
            ym[c] -= d;
            let (fp, fm) = (step_map(&yp), step_map(&ym));
            for i in 0..2 {
                let fd = (fp[i] - fm[i]) / (2.0 * d);
                worst = worst.max((fd - st.tangent()[c * 2 + i]).abs());
            }
        }
        eprintln!("one-step tangent vs FD of step map: {worst:e}");
        assert!(worst < 1e-8, "{worst:e}");
    }

    #[test]
    fn set_tangent_restarts_the_columns() {
        let sys = StiffLinear {
            l1: -1.0,
            l2: -500.0,
        };
        let mut st = Rodas5P::new(&sys, 0.0, &[1.0, 1.0], &[1.0, 0.0], options(1e-9)).unwrap();
        run(&mut st, 1.0);
        st.set_tangent(&[0.0, 1.0]);
        run(&mut st, 2.5);
        let e = sys.expm(1.5);
        let expect = [e[1], e[3]]; // exp(A·1.5) e_2
        let worst = max_abs_diff(st.tangent(), &expect);
        assert!(worst < 1e-7, "{worst:e}");
    }

    #[test]
    fn tangent_error_control_switch() {
        // Excluding the tangent from the norm can only allow larger steps.
        let count = |control: bool| {
            let o = StepperOptions {
                tangent_error_control: control,
                ..options(1e-8)
            };
            let mut st =
                Rodas5P::new(ForcedPendulum, 0.0, &[0.3, 0.0], &[1.0, 0.0, 0.0, 1.0], o).unwrap();
            run(&mut st, 20.0);
            st.stats()
        };
        let (with, without) = (count(true), count(false));
        eprintln!("tangent in norm: {with:?}; not: {without:?}");
        assert!(with.accepted >= without.accepted);
        // 8 stages × (1 + 2 columns) solves per attempt.
        assert_eq!(with.linear_solves, 24 * (with.accepted + with.rejected));
    }

    // ---------------------------------------------------------------- controls and errors

    #[test]
    fn h_max_is_respected_and_limit_is_hit_exactly() {
        let o = StepperOptions {
            h_max: 0.05,
            ..options(1e-4)
        };
        let mut st = Rodas5P::new(Hopf, 0.0, &[0.5, 0.0], &[], o).unwrap();
        while st.t() != 1.0 {
            st.step(1.0).unwrap();
            assert!(st.t() - st.t_prev() <= 0.05 * (1.0 + 1e-12));
        }
        assert_eq!(st.t(), 1.0);
        assert!(st.stats().accepted >= 20);
    }

    #[test]
    fn singular_iteration_matrix_is_a_typed_error() {
        // J = 1/(hγ) exactly makes I/(hγ) − J zero.
        let h = 0.125;
        let lambda = 1.0 / (h * RODAS5P.gamma);
        let o = StepperOptions {
            h_init: Some(h),
            ..options(1e-6)
        };
        let mut st = Rodas5P::new(ProtheroRobinson::sine(lambda), 0.0, &[0.0], &[], o).unwrap();
        match st.step(10.0) {
            Err(IntegrationError::LinearSolveFailed { h: hh, .. }) => assert_eq!(hh, h),
            other => panic!("expected LinearSolveFailed, got {other:?}"),
        }
    }

    #[test]
    fn blow_up_is_a_typed_error() {
        // y' = y², y(0) = 1: y = 1/(1 − τ) blows up at τ = 1.
        let mut st = Rodas5P::new(Square, 0.0, &[1.0], &[], options(1e-8)).unwrap();
        let res = loop {
            match st.step(2.0) {
                Ok(()) if st.t() == 2.0 => break Ok(()),
                Ok(()) => {}
                Err(e) => break Err(e),
            }
        };
        match res {
            Err(IntegrationError::StepSizeTooSmall { tau, .. })
            | Err(IntegrationError::NonFiniteState { tau, .. })
            | Err(IntegrationError::LinearSolveFailed { tau, .. }) => {
                assert!((tau - 1.0).abs() < 1e-3, "failed at {tau}")
            }
            other => panic!("expected a typed failure near τ = 1, got {other:?}"),
        }
    }

    #[test]
    fn non_finite_rhs_is_a_typed_error() {
        let mut st = Rodas5P::new(NanRhs, 0.0, &[1.0], &[], options(1e-6)).unwrap();
        assert!(matches!(
            st.step(1.0),
            Err(IntegrationError::NonFiniteState { .. })
        ));
    }

    #[test]
    fn invalid_settings_are_rejected() {
        let o = StepperOptions {
            tolerances: Tolerances {
                rtol: -1.0,
                atol: 1e-6,
            },
            ..StepperOptions::default()
        };
        assert!(matches!(
            Rodas5P::new(Hopf, 0.0, &[1.0, 0.0], &[], o),
            Err(IntegrationError::InvalidSetting { .. })
        ));
        assert!(Rodas5P::new(Hopf, 0.0, &[1.0], &[], options(1e-6)).is_err());
        assert!(Rodas5P::new(Hopf, 0.0, &[1.0, 0.0], &[1.0], options(1e-6)).is_err());
    }

    // ---------------------------------------------------------------- the paper's stiff system

    #[test]
    fn hybrid_pendulum_steps_are_set_by_accuracy() {
        // τ = 1000 at the paper's tolerance; DP5 needs ≈ 900 000 steps for this
        // (stability bound |hλ| ≲ 3.3 with λ ≈ −2365). Measured: 40 490 accepted
        // + 1 268 rejected; the step is set by the (order-reduced) local error
        // of the stiff component θp'', which carries > 99.9 % of the error norm.
        let sys = hybrid(1.2);
        let mut st = Rodas5P::new(sys, 0.0, &[0.0; 5], &[], options(1e-7)).unwrap();
        run(&mut st, 1000.0);
        let s = st.stats();
        eprintln!("hybrid τ=1000 tol 1e-7: {s:?}");
        assert!(s.accepted + s.rejected < 45_000, "{s:?}");
    }

    /// DP5 from rest to `t_end`: the final state and the steps (accepted + rejected).
    fn dp5<S: System>(sys: &S, t_end: f64, tol: f64) -> (Vec<f64>, u64) {
        let mut st =
            crate::integrate::explicit_rk::Dopri5::new(sys, 0.0, &[0.0; 5], &[], options(tol))
                .unwrap();
        run(&mut st, t_end);
        (
            st.state().to_vec(),
            st.stats().accepted + st.stats().rejected,
        )
    }

    /// Work and accuracy on the paper's system against DP5:
    /// `cargo test --release --lib hybrid_measurements -- --ignored --nocapture`.
    #[test]
    #[ignore = "measurement, prints numbers"]
    fn hybrid_measurements() {
        use crate::linalg::qr_mgs_in_place;
        use std::time::Instant;
        let sys = hybrid(1.2);
        let t_end = 1e4;

        let start = Instant::now();
        let mut st = Rodas5P::new(&sys, 0.0, &[0.0; 5], &[], options(1e-7)).unwrap();
        run(&mut st, t_end);
        let secs = start.elapsed().as_secs_f64();
        eprintln!("Rodas5P τ = 1e4, k = 0: {secs:.3} s, {:?}", st.stats());

        let start = Instant::now();
        let (_, dp_steps) = dp5(&sys, t_end, 1e-7);
        let secs = start.elapsed().as_secs_f64();
        eprintln!("DP5 τ = 1e4: {secs:.3} s, {dp_steps} steps (incl. rejected)");

        // Full tangent (k = 5), re-orthonormalised every τ = 1: Lyapunov spectrum.
        // Over τ = 1 the fastest direction contracts by e^{−2365}, far below the
        // rounding leak (~1e-16) from the other columns, so λ5 comes out ≈ ln(1e-16);
        // λ1..λ4 are fine and λ5 follows from the trace identity.
        let mut eye = vec![0.0; 25];
        for c in 0..5 {
            eye[c * 5 + c] = 1.0;
        }
        let start = Instant::now();
        let mut st = Rodas5P::new(&sys, 0.0, &[0.0; 5], &eye, options(1e-7)).unwrap();
        let (mut q, mut r, mut sum_log) = (vec![0.0; 25], [0.0; 5], [0.0; 5]);
        for p in 1..=t_end as usize {
            run(&mut st, p as f64);
            q.copy_from_slice(st.tangent());
            assert!(qr_mgs_in_place(5, 5, &mut q, &mut r));
            for c in 0..5 {
                sum_log[c] += r[c].ln();
            }
            st.set_tangent(&q);
        }
        let secs = start.elapsed().as_secs_f64();
        let lyap = sum_log.map(|s| s / t_end);
        eprintln!(
            "Rodas5P τ = 1e4, k = 5 (QR every 1): {secs:.3} s, {:?}\n  exponents {lyap:?}, sum {:.4} (trace −2366.2037)",
            st.stats(),
            lyap.iter().sum::<f64>()
        );
        eprintln!(
            "  λ5 from the trace identity: {:.4}",
            -2366.2037 - lyap[..4].iter().sum::<f64>()
        );

        // Accuracy against work at τ = 50: periodic (μ̄ = 0.7) and chaotic
        // (μ̄ = 1.2, where local errors are amplified by up to e^{λ1 τ} ≈ 1e5).
        for mu_bar in [0.7, 1.2] {
            let sys = hybrid(mu_bar);
            let t_acc = 50.0;
            let rodas = |tol: f64| {
                let mut st = Rodas5P::new(&sys, 0.0, &[0.0; 5], &[], options(tol)).unwrap();
                let start = Instant::now();
                run(&mut st, t_acc);
                let secs = start.elapsed().as_secs_f64();
                (
                    st.state().to_vec(),
                    st.stats().accepted + st.stats().rejected,
                    secs,
                )
            };
            let dp5 = |tol: f64| {
                let start = Instant::now();
                let (y, steps) = dp5(&sys, t_acc, tol);
                (y, steps, start.elapsed().as_secs_f64())
            };
            let (reference, ..) = rodas(1e-13);
            let (dp_ref, ..) = dp5(1e-13);
            eprintln!(
                "μ̄ = {mu_bar}: references (Rodas5P, DP5 at 1e-13) differ by {:.1e}",
                max_abs_diff(&reference, &dp_ref)
            );
            for tol in [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10] {
                let (y, steps, secs) = rodas(tol);
                let (yd, dsteps, dsecs) = dp5(tol);
                eprintln!(
                    "  tol {tol:e}: Rodas5P error {:.1e}, {steps} steps, {:.1} ms | DP5 error {:.1e}, {dsteps} steps, {:.1} ms",
                    max_abs_diff(&y, &reference),
                    1e3 * secs,
                    max_abs_diff(&yd, &reference),
                    1e3 * dsecs
                );
            }
        }
    }
}
