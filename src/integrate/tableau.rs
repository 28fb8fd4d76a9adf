//! Explicit embedded Runge–Kutta methods as data.
//!
//! A method is its Butcher tableau
//!
//! ```text
//!   c | A
//!   --+----
//!     | bᵀ      (propagating solution, order p)
//!     | b̂ᵀ      (embedded solution, order p̂; stored as e = b − b̂)
//! ```
//!
//! plus the coefficients of a continuous extension (dense output). One
//! generic engine ([`super::explicit_rk`]) steps any tableau of this form.
//! Reference: Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.1 (order
//! conditions), §II.4 (embedded pairs), §II.5 (Dormand–Prince), §II.6 (dense output).

/// Largest number of stages supported by the engine (stack buffers for the
/// dense-output weights are sized by it).
pub const MAX_STAGES: usize = 16;

/// An explicit embedded Runge–Kutta tableau with a continuous extension.
#[derive(Debug, Clone, Copy)]
pub struct ExplicitTableau {
    /// Name of the method, for reports.
    pub name: &'static str,
    /// Nodes `c_i` (length `s`).
    pub c: &'static [f64],
    /// Strictly lower-triangular `A`, by rows: row `i` holds `a_{i,0..i}` (so row 0 is empty).
    pub a: &'static [&'static [f64]],
    /// Weights `b_i` of the propagated solution.
    pub b: &'static [f64],
    /// Error weights `e_i = b_i − b̂_i`; the local error estimate is `h Σ e_i k_i`.
    pub e: &'static [f64],
    /// Dense output: row `i` holds `p_{i,1..q}` with
    /// `b_i(θ) = Σ_j p_{i,j} θ^j`, so that `u(t₀ + θh) = y₀ + h Σ_i b_i(θ) k_i`.
    pub dense: &'static [&'static [f64]],
    /// Order `p` of the propagated solution.
    pub order: u32,
    /// Order `p̂` of the embedded solution (the error estimate is `O(h^{p̂+1})`).
    pub error_order: u32,
    /// Order of the continuous extension (local error `O(h^{order+1})` for all θ).
    pub dense_order: u32,
    /// First Same As Last: the last row of `A` equals `b` and `c_s = 1`, so the
    /// last stage of an accepted step is the first stage of the next one.
    pub fsal: bool,
    /// Radius of a disk about the origin that contains the stability region
    /// `{z : |R(z)| ≤ 1}`: no step with `h ρ(J) > stability_radius` is stable.
    pub stability_radius: f64,
}

impl ExplicitTableau {
    /// Number of stages `s`.
    pub fn stages(&self) -> usize {
        self.c.len()
    }

    /// Dense-output weights `b_i(θ)` for `θ ∈ [0, 1]` into `w[..s]`
    /// (Horner in θ; `b_i(0) = 0`, `b_i(1) = b_i`).
    #[inline]
    pub fn dense_weights(&self, theta: f64, w: &mut [f64]) {
        for (wi, row) in w.iter_mut().zip(self.dense) {
            let mut acc = 0.0;
            for p in row.iter().rev() {
                acc = acc * theta + p;
            }
            *wi = acc * theta;
        }
    }
}

/// Dormand–Prince 5(4) (Dormand & Prince 1980, "A family of embedded
/// Runge–Kutta formulae", J. Comput. Appl. Math. 6), the method of the paper
/// and of MATLAB's `ode45`; Hairer I Table II.5.2. Seven stages, FSAL, with
/// the 4th-order continuous extension of Hairer's DOPRI5 / Shampine
/// (Hairer I §II.6, Eq. (6.12)–(6.13)), written in the monomial basis of θ.
pub const DORMAND_PRINCE_54: ExplicitTableau = ExplicitTableau {
    name: "Dormand-Prince 5(4)",
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
    b: &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    // b − b̂ with b̂ = (5179/57600, 0, 7571/16695, 393/640, −92097/339200, 187/2100, 1/40).
    e: &[
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ],
    dense: &[
        &[
            1.0,
            -8048581381.0 / 2820520608.0,
            8663915743.0 / 2820520608.0,
            -12715105075.0 / 11282082432.0,
        ],
        &[0.0, 0.0, 0.0, 0.0],
        &[
            0.0,
            131558114200.0 / 32700410799.0,
            -68118460800.0 / 10900136933.0,
            87487479700.0 / 32700410799.0,
        ],
        &[
            0.0,
            -1754552775.0 / 470086768.0,
            14199869525.0 / 1410260304.0,
            -10690763975.0 / 1880347072.0,
        ],
        &[
            0.0,
            127303824393.0 / 49829197408.0,
            -318862633887.0 / 49829197408.0,
            701980252875.0 / 199316789632.0,
        ],
        &[
            0.0,
            -282668133.0 / 205662961.0,
            2019193451.0 / 616988883.0,
            -1453857185.0 / 822651844.0,
        ],
        &[
            0.0,
            40617522.0 / 29380423.0,
            -110615467.0 / 29380423.0,
            69997945.0 / 29380423.0,
        ],
    ],
    order: 5,
    error_order: 4,
    dense_order: 4,
    fsal: true,
    // The region reaches |z| ≈ 3.98 (not on the real axis, where it ends at
    // −3.31); test `stability_region_lies_inside_the_stated_radius`.
    stability_radius: 4.0,
};

