//! Roots of real polynomials whose coefficients span many decades, each with
//! an error bound, and the stability verdict they support.
//!
//! The interface's polynomials multiply parts of very different time scales
//! (a Padé delay's `c_j τd^j`, a lead compensator's `T = 10⁻²⁰`, a derivative
//! filter's `1/N`), so their roots can span twenty decades and a Routh array
//! of their coefficients cancels catastrophically. Here the roots come from
//! the Ehrlich–Aberth simultaneous iteration started on the circles of the
//! Newton polygon (Bini, *Numer. Algorithms* 13 (1996) 179–200, the method
//! of MPSolve), which finds small and large roots alike to a small backward
//! error; every root carries the first-order bound of its sensitivity to
//! relative coefficient perturbations (Wilkinson, *Rounding Errors in
//! Algebraic Processes*, 1963, §2.7), and stability is decided only where
//! that bound allows.

use num_complex::Complex64;

/// Relative perturbation of the coefficients a verdict must survive: the
/// coefficients are products and sums of the parts' values, each a few
/// roundings (`ε ≈ 2.2·10⁻¹⁶`) off, so a root within `ROOT_EPSILON` ×
/// its sensitivity of the imaginary axis is on the axis as far as the
/// arithmetic can tell.
pub const ROOT_EPSILON: f64 = 1e-12;

/// Iterations of the Aberth sweep before giving up on unconverged roots
/// (convergence is cubic near simple roots; a few dozen sweeps suffice for
/// degree 20 from the Newton-polygon start).
const MAX_SWEEPS: usize = 500;

/// `a / b` without the overflow of `|b|²` (Smith's scaling): the roots
/// here reach `10³⁰⁰`, whose squared modulus is not a double.
fn div(a: Complex64, b: Complex64) -> Complex64 {
    let scale = b.re.abs().max(b.im.abs());
    if !(scale > 0.0) || !scale.is_finite() {
        return a / b;
    }
    (a / scale) / (b / scale)
}

/// `1 / z`, as [`div`].
fn inv(z: Complex64) -> Complex64 {
    div(Complex64::new(1.0, 0.0), z)
}

/// `p(z)/p′(z)` and whether `|p(z)|` is within a few roundings of the sum of
/// the absolute terms (the root is as good as the arithmetic allows).
///
/// For `|z| > 1` the reversed polynomial `q(w) = w^m p(1/w)` is evaluated at
/// `w = 1/z` instead, so that no power of `z` overflows:
/// `p/p′ = z / (m − w q′(w)/q(w))`.
fn newton_ratio(a: &[f64], z: Complex64) -> (Complex64, bool) {
    let m = a.len() - 1;
    let eps = 4.0 * (m as f64 + 1.0) * f64::EPSILON;
    let zero = Complex64::new(0.0, 0.0);
    if z.norm() <= 1.0 {
        let (mut p, mut dp, mut abs) = (zero, zero, 0.0);
        for &c in a.iter().rev() {
            dp = dp * z + p;
            p = p * z + c;
            abs = abs * z.norm() + c.abs();
        }
        (div(p, dp), p.norm() <= eps * abs)
    } else {
        let w = inv(z);
        let (mut q, mut dq, mut abs) = (zero, zero, 0.0);
        for &c in a.iter() {
            dq = dq * w + q;
            q = q * w + c;
            abs = abs * w.norm() + c.abs();
        }
        (div(z, m as f64 - w * div(dq, q)), q.norm() <= eps * abs)
    }
}

/// First-order bound on how far a simple root `z` moves when every
/// coefficient moves by a relative `δ`: `δ Σ|a_j||z|^j / |p′(z)|` (computed
/// on the reversed polynomial for `|z| > 1`, as in [`newton_ratio`]).
/// Infinite at a multiple root.
pub fn sensitivity(a: &[f64], z: Complex64) -> f64 {
    let m = a.len() - 1;
    if m == 0 {
        return 0.0;
    }
    let zero = Complex64::new(0.0, 0.0);
    if z.norm() <= 1.0 {
        let (mut p, mut dp, mut abs) = (zero, zero, 0.0);
        for &c in a.iter().rev() {
            dp = dp * z + p;
            p = p * z + c;
            abs = abs * z.norm() + c.abs();
        }
        abs / dp.norm()
    } else {
        // p′(z) = z^{m−1} (m q(w) − w q′(w)), Σ|a_j||z|^j = |z|^m Σ|a_{m−j}||w|^j.
        let w = inv(z);
        let (mut q, mut dq, mut abs) = (zero, zero, 0.0);
        for &c in a.iter() {
            dq = dq * w + q;
            q = q * w + c;
            abs = abs * w.norm() + c.abs();
        }
        z.norm() * abs / (m as f64 * q - w * dq).norm()
    }
}

