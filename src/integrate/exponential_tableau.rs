//! Exponential Runge–Kutta tableaux, as data.
//!
//! For `y' = L y + N(τ, y)` an explicit exponential Runge–Kutta method is
//!
//! ```text
//! Y_i = e^{c_i h L} y0 + h Σ_{j<i} a_ij(hL) N(τ0 + c_j h, Y_j),
//! y1  = e^{h L} y0     + h Σ_i    b_i(hL)  N(τ0 + c_i h, Y_i)
//! ```
//!
//! (Hochbruck & Ostermann, Acta Numerica 19 (2010), §2.3). Every coefficient
//! of the methods here is a linear combination of six matrix functions, the
//! [`BASIS`]: `φ_1, φ_2, φ_3` at `hL/2` and at `hL`. A coefficient is stored as
//! its six weights.

/// Number of basis functions: `[φ1(hL/2), φ2(hL/2), φ3(hL/2), φ1(hL), φ2(hL), φ3(hL)]`.
pub const BASIS: usize = 6;

/// Weights of one coefficient on the [`BASIS`].
pub type Combination = [f64; BASIS];

/// Largest number of stages of a tableau.
pub const MAX_STAGES: usize = 5;

const O: Combination = [0.0; BASIS];

/// An explicit exponential Runge–Kutta method with an embedded error estimate
/// and a continuous extension.
#[derive(Debug)]
pub struct ExponentialTableau {
    /// Name for reports.
    pub name: &'static str,
    /// Number of stages `s ≤ MAX_STAGES`.
    pub stages: usize,
    /// Nodes `c_i`, each 0, 1/2 or 1 (the basis holds no other arguments).
    pub nodes: [f64; MAX_STAGES],
    /// Stage coefficients `a_ij(hL)`, `j < i`.
    pub a: [[Combination; MAX_STAGES]; MAX_STAGES],
    /// Weights `b_i(hL)` of the solution.
    pub b: [Combination; MAX_STAGES],
    /// Weights `b̂_i(hL)` of the embedded solution (kept as the published
    /// pair; the engine estimates against an end-point quadrature instead,
    /// see [`super::exponential`]).
    pub b_hat: [Combination; MAX_STAGES],
    /// Continuous extension: `y(τ0 + θh) = y0 + θh [φ1(θhL) f(y0) + Σ_i b_i(θ) (N_i − N_1)]`
    /// with `b_i(θ) = Σ_{j=1}^{3} dense[i][j−1] θ^{j−1} φ_j(θhL)`.
    pub dense: [[f64; 3]; MAX_STAGES],
    /// Stiff order of the solution.
    pub order: u32,
    /// Stiff order of the embedded solution (sets the step-size controller).
    pub embedded_order: u32,
}