#[cfg(test)]
mod tests {
    use super::*;

    const T: ExplicitTableau = DORMAND_PRINCE_54;

    /// `|R(z)|`, `R(z) = 1 + z bᵀ (I − zA)⁻¹ 1`, by the stage recursion
    /// `g_i = z (1 + Σ_j a_ij g_j)`, `R = 1 + Σ b_i g_i` (Hairer II §IV.2).
    fn stability_function_modulus(t: &ExplicitTableau, z: num_complex::Complex64) -> f64 {
        let mut g: Vec<num_complex::Complex64> = Vec::new();
        for row in t.a {
            let sum: num_complex::Complex64 = row.iter().zip(&g).map(|(a, gj)| *a * gj).sum();
            g.push(z * (1.0 + sum));
        }
        (1.0 + t
            .b
            .iter()
            .zip(&g)
            .map(|(b, gi)| *b * gi)
            .sum::<num_complex::Complex64>())
        .norm()
    }

    #[test]
    fn stability_region_lies_inside_the_stated_radius() {
        let mut largest_stable = 0.0_f64;
        for k in 0..=720 {
            let direction =
                num_complex::Complex64::from_polar(1.0, std::f64::consts::PI * k as f64 / 720.0);
            for i in 0..=5000 {
                let r = 0.01 * i as f64;
                if stability_function_modulus(&T, r * direction) <= 1.0 {
                    largest_stable = largest_stable.max(r);
                }
            }
        }
        // Tight: the region reaches within 1 % of the radius (3.98), and no
        // point of |z| ∈ [4, 50] on 721 rays is stable.
        assert!(largest_stable < T.stability_radius, "{largest_stable}");
        assert!(
            largest_stable > 0.99 * T.stability_radius,
            "{largest_stable}"
        );
        // On the negative real axis, the classical −3.3 (Hairer II Fig. IV.2.1).
        assert!(stability_function_modulus(&T, (-3.30).into()) < 1.0);
        assert!(stability_function_modulus(&T, (-3.32).into()) > 1.0);
    }

    fn dot(u: &[f64], v: &[f64]) -> f64 {
        u.iter().zip(v).map(|(a, b)| a * b).sum()
    }

    /// `(A v)_i = Σ_j a_ij v_j`.
    fn a_times(v: &[f64]) -> Vec<f64> {
        T.a.iter().map(|row| dot(row, v)).collect()
    }

    fn hadamard(u: &[f64], v: &[f64]) -> Vec<f64> {
        u.iter().zip(v).map(|(a, b)| a * b).collect()
    }

    fn b_hat() -> Vec<f64> {
        T.b.iter().zip(T.e).map(|(b, e)| b - e).collect()
    }

    /// `(Φ(t), 1/γ(t))` for every rooted tree `t` with at most 5 vertices
    /// (Hairer I Table II.2.2): the method has order `p` for weights `w`
    /// when `w · Φ(t) = 1/γ(t)` for all trees of order ≤ p.
    fn trees(max_order: usize) -> Vec<(Vec<f64>, f64)> {
        let c = T.c.to_vec();
        let c2 = hadamard(&c, &c);
        let c3 = hadamard(&c2, &c);
        let ones = vec![1.0; c.len()];
        let ac = a_times(&c);
        let ac2 = a_times(&c2);
        let aac = a_times(&ac);
        let mut t = vec![(ones, 1.0), (c.clone(), 0.5)];
        if max_order >= 3 {
            t.push((c2.clone(), 1.0 / 3.0));
            t.push((ac.clone(), 1.0 / 6.0));
        }
        if max_order >= 4 {
            t.push((c3.clone(), 0.25));
            t.push((hadamard(&c, &ac), 1.0 / 8.0));
            t.push((ac2.clone(), 1.0 / 12.0));
            t.push((aac.clone(), 1.0 / 24.0));
        }
        if max_order >= 5 {
            t.push((hadamard(&c3, &c), 0.2));
            t.push((hadamard(&c2, &ac), 0.1));
            t.push((hadamard(&c, &ac2), 1.0 / 15.0));
            t.push((hadamard(&c, &aac), 1.0 / 30.0));
            t.push((hadamard(&ac, &ac), 1.0 / 20.0));
            t.push((a_times(&c3), 1.0 / 20.0));
            t.push((a_times(&hadamard(&c, &ac)), 1.0 / 40.0));
            t.push((a_times(&ac2), 1.0 / 60.0));
            t.push((a_times(&aac), 1.0 / 120.0));
        }
        t
    }