/// Starting points on the circles of the Newton polygon (Bini 1996, §3):
/// the upper convex hull of `(j, ln|a_j|)`; an edge from `j` to `k` holds
/// `k − j` roots of modulus about `(|a_j|/|a_k|)^{1/(k−j)}`, spread evenly
/// on that circle and turned by an offset so that no start is real.
fn starts(a: &[f64]) -> Vec<Complex64> {
    let m = a.len() - 1;
    let points: Vec<(usize, f64)> = a
        .iter()
        .enumerate()
        .filter(|(_, c)| **c != 0.0)
        .map(|(j, c)| (j, c.abs().ln()))
        .collect();
    let mut hull: Vec<(usize, f64)> = Vec::new();
    for &p in &points {
        while hull.len() >= 2 {
            let (o, q) = (hull[hull.len() - 2], hull[hull.len() - 1]);
            // Drop q if it lies on or below the chord from o to p.
            let cross =
                (q.0 as f64 - o.0 as f64) * (p.1 - o.1) - (q.1 - o.1) * (p.0 as f64 - o.0 as f64);
            if cross >= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(p);
    }
    let mut z = Vec::with_capacity(m);
    let offset = 0.7;
    for edge in hull.windows(2) {
        let (j, k) = (edge[0].0, edge[1].0);
        let n = k - j;
        let radius = ((edge[0].1 - edge[1].1) / n as f64).exp();
        for i in 0..n {
            let angle =
                std::f64::consts::TAU * (i as f64 / n as f64 + z.len() as f64 / m as f64) + offset;
            z.push(Complex64::from_polar(radius, angle));
        }
    }
    z
}

/// All roots of `Σ a_j s^j` (`a_0 ≠ 0 ≠ a_m`, finite), by the Ehrlich–Aberth
/// iteration `z_i ← z_i − N_i / (1 − N_i Σ_{j≠i} 1/(z_i − z_j))`,
/// `N_i = p(z_i)/p′(z_i)`, each root frozen once `|p(z_i)|` is within a few
/// roundings of `Σ|a_j||z_i|^j`.
fn aberth(a: &[f64]) -> Vec<Complex64> {
    let m = a.len() - 1;
    if m == 1 {
        return vec![Complex64::new(-a[0] / a[1], 0.0)];
    }
    let mut z = starts(a);
    let mut done = vec![false; m];
    for _ in 0..MAX_SWEEPS {
        for i in 0..m {
            if done[i] {
                continue;
            }
            let (ratio, converged) = newton_ratio(a, z[i]);
            if converged || !ratio.is_finite() {
                // An exact root (p = 0) or one the arithmetic cannot improve.
                done[i] = converged || ratio.is_nan();
                if !done[i] {
                    z[i] *= Complex64::new(1.0 + 1e-8, 1e-8);
                }
                continue;
            }
            let repulsion: Complex64 = (0..m)
                .filter(|&j| j != i && z[j] != z[i])
                .map(|j| inv(z[i] - z[j]))
                .sum();
            let step = div(ratio, 1.0 - ratio * repulsion);
            z[i] -= if step.is_finite() { step } else { ratio };
        }
        if done.iter().all(|&d| d) {
            break;
        }
    }
    z
}

/// The error bound of root `z`: [`ROOT_EPSILON`] times its [`sensitivity`],
/// and at least `ROOT_EPSILON |z|`.
fn error_bound(a: &[f64], z: Complex64) -> f64 {
    ROOT_EPSILON * sensitivity(a, z).max(z.norm())
}

/// Make conjugate pairs exact and real roots real: a real polynomial's roots
/// are symmetric about the real axis, the iteration's only to rounding. A
/// root whose imaginary part exceeds its error bound is paired with the
/// nearest root to its conjugate (within twice the bound) and both are set
/// to the pair's mean; any other root's imaginary part is within its bound
/// and is dropped.
fn symmetrise(mut z: Vec<Complex64>, a: &[f64]) -> Vec<Complex64> {
    let m = z.len();
    let bounds: Vec<f64> = z.iter().map(|&r| error_bound(a, r)).collect();
    let mut paired = vec![false; m];
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| z[j].im.total_cmp(&z[i].im));
    for &i in &order {
        if paired[i] || z[i].im <= bounds[i] {
            continue;
        }
        let target = z[i].conj();
        let partner = (0..m)
            .filter(|&j| j != i && !paired[j] && z[j].im < 0.0)
            .min_by(|&j, &k| (z[j] - target).norm().total_cmp(&(z[k] - target).norm()));
        let Some(j) = partner else { continue };
        if (z[j] - target).norm() <= 2.0 * bounds[i].max(bounds[j]) {
            let mean = 0.5 * (z[i] + z[j].conj());
            z[i] = mean;
            z[j] = mean.conj();
            paired[i] = true;
            paired[j] = true;
        }
    }
    for i in 0..m {
        if !paired[i] && z[i].im.abs() <= bounds[i] {
            z[i].im = 0.0;
        }
    }
    z
}