/// Hochbruck & Ostermann's five-stage method of **stiff order 4**,
/// SIAM J. Numer. Anal. 43 (2005) 1069, Eq. (5.19):
///
/// ```text
/// c = (0, 1/2, 1/2, 1, 1/2)
/// a21 = ½φ1,2                 a31 = ½φ1,2 − φ2,2     a32 = φ2,2
/// a41 = φ1 − 2φ2              a42 = a43 = φ2
/// a52 = a53 = ½φ2,2 − φ3 + ¼φ2 − ½φ3,2     a54 = ¼φ2,2 − a52     a51 = ½φ1,2 − 2a52 − a54
/// b1 = φ1 − 3φ2 + 4φ3         b4 = −φ2 + 4φ3         b5 = 4φ2 − 8φ3
/// ```
///
/// (`φ_j = φ_j(hL)`, `φ_j,2 = φ_j(hL/2)`). Its order holds however stiff `L` is
/// (no order reduction), given a smooth `N` along the solution.
///
/// **Embedded solution** (derived here): the stiff order-3 conditions
/// `Σb̂ = φ1, Σb̂c = φ2, Σb̂c²/2 = φ3, Σ b̂_i J ψ_{2,i} = 0` with
/// `ψ_{2,2} = −ψ_{2,3} = ¼φ2,2`, `ψ_{2,4} = ψ_{2,5} = 0` leave the weight
/// `4φ2 − 8φ3` of the `c = ½` stages free to split as `b̂2 = b̂3`; the main
/// method puts it all on stage 5, the embedded one on stages 2 and 3 equally.
/// Measured on the hybrid pendulum (one step from the attractor, h = 0.025…0.2)
/// the estimate is 0.4–0.7 of the true local error of the velocities, under
/// 1 % of that of the angles (which is smaller), and it does not see the
/// error of the interface's internal state θp'' (local error O(h²), of size
/// 2·10⁻⁴ h², from the quasi-static response of the stiff mode): the step is
/// set by the pendulum's velocities. (Using `N(τ0 + h, y1)` in place of stage 4
/// as the embedding, tried too, underestimates the velocities 100-fold.)
///
/// **Continuous extension** (stiff order 3): the weights of stages 4 and 5 with
/// `φ_j(θhL) θ^{j−1}` in place of `φ_j(hL)`, exact quadrature of the quadratic
/// through the nonlinearity at `c = 0, ½, 1`.
pub const HOCHBRUCK_OSTERMANN_4: ExponentialTableau = {
    let a52: Combination = [0.0, 0.5, -0.5, 0.0, 0.25, -1.0];
    let a54: Combination = [0.0, -0.25, 0.5, 0.0, -0.25, 1.0];
    let a51: Combination = [0.5, -0.75, 0.5, 0.0, -0.25, 1.0];
    ExponentialTableau {
        name: "Hochbruck–Ostermann 4(3)",
        stages: 5,
        nodes: [0.0, 0.5, 0.5, 1.0, 0.5],
        a: [
            [O, O, O, O, O],
            [[0.5, 0.0, 0.0, 0.0, 0.0, 0.0], O, O, O, O],
            [
                [0.5, -1.0, 0.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                O,
                O,
                O,
            ],
            [
                [0.0, 0.0, 0.0, 1.0, -2.0, 0.0],
                [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                O,
                O,
            ],
            [a51, a52, a52, a54, O],
        ],
        b: [
            [0.0, 0.0, 0.0, 1.0, -3.0, 4.0],
            O,
            O,
            [0.0, 0.0, 0.0, 0.0, -1.0, 4.0],
            [0.0, 0.0, 0.0, 0.0, 4.0, -8.0],
        ],
        b_hat: [
            [0.0, 0.0, 0.0, 1.0, -3.0, 4.0],
            [0.0, 0.0, 0.0, 0.0, 2.0, -4.0],
            [0.0, 0.0, 0.0, 0.0, 2.0, -4.0],
            [0.0, 0.0, 0.0, 0.0, -1.0, 4.0],
            O,
        ],
        dense: [
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            [0.0, -1.0, 4.0],
            [0.0, 4.0, -8.0],
        ],
        order: 4,
        embedded_order: 3,
    }
};

/// `Σ_j w_j` of a row of combinations.
pub fn sum(row: &[Combination]) -> Combination {
    let mut s = O;
    for c in row {
        for (x, v) in s.iter_mut().zip(c) {
            *x += v;
        }
    }
    s
}

/// `c φ1(c hL)` as a combination: the row sum every consistent row must have.
pub fn node_phi1(c: f64) -> Combination {
    let mut v = O;
    if c == 0.5 {
        v[0] = 0.5;
    } else if c == 1.0 {
        v[3] = 1.0;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::phi::{phi_functions, PhiSet, PhiWorkspace};

    const T: &ExponentialTableau = &HOCHBRUCK_OSTERMANN_4;

    /// Scalar basis values at `z = hλ`.
    fn basis(z: f64) -> [f64; BASIS] {
        let (mut full, mut half) = (PhiSet::zeros(1), PhiSet::zeros(1));
        phi_functions(&[z], 1.0, &mut full, &mut half, &mut PhiWorkspace::new(1));
        [
            half.phi[1][0],
            half.phi[2][0],
            half.phi[3][0],
            full.phi[1][0],
            full.phi[2][0],
            full.phi[3][0],
        ]
    }

    fn eval(c: &Combination, z: f64) -> f64 {
        c.iter().zip(basis(z)).map(|(w, v)| w * v).sum()
    }

    /// Scalar φ_j(z) for j = 1..3 from the basis.
    fn phi(j: usize, z: f64) -> f64 {
        basis(z)[3 + j - 1]
    }

    #[test]
    fn rows_sum_to_c_phi1_of_c() {
        for i in 0..T.stages {
            assert_eq!(sum(&T.a[i][..i]), node_phi1(T.nodes[i]), "row {i}");
        }
        assert_eq!(sum(&T.b), node_phi1(1.0));
        assert_eq!(sum(&T.b_hat), node_phi1(1.0));
    }

    /// ψ_{2,i}(z) = c_i² φ2(c_i z) − Σ_k a_ik(z) c_k (Hochbruck–Ostermann 2005, Eq. 4.6).
    fn psi2(i: usize, z: f64) -> f64 {
        let c = T.nodes[i];
        let phi2c = if c == 0.0 { 0.5 } else { phi(2, c * z) };
        c * c * phi2c
            - (0..i)
                .map(|k| eval(&T.a[i][k], z) * T.nodes[k])
                .sum::<f64>()
    }

    #[test]
    fn stiff_order_conditions_hold_for_any_stiffness() {
        // Conditions 1–4 of Hochbruck–Ostermann's Table 5.1, for b and b̂, at
        // z from the non-stiff to the very stiff; the ψ condition with b and ψ at
        // independent arguments (L need not commute with the nonlinearity's Jacobian).
        for z in [-2365.0, -100.0, -3.0, -0.2, 0.0, 0.3] {
            for weights in [&T.b, &T.b_hat] {
                let w = |i: usize| eval(&weights[i], z);
                let c = T.nodes;
                let s1: f64 = (0..T.stages).map(w).sum();
                let s2: f64 = (0..T.stages).map(|i| w(i) * c[i]).sum();
                let s3: f64 = (0..T.stages).map(|i| w(i) * c[i] * c[i] / 2.0).sum();
                let tol = 1e-13 * (1.0 + phi(1, z).abs());
                assert!((s1 - phi(1, z)).abs() < tol, "z {z}: Σb = {s1}");
                assert!((s2 - phi(2, z)).abs() < tol, "z {z}: Σbc = {s2}");
                assert!((s3 - phi(3, z)).abs() < tol, "z {z}: Σbc²/2 = {s3}");
                for z2 in [-2365.0, -1.0, 0.0] {
                    let s4: f64 = (0..T.stages)
                        .map(|i| eval(&weights[i], z) * psi2(i, z2))
                        .sum();
                    assert!(s4.abs() < 1e-13, "z {z}, {z2}: Σ b ψ2 = {s4}");
                }
            }
        }
    }

    #[test]
    fn classical_fourth_order_conditions_hold_at_z_zero() {
        // The weakened conditions 5–9 (b_i(0)): the classical order-4 tree conditions
        // of the underlying Runge–Kutta method with a_ij(0), b_i(0).
        let a = |i: usize, j: usize| eval(&T.a[i][j], 0.0);
        let b = |i: usize| eval(&T.b[i], 0.0);
        let c = T.nodes;
        let s = T.stages;
        let sum_b = |f: &dyn Fn(usize) -> f64| (0..s).map(|i| b(i) * f(i)).sum::<f64>();
        let ac = |i: usize| (0..i).map(|j| a(i, j) * c[j]).sum::<f64>();
        let acc = |i: usize| (0..i).map(|j| a(i, j) * c[j] * c[j]).sum::<f64>();
        let aac = |i: usize| (0..i).map(|j| a(i, j) * ac(j)).sum::<f64>();
        let checks = [
            (sum_b(&|_| 1.0), 1.0),
            (sum_b(&|i| c[i]), 0.5),
            (sum_b(&|i| c[i] * c[i]), 1.0 / 3.0),
            (sum_b(&ac), 1.0 / 6.0),
            (sum_b(&|i| c[i].powi(3)), 0.25),
            (sum_b(&|i| c[i] * ac(i)), 1.0 / 8.0),
            (sum_b(&acc), 1.0 / 12.0),
            (sum_b(&aac), 1.0 / 24.0),
        ];
        for (k, (got, want)) in checks.iter().enumerate() {
            assert!((got - want).abs() < 1e-14, "tree {k}: {got} vs {want}");
        }
    }

    #[test]
    fn dense_output_ends_at_the_solution() {
        // b_i(1) = b_i for the stages the continuous extension uses.
        for i in 1..T.stages {
            let d = T.dense[i];
            let mut as_combination = [0.0; BASIS];
            as_combination[3..].copy_from_slice(&d);
            assert_eq!(as_combination, T.b[i], "stage {i}");
        }
    }
}
