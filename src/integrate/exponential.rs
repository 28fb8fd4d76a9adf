//! Explicit exponential Runge–Kutta engine for `y' = L y + N(τ, y)` with a
//! constant matrix `L` ([`System::linear_part`]), used with the
//! Hochbruck–Ostermann tableau.
//!
//! In the form that avoids `e^{hL} y0` (Hochbruck & Ostermann, Acta Numerica 19
//! (2010), Eq. 2.21), with `f0 = f(τ0, y0)`, `N_i = N(τ0 + c_i h, Y_i)` and
//! `D_i = N_i − N_1`,
//!
//! ```text
//! Y_i = y0 + h [ c_i φ1(c_i hL) f0 + Σ_{1<j<i} a_ij(hL) D_j ]
//! y1  = y0 + h [ φ1(hL) f0 + Σ_{j>1} b_j(hL) D_j ]
//! ```
//!
//! (the rows of `a` sum to `c_i φ1(c_i hL)`, which turns the `N_1` terms into `f0`).
//! `L` is treated exactly, so the stiff interface mode of the hybrid pendulum
//! (eigenvalue ≈ −2365, all in `L`) limits neither stability nor accuracy, and
//! the pendulum's variables show **no order reduction** (order 4 measured over
//! h|λ| = 30…240): the step is set by the pendulum alone. Nothing is factored
//! or solved; a step costs matrix–vector products with `n × n` coefficient
//! matrices and five evaluations of `f`. Step-size control is the shared loop
//! [`Adaptive`], to which the method offers only step sizes on its grid
//! ([`Method::admissible_step`]).
//!
//! # Fast modes in closed form
//! The method integrates the nonlinearity by a quadratic through its stages,
//! so a fast mode's coordinate (the interface's θp'') gets the slope `n′(τ1)`
//! of that quadratic, wrong by `O(h² n‴)`: a local error `4.5·10⁻⁴ h²` in
//! θp'' on the hybrid pendulum, for every stiffness. After each step (and at
//! each dense-output time) the fast coordinates are therefore set from their
//! closed form, the outer expansion `W = −Σ_k n^{(k)}/λ^{k+1}` with the
//! derivatives from the system along the flow ([`super::quasi_static`]).
//!
//! # Error estimate
//! Against the quadrature through `N(τ0)`, `N(τ1, y1)` and `N′(τ1, y1)`
//! (exact for quadratics, not cubics; the method's nodes `0, ½, 1` are exact
//! for cubics), in `end_point_estimate`: a genuine order-3
//! estimate with the fast coordinates projected out. The five-stage
//! embedding `b̂` of the tableau compares stages at the same node `c = ½`;
//! it is blind to a nonlinearity that depends on time only and, on the
//! hybrid, is of the main solution's own order, so the global error ran to
//! `10²–10⁵ ×` the tolerance; it is no longer used.
//!
//! # Coefficient matrices and step sizes
//! The coefficients are matrix functions of `hL`, computed by
//! `phi_functions` (about 60 small matrix products).
//! Step sizes are therefore taken from the grid `h = 2^{j/8}` (at most 9 % below
//! what the controller proposes) and the coefficients of every grid step size
//! used are cached, so they are computed once per size, not once per step. A
//! step cut short to land on an output time is off the grid; it is cached by
//! its exact value, which recurs when outputs are evenly spaced.
//!
//! # Tangent columns
//! The variational equations `Y' = J Y = L Y + (J − L) Y` have the same linear
//! part; the method is applied to the augmented system `(y, Y)` with the
//! nonlinearity `(N(y), (J(y) − L) Y)`. Their fast coordinates are set by the
//! derivative of the closed form, `∇W · Y`, to the terms in `N` and `N′`; so
//! the tangent is the derivative of the discrete flow `y0 ↦ y1` up to the
//! omitted `ℓᵀ∇N″ Y/λ³` (`5·10⁻⁶` of θp'' in the test).

use std::cell::RefCell;
use std::collections::HashMap;

use num_complex::Complex64;

use super::adaptive::{Adaptive, Landing, Method, Start};
use super::exponential_tableau::{
    node_phi1, sum, Combination, ExponentialTableau, BASIS, HOCHBRUCK_OSTERMANN_4,
};
use super::phi::{phi_functions, PhiSet, PhiWorkspace};
use super::quasi_static::{jacobian_of_n_prime, FastModes, Slaved};
use super::{StepStats, StepperOptions};
use crate::error::IntegrationError;
use crate::linalg::mat_vec;
use crate::system::System;

/// Step sizes per octave of the step-size grid.
const LEVELS_PER_OCTAVE: f64 = 8.0;

/// Step sizes whose coefficients are kept; beyond that the cache restarts.
const CACHE_LIMIT: usize = 256;

/// One row of the method in the `D` form: the coefficient of `f0` (if any, as
/// a slot of [`Plan::f0_coefficients`]) and the distinct coefficients with the
/// stages they multiply.
#[derive(Debug, Clone, Default)]
struct Row {
    f0: Option<usize>,
    groups: Vec<(usize, Vec<usize>)>,
}

/// The tableau compiled once: distinct coefficient combinations, and which rows use them.
#[derive(Debug, Clone)]
struct Plan {
    combinations: Vec<Combination>,
    /// Combinations that multiply `f0` (several rows share them: `c φ1(c hL)`
    /// for each distinct node), so `C f0` is formed once per step.
    f0_coefficients: Vec<usize>,
    stages: Vec<Row>,
    output: Row,
    /// `2φ2 − 2φ3` and `2φ3 − φ2` at `hL`: the weights of `N(τ1) − N(τ0)` and
    /// `h N′(τ1)` in the end-point quadrature of the error estimate.
    end_value: usize,
    end_slope: usize,
}