/// All roots of the polynomial with ascending coefficients `a` (trailing
/// zeros trimmed, degree ≥ 1): an exact zero root for every zero lowest
/// coefficient, the rest by [`aberth`], conjugate pairs exact, sorted by
/// real part, largest first (of a pair, the negative imaginary part first).
pub fn roots(a: &[f64]) -> Vec<Complex64> {
    let m = a.len().saturating_sub(1);
    if m == 0 {
        return Vec::new();
    }
    let zeros = a.iter().take(m).take_while(|&&c| c == 0.0).count();
    let rest = &a[zeros..];
    let mut z = if rest.len() > 1 {
        symmetrise(aberth(rest), rest)
    } else {
        Vec::new()
    };
    z.extend(std::iter::repeat_n(Complex64::new(0.0, 0.0), zeros));
    z.sort_by(|x, y| y.re.total_cmp(&x.re).then(x.im.total_cmp(&y.im)));
    z
}

/// Where the roots of a polynomial lie, as far as its coefficients'
/// accuracy ([`ROOT_EPSILON`]) can tell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stability {
    /// Every root in the open left half-plane, each farther from the
    /// imaginary axis than its error bound.
    Stable,
    /// No root in the right half-plane beyond its error bound, but a simple
    /// root exactly at `0` (a zero lowest coefficient: a neutral mode, a
    /// constant offset) or a root on the axis within its bound.
    Marginal,
    /// A root in the right half-plane beyond its error bound (the rightmost),
    /// or a repeated exact root at `0` (polynomial growth).
    Unstable(Complex64),
    /// A root the iteration could not resolve (not finite).
    Undetermined,
}

/// The verdict of [`Stability`] for the polynomial with ascending
/// coefficients `a` (trimmed), from [`roots`] and each root's bound
/// `ROOT_EPSILON · Σ|a_j||z|^j / |p′(z)|` (a root's real part beyond it has
/// the same sign for every polynomial within that relative perturbation).
pub fn stability(a: &[f64]) -> Stability {
    let m = a.len().saturating_sub(1);
    if m == 0 {
        return if a[0] != 0.0 {
            Stability::Stable
        } else {
            Stability::Undetermined
        };
    }
    let zeros = a.iter().take(m).take_while(|&&c| c == 0.0).count();
    if zeros >= 2 {
        return Stability::Unstable(Complex64::new(0.0, 0.0));
    }
    let rest = &a[zeros..];
    let z = roots(rest);
    if z.iter().any(|r| !r.is_finite()) {
        return Stability::Undetermined;
    }
    let mut verdict = if zeros == 1 {
        Stability::Marginal
    } else {
        Stability::Stable
    };
    for r in &z {
        let bound = error_bound(rest, *r);
        if r.re > bound {
            return Stability::Unstable(*r);
        }
        if r.re >= -bound {
            verdict = Stability::Marginal;
        }
    }
    verdict
}

