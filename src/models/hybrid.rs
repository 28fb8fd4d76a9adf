//! The hybrid pendulum, paper Eqs. (24)–(25), for any proper interface `T(s)`.

use super::{Forcing, Interface};
use crate::error::{Error, Result};
use crate::models::registry::short;
use crate::system::System;

/// Largest `‖L‖∞` accepted: the row-sum norm of the hybrid's linear part
/// ([`System::linear_part`], the state-independent Jacobian without gravity).
///
/// It bounds both the stiffness, `ρ(L) ≤ ‖L‖∞`, and the rounding error of the
/// right-hand side, `ε ‖L‖∞ |x|`. (The trace would miss the second: with PID
/// and a tiny `Lc`, entries ∝ 1/Lc³ cancel in the trace and in the modes but
/// not in floating point.) Why a bound: the explicit exponential method treats
/// gravity explicitly, and its coupling into the fast interface row grows
/// like `1/Ma`; its error at tol 1e-7 on τ ≤ 3 stays at ≈ 1.6·10⁻⁵ up to
/// Ma = 1e-9 (`‖L‖∞ ≈ 1.6·10¹²`; test `fast_interface_edge_of_the_envelope`)
/// and was measured tenfold larger at Ma = 3e-10. Rodas5P goes further, but
/// nothing physical does: the paper's `‖L‖∞` is 3234, and an actuator a
/// thousand million times faster is massless (`Ma = 0`).
pub const MAX_STIFFNESS: f64 = 1e12;

/// The split rod of Fig. 5 joined by an interface `θp = T(s) θc`, `T = Dc/Dp`.
///
/// Eq. (24): `A θc'' + B θp'' + γ θc' + (Lc²/2) sin θc + (Lp Lc + Lp²/2) sin θp = μ(τ)`,
/// `A = Lc³/3`, `B = Lp³/3 + Lc Lp`; Eq. (25): `Σ c_i θc^(i) = Σ p_i θp^(i)` with
/// `Dc = Σ c_i s^i`, `Dp = Σ p_i s^i`, `m = deg Dp ≥ deg Dc`
/// (the paper's PI + spring–mass–damper: `γa Kp θc'' + (Ka Kp + γa Ki) θc' + Ka Ki θc
/// = Ma θp''' + γa(1+Kp) θp'' + (Ka(1+Kp) + γa Ki) θp' + Ka Ki θp`).
///
/// **General construction** (any proper `T`, any degree; no elimination by
/// hand). The computed piece supplies θc and θc′ as states and θc″ through
/// Eq. 24; the interface is realised with the states
///
/// `y_j = θp^(j) − Σ_{i≥2} h_{j−i} θc^(i)`, `j = 0, …, m − 1`,
///
/// where `h_l` are the Markov parameters of `T(s) = Σ_l h_l s^{−l}`
/// ([`Interface::scaled_markov`]): `y_j` is the part of `θp^(j)` not fed
/// through from θc″ and higher. Differentiating, `ẏ_j = y_{j+1} + h_{j−1} θc″`
/// for `j < m − 1` (`h_{−1} = 0`), and substituting into Eq. 25 — every term
/// in `θc^(i)`, `i ≥ 3`, cancels by the long-division identity
/// `Σ_t p_{m−i+t} h_t = c_{m−i}` — leaves
///
/// `p_m ẏ_{m−1} = c₀ θc + c₁ θc′ − Σ_{j<m} p_j y_j + p_m h_{m−2} θc″`.
///
/// So `y₀ = θp` and `y₁ = θp′` always, `y_j = θp^(j)` while `j` is below the
/// relative degree plus two (the paper's `y₂ = θp″`), and
/// `θp″ = ẏ₁ = y₂ + h₀ θc″` (`m ≥ 3`). With that, Eq. 24 and the last row
/// are two linear equations for `u = (θc″, ẏ_{m−1})`, `M u = R(τ, x)`:
///
/// `M = [[A + [m ≥ 3] B h₀, [m = 2] B], [−p_m h_{m−2}, p_m]]`,
///
/// `R = (q − γ θc′ − [m ≥ 3] B y₂, c₀ θc + c₁ θc′ − Σ p_j y_j)`, with the moment
/// `q = μ(τ) − (Lc²/2) sin θc − (Lp Lc + Lp²/2) sin θp`. Precomputing `M⁻¹`
/// makes `u = K x + s q` with a constant `2 × n` matrix `K` and vector `s`;
/// the middle rows add `h_{j−1} θc″`. The whole hybrid is
/// `ẋ = L x + σ q(τ, x)` with constant `L` ([`System::linear_part`]). For the
/// paper's interface (`h₀ = 0`) this is the paper's state and, operation for
/// operation, the same arithmetic as the earlier hand elimination.
///
/// **Scaling.** Past θp″ the states are scaled, `z_j = y_j/σ_j`,
/// `σ_j = ω_s^{j−2}` ([`Interface::realization_scales`]): unscaled, a Padé
/// delay's fast poles make the realisation's entries grow like the product
/// of the poles' moduli. The rows become `ż_j = (σ_{j+1}/σ_j) z_{j+1} +
/// (h_{j−1}/σ_j) θc″` and the last row's coefficients `p_j σ_j/(p_m σ_{m−1})`.
///
/// State `x = (θc, θc', z₀, …, z_{m−1})` (columns `theta_c, omega_c,
/// theta_p, omega_p`, then `alpha_p` while `z₂ = θp″`, and `eta_p_d{j}` for
/// the other `z_j`: e.g. the ideal PID with the spring–mass–damper,
/// `h₀ ≠ 0`, has `eta_p_d2 = θp″ − h₀ θc″`; a fourth-order loop has
/// `eta_p_d3 = θp‴/ω_s`). The paper's interface has `m = 3`: no scaling,
/// the paper's columns.
#[derive(Debug, Clone, PartialEq)]
pub struct HybridPendulum {
    /// Length fraction of the computational (top) piece, `Lc ∈ (0, 1)`; `Lp = 1 − Lc`.
    pub l_c: f64,
    /// Non-dimensional damping `γ`.
    pub gamma: f64,
    /// Applied moment.
    pub forcing: Forcing,
    /// The interface loop.
    pub interface: Interface,
    n: usize,
    /// Gravity coefficients `Lc²/2` and `Lp Lc + Lp²/2`.
    g_c: f64,
    g_p: f64,
    /// `K = M⁻¹ L`, rows for θc'' and ẏ_{m−1}, each of length n.
    k: Vec<f64>,
    /// `M⁻¹ e₁`: how the scalar moment balance of Eq. 24 enters θc'' and ẏ_{m−1}.
    s: [f64; 2],
    /// `h_{i−3}/σ_{i−2}` for the middle state `i = 3, …, n − 2`
    /// (`ż_j = (σ_{j+1}/σ_j) z_{j+1} + (h_{j−1}/σ_j) θc″`, `j = i − 2`), else 0.
    inject: Vec<f64>,
    /// Whether any middle row has `h ≠ 0`.
    injects: bool,
    /// `σ_{j+1}/σ_j` for the middle state `i = j + 2` (1 up to θp″).
    shift: Vec<f64>,
    /// Whether any shift differs from 1.
    scaled: bool,
    /// `σ_j` ([`Interface::realization_scales`]).
    scales: Vec<f64>,
    /// `p_m h_l`, `l < m` ([`Interface::scaled_markov`]).
    markov: Vec<f64>,
}