impl Plan {
    fn new(tab: &ExponentialTableau) -> Self {
        let mut combinations: Vec<Combination> = Vec::new();
        let mut f0_coefficients: Vec<usize> = Vec::new();
        let mut intern = |c: Combination| -> Option<usize> {
            if c.iter().all(|w| *w == 0.0) {
                return None;
            }
            Some(match combinations.iter().position(|x| *x == c) {
                Some(p) => p,
                None => {
                    combinations.push(c);
                    combinations.len() - 1
                }
            })
        };
        let mut row = |coefficients: &[Combination], f0: Combination| -> Row {
            let f0 = intern(f0).map(|id| match f0_coefficients.iter().position(|&x| x == id) {
                Some(slot) => slot,
                None => {
                    f0_coefficients.push(id);
                    f0_coefficients.len() - 1
                }
            });
            let mut r = Row {
                f0,
                groups: Vec::new(),
            };
            // Stage 1 enters through f0 only (D_1 = 0).
            for (j, c) in coefficients.iter().enumerate().skip(1) {
                if let Some(id) = intern(*c) {
                    match r.groups.iter_mut().find(|(g, _)| *g == id) {
                        Some((_, js)) => js.push(j),
                        None => r.groups.push((id, vec![j])),
                    }
                }
            }
            r
        };
        let s = tab.stages;
        let stages = (0..s)
            .map(|i| row(&tab.a[i][..i], sum(&tab.a[i][..i])))
            .collect();
        let output = row(&tab.b[..s], node_phi1(1.0));
        let end_value = intern([0.0, 0.0, 0.0, 0.0, 2.0, -2.0]).unwrap_or(0);
        let end_slope = intern([0.0, 0.0, 0.0, 0.0, -1.0, 2.0]).unwrap_or(0);
        Plan {
            combinations,
            f0_coefficients,
            stages,
            output,
            end_value,
            end_slope,
        }
    }
}

/// Buffers of one step attempt, allocated once.
/// Buffers of `end_point_estimate`, which takes `&self`.
#[derive(Debug, Clone, Default)]
struct EndBuffers {
    f1: Vec<f64>,
    /// `J(τ1, y1) − L`.
    jac: Vec<f64>,
    sparse: Vec<(usize, usize, f64)>,
    d_end: Vec<f64>,
    /// `N(τ1, y1)`.
    nonlinear_end: Vec<f64>,
    /// `N′(τ1, y1)` and, per tangent column, `∇N′ Y1`.
    slope: Vec<f64>,
    jac_tau: Vec<f64>,
    /// `∇N′(τ1, y1)`, with tangent columns only.
    grad_n_prime: Vec<f64>,
}

struct Workspace {
    /// `D_i` of every stage, `stages × n(1+k)`.
    d: Vec<f64>,
    f0_products: Vec<f64>,
    /// Non-zero entries `(i, j, value)` of `J − L` at the current stage.
    sparse: Vec<(usize, usize, f64)>,
    z_stage: Vec<f64>,
    f_stage: Vec<f64>,
    jac: Vec<f64>,
    sum: Vec<f64>,
    z_new: Vec<f64>,
    err: Vec<f64>,
}

/// An explicit exponential Runge–Kutta method for an [`ExponentialTableau`]:
/// stages, trial step, error estimate and dense output ([`Method`] for the
/// step loop [`Adaptive`]), optionally carrying `k` tangent columns.
pub struct ExponentialRk<S: System> {
    system: S,
    tableau: &'static ExponentialTableau,
    plan: Plan,
    n: usize,
    k: usize,
    /// Augmented state `(y, Y)`, `Y` column-major.
    z: Vec<f64>,
    z_prev: Vec<f64>,
    /// The linear part `L`, row-major.
    l: Vec<f64>,
    start_valid: bool,
    /// `(f(y0), J(y0) Y0)`.
    f0: Vec<f64>,
    /// `(N(y0), (J(y0) − L) Y0)`.
    n0: Vec<f64>,
    /// `J(y0) − L` (with tangents), to refresh the tangent parts of `f0`, `N0`
    /// when [`Method::set_tangent`] replaces the columns.
    jac0_minus_l: Vec<f64>,
    /// Coefficient matrices for the step size `current_h` (`plan.combinations × n²`);
    /// the other step sizes used are in `cache`.
    current: Vec<f64>,
    current_h: f64,
    current_key: Option<i64>,
    cache: HashMap<(i64, u64), Vec<f64>>,
    phi_full: PhiSet,
    phi_half: PhiSet,
    phi_work: PhiWorkspace,
    work: Workspace,
    /// Dense output of the last step: its size, `f0` and the stage `D_i` (state parts).
    dense_h: f64,
    dense_f0: Vec<f64>,
    dense_d: Vec<f64>,
    /// Scratch for [`Method::interpolate`], which takes `&self`.
    dense_scratch: RefCell<(PhiSet, PhiSet, PhiWorkspace, Vec<f64>)>,
    /// The fast modes of `L`, whose coordinates are set in closed form
    /// ([`super::quasi_static`]).
    fast: Option<FastModes>,
    /// Their particular solutions at the step start, at the trial end, at
    /// the start of the last accepted step (for dense output) and of the one
    /// before: the points of the osculating polynomial of `ℓᵀN`.
    slaved_start: Slaved,
    slaved_end: Slaved,
    slaved_dense: Slaved,
    slaved_before: Slaved,
    /// Whether `slaved_start` was carried over from the last step's end.
    slaved_carried: bool,
    end_buffers: RefCell<EndBuffers>,
    /// `W` at a dense-output time, for [`Method::interpolate`] (`&self`).
    dense_slaved: RefCell<Slaved>,
    /// `ℓᵀY0`, `∇W0·Y0`, `∇W1·Y1` of the tangent columns, per step.
    tangent_fast: [Vec<Complex64>; 3],
}

/// Exponential Runge–Kutta method of stiff order 4 with an order-3 embedded
/// estimate (Hochbruck & Ostermann 2005; [`HOCHBRUCK_OSTERMANN_4`] on
/// [`ExponentialRk`]), optionally carrying `k` tangent columns.
pub type ExpRk4<S> = Adaptive<ExponentialRk<S>>;

/// What a row of the method acts on during one step.
struct Operands<'a> {
    n: usize,
    m: usize,
    coefficients: &'a [f64],
    h: f64,
    /// `C f0` for each of [`Plan::f0_coefficients`] (`m` values each).
    f0_products: &'a [f64],
    d: &'a [f64],
}

impl Operands<'_> {
    /// `out += h (row applied to f0 and the stage D's)`; `sum` is scratch.
    fn apply(&self, row: &Row, sum: &mut [f64], out: &mut [f64]) {
        let (n, m, h) = (self.n, self.m, self.h);
        let nn = n * n;
        let matrix = |c: usize| &self.coefficients[c * nn..(c + 1) * nn];
        if let Some(slot) = row.f0 {
            for (o, p) in out
                .iter_mut()
                .zip(&self.f0_products[slot * m..(slot + 1) * m])
            {
                *o += h * p;
            }
        }
        for (c, js) in &row.groups {
            let stage = |j: usize| &self.d[j * m..(j + 1) * m];
            if let [j] = js[..] {
                add_product(n, matrix(*c), h, stage(j), out);
            } else {
                sum.copy_from_slice(stage(js[0]));
                for &j in &js[1..] {
                    for (s, x) in sum.iter_mut().zip(stage(j)) {
                        *s += x;
                    }
                }
                add_product(n, matrix(*c), h, sum, out);
            }
        }
    }
}