/// The roots of `a` whose real part is positive beyond their error bound
/// (the right half-plane as far as the coefficients' accuracy can tell),
/// largest real part first.
pub fn right_half_plane(a: &[f64]) -> Vec<Complex64> {
    let m = a.len().saturating_sub(1);
    let zeros = a.iter().take(m).take_while(|&&c| c == 0.0).count();
    let rest = &a[zeros..];
    roots(rest)
        .into_iter()
        .filter(|r| r.re > error_bound(rest, *r))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ascending coefficients of `Π (s − r)` for real or conjugate-paired `r`.
    fn from_roots(r: &[Complex64]) -> Vec<f64> {
        let mut c = vec![Complex64::new(1.0, 0.0)];
        for &root in r {
            let mut next = vec![Complex64::new(0.0, 0.0); c.len() + 1];
            for (i, &ci) in c.iter().enumerate() {
                next[i + 1] += ci;
                next[i] -= ci * root;
            }
            c = next;
        }
        c.iter().map(|z| z.re).collect()
    }

    fn re(x: f64) -> Complex64 {
        Complex64::new(x, 0.0)
    }

    /// Every known root is found to a relative accuracy of `tolerance`.
    fn assert_roots(known: &[Complex64], tolerance: f64) {
        let found = roots(&from_roots(known));
        assert_eq!(found.len(), known.len());
        for k in known {
            let nearest = found
                .iter()
                .map(|f| (f - k).norm() / k.norm())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < tolerance, "{k} not among {found:?}");
        }
    }

    #[test]
    fn roots_spanning_twenty_three_decades_are_each_found_to_their_own_scale() {
        // The lead compensator's T = 1e-20 beside the paper's loop: moduli
        // from 1e-3 to 1e20 in one polynomial.
        assert_roots(
            &[re(-1e-3), re(-0.27), re(-0.5), re(-549.0), re(-1e20)],
            1e-12,
        );
        // A root near the top of the doubles' range: |z|² is not a double.
        assert_roots(&[re(-0.27), re(-0.5), re(-549.0), re(-1e300)], 1e-12);
        assert_roots(
            &[
                Complex64::new(-2.0, 3.0),
                Complex64::new(-2.0, -3.0),
                re(-1e8),
                re(4e-3),
                Complex64::new(1e5, 2e6),
                Complex64::new(1e5, -2e6),
            ],
            1e-10,
        );
    }

    #[test]
    fn the_roots_of_a_real_polynomial_are_conjugate_symmetric() {
        let c = from_roots(&[
            Complex64::new(-1.0, 2.0),
            Complex64::new(-1.0, -2.0),
            Complex64::new(3e3, 1e-2),
            Complex64::new(3e3, -1e-2),
            re(-7.0),
        ]);
        let z = roots(&c);
        for r in &z {
            assert!(
                z.iter().any(|q| *q == r.conj()),
                "{r} has no exact conjugate among {z:?}"
            );
        }
        assert_eq!(z.iter().filter(|r| r.im == 0.0).count(), 1, "{z:?}");
    }

    #[test]
    fn a_pade_denominator_of_order_ten_has_its_closed_form_scale() {
        // P_K(sτ) has its roots at x_k/τ, x_k the roots of P_K: the
        // polynomial in s and the one in x = sτ agree root by root.
        let k = 10;
        let mut c = vec![1.0f64; k + 1];
        for j in 0..k {
            c[j + 1] = c[j] * (k - j) as f64 / (((2 * k - j) * (j + 1)) as f64);
        }
        let in_x = roots(&c);
        for tau in [1e-3f64, 200.0, 1e6] {
            let in_s: Vec<f64> = c
                .iter()
                .enumerate()
                .map(|(j, cj)| cj * tau.powi(j as i32))
                .collect();
            let z = roots(&in_s);
            for (x, s) in in_x.iter().zip(&z) {
                assert!(
                    (s * tau - x).norm() < 1e-9 * x.norm(),
                    "τ = {tau}: {s} vs {x}"
                );
            }
            assert_eq!(stability(&in_s), Stability::Stable, "τ = {tau}");
        }
    }

    #[test]
    fn stability_allows_for_rounding_and_not_more() {
        // (s + 1)(s + 2)(s + 3) and (s − 1)(s + 2)(s + 3).
        assert_eq!(stability(&[6.0, 11.0, 6.0, 1.0]), Stability::Stable);
        let Stability::Unstable(r) = stability(&[-6.0, 1.0, 4.0, 1.0]) else {
            panic!()
        };
        assert!((r - 1.0).norm() < 1e-14, "{r}");
        // s² + 1: on the axis.
        assert_eq!(stability(&[1.0, 0.0, 1.0]), Stability::Marginal);
        // s (s + 1)(s + 2): a neutral root exactly at 0; s² (s + 1): growth.
        assert_eq!(stability(&[0.0, 2.0, 3.0, 1.0]), Stability::Marginal);
        assert_eq!(
            stability(&[0.0, 0.0, 1.0, 1.0]),
            Stability::Unstable(re(0.0))
        );
        // A root at 1e-9 with the others O(1) is resolved: unstable.
        assert!(matches!(
            stability(&from_roots(&[re(1e-9), re(-1.0), re(-2.0)])),
            Stability::Unstable(_)
        ));
        // Not a number: no verdict.
        assert_eq!(stability(&[0.0]), Stability::Undetermined);
    }

    #[test]
    fn the_sensitivity_bound_is_the_first_order_root_shift() {
        // (s − 2)(s + 5): moving a_0 by δ·|a_0| moves the root 2 by
        // δ|a_0|/|p′(2)| = δ·10/7; the bound adds the other coefficients.
        let a = [-10.0, 3.0, 1.0];
        let bound = sensitivity(&a, re(2.0));
        assert!(
            (bound - (10.0 + 3.0 * 2.0 + 4.0) / 7.0).abs() < 1e-14,
            "{bound}"
        );
        let delta = 1e-9;
        let shifted = roots(&[-10.0 * (1.0 + delta), 3.0, 1.0]);
        let moved = shifted
            .iter()
            .map(|z| (z - 2.0).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            moved <= delta * bound * (1.0 + 1e-3),
            "{moved} vs {}",
            delta * bound
        );
    }
}
