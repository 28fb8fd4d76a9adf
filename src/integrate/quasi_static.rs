//! The fast modes of a constant linear part, in closed form: the slaved
//! states of a stiff interface without an order-2 error.
//!
//! For `y' = L y + N(τ, y)` let `λ` be an eigenvalue of `L` far left of the
//! rest, `v`, `ℓ` its right and left eigenvectors (`ℓᵀ v = 1`). Its coordinate
//! `w = ℓᵀ y` obeys the scalar equation `ẇ = λ w + n(τ)`, `n = ℓᵀ N(τ, y(τ))`,
//! whose solution over a step is (variation of constants, integrated by parts)
//!
//! ```text
//! w(τ) = e^{(τ−τ0)λ} (w(τ0) − W(τ0)) + W(τ),
//! W(τ) = −n/λ − n′/λ² − n″/λ³ − …            (the particular solution)
//! ```
//!
//! (Hairer & Wanner, *Solving ODEs II*, §VI.2: the outer expansion of a
//! singularly perturbed problem). The series is truncated after `n″`: its
//! next term is `n‴/λ⁴`, for the paper's interface (`λ ≈ −2365`, `ℓᵀN ≈
//! 6944 q`) about `2·10⁻¹⁰ q‴`.
//!
//! An exponential Runge–Kutta method integrates `n` by a quadratic through
//! its stages: its `n′(τ1)` is the slope of that quadratic at the step end,
//! wrong by `O(h² n‴)`, so its fast coordinate carries `O(h² n‴/λ²)`, a
//! local error the embedded estimate does not see (measured on the hybrid
//! pendulum: `4.5·10⁻⁴ h²` in θp″). The derivatives here come from the
//! system along the flow instead, at the step end:
//!
//! ```text
//! N′ = (J − L) f + ∂_τ f,        N″ = d/dε N′(τ + ε, y + ε f) at ε = 0
//! ```
//!
//! (the second by a central difference of `N′` along `(1, f)`; `N″` enters
//! divided by `λ³`, so its difference error does not show).

use std::cell::RefCell;

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::system::System;

/// A mode is fast if `|λ|` is at least this many times the largest `|λ|` of
/// the others, and at least [`FAST_MODULUS`].
const FAST_RATIO: f64 = 100.0;

/// Smallest `|λ|` of a fast mode, in the system's time units: the outer
/// expansion converges when `λ` is far faster than the slow dynamics, whose
/// rates are O(1) in the non-dimensional time of the models here.
const FAST_MODULUS: f64 = 100.0;

/// Step (in τ) of the central differences that give `N″` and `N‴`: their
/// truncation error, `δ² N⁽⁴⁾`, and rounding, `ε N′/δ²`, both reach `W`
/// divided by `λ³` or `λ⁴`.
const DIFFERENCE_STEP: f64 = 1e-3;

/// One fast mode: `λ`, `v`, `ℓ` with `ℓᵀ v = 1`.
#[derive(Debug, Clone)]
struct Mode {
    lambda: Complex64,
    right: Vec<Complex64>,
    left: Vec<Complex64>,
}

/// The fast modes of `L` and scratch for their particular solutions.
#[derive(Debug, Clone)]
pub struct FastModes {
    n: usize,
    l: Vec<f64>,
    modes: Vec<Mode>,
    scratch: RefCell<Scratch>,
}

/// Buffers of [`FastModes::slaved`], which dense output calls through `&self`.
#[derive(Debug, Clone)]
struct Scratch {
    f: Vec<f64>,
    shifted: Vec<f64>,
    f_shifted: Vec<f64>,
    nonlinear: Vec<f64>,
    first: Vec<f64>,
    plus: Vec<f64>,
    minus: Vec<f64>,
    jac: Vec<f64>,
    acceleration: Vec<f64>,
    sideways: [Vec<f64>; 2],
    jac_tau: Vec<f64>,
    dj: Vec<f64>,
    jy: Vec<f64>,
    second: Vec<f64>,
}

/// `W` of every fast mode at one point, with the coordinates `w = ℓᵀ y` there.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Slaved {
    /// `W(τ)` per mode.
    pub particular: Vec<Complex64>,
    /// `ℓᵀ y` per mode.
    pub coordinate: Vec<Complex64>,
}