/// `y += h A x` for the `n`-blocks of augmented vectors.
#[inline]
fn add_product(n: usize, a: &[f64], h: f64, x: &[f64], y: &mut [f64]) {
    let mut ax = [0.0; 8];
    for (xb, yb) in x.chunks_exact(n).zip(y.chunks_exact_mut(n)) {
        if n <= ax.len() {
            mat_vec(n, a, xb, &mut ax[..n]);
            for (o, v) in yb.iter_mut().zip(&ax[..n]) {
                *o += h * v;
            }
        } else {
            for i in 0..n {
                let row = &a[i * n..(i + 1) * n];
                let dot: f64 = row.iter().zip(xb).map(|(r, v)| r * v).sum();
                yb[i] += h * dot;
            }
        }
    }
}

impl<S: System> Adaptive<ExponentialRk<S>> {
    /// ExpRk4 stepper for `system` at `(t0, y0)` with tangent columns `tangent0`
    /// (`n × k` column-major, empty for none).
    ///
    /// The linear part is [`System::linear_part`], or the Jacobian at `(t0, y0)`
    /// if the system gives none.
    ///
    /// # Errors
    /// [`IntegrationError::InvalidSetting`] for invalid tolerances, step
    /// settings, mismatched lengths or a non-finite linear part.
    pub fn new(
        system: S,
        t0: f64,
        y0: &[f64],
        tangent0: &[f64],
        options: StepperOptions,
    ) -> Result<Self, IntegrationError> {
        let (start, z) = Start::new(&system, t0, y0, tangent0, options)?;
        let (n, k) = (start.n, start.k);
        let l = match system.linear_part() {
            Some(l) => l,
            None => {
                let mut j = vec![0.0; n * n];
                system.jacobian(t0, y0, &mut j);
                j
            }
        };
        if l.len() != n * n || !l.iter().all(|x| x.is_finite()) {
            return Err(IntegrationError::InvalidSetting {
                name: "linear_part",
                value: format!("{} entries", l.len()),
                expected: "n × n finite numbers",
            });
        }
        let tableau = &HOCHBRUCK_OSTERMANN_4;
        let plan = Plan::new(tableau);
        let m = z.len();
        let coefficients = plan.combinations.len() * n * n;
        let method = ExponentialRk {
            system,
            tableau,
            n,
            k,
            z_prev: z.clone(),
            z,
            l: l.clone(),
            start_valid: false,
            f0: vec![0.0; m],
            n0: vec![0.0; m],
            jac0_minus_l: vec![0.0; if k > 0 { n * n } else { 0 }],
            current: vec![0.0; coefficients],
            current_h: f64::NAN,
            current_key: None,
            cache: HashMap::new(),
            phi_full: PhiSet::zeros(n),
            phi_half: PhiSet::zeros(n),
            phi_work: PhiWorkspace::new(n),
            work: Workspace {
                d: vec![0.0; tableau.stages * m],
                f0_products: vec![0.0; plan.f0_coefficients.len() * m],
                sparse: Vec::with_capacity(n * n),
                z_stage: vec![0.0; m],
                f_stage: vec![0.0; n],
                jac: vec![0.0; n * n],
                sum: vec![0.0; m],
                z_new: vec![0.0; m],
                err: vec![0.0; m],
            },
            dense_h: 0.0,
            dense_f0: vec![0.0; n],
            dense_d: vec![0.0; tableau.stages * n],
            dense_scratch: RefCell::new((
                PhiSet::zeros(n),
                PhiSet::zeros(n),
                PhiWorkspace::new(n),
                vec![0.0; 4 * n],
            )),
            fast: FastModes::new(n, &l),
            slaved_start: Slaved::default(),
            slaved_end: Slaved::default(),
            slaved_dense: Slaved::default(),
            slaved_before: Slaved::default(),
            slaved_carried: false,
            end_buffers: RefCell::new(EndBuffers {
                f1: vec![0.0; n],
                jac: vec![0.0; n * n],
                sparse: Vec::with_capacity(n * n),
                d_end: vec![0.0; m],
                nonlinear_end: vec![0.0; n],
                slope: vec![0.0; m],
                jac_tau: vec![0.0; n * n],
                grad_n_prime: vec![0.0; n * n],
            }),
            dense_slaved: RefCell::new(Slaved::default()),
            tangent_fast: Default::default(),
            plan,
        };
        Ok(Adaptive::from_method(method, start, Landing::KeepProposal))
    }
}

impl<S: System> ExponentialRk<S> {
    /// `N_aug` at `(τ, z)` into `out`, given `f(τ, y)` in `f_y` (and, with
    /// tangents, the non-zeros of `J(τ, y) − L` in `jac_minus_l`: the Jacobian
    /// of the nonlinearity, sparse for the models here — the hybrid's has 4 entries).
    fn nonlinearity(
        &self,
        z: &[f64],
        f_y: &[f64],
        jac_minus_l: &[(usize, usize, f64)],
        out: &mut [f64],
    ) {
        let n = self.n;
        mat_vec(n, &self.l, &z[..n], &mut out[..n]);
        for (o, f) in out[..n].iter_mut().zip(f_y) {
            *o = f - *o;
        }
        for c in 0..self.k {
            let (col, dst) = (
                &z[(1 + c) * n..(2 + c) * n],
                &mut out[(1 + c) * n..(2 + c) * n],
            );
            dst.iter_mut().for_each(|x| *x = 0.0);
            for &(i, j, v) in jac_minus_l {
                dst[i] += v * col[j];
            }
        }
    }

    /// `J − L` (from `jac`, overwritten) as its non-zero entries.
    fn subtract_linear_part(&self, jac: &mut [f64], sparse: &mut Vec<(usize, usize, f64)>) {
        let n = self.n;
        sparse.clear();
        for (idx, (j, l)) in jac.iter_mut().zip(&self.l).enumerate() {
            *j -= l;
            if *j != 0.0 {
                sparse.push((idx / n, idx % n, *j));
            }
        }
    }