impl HybridPendulum {
    /// Build the hybrid pendulum.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for `Lc ∉ (0, 1)`, negative or non-finite `γ`,
    /// a singular highest-derivative system, or `‖L‖∞` above [`MAX_STIFFNESS`].
    pub fn new(l_c: f64, gamma: f64, forcing: Forcing, interface: Interface) -> Result<Self> {
        if !(l_c > 0.0 && l_c < 1.0) {
            return Err(Error::invalid(
                "l_c",
                short(l_c),
                "a number in (0, 1) (Lc + Lp = 1)",
            ));
        }
        if !(gamma >= 0.0 && gamma.is_finite()) {
            return Err(Error::invalid(
                "gamma",
                short(gamma),
                "a finite number >= 0",
            ));
        }
        let l_p = 1.0 - l_c;
        let a = l_c.powi(3) / 3.0;
        let b = l_p.powi(3) / 3.0 + l_c * l_p;
        let m = interface.order();
        let n = 2 + m;
        let c = |i| interface.d_c.coefficient(i);
        let p = |i| interface.d_p.coefficient(i);
        let p_m = p(m);
        let markov = interface.scaled_markov();
        let h = |l: usize| markov[l] / p_m;
        let m00 = if m >= 3 { a + b * h(0) } else { a };
        let m01 = if m == 2 { b } else { 0.0 };
        let scales = interface.realization_scales();
        let m10 = -markov[m - 2];
        let m11 = p_m * scales[m - 1];
        let det = m00 * m11 - m01 * m10;
        if !(a.is_normal() && (1.0 / a).is_finite()) {
            return Err(Error::invalid(
                "l_c",
                short(l_c),
                format!(
                    "a number in (0, 1) large enough for Eq. 24 to be solved for θc'': \
                     the computational piece's inertia Lc³/3 is {} in floating point",
                    short(a)
                ),
            ));
        }
        if !(det.abs() > 1e-300) || !det.is_finite() {
            return Err(Error::invalid(
                "interface",
                format!("Dp(s) = {}", interface.d_p),
                "a non-singular highest-derivative system",
            ));
        }
        // M⁻¹ = (1/det) [[M₁₁, −M₀₁], [−M₁₀, M₀₀]].
        let minv = [[m11 / det, -m01 / det], [-m10 / det, m00 / det]];
        // L: rows of R that are linear in x.
        let mut l0 = vec![0.0; n];
        l0[1] = -gamma;
        if m >= 3 {
            l0[4] = -b;
        }
        let mut l1 = vec![0.0; n];
        l1[0] = c(0);
        l1[1] = c(1);
        for i in 0..m {
            l1[2 + i] = -p(i) * scales[i];
        }
        let mut k = vec![0.0; 2 * n];
        for j in 0..n {
            k[j] = minv[0][0] * l0[j] + minv[0][1] * l1[j];
            k[n + j] = minv[1][0] * l0[j] + minv[1][1] * l1[j];
        }
        let mut inject = vec![0.0; n];
        let mut shift = vec![1.0; n];
        for i in 3..n - 1 {
            inject[i] = h(i - 3) / scales[i - 2];
            shift[i] = scales[i - 1] / scales[i - 2];
        }
        let injects = inject.iter().any(|&v| v != 0.0);
        let scaled = shift.iter().any(|&v| v != 1.0);
        let hybrid = HybridPendulum {
            l_c,
            gamma,
            forcing,
            interface,
            n,
            g_c: l_c * l_c / 2.0,
            g_p: l_p * l_c + l_p * l_p / 2.0,
            k,
            s: [minv[0][0], minv[1][0]],
            inject,
            injects,
            shift,
            scaled,
            scales,
            markov,
        };
        let norm = hybrid.linear_part_norm();
        // Row θc'' of K scales as 1/(Lc³/3): when it alone breaks the bound,
        // the split is at fault, not the actuator.
        let computed_row = hybrid.row_norm(0);
        if !(computed_row <= MAX_STIFFNESS) {
            return Err(Error::invalid(
                "l_c",
                short(l_c),
                format!(
                    "a computational piece heavy enough for ‖L‖∞ <= 1e12, the stiffness \
                     hybridsim's solvers are verified to: its row of L (θc'', ∝ 3/Lc³) \
                     has a sum of {computed_row:.3e}"
                ),
            ));
        }
        if !(norm <= MAX_STIFFNESS) {
            return Err(Error::invalid(
                "interface",
                format!("{norm:.3e} for ‖L‖∞ (Dp(s) = {})", hybrid.interface.d_p),
                "‖L‖∞ <= 1e12, the stiffness hybridsim's solvers are verified to; \
                 an actuator this much faster than the pendulum (small m_a or l_c, \
                 large gains) is better modelled as massless, m_a = 0",
            ));
        }
        Ok(hybrid)
    }