impl FastModes {
    /// The fast modes of the `n × n` row-major `l`, or `None` if it has none
    /// (or its eigenvectors cannot be found to working accuracy).
    pub fn new(n: usize, l: &[f64]) -> Option<Self> {
        if n < 2 || l.len() != n * n || !l.iter().all(|x| x.is_finite()) {
            return None;
        }
        let matrix = DMatrix::from_row_slice(n, n, l);
        let eigenvalues: Vec<Complex64> = matrix
            .clone()
            .complex_eigenvalues()
            .iter()
            .copied()
            .collect();
        if eigenvalues
            .iter()
            .any(|z| !z.re.is_finite() || !z.im.is_finite())
        {
            return None;
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| eigenvalues[b].norm().total_cmp(&eigenvalues[a].norm()));
        // The fast set is the largest gap in modulus that clears both bounds.
        let mut count = 0;
        for k in 1..n {
            let fast = eigenvalues[order[k - 1]].norm();
            let slow = eigenvalues[order[k]].norm();
            if fast >= FAST_MODULUS && fast >= FAST_RATIO * slow {
                count = k;
            }
        }
        if count == 0 {
            return None;
        }
        let complex = matrix.map(|x| Complex64::new(x, 0.0));
        let mut modes = Vec::with_capacity(count);
        for &i in &order[..count] {
            let lambda = eigenvalues[i];
            if lambda.re >= 0.0 {
                return None;
            }
            let right = null_vector(&complex, lambda)?;
            let left = null_vector(&complex.transpose(), lambda)?;
            let scale: Complex64 = left.iter().zip(&right).map(|(a, b)| a * b).sum();
            if !(scale.norm() > 1e-12) {
                return None;
            }
            let left = left.iter().map(|x| x / scale).collect();
            modes.push(Mode {
                lambda,
                right: right.iter().copied().collect(),
                left,
            });
        }
        let v = || vec![0.0; n];
        Some(FastModes {
            n,
            l: l.to_vec(),
            modes,
            scratch: RefCell::new(Scratch {
                f: v(),
                shifted: v(),
                f_shifted: v(),
                nonlinear: v(),
                first: v(),
                plus: v(),
                minus: v(),
                jac: vec![0.0; n * n],
                acceleration: v(),
                sideways: [v(), v()],
                jac_tau: vec![0.0; n * n],
                dj: vec![0.0; n * n],
                jy: v(),
                second: v(),
            }),
        })
    }

    /// Number of fast modes.
    pub fn count(&self) -> usize {
        self.modes.len()
    }

    /// The fast eigenvalues.
    pub fn eigenvalues(&self) -> Vec<Complex64> {
        self.modes.iter().map(|m| m.lambda).collect()
    }

    /// `W(τ)` and `ℓᵀ y` of every fast mode at `(τ, y)`.
    pub fn slaved<S: System + ?Sized>(&self, system: &S, tau: f64, y: &[f64], out: &mut Slaved) {
        let n = self.n;
        let mut guard = self.scratch.borrow_mut();
        let Scratch {
            f,
            shifted,
            f_shifted,
            nonlinear,
            first,
            plus,
            minus,
            jac,
            acceleration,
            sideways,
            ..
        } = &mut *guard;
        system.rhs(tau, y, f);
        crate::linalg::mat_vec(n, &self.l, y, nonlinear);
        for (x, fi) in nonlinear.iter_mut().zip(f.iter()) {
            *x = fi - *x;
        }
        self.first_derivative(system, tau, y, f, jac, first);
        // f′ = J f + ∂_τ f, the trajectory's acceleration (`jac` holds J − L).
        system.time_derivative(tau, y, acceleration);
        for (i, a) in acceleration.iter_mut().enumerate() {
            *a += jac[i * n..(i + 1) * n]
                .iter()
                .zip(f.iter())
                .map(|(j, v)| j * v)
                .sum::<f64>()
                + self.l[i * n..(i + 1) * n]
                    .iter()
                    .zip(f.iter())
                    .map(|(j, v)| j * v)
                    .sum::<f64>();
        }
        // The step as represented: τ ± δ rounds for large τ.
        let delta = (tau + DIFFERENCE_STEP) - tau;
        for (sign, out, side) in [(1.0, &mut *plus, 0usize), (-1.0, &mut *minus, 1usize)] {
            for ((s, a), b) in shifted.iter_mut().zip(y).zip(f.iter()) {
                *s = a + sign * delta * b;
            }
            system.rhs(tau + sign * delta, shifted, f_shifted);
            self.first_derivative(system, tau + sign * delta, shifted, f_shifted, jac, out);
            for ((s, a), b) in shifted.iter_mut().zip(y).zip(acceleration.iter()) {
                *s = a + sign * delta * b;
            }
            system.rhs(tau, shifted, f_shifted);
            self.first_derivative(system, tau, shifted, f_shifted, jac, &mut sideways[side]);
        }
        out.particular.clear();
        out.coordinate.clear();
        for mode in &self.modes {
            let project =
                |x: &[f64]| -> Complex64 { mode.left.iter().zip(x).map(|(l, v)| l * v).sum() };
            let inv = 1.0 / mode.lambda;
            let (n0, n1) = (project(nonlinear), project(first));
            let (np, nm) = (project(plus), project(minus));
            let n2 = (np - nm) / (2.0 * delta);
            let n3 = (np - 2.0 * n1 + nm) / (delta * delta)
                + (project(&sideways[0]) - project(&sideways[1])) / (2.0 * delta);
            out.particular
                .push(-inv * (n0 + inv * (n1 + inv * (n2 + inv * n3))));
            out.coordinate.push(project(y));
        }
    }