    /// Make `current` hold the coefficient matrices for the signed step `h`
    /// (`key`: its grid level, `None` off the grid).
    fn prepare_coefficients(
        &mut self,
        tau: f64,
        h: f64,
        key: Option<i64>,
        stats: &mut StepStats,
    ) -> Result<(), IntegrationError> {
        if key.is_some() && key == self.current_key || key.is_none() && h == self.current_h {
            return Ok(());
        }
        // Grid steps are keyed by level, off-grid steps (cut to land on a limit)
        // by their exact bits: with a constant output interval and a steady step
        // size the same remainder recurs (38 % hits in a Lyapunov run with Δτ = 1).
        let full_key = |h: f64, key: Option<i64>| match key {
            Some(k) => (k, 0u64),
            None => (i64::MIN, h.to_bits()),
        };
        let old = full_key(self.current_h, self.current_key);
        if !self.current_h.is_nan() {
            if self.cache.len() >= CACHE_LIMIT {
                self.cache.clear();
            }
            let fresh = vec![0.0; self.current.len()];
            self.cache
                .insert(old, std::mem::replace(&mut self.current, fresh));
        }
        self.current_h = h;
        self.current_key = key;
        if let Some(cached) = self.cache.remove(&full_key(h, key)) {
            self.current = cached;
            return Ok(());
        }
        phi_functions(
            &self.l,
            h,
            &mut self.phi_full,
            &mut self.phi_half,
            &mut self.phi_work,
        );
        stats.matrix_functions += 1;
        let nn = self.n * self.n;
        let basis: [&[f64]; BASIS] = [
            &self.phi_half.phi[1],
            &self.phi_half.phi[2],
            &self.phi_half.phi[3],
            &self.phi_full.phi[1],
            &self.phi_full.phi[2],
            &self.phi_full.phi[3],
        ];
        for (c, weights) in self.plan.combinations.iter().enumerate() {
            let dst = &mut self.current[c * nn..(c + 1) * nn];
            dst.iter_mut().for_each(|x| *x = 0.0);
            for (w, m) in weights.iter().zip(basis) {
                if *w != 0.0 {
                    for (x, v) in dst.iter_mut().zip(m) {
                        *x += w * v;
                    }
                }
            }
        }
        if let Some(i) = self.current.iter().position(|x| !x.is_finite()) {
            self.current_key = None;
            self.current_h = f64::NAN;
            return Err(IntegrationError::NonFiniteState {
                tau,
                what: format!(
                    "the φ-function coefficients of h·L for h = {h:e} are not finite, entry {i}"
                ),
                component: None,
                state: self.z[..self.n].to_vec(),
            });
        }
        Ok(())
    }

    /// Error estimate against the quadrature through `N(τ0)`, `N(τ1)`, `N′(τ1)`
    /// (exact for quadratics, not cubics, unlike the method's `c = 0, ½, 1`):
    ///
    /// `ŷ1 = y0 + h φ1 f0 + h (2φ2 − 2φ3)(N(τ1, y1) − N0) + h² (2φ3 − φ2) N′(τ1, y1)`,
    ///
    /// `err = y1 − ŷ1` without its fast coordinates (set in closed form, not by
    /// the step), in `work.err`; `work.z_new` holds `y1`.
    fn end_point_estimate(&self, t0: f64, h: f64, work: &mut Workspace) {
        let (n, k) = (self.n, self.k);
        let m = n * (1 + k);
        let t1 = t0 + h;
        let y1 = &work.z_new[..n];
        let mut buffers = self.end_buffers.borrow_mut();
        let EndBuffers {
            f1,
            jac,
            sparse,
            d_end,
            slope,
            nonlinear_end,
            jac_tau,
            grad_n_prime,
        } = &mut *buffers;
        self.system.rhs(t1, y1, f1);
        self.system.jacobian(t1, y1, jac);
        for (j, l) in jac.iter_mut().zip(&self.l) {
            *j -= l;
        }
        sparse.clear();
        for (idx, v) in jac.iter().enumerate() {
            if *v != 0.0 {
                sparse.push((idx / n, idx % n, *v));
            }
        }
        self.nonlinearity(&work.z_new, f1, sparse, d_end);
        nonlinear_end.copy_from_slice(&d_end[..n]);
        for (x, n0) in d_end.iter_mut().zip(&self.n0) {
            *x -= n0;
        }
        // N′ = (J − L) f + ∂_τ f; for a tangent column ∇N′ Y.
        self.system.time_derivative(t1, y1, &mut slope[..n]);
        let row = |mat: &[f64], i: usize, v: &[f64]| -> f64 {
            mat[i * n..(i + 1) * n]
                .iter()
                .zip(v)
                .map(|(a, b)| a * b)
                .sum()
        };
        for i in 0..n {
            slope[i] += row(jac, i, f1);
        }
        if k > 0 {
            jacobian_of_n_prime(
                &self.system,
                t1,
                y1,
                f1,
                jac,
                &self.l,
                jac_tau,
                grad_n_prime,
            );
            for c in 0..k {
                let cols = (1 + c) * n..(2 + c) * n;
                mat_vec(n, grad_n_prime, &work.z_new[cols.clone()], &mut slope[cols]);
            }
        }
        if let Some(bad) = d_end
            .iter()
            .zip(slope.iter())
            .position(|(d, s)| !(d.is_finite() && s.is_finite()))
        {
            // Name the component that failed: the products below would spread it.
            work.err.iter_mut().for_each(|x| *x = 0.0);
            work.err[bad] = f64::NAN;
            return;
        }
        // err = h Σ b_i D_i − h C_v D_end − h² C_s N′, where y1 − y0 − h φ1 f0 = h Σ b_i D_i.
        let nn = n * n;
        let matrix = |c: usize| &self.current[c * nn..(c + 1) * nn];
        for ((e, z1), z0) in work.err.iter_mut().zip(&work.z_new).zip(&self.z) {
            *e = z1 - z0;
        }
        if let Some(slot) = self.plan.output.f0 {
            for (e, p) in work
                .err
                .iter_mut()
                .zip(&work.f0_products[slot * m..(slot + 1) * m])
            {
                *e -= h * p;
            }
        }
        add_product(n, matrix(self.plan.end_value), -h, d_end, &mut work.err);
        add_product(n, matrix(self.plan.end_slope), -h * h, slope, &mut work.err);
        if let Some(fast) = &self.fast {
            fast.project_out(&mut work.err);
        }
    }

    /// Grid level and step size at or below `h_abs`.
    fn grid(h_abs: f64) -> (i64, f64) {
        let level = (LEVELS_PER_OCTAVE * h_abs.log2()).floor();
        let h = (level / LEVELS_PER_OCTAVE).exp2();
        // Guard against log2/exp2 rounding putting the grid value above h_abs.
        if h > h_abs {
            let level = level - 1.0;
            (level as i64, (level / LEVELS_PER_OCTAVE).exp2())
        } else {
            (level as i64, h)
        }
    }
}