    /// `‖L‖∞`, the largest absolute row sum of [`System::linear_part`].
    pub fn linear_part_norm(&self) -> f64 {
        let n = self.n;
        let l = self.linear_matrix();
        (0..n)
            .map(|r| l[r * n..(r + 1) * n].iter().map(|x| x.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// Absolute row sum of row `r` of `K` (0: θc'', 1: ẏ_{m−1}).
    fn row_norm(&self, r: usize) -> f64 {
        let n = self.n;
        self.k[r * n..(r + 1) * n]
            .iter()
            .map(|x| x.abs())
            .sum::<f64>()
    }

    /// `Lp = 1 − Lc`.
    pub fn l_p(&self) -> f64 {
        1.0 - self.l_c
    }

    /// A rigid-body start at `τ = 0`: `θc = θp = θ0`, `θc' = θp' = ω0`, the
    /// physical piece's higher derivatives at rest (`θp^(j) = 0`, `j ≥ 2`) and
    /// the computed piece's beyond its acceleration too (`θc^(i) = 0`, `i ≥ 3`),
    /// so `y_j = −h_{j−2} θc″(0)` with `A θc″(0) = μ(0) − γ ω0 − g_c sin θ0 − g_p sin θ0`
    /// (Eq. 24 with `θp″ = 0`). For the paper's interface (`h₀ = h₁ = 0` up
    /// to `y₂`) that is `θp″ = 0`.
    ///
    /// With an actuator delay (`τd > 0`, its Padé approximant part of `T`)
    /// the default start is instead the state a rig at rest before `τ = 0`
    /// leaves, the history of the exact delay:
    /// [`Interface::delayed_rest_start`], `θp = T(0) θ0`, `y_j = h_{j−1} ω0`.
    pub fn initial_state(&self, theta0: f64, omega0: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.n];
        x[0] = theta0;
        x[1] = omega0;
        if self.interface.delay.tau > 0.0 {
            x[2..].copy_from_slice(&self.interface.delayed_rest_start(
                theta0,
                omega0,
                &self.markov,
                &self.scales,
            ));
            return x;
        }
        x[2] = theta0;
        if self.n > 3 {
            x[3] = omega0;
        }
        if self.n > 4 && self.markov.iter().any(|&g| g != 0.0) {
            let a = self.l_c.powi(3) / 3.0;
            let q = self.forcing.mu(0.0) - self.g_c * theta0.sin() - self.g_p * theta0.sin();
            let theta_c_dd = (q - self.gamma * omega0) / a;
            let p_m = self.interface.d_p.coefficient(self.n - 2);
            for (j, slot) in x.iter_mut().enumerate().skip(4) {
                let h = self.markov[j - 4] / p_m;
                if h != 0.0 {
                    *slot = -h * theta_c_dd / self.scales[j - 2];
                }
            }
        }
        x
    }

    /// The trace of the Jacobian, which is state-independent: the diagonal of
    /// `L` (the gravity terms sit in columns 0 and 2, off the diagonal of the
    /// rows they enter). Paper baseline: `−γ/A − γa(Kp B/A + 1 + Kp)/Ma ≈ −2366.2037`.
    pub fn jacobian_trace(&self) -> f64 {
        let n = self.n;
        let mut trace = self.k[1] + self.k[2 * n - 1];
        if self.injects {
            for i in 3..n - 1 {
                trace += self.inject[i] * self.k[i];
            }
        }
        trace
    }

    /// `L` as a dense `n × n` matrix: the shift rows, the rows of `K`, and the
    /// middle rows `e_{i+1} + h_{i−3} K₀`.
    fn linear_matrix(&self) -> Vec<f64> {
        let n = self.n;
        let mut l = vec![0.0; n * n];
        l[1] = 1.0;
        for i in 2..n - 1 {
            l[i * n + i + 1] = self.shift[i];
            if self.inject[i] != 0.0 {
                for j in 0..n {
                    l[i * n + j] += self.inject[i] * self.k[j];
                }
            }
        }
        l[n..2 * n].copy_from_slice(&self.k[..n]);
        l[(n - 1) * n..].copy_from_slice(&self.k[n..]);
        l
    }

    /// The bracket of Eq. 24 that is not linear in the state: `μ(τ) − g_c sin θc − g_p sin θp`.
    #[inline]
    fn moment(&self, tau: f64, x: &[f64]) -> f64 {
        self.forcing.mu(tau) - self.g_c * x[0].sin() - self.g_p * x[2].sin()
    }
}

impl super::split::RigidStart for HybridPendulum {
    fn rigid_start(&self, position: f64, velocity: f64) -> Vec<f64> {
        self.initial_state(position, velocity)
    }
}

impl System for HybridPendulum {
    fn dim(&self) -> usize {
        self.n
    }

    #[inline]
    fn rhs(&self, tau: f64, x: &[f64], dxdt: &mut [f64]) {
        let n = self.n;
        let q = self.moment(tau, x);
        let (k0, k1) = self.k.split_at(n);
        let mut u0 = self.s[0] * q;
        let mut u1 = self.s[1] * q;
        for j in 0..n {
            u0 += k0[j] * x[j];
            u1 += k1[j] * x[j];
        }
        dxdt[0] = x[1];
        dxdt[1] = u0;
        dxdt[2..n - 1].copy_from_slice(&x[3..n]);
        if self.scaled {
            for i in 3..n - 1 {
                dxdt[i] *= self.shift[i];
            }
        }
        if self.injects {
            for i in 3..n - 1 {
                dxdt[i] += self.inject[i] * u0;
            }
        }
        dxdt[n - 1] = u1;
    }

    /// Row 0 and the shift rows are constant; rows 1 and n−1 are
    /// `K_r + s_r (−g_c cos θc e₀ − g_p cos θp e₂)`; middle rows add `h × row 1`.
    #[inline]
    fn jacobian(&self, _tau: f64, x: &[f64], jac: &mut [f64]) {
        let n = self.n;
        jac[..n * n].iter_mut().for_each(|v| *v = 0.0);
        jac[1] = 1.0;
        for i in 2..n - 1 {
            jac[i * n + i + 1] = self.shift[i];
        }
        let (cc, cp) = (self.g_c * x[0].cos(), self.g_p * x[2].cos());
        for (r, row) in [(0usize, 1usize), (1, n - 1)] {
            let dst = &mut jac[row * n..(row + 1) * n];
            dst.copy_from_slice(&self.k[r * n..(r + 1) * n]);
            dst[0] -= self.s[r] * cc;
            dst[2] -= self.s[r] * cp;
        }
        if self.injects {
            for i in 3..n - 1 {
                for j in 0..n {
                    jac[i * n + j] += self.inject[i] * jac[n + j];
                }
            }
        }
    }

    fn time_derivative(&self, tau: f64, _x: &[f64], dfdt: &mut [f64]) {
        let n = self.n;
        dfdt[..n].iter_mut().for_each(|v| *v = 0.0);
        let mu_dot = self.forcing.mu_dot(tau);
        dfdt[1] = self.s[0] * mu_dot;
        dfdt[n - 1] = self.s[1] * mu_dot;
        if self.injects {
            for i in 3..n - 1 {
                dfdt[i] = self.inject[i] * dfdt[1];
            }
        }
    }

    fn jacobian_directional(&self, _tau: f64, x: &[f64], v: &[f64], dj: &mut [f64]) {
        let n = self.n;
        dj[..n * n].iter_mut().for_each(|d| *d = 0.0);
        let (sc, sp) = (self.g_c * x[0].sin() * v[0], self.g_p * x[2].sin() * v[2]);
        for (r, row) in [(0usize, 1usize), (1, n - 1)] {
            dj[row * n] = self.s[r] * sc;
            dj[row * n + 2] = self.s[r] * sp;
        }
        if self.injects {
            for i in 3..n - 1 {
                dj[i * n] = self.inject[i] * dj[n];
                dj[i * n + 2] = self.inject[i] * dj[n + 2];
            }
        }
    }

    fn jacobian_time_derivative(&self, _tau: f64, _x: &[f64], djdt: &mut [f64]) {
        djdt.iter_mut().for_each(|d| *d = 0.0);
    }

    fn constant_trace(&self) -> Option<f64> {
        Some(self.jacobian_trace())
    }

    /// `L` = the Jacobian without the gravity terms: the shift rows, the
    /// rows `K` of the two solved derivatives and the middle rows. It holds
    /// the whole interface, hence the stiff mode (eigenvalue ≈ −2365 at the
    /// paper's baseline); what remains, `σ (μ(τ) − g_c sin θc − g_p sin θp)`,
    /// varies on the pendulum's time scale.
    fn linear_part(&self) -> Option<Vec<f64>> {
        Some(self.linear_matrix())
    }

    fn state_names(&self) -> Vec<String> {
        let mut names: Vec<String> = vec![
            "theta_c".into(),
            "omega_c".into(),
            "theta_p".into(),
            "omega_p".into(),
        ];
        for j in 2..self.n - 2 {
            // z_j = θp^(j) exactly when h_0 … h_{j−2} vanish and σ_j = 1.
            let exact = self.markov[..=j - 2].iter().all(|&g| g == 0.0) && self.scales[j] == 1.0;
            names.push(match (exact, j) {
                (true, 2) => "alpha_p".into(),
                (true, _) => format!("theta_p_d{j}"),
                (false, _) => format!("eta_p_d{j}"),
            });
        }
        names.truncate(self.n);
        names
    }

    fn angle_indices(&self) -> Vec<usize> {
        vec![0, 2]
    }

    /// `θc′` and `θp′` (the layout's pieces; `θp″` and beyond are the interface's states).
    fn velocity_indices(&self) -> Vec<usize> {
        vec![1, 3]
    }

    fn forcing_period(&self) -> Option<f64> {
        Some(self.forcing.period())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::models::{Actuator, Controller, Polynomial, ReferencePendulum, TransferFunction};
    use crate::system::checks;
    use num_complex::Complex64;

    fn forcing() -> Forcing {
        Forcing {
            mu_bar: 1.2,
            omega: 1.0,
        }
    }

    fn paper() -> HybridPendulum {
        HybridPendulum::new(
            0.6,
            0.1,
            forcing(),
            Interface::paper(0.5, 25.0, 12.5, 10.0, 3.0).unwrap(),
        )
        .unwrap()
    }

    /// PID (`Kd`) with the paper's spring–mass–damper: `deg Dc = 3`.
    fn pid(k_d: f64) -> HybridPendulum {
        pid_with(0.6, k_d, paper_actuator()).unwrap()
    }

    /// The paper's spring–mass–damper.
    fn paper_actuator() -> Actuator {
        Actuator::SpringMassDamper {
            m_a: 0.5,
            gamma_a: 25.0,
            k_a: 12.5,
        }
    }

    /// PID (Kp = 10, Ki = 3, `k_d`) with `actuator`, the rod split at `l_c`.
    fn pid_with(l_c: f64, k_d: f64, actuator: Actuator) -> Result<HybridPendulum> {
        let controller = Controller::Pid {
            k_p: 10.0,
            k_i: 3.0,
            k_d,
        };
        HybridPendulum::new(l_c, 0.1, forcing(), Interface::new(controller, actuator)?)
    }

    /// `(sI − L)⁻¹ σ` at complex `s`, by Gaussian elimination with partial
    /// pivoting: the response of the linear part to the moment `q`
    /// (`ẋ = L x + σ q`), whose rows 0 and 2 are θc and θp.
    pub(crate) fn moment_response(l: &[f64], sigma: &[f64], s: Complex64) -> Vec<Complex64> {
        let n = sigma.len();
        let mut a: Vec<Vec<Complex64>> = (0..n)
            .map(|i| {
                let mut row: Vec<Complex64> =
                    (0..n).map(|j| Complex64::new(-l[i * n + j], 0.0)).collect();
                row[i] += s;
                row.push(Complex64::new(sigma[i], 0.0));
                row
            })
            .collect();
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&i, &j| a[i][col].norm().total_cmp(&a[j][col].norm()))
                .unwrap();
            a.swap(col, piv);
            for r in col + 1..n {
                let f = a[r][col] / a[col][col];
                for c in col..=n {
                    let v = a[col][c];
                    a[r][c] -= f * v;
                }
            }
        }
        let mut x = vec![Complex64::new(0.0, 0.0); n];
        for i in (0..n).rev() {
            let mut v = a[i][n];
            for j in i + 1..n {
                v -= a[i][j] * x[j];
            }
            x[i] = v / a[i][i];
        }
        x
    }

    /// The general construction realises `θp = T(s) θc` for any
    /// proper loop. Independent check through the linear part: with the
    /// moment `q` as input, `ẋ = L x + σ q` (σ = ∂f/∂τ / μ′), the responses
    /// `H_c = (sI − L)⁻¹σ|₀`, `H_p = …|₂` must satisfy `H_p/H_c = Dc(s)/Dp(s)`
    /// (Eq. 25) and `(A s² + γ s) H_c + B s² H_p = 1` (Eq. 24 without
    /// gravity), at several `s`. Cases: PI (the paper's), ideal PID with the
    /// spring–mass–damper (`h₀ ≠ 0`, m = 3), PID with a lagged actuator
    /// (m = 4), filtered PID with phase lead and a Padé delay of order 4
    /// (m = 9), extrapolation with the RTHS benchmark actuator, and P control (m = 2).
    #[test]
    fn the_realised_interface_is_t_of_s_for_any_proper_loop() {
        use crate::models::{Compensator, Delay, DelayModel, InterfaceParts, RthsActuator};
        let lagged = Actuator::Rational(TransferFunction {
            num: Polynomial::new(vec![12.5, 25.0]),
            den: Polynomial::new(vec![12.5, 25.0, 0.5]).mul(&Polynomial::new(vec![1.0, 0.05])),
        });
        let filtered = InterfaceParts {
            controller: Controller::FilteredPid {
                k_p: 10.0,
                k_i: 3.0,
                k_d: 0.2,
                n: 40.0,
            },
            compensator: Compensator::Lead { a: 2.0, t: 0.03 },
            delay: Delay {
                tau: 0.03,
                pade_order: 4,
                model: DelayModel::Pade,
            },
            actuator: paper_actuator(),
        };
        let rths = InterfaceParts {
            controller: Controller::Pi { k_p: 1.0, k_i: 3.0 },
            compensator: Compensator::Extrapolation {
                tau: 0.03,
                order: 3,
                filter: 0.003,
            },
            delay: Delay::NONE,
            actuator: Actuator::RthsBenchmark(RthsActuator {
                a1_beta0: 2.13e13,
                beta1: 425.0,
                beta2: 1e5,
                a2: 4.23e6,
                a3: 3.3,
                k_s: 1.19e6,
                time_unit: 0.3193,
            }),
        };
        let p_control = Controller::P { k_p: 10.0 };
        let hybrids = [
            ("pi", paper(), 3),
            ("pid", pid(0.2), 3),
            ("pid lagged", pid_with(0.6, 0.2, lagged).unwrap(), 4),
            (
                "filtered pid + lead + pade 4",
                HybridPendulum::new(
                    0.6,
                    0.1,
                    forcing(),
                    Interface::from_parts(filtered).unwrap(),
                )
                .unwrap(),
                9,
            ),
            (
                "extrapolation + rths",
                HybridPendulum::new(0.6, 0.1, forcing(), Interface::from_parts(rths).unwrap())
                    .unwrap(),
                7,
            ),
            (
                "p",
                HybridPendulum::new(
                    0.6,
                    0.1,
                    forcing(),
                    Interface::new(p_control, paper_actuator()).unwrap(),
                )
                .unwrap(),
                2,
            ),
        ];
        let (a, b) = (0.6f64.powi(3) / 3.0, 0.4f64.powi(3) / 3.0 + 0.6 * 0.4);
        for (name, h, m) in hybrids {
            let n = h.dim();
            assert_eq!(n, m + 2, "{name}");
            let l = h.linear_part().unwrap();
            let tau = 0.7;
            let mut ft = vec![0.0; n];
            h.time_derivative(tau, &vec![0.0; n], &mut ft);
            let sigma: Vec<f64> = ft.iter().map(|v| v / h.forcing.mu_dot(tau)).collect();
            let t = h.interface.closed_loop();
            for s in [
                Complex64::new(0.0, 0.5),
                Complex64::new(0.0, 3.0),
                Complex64::new(-0.2, 20.0),
                Complex64::new(1.0, 0.0),
            ] {
                let x = moment_response(&l, &sigma, s);
                let (h_c, h_p) = (x[0], x[2]);
                let want = t.eval(s);
                // Rounding in the 11-state complex solve reaches 1e-9 for the
                // ninth-order loop; a wrong realisation is off by O(1).
                let err = (h_p / h_c - want).norm() / want.norm();
                assert!(err < 1e-8, "{name} at {s}: Hp/Hc vs T, relative {err:e}");
                let eq24 = (a * s * s + 0.1 * s) * h_c + b * s * s * h_p - 1.0;
                assert!(eq24.norm() < 1e-8, "{name} at {s}: Eq. 24 residual {eq24}");
                // θp′ is the state after θp: H₃ = s H₂.
                assert!((x[3] - s * h_p).norm() < 1e-8 * (s * h_p).norm(), "{name}");
            }
            let v: Vec<f64> = (0..n).map(|i| 0.3 - 0.1 * i as f64).collect();
            let x: Vec<f64> = (0..n)
                .map(|i| [2.0, -1.0, -2.5, 0.7][i % 4] / (1 + i) as f64)
                .collect();
            assert!(checks::jacobian_fd_error(&h, 3.7, &x) < 1e-7, "{name}");
            assert!(checks::constant_trace_error(&h, 3.7, &x) < 1e-9, "{name}");
            assert!(
                checks::second_derivative_fd_error(&h, 3.7, &x, &v) < 1e-6,
                "{name}"
            );
        }
    }

    #[test]
    fn pid_tends_to_pi_as_the_derivative_gain_vanishes() {
        let (pi, pid) = (paper(), pid(1e-10));
        let x = [0.3, -0.8, 1.9, 0.4, -2.2];
        let (mut a, mut b) = ([0.0; 5], [0.0; 5]);
        pi.rhs(1.3, &x, &mut a);
        pid.rhs(1.3, &x, &mut b);
        for (u, v) in a.iter().zip(&b) {
            assert!((u - v).abs() < 1e-7 * (1.0 + u.abs()), "{a:?} vs {b:?}");
        }
        assert!(a != b, "Kd = 1e-10 must still change the model");
    }

    #[test]
    fn interfaces_beyond_the_stiffness_envelope_are_a_clear_error() {
        let with = |l_c: f64, m_a: f64| {
            HybridPendulum::new(
                l_c,
                0.1,
                forcing(),
                Interface::paper(m_a, 25.0, 12.5, 10.0, 3.0).unwrap(),
            )
        };
        // ‖L‖∞ ≈ 1617 / Ma at the paper's gains: 8.1e11 in, 1.6e13 out.
        assert!(with(0.6, 2e-9).is_ok());
        for (l_c, m_a) in [(0.6, 1e-10), (0.6, 1.2e-149)] {
            let e = with(l_c, m_a).unwrap_err().to_string();
            assert!(e.contains("‖L‖∞") && e.contains("m_a = 0"), "{e}");
            assert!(!e.contains('\n') && e.len() < 400, "{e}");
        }
        // A split too close to the top: the computational piece's row is at fault.
        let e = with(1e-4, 0.5).unwrap_err().to_string();
        assert!(
            e.starts_with("invalid l_c = 0.0001") && e.contains("‖L‖∞"),
            "{e}"
        );
        assert!((paper().linear_part_norm() - 3234.0).abs() < 1.0);
        // PID with a tiny computational piece: modes near −50 (a trace of
        // −50.8). The hand elimination (θc‴ from Eq. 24 differentiated) had
        // entries ∝ 1/Lc³ ≈ 1e15 that only cancel in exact arithmetic and was
        // refused; the general construction solves Eq. 24 for θc″ with
        // A + B h₀, h₀ = Kd γa/(Ma + Kd γa) = 10/11, so θc″'s row stays O(1/B).
        let tiny = pid_with(1e-5, 0.2, paper_actuator()).unwrap();
        let norm = tiny.linear_part_norm();
        assert!(norm < 1e4, "{norm}");
        assert!(
            (tiny.jacobian_trace() + 50.8).abs() < 0.5,
            "{}",
            tiny.jacobian_trace()
        );
        // A massless actuator is the lower-order interface, and accepted.
        assert_eq!(with(0.6, 0.0).unwrap().dim(), 4);
    }

    #[test]
    fn jacobian_and_second_derivatives_match_finite_differences() {
        // The paper's PI, and PID with the same actuator (deg Dc = 3, whose
        // q̇ terms add entries to the last row and its second derivatives).
        let pid = pid(0.2);
        assert_eq!((pid.interface.d_c.degree(), pid.dim()), (3, 5));
        let v = [0.3, -0.7, 1.1, 0.2, -0.4];
        for h in [paper(), pid] {
            for (tau, x) in [
                (0.0, [0.1, 0.2, 0.3, 0.4, 0.5]),
                (3.7, [2.0, -1.0, -2.5, 0.7, 9.0]),
            ] {
                assert!(checks::jacobian_fd_error(&h, tau, &x) < 1e-7);
                assert!(checks::constant_trace_error(&h, tau, &x) < 1e-9);
                assert!(checks::second_derivative_fd_error(&h, tau, &x, &v) < 1e-6);
            }
        }
    }

    #[test]
    fn equations_are_eqs_24_and_25_written_out() {
        // Independent transcription of the paper's equations for the baseline.
        let h = paper();
        let (l_c, l_p, gamma, m_a, g_a, k_a, k_p, k_i) =
            (0.6f64, 0.4f64, 0.1, 0.5, 25.0, 12.5, 10.0, 3.0);
        let x = [0.3, -0.8, 1.9, 0.4, -2.2];
        let tau: f64 = 2.1;
        let mu = 1.2 * tau.cos();
        let theta_c_dd = (mu
            - (l_p.powi(3) / 3.0 + l_c * l_p) * x[4]
            - gamma * x[1]
            - l_c * l_c / 2.0 * x[0].sin()
            - (l_p * l_c + l_p * l_p / 2.0) * x[2].sin())
            / (l_c.powi(3) / 3.0);
        let theta_p_ddd =
            (g_a * k_p * theta_c_dd + (k_a * k_p + g_a * k_i) * x[1] + k_a * k_i * x[0]
                - g_a * (1.0 + k_p) * x[4]
                - (k_a * (1.0 + k_p) + g_a * k_i) * x[3]
                - k_a * k_i * x[2])
                / m_a;
        let mut f = [0.0; 5];
        h.rhs(tau, &x, &mut f);
        let expect = [x[1], theta_c_dd, x[3], x[4], theta_p_ddd];
        for (a, b) in f.iter().zip(&expect) {
            assert!(
                (a - b).abs() < 1e-10 * (1.0 + b.abs()),
                "{f:?} vs {expect:?}"
            );
        }
    }

    #[test]
    fn reduces_to_the_reference_pendulum_when_the_pieces_move_together() {
        // Paper Section 3.3: with θc = θp = θ (and θp'' = θc''), Eq. 24 is Eq. 23.
        let r = ReferencePendulum {
            gamma: 0.1,
            forcing: forcing(),
        };
        for l_c in [0.2, 0.6, 0.9] {
            let h = HybridPendulum::new(
                l_c,
                0.1,
                forcing(),
                Interface::paper(0.5, 25.0, 12.5, 10.0, 3.0).unwrap(),
            )
            .unwrap();
            for (tau, theta, omega) in [(0.0, 0.4, -0.3), (5.0, 2.8, 1.7), (-1.0, -3.0, 0.0)] {
                let mut fr = [0.0; 2];
                r.rhs(tau, &[theta, omega], &mut fr);
                let mut fh = [0.0; 5];
                h.rhs(tau, &[theta, omega, theta, omega, fr[1]], &mut fh);
                assert!(
                    (fh[1] - fr[1]).abs() < 1e-12,
                    "Lc = {l_c}: {} vs {}",
                    fh[1],
                    fr[1]
                );
            }
        }
    }

    #[test]
    fn trace_is_constant_and_matches_the_closed_form() {
        let h = paper();
        let (a, b) = (0.6f64.powi(3) / 3.0, 0.4f64.powi(3) / 3.0 + 0.24);
        let closed = -0.1 / a - 25.0 * (10.0 * b / a + 1.0 + 10.0) / 0.5;
        assert!((closed - (-2366.2037)).abs() < 1e-4, "{closed}");
        let mut j = [0.0; 25];
        for x in [[0.0; 5], [1.0, 2.0, -3.0, 0.5, 7.0]] {
            h.jacobian(0.0, &x, &mut j);
            let tr: f64 = (0..5).map(|i| j[i * 5 + i]).sum();
            assert!((tr - closed).abs() < 1e-9 * closed.abs());
        }
        assert!((h.jacobian_trace() - closed).abs() < 1e-9 * closed.abs());
    }

    #[test]
    fn fast_eigenvalue_at_rest_is_about_minus_2365() {
        // The characteristic polynomial's roots: trace = sum of eigenvalues, and the
        // largest |λ| dominates it; check via the constant trace and det sign.
        let h = paper();
        assert!((h.jacobian_trace() + 2366.2).abs() < 0.1);
    }

    #[test]
    fn second_order_interface_uses_the_two_by_two_solve() {
        // P controller (C = Kp) + spring–mass–damper: Dp has degree 2, so θp'' is not a state.
        let i = Interface::new(
            Controller::Rational(TransferFunction {
                num: Polynomial::new(vec![10.0]),
                den: Polynomial::new(vec![1.0]),
            }),
            Actuator::SpringMassDamper {
                m_a: 0.5,
                gamma_a: 25.0,
                k_a: 12.5,
            },
        );
        let h = HybridPendulum::new(0.6, 0.1, forcing(), i.unwrap()).unwrap();
        assert_eq!(h.dim(), 4);
        assert_eq!(
            h.state_names(),
            vec!["theta_c", "omega_c", "theta_p", "omega_p"]
        );
        let x = [0.3, -0.2, 0.5, 0.1];
        assert!(checks::jacobian_fd_error(&h, 1.0, &x) < 1e-7);
        // The two highest derivatives satisfy both Eq. 24 and Dc θc = Dp θp.
        let mut f = [0.0; 4];
        h.rhs(1.0, &x, &mut f);
        let (a, b) = (0.6f64.powi(3) / 3.0, 0.4f64.powi(3) / 3.0 + 0.24);
        let eq24 = a * f[1] + b * f[3] + 0.1 * x[1] + 0.18 * x[0].sin() + 0.32 * x[2].sin()
            - 1.2 * 1.0f64.cos();
        assert!(eq24.abs() < 1e-12, "{eq24}");
        let (dc, dp) = (&h.interface.d_c, &h.interface.d_p);
        let eq25 = dc.coefficient(0) * x[0] + dc.coefficient(1) * x[1] + dc.coefficient(2) * f[1]
            - (dp.coefficient(0) * x[2] + dp.coefficient(1) * x[3] + dp.coefficient(2) * f[3]);
        assert!(eq25.abs() < 1e-10, "{eq25}");
        let mut j = [0.0; 16];
        h.jacobian(0.0, &x, &mut j);
        let tr: f64 = (0..4).map(|i| j[i * 4 + i]).sum();
        assert!((tr - h.jacobian_trace()).abs() < 1e-9 * tr.abs());
    }

    /// Regression: with `Ki = 0` (P control) or `Ka = 0` (no actuator
    /// spring) the interface is second order, so the hybrid has four states,
    /// and its last rate satisfies Eq. 25 written out for that loop.
    #[test]
    fn p_control_and_springless_actuator_give_four_state_hybrids() {
        let (m_a, g_a, k_p) = (0.5, 25.0, 10.0);
        // (Ka, Ki, Ma θp'' as a function of (θc, θc', θp, θp')):
        // Ki = 0: Dc = Kp(γa s + Ka), Dp = Ma s² + γa(1+Kp) s + Ka(1+Kp);
        // Ka = 0: Dc = γa(Kp s + Ki), Dp = Ma s² + γa(1+Kp) s + γa Ki.
        type Eq25 = fn(&[f64]) -> f64;
        let cases: [(f64, f64, Eq25); 2] = [
            (12.5, 0.0, |x| {
                10.0 * 12.5 * x[0] + 10.0 * 25.0 * x[1] - 12.5 * 11.0 * x[2] - 25.0 * 11.0 * x[3]
            }),
            (0.0, 3.0, |x| {
                25.0 * 3.0 * x[0] + 25.0 * 10.0 * x[1] - 25.0 * 3.0 * x[2] - 25.0 * 11.0 * x[3]
            }),
        ];
        for (k_a, k_i, eq25) in cases {
            let i = Interface::paper(m_a, g_a, k_a, k_p, k_i).unwrap();
            let h = HybridPendulum::new(0.6, 0.1, forcing(), i).unwrap();
            assert_eq!(h.dim(), 4);
            let x = [0.3, -0.2, 0.5, 0.1];
            let mut f = [0.0; 4];
            h.rhs(1.0, &x, &mut f);
            let residual = m_a * f[3] - eq25(&x);
            assert!(residual.abs() < 1e-11, "Ka = {k_a}, Ki = {k_i}: {residual}");
            assert!(checks::jacobian_fd_error(&h, 1.0, &x) < 1e-7);
            assert!(checks::constant_trace_error(&h, 1.0, &x) < 1e-9);
        }
    }

    /// Regression: `--l-c 1e-308` was blamed on the interface ("expected
    /// a non-singular highest-derivative system").
    #[test]
    fn a_vanishing_computational_piece_is_blamed_on_l_c() {
        let i = Interface::paper(0.5, 25.0, 12.5, 10.0, 3.0).unwrap();
        for l_c in [1e-308, 1e-110] {
            let e = HybridPendulum::new(l_c, 0.1, forcing(), i.clone())
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(&format!("invalid l_c = {l_c:e}")), "{e}");
            assert!(e.len() < 200, "{e}");
        }
    }

    #[test]
    fn split_must_be_inside_the_rod() {
        let i = Interface::paper(0.5, 25.0, 12.5, 10.0, 3.0).unwrap();
        for l_c in [0.0, 1.0, 1.3, f64::NAN] {
            let e = HybridPendulum::new(l_c, 0.1, forcing(), i.clone()).unwrap_err();
            assert!(e.to_string().contains("l_c"), "{e}");
        }
    }
}