    /// `∇W · Y` of every fast mode for the `k` columns `cols` (`n × k`,
    /// column-major) at `(τ, y)`, with `f = f(τ, y)` and `J − L` there
    /// (row-major), mode-major into `out` (`out[mode · k + column]`):
    ///
    /// `∇W·Y = −(ℓᵀ(J − L)Y + ℓᵀ[(D_Y J) f + (J − L) J Y + ∂_τJ Y]/λ)/λ`,
    ///
    /// the derivative of the first two terms of `W` (that of `N″/λ³`, of
    /// relative size `ℓᵀ∇N″/λ³`, is left out: `5·10⁻⁷` for the paper's interface).
    #[allow(clippy::too_many_arguments)]
    pub fn tangent_particular<S: System + ?Sized>(
        &self,
        system: &S,
        tau: f64,
        y: &[f64],
        f: &[f64],
        jac_minus_l: &[f64],
        cols: &[f64],
        out: &mut Vec<Complex64>,
    ) {
        let n = self.n;
        let k = cols.len() / n;
        let mut guard = self.scratch.borrow_mut();
        let Scratch {
            first,
            jac_tau,
            dj,
            jy,
            second,
            ..
        } = &mut *guard;
        system.jacobian_time_derivative(tau, y, jac_tau);
        out.clear();
        out.resize(self.modes.len() * k, Complex64::new(0.0, 0.0));
        for c in 0..k {
            let col = &cols[c * n..(c + 1) * n];
            crate::linalg::mat_vec(n, jac_minus_l, col, first);
            crate::linalg::mat_vec(n, &self.l, col, jy);
            for (a, b) in jy.iter_mut().zip(first.iter()) {
                *a += b;
            }
            system.jacobian_directional(tau, y, col, dj);
            for i in 0..n {
                let row = |m: &[f64], v: &[f64]| -> f64 {
                    m[i * n..(i + 1) * n]
                        .iter()
                        .zip(v)
                        .map(|(a, b)| a * b)
                        .sum()
                };
                second[i] = row(dj, f) + row(jac_minus_l, jy) + row(jac_tau, col);
            }
            for (m, mode) in self.modes.iter().enumerate() {
                let project =
                    |x: &[f64]| -> Complex64 { mode.left.iter().zip(x).map(|(l, v)| l * v).sum() };
                let inv = 1.0 / mode.lambda;
                out[m * k + c] = -inv * (project(first) + inv * project(second));
            }
        }
    }

    /// `ℓᵀ Y` of every fast mode for the columns `cols`, mode-major.
    pub fn tangent_coordinates(&self, cols: &[f64], out: &mut Vec<Complex64>) {
        let n = self.n;
        let k = cols.len() / n;
        out.clear();
        for mode in &self.modes {
            for c in 0..k {
                out.push(
                    mode.left
                        .iter()
                        .zip(&cols[c * n..(c + 1) * n])
                        .map(|(l, v)| l * v)
                        .sum(),
                );
            }
        }
    }

    /// The tangent columns' counterpart of [`FastModes::impose`]:
    /// `Y += Σ v (e^{sλ}(ℓᵀY0 − ∇W0·Y0) + ∇W·Y − ℓᵀY)`, each list mode-major.
    pub fn impose_tangent(
        &self,
        start_coordinate: &[Complex64],
        start_particular: &[Complex64],
        s: f64,
        particular: &[Complex64],
        cols: &mut [f64],
    ) {
        let n = self.n;
        let k = cols.len() / n;
        let mut coordinate = Vec::new();
        self.tangent_coordinates(cols, &mut coordinate);
        for (m, mode) in self.modes.iter().enumerate() {
            let decay = (mode.lambda * s).exp();
            for c in 0..k {
                let i = m * k + c;
                let target = decay * (start_coordinate[i] - start_particular[i]) + particular[i];
                let change = target - coordinate[i];
                for (x, v) in cols[c * n..(c + 1) * n].iter_mut().zip(&mode.right) {
                    *x += (v * change).re;
                }
            }
        }
    }