impl<S: System> Method for ExponentialRk<S> {
    fn augmented(&self) -> &[f64] {
        &self.z
    }
    fn error_order(&self) -> u32 {
        self.tableau.embedded_order
    }
    /// The embedded order (3).
    fn starting_step_order(&self) -> u32 {
        self.tableau.embedded_order
    }
    fn rhs(&self, tau: f64, y: &[f64], out: &mut [f64]) {
        self.system.rhs(tau, y, out);
    }

    /// `f0`, `N0` at the step start, once per accepted step.
    fn prepare(&mut self, tau: f64, stats: &mut StepStats) -> Result<(), IntegrationError> {
        if self.start_valid {
            return Ok(());
        }
        let n = self.n;
        let mut f = std::mem::take(&mut self.work.f_stage);
        let mut jac = std::mem::take(&mut self.work.jac);
        let mut sparse = std::mem::take(&mut self.work.sparse);
        self.system.rhs(tau, &self.z[..n], &mut f);
        stats.rhs_evals += 1;
        if self.k > 0 {
            self.system.jacobian(tau, &self.z[..n], &mut jac);
            stats.jacobian_evals += 1;
            self.subtract_linear_part(&mut jac, &mut sparse);
        }
        // f0 tangent part J Y0 = (J − L) Y0 + L Y0.
        for c in 0..self.k {
            let cols = (1 + c) * n..(2 + c) * n;
            let (col, out) = (&self.z[cols.clone()], &mut self.f0[cols]);
            mat_vec(n, &self.l, col, out);
            for (i, o) in out.iter_mut().enumerate() {
                let row = &jac[i * n..(i + 1) * n];
                *o += row.iter().zip(col).map(|(a, b)| a * b).sum::<f64>();
            }
        }
        self.f0[..n].copy_from_slice(&f);
        let mut n0 = std::mem::take(&mut self.n0);
        self.nonlinearity(&self.z, &f, &sparse, &mut n0);
        self.n0 = n0;
        self.work.sparse = sparse;
        if self.k > 0 {
            self.jac0_minus_l.copy_from_slice(&jac);
        }
        self.work.f_stage = f;
        self.work.jac = jac;
        let first_bad = |v: &[f64]| v.iter().position(|x| !x.is_finite());
        if let Some((name, i)) = [
            (
                "(f, J Y) at the step start is not finite",
                first_bad(&self.f0),
            ),
            (
                "the nonlinearity (N, (J − L) Y) at the step start is not finite",
                first_bad(&self.n0),
            ),
        ]
        .into_iter()
        .find_map(|(name, i)| i.map(|i| (name, i)))
        {
            return Err(IntegrationError::NonFiniteState {
                tau,
                what: name.into(),
                component: Some(i),
                state: self.z[..n].to_vec(),
            });
        }
        if let Some(fast) = &self.fast {
            if !self.slaved_carried {
                // No earlier points: the interpolant starts afresh here.
                self.slaved_dense = Slaved::default();
                self.slaved_before = Slaved::default();
                let y0 = &self.z[..n];
                fast.slaved(&self.system, tau, y0, &mut self.slaved_start);
                if self.k > 0 {
                    let (f0, jac0) = (&self.f0[..n], &self.jac0_minus_l);
                    fast.gradient_at(&self.system, tau, y0, f0, jac0, &mut self.slaved_start);
                }
            }
            self.slaved_carried = false;
        }
        self.start_valid = true;
        Ok(())
    }

    fn start_derivative(&self) -> &[f64] {
        &self.f0[..self.n]
    }

    /// The grid step `2^{j/8}` at or below `h_abs`, and its level `j`.
    fn admissible_step(&self, h_abs: f64) -> (f64, Option<i64>) {
        let (level, h) = Self::grid(h_abs);
        (h, Some(level))
    }

    /// Stages, solution and error estimate of a step of signed size `h`.
    ///
    /// # Errors
    /// [`IntegrationError::NonFiniteState`] if the coefficients of `hL` are not finite.
    fn attempt(
        &mut self,
        t0: f64,
        h: f64,
        level: Option<i64>,
        stats: &mut StepStats,
    ) -> Result<bool, IntegrationError> {
        // Coefficients of hL and −hL are cached apart.
        let key = level.map(|j| 2 * j + i64::from(h < 0.0));
        self.prepare_coefficients(t0, h, key, stats)?;
        let (n, k) = (self.n, self.k);
        let m = n * (1 + k);
        let tab = self.tableau;
        let mut work = std::mem::replace(
            &mut self.work,
            Workspace {
                d: Vec::new(),
                f0_products: Vec::new(),
                sparse: Vec::new(),
                z_stage: Vec::new(),
                f_stage: Vec::new(),
                jac: Vec::new(),
                sum: Vec::new(),
                z_new: Vec::new(),
                err: Vec::new(),
            },
        );
        work.d[..m].iter_mut().for_each(|x| *x = 0.0);
        let nn = n * n;
        for (slot, &c) in self.plan.f0_coefficients.iter().enumerate() {
            let product = &mut work.f0_products[slot * m..(slot + 1) * m];
            product.iter_mut().for_each(|x| *x = 0.0);
            add_product(
                n,
                &self.current[c * nn..(c + 1) * nn],
                1.0,
                &self.f0,
                product,
            );
        }
        for i in 1..tab.stages {
            work.z_stage.copy_from_slice(&self.z);
            let ops = Operands {
                n,
                m,
                coefficients: &self.current,
                h,
                f0_products: &work.f0_products,
                d: &work.d,
            };
            ops.apply(&self.plan.stages[i], &mut work.sum, &mut work.z_stage);
            let ti = if tab.nodes[i] == 1.0 {
                t0 + h
            } else {
                t0 + tab.nodes[i] * h
            };
            self.system.rhs(ti, &work.z_stage[..n], &mut work.f_stage);
            stats.rhs_evals += 1;
            if k > 0 {
                self.system.jacobian(ti, &work.z_stage[..n], &mut work.jac);
                stats.jacobian_evals += 1;
                self.subtract_linear_part(&mut work.jac, &mut work.sparse);
            }
            let di = &mut work.d[i * m..(i + 1) * m];
            self.nonlinearity(&work.z_stage, &work.f_stage, &work.sparse, di);
            for (x, n0) in di.iter_mut().zip(&self.n0) {
                *x -= n0;
            }
        }
        work.z_new.copy_from_slice(&self.z);
        work.err.iter_mut().for_each(|x| *x = 0.0);
        let ops = Operands {
            n,
            m,
            coefficients: &self.current,
            h,
            f0_products: &work.f0_products,
            d: &work.d,
        };
        ops.apply(&self.plan.output, &mut work.sum, &mut work.z_new);
        if !work.z_new.iter().all(|x| x.is_finite()) {
            // Rejected as it is; the closed form and the estimate would only
            // spread the non-finite component over the others.
            work.err.iter_mut().for_each(|x| *x = 0.0);
            self.work = work;
            return Ok(true);
        }
        self.end_point_estimate(t0, h, &mut work);
        if let Some(fast) = &self.fast {
            let end = self.end_buffers.borrow();
            let (y1, cols1) = work.z_new.split_at_mut(n);
            fast.at_step_end(
                &self.system,
                &[&self.slaved_dense, &self.slaved_start],
                t0 + h,
                y1,
                &end.nonlinear_end,
                &end.slope[..n],
                &mut self.slaved_end,
            );
            if k > 0 {
                fast.set_gradient(&end.jac, &end.grad_n_prime, &mut self.slaved_end);
                let [coordinate0, particular0, particular1] = &mut self.tangent_fast;
                let cols0 = &self.z[n..];
                fast.tangent_coordinates(cols0, coordinate0);
                fast.tangent_particular(&self.slaved_start, cols0, particular0);
                fast.tangent_particular(&self.slaved_end, cols1, particular1);
                fast.impose_tangent(coordinate0, particular0, h, particular1, cols1);
            }
            fast.impose(&self.slaved_start, h, &mut self.slaved_end, y1);
        }
        self.work = work;
        Ok(true)
    }

