//! The φ-functions of a matrix, which exponential integrators are built from:
//!
//! ```text
//! φ_0(A) = e^A,    φ_k(A) = Σ_{i ≥ 0} A^i / (i + k)!,    φ_k(z) = (φ_{k−1}(z) − 1/(k−1)!) / z
//! ```
//!
//! (Hochbruck & Ostermann, *Exponential integrators*, Acta Numerica 19 (2010) 209, §2.1).
//!
//! Computed by **scaling and modified squaring** (Skaflestad & Wright, Appl. Numer.
//! Math. 59 (2009) 783): with `B = A / 2^s` and `‖B‖∞ ≤ 1/2`, a Taylor series gives
//! `φ_3(B)` (Horner), the recurrence `φ_{k−1}(B) = B φ_k(B) + I/(k−1)!` the lower
//! ones, and `s` doublings
//!
//! ```text
//! φ_0(2z) = φ_0(z)²,    φ_k(2z) = 2^{−k} [ φ_0(z) φ_k(z) + Σ_{j=1}^{k} φ_j(z) / (k − j)! ]
//! ```
//!
//! return to `A`. The level before the last doubling is `φ_k(A/2)`, which the
//! half-step stages of an exponential Runge–Kutta method need, so it is kept.
//!
//! Written here rather than taken from a crate because the integrator needs all
//! four functions at `A` and `A/2` at once, for small dense matrices, without
//! allocating; the general-purpose `expm` implementations give `e^A` only.
//! For a stiff `A` with eigenvalues far in the left half plane the doublings are
//! benign: `φ_k` of the fast modes shrinks like `1/|z|`, with no cancellation.

use crate::linalg::mat_mul;

/// Number of φ-functions a [`PhiSet`] holds: `φ_0 … φ_4`.
pub const PHI_COUNT: usize = 5;

/// Degree of the Taylor polynomial for the highest `φ_p(B)`, `p ≤ 4`,
/// `‖B‖∞ ≤ 1/2`: the remainder is below `2^{−13}/(13 + p)! ≈ 6·10⁻¹⁸` (p = 3),
/// under the unit roundoff relative to `φ_p ≈ 1/p!`.
const TAYLOR_DEGREE: usize = 12;

/// Largest `‖B‖∞` the Taylor series is used for.
const SCALED_NORM: f64 = 0.5;

/// `φ_0 … φ_4` of one matrix, each `n × n` row-major (those above the
/// requested highest one are left untouched).
#[derive(Debug, Clone, PartialEq)]
pub struct PhiSet {
    /// `phi[k]` holds `φ_k`.
    pub phi: [Vec<f64>; PHI_COUNT],
}

impl PhiSet {
    /// Zero matrices of size `n × n`.
    pub fn zeros(n: usize) -> Self {
        PhiSet {
            phi: std::array::from_fn(|_| vec![0.0; n * n]),
        }
    }
}

/// Scratch matrices of [`phi_functions`], allocated once per stepper.
#[derive(Debug, Clone)]
pub struct PhiWorkspace {
    n: usize,
    b: Vec<f64>,
    t1: Vec<f64>,
    t2: Vec<f64>,
    current: PhiSet,
    next: PhiSet,
}

impl PhiWorkspace {
    /// Workspace for `n × n` matrices.
    pub fn new(n: usize) -> Self {
        PhiWorkspace {
            n,
            b: vec![0.0; n * n],
            t1: vec![0.0; n * n],
            t2: vec![0.0; n * n],
            current: PhiSet::zeros(n),
            next: PhiSet::zeros(n),
        }
    }
}

/// `m += v I`.
#[inline]
fn add_identity(n: usize, m: &mut [f64], v: f64) {
    for i in 0..n {
        m[i * n + i] += v;
    }
}

/// `1/m!`.
fn inverse_factorial(m: usize) -> f64 {
    (1..=m).fold(1.0, |acc, v| acc / v as f64)
}

/// One doubling `φ_k(z) → φ_k(2z)`, `k = 0 … top` (module docs).
fn double(n: usize, top: usize, from: &PhiSet, to: &mut PhiSet) {
    mat_mul(n, &from.phi[0], &from.phi[0], &mut to.phi[0]);
    for k in 1..=top {
        mat_mul(n, &from.phi[0], &from.phi[k], &mut to.phi[k]);
        for j in 1..=k {
            let c = inverse_factorial(k - j);
            for (x, y) in to.phi[k].iter_mut().zip(&from.phi[j]) {
                *x += c * y;
            }
        }
        let w = 0.5f64.powi(k as i32);
        to.phi[k].iter_mut().for_each(|x| *x *= w);
    }
}

/// `φ_k(h A)` into `full` and `φ_k(h A / 2)` into `half`, `k = 0 … 3`.
///
/// `a` is `n × n` row-major; `h` may have either sign. Non-finite input gives
/// non-finite output (the caller checks).
pub fn phi_functions(
    a: &[f64],
    h: f64,
    full: &mut PhiSet,
    half: &mut PhiSet,
    ws: &mut PhiWorkspace,
) {
    phi_functions_to(a, h, 3, full, half, ws);
}