    /// `N′ = (J − L) f + ∂_τ f` at `(τ, y)` with `f = f(τ, y)` into `out`.
    fn first_derivative<S: System + ?Sized>(
        &self,
        system: &S,
        tau: f64,
        y: &[f64],
        f: &[f64],
        jac: &mut [f64],
        out: &mut [f64],
    ) {
        let n = self.n;
        system.jacobian(tau, y, jac);
        for (j, l) in jac.iter_mut().zip(&self.l) {
            *j -= l;
        }
        system.time_derivative(tau, y, out);
        for (i, o) in out.iter_mut().enumerate() {
            *o += jac[i * n..(i + 1) * n]
                .iter()
                .zip(f)
                .map(|(a, b)| a * b)
                .sum::<f64>();
        }
    }

    /// Remove the fast coordinates from each `n`-block of `x` (the state and
    /// tangent parts of an error estimate): `x −= Σ v ℓᵀ x`.
    pub fn project_out(&self, x: &mut [f64]) {
        for block in x.chunks_exact_mut(self.n) {
            for mode in &self.modes {
                let c: Complex64 = mode.left.iter().zip(block.iter()).map(|(l, v)| l * v).sum();
                for (x, v) in block.iter_mut().zip(&mode.right) {
                    *x -= (v * c).re;
                }
            }
        }
    }

    /// Set the fast coordinates of `y` to `e^{sλ}(w0 − W0) + W` (per mode),
    /// `s = τ − τ0`, the slow ones unchanged: `y += Σ v (target − ℓᵀ y)`.
    ///
    /// `at.coordinate` becomes the imposed value, so `at` describes the
    /// corrected `y` (its `W` changes by less than the rounding: `W` depends
    /// on the slow coordinates, which the fast eigenvectors barely touch).
    pub fn impose(&self, start: &Slaved, s: f64, at: &mut Slaved, y: &mut [f64]) {
        for (k, mode) in self.modes.iter().enumerate() {
            let transient = (mode.lambda * s).exp() * (start.coordinate[k] - start.particular[k]);
            let target = transient + at.particular[k];
            let change = target - at.coordinate[k];
            for (x, v) in y.iter_mut().zip(&mode.right) {
                *x += (v * change).re;
            }
            at.coordinate[k] = target;
        }
    }
}