    fn trial(&self) -> (&[f64], &[f64]) {
        (&self.work.z_new, &self.work.err)
    }

    fn last_step(&self) -> (&[f64], &[f64]) {
        (&self.z_prev, &self.work.err)
    }

    fn accept(&mut self, h: f64) {
        let (n, m) = (self.n, self.z.len());
        self.z_prev.copy_from_slice(&self.z);
        self.dense_h = h;
        self.dense_f0.copy_from_slice(&self.f0[..n]);
        for i in 0..self.tableau.stages {
            self.dense_d[i * n..(i + 1) * n].copy_from_slice(&self.work.d[i * m..i * m + n]);
        }
        self.z.copy_from_slice(&self.work.z_new);
        if self.fast.is_some() {
            // Shift the points: the last step's start serves its dense
            // output, its end is the next start.
            std::mem::swap(&mut self.slaved_before, &mut self.slaved_dense);
            std::mem::swap(&mut self.slaved_dense, &mut self.slaved_start);
            std::mem::swap(&mut self.slaved_start, &mut self.slaved_end);
            self.slaved_carried = true;
        }
        self.start_valid = false;
    }

    fn set_tangent(&mut self, tangent: &[f64]) {
        self.z[self.n..].copy_from_slice(tangent);
        if self.start_valid {
            // N0 = (J0 − L) Y0 and f0 = N0 + L Y0 for the new columns.
            let n = self.n;
            for c in 0..self.k {
                let cols = (1 + c) * n..(2 + c) * n;
                mat_vec(
                    n,
                    &self.jac0_minus_l,
                    &self.z[cols.clone()],
                    &mut self.n0[cols.clone()],
                );
                mat_vec(
                    n,
                    &self.l,
                    &self.z[cols.clone()],
                    &mut self.f0[cols.clone()],
                );
                for (f, x) in self.f0[cols.clone()].iter_mut().zip(&self.n0[cols]) {
                    *f += x;
                }
            }
        }
    }