    #[test]
    fn shapes_are_consistent() {
        let s = T.stages();
        assert!(s <= MAX_STAGES);
        assert_eq!(T.a.len(), s);
        assert_eq!(T.b.len(), s);
        assert_eq!(T.e.len(), s);
        assert_eq!(T.dense.len(), s);
        for (i, row) in T.a.iter().enumerate() {
            assert_eq!(
                row.len(),
                i,
                "row {i} of A must be strictly lower triangular"
            );
        }
    }

    #[test]
    fn row_sums_of_a_equal_c() {
        for (i, row) in T.a.iter().enumerate() {
            let sum: f64 = row.iter().sum();
            assert!(
                (sum - T.c[i]).abs() <= 1e-15,
                "row {i}: {sum} vs {}",
                T.c[i]
            );
        }
    }

    #[test]
    fn weights_sum_to_one() {
        assert!((T.b.iter().sum::<f64>() - 1.0).abs() <= 1e-15);
        assert!((b_hat().iter().sum::<f64>() - 1.0).abs() <= 1e-15);
        assert!(T.e.iter().sum::<f64>().abs() <= 1e-15);
    }

    #[test]
    fn order_conditions_b_order_5() {
        let all = trees(5);
        assert_eq!(all.len(), 17);
        for (k, (phi, inv_gamma)) in all.iter().enumerate() {
            let r = dot(T.b, phi) - inv_gamma;
            assert!(r.abs() <= 1e-15, "tree {k}: residual {r:e}");
        }
    }

    #[test]
    fn order_conditions_b_hat_order_4_but_not_5() {
        let bh = b_hat();
        for (k, (phi, inv_gamma)) in trees(4).iter().enumerate() {
            let r = dot(&bh, phi) - inv_gamma;
            assert!(r.abs() <= 1e-15, "tree {k}: residual {r:e}");
        }
        // The embedded solution is genuinely of order 4: some order-5 condition fails.
        let worst = trees(5)[8..]
            .iter()
            .map(|(phi, g)| (dot(&bh, phi) - g).abs())
            .fold(0.0, f64::max);
        assert!(worst > 1e-6);
    }

    #[test]
    fn fsal_last_row_equals_b() {
        let fsal = T.fsal;
        assert!(fsal);
        assert_eq!(T.c[T.stages() - 1], 1.0);
        let last = T.a[T.stages() - 1];
        for (j, &aj) in last.iter().enumerate() {
            assert_eq!(aj, T.b[j]);
        }
        assert_eq!(T.b[T.stages() - 1], 0.0);
    }

    #[test]
    fn dense_output_at_theta_one_reproduces_b() {
        let mut w = [0.0; MAX_STAGES];
        T.dense_weights(1.0, &mut w);
        for (i, (wi, bi)) in w.iter().zip(T.b).enumerate() {
            assert!((wi - bi).abs() <= 1e-15, "stage {i}: {wi} vs {bi}");
        }
        T.dense_weights(0.0, &mut w);
        assert!(w[..T.stages()].iter().all(|&x| x == 0.0));
    }

    /// The continuous extension satisfies the order conditions up to order 4
    /// for every θ: `b(θ) · Φ(t) = θ^{ρ(t)} / γ(t)` (Hairer I §II.6, Eq. (6.6)).
    #[test]
    fn dense_output_order_conditions_order_4() {
        let orders = [1, 2, 3, 3, 4, 4, 4, 4];
        let all = trees(4);
        let mut w = [0.0; MAX_STAGES];
        for &theta in &[0.1, 0.25, 0.5, 0.7, 0.9, 1.0] {
            T.dense_weights(theta, &mut w);
            for (k, ((phi, inv_gamma), &rho)) in all.iter().zip(&orders).enumerate() {
                let r = dot(&w[..T.stages()], phi) - inv_gamma * f64::powi(theta, rho);
                assert!(r.abs() <= 1e-15, "θ = {theta}, tree {k}: residual {r:e}");
            }
        }
    }
}