/// A unit null vector of `a − λ I` by two steps of inverse iteration with a
/// shift perturbed off the eigenvalue (so the solve is not singular).
fn null_vector(a: &DMatrix<Complex64>, lambda: Complex64) -> Option<DVector<Complex64>> {
    let n = a.nrows();
    let shift = lambda * (1.0 + 1e-10) + Complex64::new(1e-300, 0.0);
    let shifted = a - DMatrix::identity(n, n) * shift;
    let lu = shifted.lu();
    let mut x = DVector::from_element(n, Complex64::new(1.0, 0.3));
    for _ in 0..3 {
        x = lu.solve(&x)?;
        let norm = x.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        x /= Complex64::new(norm, 0.0);
    }
    let residual = (a * &x - &x * lambda).norm();
    let scale = a.norm().max(lambda.norm());
    (residual <= 1e-8 * scale).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::test_problems::{hybrid, options};
    use crate::integrate::{make_stepper, sample_at, Solver};
    use crate::models::Polynomial;

    #[test]
    fn the_paper_hybrid_has_one_fast_mode_at_the_loop_root() {
        // L is the hybrid without gravity: det(sI − L) = s ((A s + γ) Dp + B s Dc),
        // from Eq. 24 with θp = (Dc/Dp) θc.
        let sys = hybrid(1.2);
        let l = sys.linear_part().unwrap();
        let modes = FastModes::new(5, &l).expect("a fast mode");
        assert_eq!(modes.count(), 1);
        let (l_c, l_p) = (sys.l_c, 1.0 - sys.l_c);
        let a = l_c.powi(3) / 3.0;
        let b = l_p.powi(3) / 3.0 + l_c * l_p;
        let loop_polynomial = Polynomial::new(vec![sys.gamma, a])
            .mul(&sys.interface.d_p)
            .add(&Polynomial::new(vec![0.0, b]).mul(&sys.interface.d_c));
        let fastest = loop_polynomial
            .roots()
            .into_iter()
            .max_by(|x, y| x.norm().total_cmp(&y.norm()))
            .unwrap();
        let lambda = modes.eigenvalues()[0];
        assert!(
            (lambda - fastest).norm() < 1e-9 * fastest.norm(),
            "{lambda} vs {fastest}"
        );
        assert!(fastest.re < -2000.0 && fastest.im.abs() < 1e-9, "{fastest}");
    }

    /// `y' = L y + a sin(ωτ)`, `L = [[α, 0], [β, λ]]`: a slow mode driving
    /// a fast one, which the forcing drives too (`a₂ ≫ a₁`, like the
    /// hybrid's `ℓᵀσ q`).
    struct ForcedPair {
        l: [f64; 4],
        a: [f64; 2],
        omega: f64,
    }

    impl System for ForcedPair {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, tau: f64, y: &[f64], dydt: &mut [f64]) {
            let s = (self.omega * tau).sin();
            dydt[0] = self.l[0] * y[0] + self.a[0] * s;
            dydt[1] = self.l[2] * y[0] + self.l[3] * y[1] + self.a[1] * s;
        }
        fn jacobian(&self, _: f64, _: &[f64], jac: &mut [f64]) {
            jac.copy_from_slice(&self.l);
        }
        fn time_derivative(&self, tau: f64, _: &[f64], dfdt: &mut [f64]) {
            let c = self.omega * (self.omega * tau).cos();
            dfdt[0] = self.a[0] * c;
            dfdt[1] = self.a[1] * c;
        }
        fn linear_part(&self) -> Option<Vec<f64>> {
            Some(self.l.to_vec())
        }
    }

    impl ForcedPair {
        /// `y(τ) = y_p(τ) + e^{Lτ}(y0 − y_p(0))`, `y_p = Im[(iω − L)⁻¹ a e^{iωτ}]`,
        /// with `e^{Lτ}` of the triangular `L` in closed form.
        fn exact(&self, y0: [f64; 2], tau: f64) -> [f64; 2] {
            let [alpha, _, beta, lambda] = self.l;
            let iw = Complex64::new(0.0, self.omega);
            let p1 = self.a[0] / (iw - alpha);
            let p2 = (self.a[1] + beta * p1) / (iw - lambda);
            let at = |t: f64| {
                let e = (iw * t).exp();
                [(p1 * e).im, (p2 * e).im]
            };
            let (p, p0) = (at(tau), at(0.0));
            let d = [y0[0] - p0[0], y0[1] - p0[1]];
            let (ea, el) = ((alpha * tau).exp(), (lambda * tau).exp());
            [
                p[0] + ea * d[0],
                p[1] + beta * (ea - el) / (alpha - lambda) * d[0] + el * d[1],
            ]
        }
    }

    #[test]
    fn a_forced_fast_mode_is_integrated_to_the_truncation_of_the_outer_expansion() {
        let sys = ForcedPair {
            l: [-0.5, 0.0, 300.0, -2000.0],
            a: [1.0, 1e4],
            omega: 3.0,
        };
        let modes = FastModes::new(2, &sys.l).expect("a fast mode");
        assert_eq!(modes.count(), 1);
        assert!((modes.eigenvalues()[0] - Complex64::new(-2000.0, 0.0)).norm() < 1e-9);
        let y0 = [0.3, -0.2];
        let times: Vec<f64> = (0..=40).map(|i| 0.125 * f64::from(i)).collect();
        let mut st = make_stepper(Solver::Exp, &sys, 0.0, &y0, &[], options(1e-8)).unwrap();
        let trajectory = sample_at(st.as_mut(), &times).unwrap();
        // Truncation: |ℓᵀa| ω³ / |λ|⁴ ≈ 1.7·10⁻⁸; a quadratic quadrature of the
        // forcing instead leaves h² |ℓᵀa| ω³ / (12 λ²) ≈ 6·10⁻³ h² in y₂.
        for (s, &t) in times.iter().enumerate() {
            let exact = sys.exact(y0, t);
            for c in 0..2 {
                let err = (trajectory.sample(s)[c] - exact[c]).abs();
                assert!(err < 1e-7, "τ = {t}, y{c}: error {err:e}");
            }
        }
        assert!(st.stats().accepted < 1000, "{:?}", st.stats());
    }
}