    /// Continuous extension of stiff order 3 (see the tableau):
    /// `y(τ0 + θh) = y0 + θh [φ1(θhL)(f0 + w_1) + φ2(θhL) w_2 + φ3(θhL) w_3]`,
    /// `w_j = θ^{j−1} Σ_i dense[i][j−1] D_i`.
    fn interpolate(&self, t_prev: f64, t_now: f64, t: f64, out: &mut [f64]) {
        let n = self.n;
        let h = self.dense_h;
        if h == 0.0 || t == t_now {
            out[..n].copy_from_slice(&self.z[..n]);
            return;
        }
        let theta = (t - t_prev) / h;
        if theta == 0.0 {
            out[..n].copy_from_slice(&self.z_prev[..n]);
            return;
        }
        let mut guard = self.dense_scratch.borrow_mut();
        let (full, half, ws, w) = &mut *guard;
        phi_functions(&self.l, theta * h, full, half, ws);
        let (w_all, v) = w.split_at_mut(3 * n);
        w_all.iter_mut().for_each(|x| *x = 0.0);
        for (i, d) in self
            .tableau
            .dense
            .iter()
            .enumerate()
            .take(self.tableau.stages)
        {
            let di = &self.dense_d[i * n..(i + 1) * n];
            for (j, weight) in d.iter().enumerate() {
                if *weight != 0.0 {
                    let scale = weight * theta.powi(j as i32);
                    for (x, y) in w_all[j * n..(j + 1) * n].iter_mut().zip(di) {
                        *x += scale * y;
                    }
                }
            }
        }
        for (x, f) in w_all[..n].iter_mut().zip(&self.dense_f0) {
            *x += f;
        }
        out[..n].copy_from_slice(&self.z_prev[..n]);
        for j in 0..3 {
            mat_vec(n, &full.phi[j + 1], &w_all[j * n..(j + 1) * n], v);
            for (o, x) in out[..n].iter_mut().zip(v.iter()) {
                *o += theta * h * x;
            }
        }
        if let Some(fast) = &self.fast {
            // The last step ran from `slaved_dense` to `slaved_start` (its end).
            let mut at = self.dense_slaved.borrow_mut();
            let points = [&self.slaved_before, &self.slaved_dense, &self.slaved_start];
            fast.inside_step(&self.system, &points, t, &out[..n], &mut at);
            fast.impose(&self.slaved_dense, t - t_prev, &mut at, &mut out[..n]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::test_problems::*;
    use crate::integrate::{integrate_to, make_stepper, Solver, Stepper};
    use crate::models::HybridPendulum;

    /// A state on the hybrid's attractor at μ̄ = 0.7 (three periods from a
    /// rigid start, so the interface's fast transient has died out), by Rodas5P at 1e-13.
    fn settled_hybrid_state(sys: &HybridPendulum) -> Vec<f64> {
        let mut st = make_stepper(
            Solver::Stiff,
            sys,
            0.0,
            &sys.initial_state(0.3, 0.0),
            &[],
            options(1e-13),
        )
        .unwrap();
        integrate_to(st.as_mut(), 6.0 * std::f64::consts::PI).unwrap();
        st.state().to_vec()
    }

    fn reference_solution(sys: &HybridPendulum, y0: &[f64], t_end: f64) -> Vec<f64> {
        let mut st = make_stepper(Solver::Stiff, sys, 0.0, y0, &[], options(1e-13)).unwrap();
        integrate_to(st.as_mut(), t_end).unwrap();
        st.state().to_vec()
    }

    fn fixed_run<S: System>(
        sys: S,
        y0: &[f64],
        tangent0: &[f64],
        t_end: f64,
        steps: usize,
    ) -> ExpRk4<S> {
        let st = ExpRk4::new(sys, 0.0, y0, tangent0, options(1e-6)).unwrap();
        fixed_steps(st, t_end, steps)
    }

    #[test]
    fn plan_shares_coefficients_between_stages() {
        let plan = Plan::new(&HOCHBRUCK_OSTERMANN_4);
        // a42 = a43 and a52 = a53 are applied to D2 + D3 at once.
        assert_eq!(plan.stages[3].groups.len(), 1);
        assert_eq!(plan.stages[3].groups[0].1, vec![1, 2]);
        assert_eq!(plan.stages[4].groups.len(), 2);
    }

    #[test]
    fn linear_systems_are_integrated_exactly_in_one_step() {
        // y' = λ y with the whole right-hand side in L: y1 = e^{hλ} y0 for any h.
        for h in [1e-4, 0.01, 0.3] {
            let st = fixed_run(Decay(-2365.0), &[1.0], &[], h, 1);
            let want = (-2365.0 * h).exp();
            // Exact up to rounding relative to y0 (the form y0 + hφ1(hL) f0 cancels
            // to e^{hλ} y0, so a tiny result carries an absolute, not relative, roundoff).
            let got = st.state()[0];
            assert!(
                (got - want).abs() <= 4.0 * f64::EPSILON,
                "h = {h}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn time_dependent_forcing_converges_with_order_four() {
        let t_end = 2.0;
        let errs: Vec<f64> = [8, 16, 32, 64]
            .iter()
            .map(|&s| {
                let st = fixed_run(ProtheroRobinson::sine(-1.0), &[0.0], &[], t_end, s);
                (st.state()[0] - t_end.sin()).abs()
            })
            .collect();
        let p = orders(&errs);
        assert!(
            p.iter().all(|&q| (3.8..4.4).contains(&q)),
            "errors {errs:?}, orders {p:?}"
        );
        // Very stiff (h|λ| ≥ 3·10⁴): the forcing −λ sin τ is huge, yet the
        // solution is followed to within 1e-8 at every step size.
        for s in [8, 64] {
            let st = fixed_run(ProtheroRobinson::sine(-1e6), &[0.0], &[], t_end, s);
            let err = (st.state()[0] - t_end.sin()).abs();
            assert!(err < 1e-8, "{s} steps: error {err}");
        }
    }

    #[test]
    fn hybrid_pendulum_converges_with_order_four() {
        let sys = hybrid(0.7);
        let y0 = settled_hybrid_state(&sys);
        let t_end = 10.0;
        let exact = reference_solution(&sys, &y0, t_end);
        let errs: Vec<f64> = [100, 200, 400, 800]
            .iter()
            .map(|&s| {
                let st = fixed_run(&sys, &y0, &[], t_end, s);
                st.state()
                    .iter()
                    .zip(&exact)
                    .take(4)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        let p = orders(&errs);
        // h|λ| runs from 237 down to 30: the whole range where Rodas5P loses order.
        assert!(
            p.iter().all(|&q| (3.8..4.3).contains(&q)),
            "errors {errs:?}, orders {p:?}"
        );
    }

    #[test]
    fn tangent_is_the_derivative_of_the_discrete_flow() {
        let sys = hybrid(1.2);
        let y0 = settled_hybrid_state(&sys);
        let n = 5;
        let identity: Vec<f64> = (0..n * n)
            .map(|i| f64::from(u8::from(i % (n + 1) == 0)))
            .collect();
        let (t_end, steps) = (0.6, 6);
        let st = fixed_run(&sys, &y0, &identity, t_end, steps);
        let tangent = st.tangent().to_vec();
        for c in 0..n {
            let eps = 1e-6;
            let mut yp = y0.clone();
            let mut ym = y0.clone();
            yp[c] += eps;
            ym[c] -= eps;
            let fp = fixed_run(&sys, &yp, &[], t_end, steps);
            let fm = fixed_run(&sys, &ym, &[], t_end, steps);
            for i in 0..n {
                let fd = (fp.state()[i] - fm.state()[i]) / (2.0 * eps);
                let exact = tangent[c * n + i];
                // The fast coordinate's tangent leaves out ∇N″/λ³ (quasi_static),
                // which shows in θp″ (the fast mode's eigenvector) at ~5·10⁻⁶.
                let tolerance = if i == 4 { 1e-5 } else { 1e-6 };
                assert!(
                    (fd - exact).abs() < tolerance * (1.0 + exact.abs()),
                    "∂y{i}/∂y0_{c}: tangent {exact}, finite difference {fd}"
                );
            }
        }
    }

    #[test]
    fn set_tangent_refreshes_the_step_start() {
        // Replacing the columns mid-run must give the same step as starting with them.
        let sys = hybrid(1.2);
        let y0 = settled_hybrid_state(&sys);
        let cols = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
        let mut a = ExpRk4::new(&sys, 0.0, &y0, &[0.0; 10], options(1e-8)).unwrap();
        a.step_fixed(0.05).unwrap();
        let mut b = ExpRk4::new(&sys, 0.05, a.state(), &cols, options(1e-8)).unwrap();
        a.set_tangent(&cols);
        a.step_fixed(0.05).unwrap();
        b.step_fixed(0.05).unwrap();
        for (x, y) in a.tangent().iter().zip(b.tangent()) {
            assert!((x - y).abs() < 1e-14 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }

    #[test]
    fn dense_output_has_local_order_four() {
        // One step from a point on the attractor; the error of y(τ0 + h/2).
        let sys = hybrid(0.7);
        let y0 = settled_hybrid_state(&sys);
        let errs: Vec<f64> = [0.2, 0.1, 0.05, 0.025]
            .iter()
            .map(|&h| {
                let st = fixed_run(&sys, &y0, &[], h, 1);
                let mut mid = vec![0.0; 5];
                st.interpolate(0.5 * h, &mut mid);
                let exact = reference_solution(&sys, &y0, 0.5 * h);
                mid.iter()
                    .zip(&exact)
                    .take(4)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        // Stiff order 3: local error O(h⁴), here below 2.5e-3 h⁴ from h = 0.2 to
        // 0.025 (an O(h³) error anchored at h = 0.2 would break the bound at 0.025).
        for (h, e) in [0.2f64, 0.1, 0.05, 0.025].iter().zip(&errs) {
            assert!(
                *e < 2.5e-3 * h.powi(4),
                "h = {h}: error {e} (all: {errs:?})"
            );
        }
        // And it is continuous at both ends of a step.
        let st = fixed_run(&sys, &y0, &[], 0.1, 1);
        let mut end = vec![0.0; 5];
        st.interpolate(0.1, &mut end);
        assert_eq!(end, st.state());
        st.interpolate(0.0, &mut end);
        assert_eq!(end, y0);
    }

    #[test]
    fn grid_step_sizes_are_computed_once() {
        let sys = hybrid(0.7);
        let mut st =
            ExpRk4::new(&sys, 0.0, &sys.initial_state(0.0, 0.0), &[], options(1e-8)).unwrap();
        while st.t() < 200.0 {
            st.step(200.0).unwrap();
        }
        let s = st.stats();
        assert!(s.accepted > 1000, "{s:?}");
        assert!(s.matrix_functions * 20 < s.accepted + s.rejected, "{s:?}");
        assert_eq!(s.factorizations + s.linear_solves, 0);
    }

    #[test]
    fn adaptive_hybrid_run_agrees_with_rodas5p() {
        let sys = hybrid(0.7);
        let y0 = settled_hybrid_state(&sys);
        let exact = reference_solution(&sys, &y0, 50.0);
        let mut st = ExpRk4::new(&sys, 0.0, &y0, &[], options(1e-10)).unwrap();
        integrate_to(&mut st, 50.0).unwrap();
        // Every component, θp'' included (the fast mode in closed form).
        let err = max_abs_diff(st.state(), &exact);
        assert!(err < 1e-9, "error {err}, {:?}", st.stats());
    }

    #[test]
    fn global_error_stays_within_thirty_tolerances_on_both_models() {
        // Measured err/tol (full grid 1e-5…1e-11, examples/tolerance_proportionality):
        // pendulum μ̄ = 0.7 ≤ 2.3, μ̄ = 1.2 (τ ≤ 20) ≤ 3.8; Duffing F = 0.2
        // ≤ 2.1, F = 0.5 ≤ 8.5. Asserted at 10. Duffing F = 0.2 at 1e-11 guards the
        // outer expansion's n⁽⁴⁾/λ⁵ term: cut after n‴ it left a 4.6·10⁻¹⁰ floor
        // in the interface state (46× the tolerance).
        assert_within_ten_tolerances(
            Solver::Exp,
            &[(0.7, 1e-6, 100.0), (0.7, 1e-10, 30.0), (1.2, 1e-8, 20.0)],
            &[(0.2, 1e-7, 100.0), (0.2, 1e-11, 20.0), (0.5, 1e-9, 20.0)],
        );
    }

    #[test]
    fn slaved_interface_state_converges_with_the_pendulum() {
        // One step from the attractor: θp'' (the fast mode's coordinate) had a
        // local error 4.5·10⁻⁴ h² before the closed form; now it converges like
        // the pendulum's velocities, order ≥ 4 down to the rounding floor.
        let sys = hybrid(1.2);
        let y0 = settled_hybrid_state(&sys);
        let errors: Vec<f64> = [0.2, 0.1, 0.05]
            .iter()
            .map(|&h| {
                let exact = reference_solution(&sys, &y0, h);
                let mut st = ExpRk4::new(&sys, 0.0, &y0, &[], options(1e-3)).unwrap();
                st.step_fixed(h).unwrap();
                (st.state()[4] - exact[4]).abs()
            })
            .collect();
        for w in errors.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(order > 3.5 || w[1] < 1e-11, "θp'' errors {errors:?}");
        }
        // The O(h²) term alone was 1.1e-6 at h = 0.05.
        assert!(errors[2] < 1e-7, "θp'' errors {errors:?}");
    }

    #[test]
    fn work_snapshot_hybrid_mu_0_7() {
        // Step control snapshot (see integrate/tests_hybrid.rs for the policy).
        let sys = hybrid(0.7);
        let mut st =
            ExpRk4::new(&sys, 0.0, &sys.initial_state(0.0, 0.0), &[], options(1e-7)).unwrap();
        integrate_to(&mut st, 200.0).unwrap();
        assert_eq!(
            st.stats(),
            StepStats {
                accepted: 5974,
                rejected: 243,
                rhs_evals: 30843,
                jacobian_evals: 0,
                factorizations: 0,
                linear_solves: 0,
                matrix_functions: 27,
            }
        );
    }

    #[test]
    fn backward_integration_retraces_the_forward_run() {
        // Forward then backward over the same span: grid coefficients of ±h must
        // not mix. (The reference pendulum: backwards, the hybrid's −2365 mode
        // grows like e^{2365 τ}, and no integrator can retrace it.)
        let sys = reference(1.2);
        let y0 = [0.4, -0.3];
        let mut st = ExpRk4::new(sys, 0.0, &y0, &[], options(1e-10)).unwrap();
        integrate_to(&mut st, 5.0).unwrap();
        integrate_to(&mut st, 0.0).unwrap();
        let err = (st.state()[0] - y0[0])
            .abs()
            .max((st.state()[1] - y0[1]).abs());
        assert!(err < 1e-6, "error {err}");
    }

    #[test]
    fn failures_are_typed_errors() {
        let mut st = ExpRk4::new(NanRhs, 0.0, &[1.0], &[], options(1e-6)).unwrap();
        assert!(matches!(
            st.step(1.0),
            Err(IntegrationError::NonFiniteState { .. })
        ));

        // y' = y², blow-up at τ = 1 (linear part: the Jacobian at the start, 2).
        let mut st = ExpRk4::new(Square, 0.0, &[1.0], &[], options(1e-8)).unwrap();
        match integrate_to(&mut st, 2.0) {
            Err(IntegrationError::StepSizeTooSmall { tau, .. })
            | Err(IntegrationError::NonFiniteState { tau, .. }) => {
                assert!((tau - 1.0).abs() < 1e-3, "failed at {tau}")
            }
            other => panic!("expected a typed failure near τ = 1, got {other:?}"),
        }
        assert!(ExpRk4::new(Square, 0.0, &[1.0, 2.0], &[], options(1e-8)).is_err());
        assert!(ExpRk4::new(Square, f64::NAN, &[1.0], &[], options(1e-8)).is_err());
    }
}