/// [`phi_functions`] for `k = 0 … top`, `top ≤ 4`.
pub fn phi_functions_to(
    a: &[f64],
    h: f64,
    top: usize,
    full: &mut PhiSet,
    half: &mut PhiSet,
    ws: &mut PhiWorkspace,
) {
    let n = ws.n;
    let norm = (0..n)
        .map(|i| a[i * n..(i + 1) * n].iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
        * h.abs();
    // At least one doubling, so that the half-step level exists.
    let s = if norm > SCALED_NORM {
        ((norm / SCALED_NORM).log2().ceil() as i32).max(1)
    } else {
        1
    };
    let scale = h / 2f64.powi(s);
    for (bi, ai) in ws.b.iter_mut().zip(a) {
        *bi = scale * ai;
    }

    debug_assert!(top < PHI_COUNT);
    // Horner for φ_top(B) = Σ_{i=0}^{d} B^i/(i+top)!, from the highest term down.
    ws.t1.iter_mut().for_each(|x| *x = 0.0);
    add_identity(n, &mut ws.t1, inverse_factorial(TAYLOR_DEGREE + top));
    for i in (0..TAYLOR_DEGREE).rev() {
        mat_mul(n, &ws.b, &ws.t1, &mut ws.t2);
        std::mem::swap(&mut ws.t1, &mut ws.t2);
        add_identity(n, &mut ws.t1, inverse_factorial(i + top));
    }
    let current = &mut ws.current;
    current.phi[top].copy_from_slice(&ws.t1);
    // φ_{k}(B) = B φ_{k+1}(B) + I/k!.
    for k in (0..top).rev() {
        let (lower, upper) = current.phi.split_at_mut(k + 1);
        mat_mul(n, &ws.b, &upper[0], &mut lower[k]);
        add_identity(n, &mut lower[k], inverse_factorial(k));
    }

    for _ in 0..s - 1 {
        double(n, top, &ws.current, &mut ws.next);
        std::mem::swap(&mut ws.current, &mut ws.next);
    }
    for k in 0..=top {
        half.phi[k].copy_from_slice(&ws.current.phi[k]);
    }
    double(n, top, &ws.current, full);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scalar φ_k(z): closed forms for |z| ≥ 1, a long Taylor sum otherwise.
    fn phi_scalar(k: usize, z: f64) -> f64 {
        if z.abs() >= 1.0 {
            let mut v = z.exp();
            for j in 1..=k {
                v = (v - inverse_factorial(j - 1)) / z;
            }
            v
        } else {
            (0..40)
                .map(|i| z.powi(i as i32) * inverse_factorial(i + k))
                .sum()
        }
    }

    fn compute(a: &[f64], n: usize, h: f64) -> (PhiSet, PhiSet) {
        let (mut full, mut half) = (PhiSet::zeros(n), PhiSet::zeros(n));
        phi_functions_to(a, h, 4, &mut full, &mut half, &mut PhiWorkspace::new(n));
        (full, half)
    }

    #[test]
    fn scalar_phi_functions_match_closed_forms() {
        for z in [-236.5, -30.0, -3.0, -0.7, -1e-3, 0.0, 0.4, 2.5] {
            let (full, half) = compute(&[z], 1, 1.0);
            for k in 0..PHI_COUNT {
                for (got, zz) in [(full.phi[k][0], z), (half.phi[k][0], z / 2.0)] {
                    let want = phi_scalar(k, zz);
                    assert!(
                        (got - want).abs() <= 1e-13 * want.abs().max(1e-300),
                        "φ_{k}({zz}) = {got}, want {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn stiff_diagonalisable_matrix_matches_its_eigen_decomposition() {
        // A = V D V⁻¹ with a unit upper-triangular V (exact inverse), one stiff
        // eigenvalue like the hybrid's interface mode, one unstable one.
        let v = [1.0, 2.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 1.0];
        let v_inv = [1.0, -2.0, -2.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0];
        let d = [-2365.0, -0.3, 0.7];
        let n = 3;
        let with_diag = |f: &dyn Fn(f64) -> f64| -> Vec<f64> {
            let mut tmp = vec![0.0; 9];
            for i in 0..n {
                for j in 0..n {
                    tmp[i * n + j] = v[i * n + j] * f(d[j]);
                }
            }
            let mut out = vec![0.0; 9];
            mat_mul(n, &tmp, &v_inv, &mut out);
            out
        };
        let a = with_diag(&|x| x);
        for h in [1e-4, 0.1, 1.3, -0.05] {
            let (full, half) = compute(&a, n, h);
            for k in 0..PHI_COUNT {
                for (got, hh) in [(&full.phi[k], h), (&half.phi[k], h / 2.0)] {
                    let want = with_diag(&|x| phi_scalar(k, hh * x));
                    let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                    for (g, w) in got.iter().zip(&want) {
                        assert!(
                            (g - w).abs() <= 1e-12 * scale,
                            "h = {hh}, φ_{k}: {g} vs {w}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn recurrence_links_consecutive_functions() {
        // A φ_{k+1}(A) = φ_k(A) − I/k! for a non-normal matrix (Jordan-like block).
        let n = 2;
        let a = [-4.0, 50.0, 0.0, -4.0];
        let (full, _) = compute(&a, n, 0.8);
        let ha: Vec<f64> = a.iter().map(|x| 0.8 * x).collect();
        for k in 0..PHI_COUNT - 1 {
            let mut lhs = vec![0.0; 4];
            mat_mul(n, &ha, &full.phi[k + 1], &mut lhs);
            add_identity(n, &mut lhs, inverse_factorial(k));
            for (l, r) in lhs.iter().zip(&full.phi[k]) {
                assert!((l - r).abs() < 1e-12 * (1.0 + r.abs()), "{l} vs {r}");
            }
        }
    }
}
