//! The hybrid with an **exact** actuator delay, as a delay differential
//! equation: its coupling is a [`DelayCoupling`], which the method of steps integrates.
//!
//! The loop (as in the interface's parts, [`DelaySplit`]): the compensator
//! computes the reference from the command, `r = K(s) xc`, with the computed
//! piece; the servo loop (controller and actuator, `T0 = C G/(1 + C G)`)
//! reproduces it `τd` late, `xp = T0(s) w`, `w(τ) = r(τ − τd)`. `K` (proper)
//! and `T0` (strictly proper) are realised in controllable canonical form
//! (Kailath, *Linear Systems*, 1980, §2.1): for `N/D`, `D = s^m + Σ d_i s^i`
//! (made monic), `N = n_m D + Σ_{i<m} b_i s^i`, the states `z' = A z + σ e_m v`,
//! `A` the companion matrix of `D`, output `(b/σ)·z + n_m v`, scaled by
//! `σ = |d_0|` so that they have the size of the output. The state is
//!
//! `x = (xc, xc′, z_K, η)`,
//!
//! with the reference `r = b_K·z_K + n_K xc` a linear function `U·x`. The
//! physical piece's motion is the servo's output and its derivatives,
//!
//! `xp = c·η`, `xp′ = c A η + (c e) w`, `xp″ = c A² η + (c A e) w + (c e) w′`
//! (`c = b_T0/σ`, `e = σ e_m`),
//!
//! with `w = U·x(τ − τd)` and `w′ = U·x′(τ − τd)`: the delayed terms are
//! linear, in the delayed state and in its derivative (the latter when `T0`
//! has relative degree 1, as the paper's PI + spring–mass–damper loop has;
//! `U·x′` reads `xc′` and `z_K′`, continuous, see
//! [`DelayCoupling`]). The computed piece is `xc″ = a(τ, xc, xc′, xp) − β xp″`
//! ([`ComputedPiece`]); for the pendulum Eq. 24 solved for `θc″` (`β = B/A`),
//! for the Duffing oscillator `β = 0`.
//!
//! **Start.** The history before `τ0` is the initial state held constant:
//! the rig at rest at `xc = x0`, `xc′ = v0`, the compensator and the servo
//! in their steady states for the reference `r0 = K(0) x0` (so `xp = T0(0) r0`,
//! `= x0` for a loop with integral action). The ODE hybrid with the delay as
//! its Padé approximant starts from the same history by default
//! ([`Interface::delayed_rest_start`](super::Interface::delayed_rest_start)),
//! so that the two delay models differ only by Padé's approximation error.

use crate::error::{Error, Result};
use crate::models::interface::DelaySplit;
use crate::models::{Forcing, TransferFunction};
use crate::system::DelayCoupling;
use crate::system::System;

/// The computed piece's equation `xc″ = a(τ, xc, xc′, xp) − β xp″`.
pub trait ComputedPiece: Sync {
    /// `a(τ, xc, xc′, xp)`.
    fn acceleration(&self, tau: f64, x: [f64; 3]) -> f64;
    /// `(∂a/∂xc, ∂a/∂xc′, ∂a/∂xp)`.
    fn gradient(&self, tau: f64, x: [f64; 3]) -> [f64; 3];
    /// `(∂²a/∂xc², ∂²a/∂xp²)` (the only second derivatives of both built-in pieces).
    fn curvature(&self, tau: f64, x: [f64; 3]) -> [f64; 2];
    /// `∂a/∂τ`.
    fn time_derivative(&self, tau: f64, x: [f64; 3]) -> f64;
    /// `β`.
    fn physical_weight(&self) -> f64;
    /// Period of the forcing.
    fn forcing_period(&self) -> f64;
}

/// The pendulum's computed piece, Eq. 24 solved for `θc″`:
/// `θc″ = (μ(τ) − γ θc′ − (Lc²/2) sin θc − (Lp Lc + Lp²/2) sin θp)/A − (B/A) θp″`,
/// `A = Lc³/3`, `B = Lp³/3 + Lc Lp`.
#[derive(Debug, Clone, PartialEq)]
pub struct PendulumPiece {
    /// `A = Lc³/3`.
    pub a: f64,
    /// `B = Lp³/3 + Lc Lp`.
    pub b: f64,
    /// `γ`.
    pub gamma: f64,
    /// `Lc²/2`, `Lp Lc + Lp²/2`.
    pub gravity: [f64; 2],
    /// `μ(τ)`.
    pub forcing: Forcing,
}

impl PendulumPiece {
    /// The piece of a rod split at `Lc`.
    pub fn new(l_c: f64, gamma: f64, forcing: Forcing) -> Self {
        let l_p = 1.0 - l_c;
        PendulumPiece {
            a: l_c.powi(3) / 3.0,
            b: l_p.powi(3) / 3.0 + l_c * l_p,
            gamma,
            gravity: [l_c * l_c / 2.0, l_p * l_c + l_p * l_p / 2.0],
            forcing,
        }
    }
}

impl ComputedPiece for PendulumPiece {
    fn acceleration(&self, tau: f64, [xc, vc, xp]: [f64; 3]) -> f64 {
        (self.forcing.mu(tau)
            - self.gamma * vc
            - self.gravity[0] * xc.sin()
            - self.gravity[1] * xp.sin())
            / self.a
    }
    fn gradient(&self, _tau: f64, [xc, _, xp]: [f64; 3]) -> [f64; 3] {
        [
            -self.gravity[0] * xc.cos() / self.a,
            -self.gamma / self.a,
            -self.gravity[1] * xp.cos() / self.a,
        ]
    }
    fn curvature(&self, _tau: f64, [xc, _, xp]: [f64; 3]) -> [f64; 2] {
        [
            self.gravity[0] * xc.sin() / self.a,
            self.gravity[1] * xp.sin() / self.a,
        ]
    }
    fn time_derivative(&self, tau: f64, _x: [f64; 3]) -> f64 {
        self.forcing.mu_dot(tau) / self.a
    }
    fn physical_weight(&self) -> f64 {
        self.b / self.a
    }
    fn forcing_period(&self) -> f64 {
        self.forcing.period()
    }
}

/// The Duffing oscillator's computed piece (mass, damper, linear spring),
/// loaded by the physical cubic spring:
/// `xc″ = (F cos Ωτ − c xc′ − k xc − k3 xp³)/m` (`β = 0`).
#[derive(Debug, Clone, PartialEq)]
pub struct DuffingPiece {
    /// `m, c, k, k3, F, Ω`.
    pub m: f64,
    /// Damping.
    pub c: f64,
    /// Linear stiffness.
    pub k: f64,
    /// Cubic stiffness (the physical specimen).
    pub k3: f64,
    /// Forcing amplitude.
    pub force: f64,
    /// Forcing frequency.
    pub omega: f64,
}

impl ComputedPiece for DuffingPiece {
    fn acceleration(&self, tau: f64, [xc, vc, xp]: [f64; 3]) -> f64 {
        (self.force * (self.omega * tau).cos() - self.c * vc - self.k * xc - self.k3 * xp.powi(3))
            / self.m
    }
    fn gradient(&self, _tau: f64, [_, _, xp]: [f64; 3]) -> [f64; 3] {
        [
            -self.k / self.m,
            -self.c / self.m,
            -3.0 * self.k3 * xp * xp / self.m,
        ]
    }
    fn curvature(&self, _tau: f64, [_, _, xp]: [f64; 3]) -> [f64; 2] {
        [0.0, -6.0 * self.k3 * xp / self.m]
    }
    fn time_derivative(&self, tau: f64, _x: [f64; 3]) -> f64 {
        -self.force * self.omega * (self.omega * tau).sin() / self.m
    }
    fn physical_weight(&self) -> f64 {
        0.0
    }
    fn forcing_period(&self) -> f64 {
        std::f64::consts::TAU / self.omega
    }
}

/// A controllable canonical realisation of `N/D` (module docs).
#[derive(Debug, Clone, PartialEq)]
struct Realisation {
    /// `d_0 … d_{m−1}` of the monic denominator.
    d: Vec<f64>,
    /// `b_0 … b_{m−1}`: output weights of the states.
    b: Vec<f64>,
    /// Feed-through `n_m`.
    feed: f64,
    /// Input gain `σ = |d_0|` (1 if `d_0 = 0`): the states are `σ` times the
    /// textbook ones, so that for a unit DC gain they are of the size of the
    /// output and its derivatives (the error control weighs them alike).
    gain: f64,
}

impl Realisation {
    fn new(tf: &TransferFunction, name: &str, strictly_proper: bool) -> Result<Self> {
        let (num, den) = (&tf.num.coefficients, &tf.den.coefficients);
        let m = tf.den.degree();
        let lead = den[m];
        let degree_num = tf.num.degree();
        if degree_num > m || (strictly_proper && degree_num == m && num[m] != 0.0) {
            return Err(Error::invalid(
                name,
                "an improper transfer function",
                if strictly_proper {
                    "a strictly proper transfer function for the exact delay"
                } else {
                    "a proper transfer function for the exact delay (an ideal PID needs its derivative filter)"
                },
            ));
        }
        let n = |i: usize| num.get(i).copied().unwrap_or(0.0) / lead;
        let feed = n(m);
        let d: Vec<f64> = den[..m].iter().map(|x| x / lead).collect();
        let gain = match d.first() {
            Some(&d0) if d0 != 0.0 => d0.abs(),
            _ => 1.0,
        };
        let b = (0..m).map(|i| (n(i) - feed * d[i]) / gain).collect();
        Ok(Realisation { d, b, feed, gain })
    }

    fn order(&self) -> usize {
        self.d.len()
    }

    /// The steady state for a constant input `v`, when `d_0 ≠ 0`: `z = (σ v/d_0, 0, …)`.
    fn steady(&self, v: f64) -> Vec<f64> {
        let mut z = vec![0.0; self.order()];
        if let Some(first) = z.first_mut().filter(|_| self.d[0] != 0.0) {
            *first = self.gain * v / self.d[0];
        }
        z
    }
}

/// The hybrid with an exact delay: the ordinary part as a [`System`], the
/// delayed terms as [`ExactDelayHybrid::coupling`].
#[derive(Debug, Clone)]
pub struct ExactDelayHybrid<P> {
    piece: P,
    compensator: Realisation,
    servo: Realisation,
    delay: f64,
    /// Offset of `η` (`z_K` starts at 2).
    servo_offset: usize,
    n: usize,
    /// `U`: `r = U·x`.
    reference: Vec<f64>,
    /// `c A^k` for k = 0, 1, 2 (rows over η).
    output_rows: [Vec<f64>; 3],
    /// `c e`, `c A e`.
    output_input: [f64; 2],
}

impl<P: ComputedPiece> ExactDelayHybrid<P> {
    /// Build from the piece and the interface split at its delay `τd > 0`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an improper compensator, a servo loop
    /// that is not strictly proper (an ideal PID passes the reference
    /// straight through), or a delay that is not positive.
    pub fn new(piece: P, split: &DelaySplit) -> Result<Self> {
        let delay = split.delay;
        if !(delay > 0.0 && delay.is_finite()) {
            return Err(Error::invalid(
                "delay",
                crate::models::registry::short(delay),
                "a positive number for --delay-model exact",
            ));
        }
        let compensator = Realisation::new(&split.compensator, "compensator", false)?;
        let servo = Realisation::new(&split.servo, "servo loop", true)?;
        let servo_offset = 2 + compensator.order();
        let n = servo_offset + servo.order();
        let mut reference = vec![0.0; n];
        reference[0] = compensator.feed;
        reference[2..servo_offset].copy_from_slice(&compensator.b);
        let m = servo.order();
        let times_a = |row: &[f64]| -> Vec<f64> {
            // (row A)_j = row_{j−1} − row_{m−1} d_j (A: ones above the diagonal, last row −d).
            (0..m)
                .map(|j| (if j > 0 { row[j - 1] } else { 0.0 }) - row[m - 1] * servo.d[j])
                .collect()
        };
        let r0 = servo.b.clone();
        let r1 = times_a(&r0);
        let r2 = times_a(&r1);
        let output_input = [servo.gain * r0[m - 1], servo.gain * r1[m - 1]];
        Ok(ExactDelayHybrid {
            piece,
            compensator,
            servo,
            delay,
            servo_offset,
            n,
            reference,
            output_rows: [r0, r1, r2],
            output_input,
        })
    }

    /// `τd`.
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// The delayed terms: `w = U·x(τ − τd)` into the servo's last state and
    /// (with weight `−β c A e`) into `xc″`; `w′ = U·x′(τ − τd)` into `xc″` with
    /// weight `−β c e`.
    pub fn coupling(&self) -> DelayCoupling {
        let beta = self.piece.physical_weight();
        let last = self.n - 1;
        let mut value = Vec::new();
        let mut derivative = Vec::new();
        for (j, &u) in self.reference.iter().enumerate() {
            if u == 0.0 {
                continue;
            }
            value.push((last, j, self.servo.gain * u));
            if beta != 0.0 && self.output_input[1] != 0.0 {
                value.push((1, j, -beta * self.output_input[1] * u));
            }
            if beta != 0.0 && self.output_input[0] != 0.0 {
                derivative.push((1, j, -beta * self.output_input[0] * u));
            }
        }
        DelayCoupling { value, derivative }
    }

    fn dot(row: &[f64], x: &[f64]) -> f64 {
        row.iter().zip(x).map(|(a, b)| a * b).sum()
    }

    /// `xp = c·η`.
    pub fn physical_position(&self, x: &[f64]) -> f64 {
        Self::dot(&self.output_rows[0], &x[self.servo_offset..])
    }

    /// `xp′ = c A η + (c e) w`, with `w` the delayed reference.
    pub fn physical_velocity(&self, x: &[f64], delayed_reference: f64) -> f64 {
        Self::dot(&self.output_rows[1], &x[self.servo_offset..])
            + self.output_input[0] * delayed_reference
    }

    /// `U`: the weights of the state in the reference `r = U·x`.
    pub fn reference_weights(&self) -> &[f64] {
        &self.reference
    }

    /// The reference `r = U·x`.
    pub fn reference(&self, x: &[f64]) -> f64 {
        Self::dot(&self.reference, x)
    }

    /// The history's constant state (module docs).
    pub fn rest_state(&self, x0: f64, v0: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.n];
        x[0] = x0;
        x[1] = v0;
        x[2..self.servo_offset].copy_from_slice(&self.compensator.steady(x0));
        let r0 = self.reference(&x);
        x[self.servo_offset..].copy_from_slice(&self.servo.steady(r0));
        x
    }

    /// `(xc, xc′, xp)` of a state.
    fn piece_arguments(&self, x: &[f64]) -> [f64; 3] {
        [x[0], x[1], self.physical_position(x)]
    }

    /// The ordinary part's linear rows as a dense matrix `L`:
    /// `g(τ, x) = L x + e₁ a(τ, xc, xc′, xp)`.
    fn linear_matrix(&self) -> Vec<f64> {
        let n = self.n;
        let mut l = vec![0.0; n * n];
        l[1] = 1.0;
        let beta = self.piece.physical_weight();
        for (j, v) in self.output_rows[2].iter().enumerate() {
            l[n + self.servo_offset + j] = -beta * v;
        }
        let block = |l: &mut Vec<f64>, offset: usize, r: &Realisation| {
            let m = r.order();
            for i in 0..m {
                if i + 1 < m {
                    l[(offset + i) * n + offset + i + 1] = 1.0;
                } else {
                    for j in 0..m {
                        l[(offset + i) * n + offset + j] = -r.d[j];
                    }
                }
            }
        };
        block(&mut l, 2, &self.compensator);
        block(&mut l, self.servo_offset, &self.servo);
        // The compensator's input is xc.
        if self.compensator.order() > 0 {
            l[(self.servo_offset - 1) * n] += self.compensator.gain;
        }
        l
    }
}

impl<P: ComputedPiece> System for ExactDelayHybrid<P> {
    fn dim(&self) -> usize {
        self.n
    }
    fn rhs(&self, tau: f64, x: &[f64], dxdt: &mut [f64]) {
        dxdt[0] = x[1];
        let eta = &x[self.servo_offset..];
        let beta = self.piece.physical_weight();
        dxdt[1] = self.piece.acceleration(tau, self.piece_arguments(x))
            - beta * Self::dot(&self.output_rows[2], eta);
        let companion = |dxdt: &mut [f64], offset: usize, r: &Realisation, input: f64| {
            let m = r.order();
            for i in 0..m {
                dxdt[offset + i] = if i + 1 < m {
                    x[offset + i + 1]
                } else {
                    r.gain * input - Self::dot(&r.d, &x[offset..offset + m])
                };
            }
        };
        companion(dxdt, 2, &self.compensator, x[0]);
        // The servo's input w is the delayed term: 0 here.
        companion(dxdt, self.servo_offset, &self.servo, 0.0);
    }
    fn jacobian(&self, tau: f64, x: &[f64], jac: &mut [f64]) {
        let n = self.n;
        jac.copy_from_slice(&self.linear_matrix());
        let [da_c, da_v, da_p] = self.piece.gradient(tau, self.piece_arguments(x));
        jac[n] += da_c;
        jac[n + 1] += da_v;
        for (j, v) in self.output_rows[0].iter().enumerate() {
            jac[n + self.servo_offset + j] += da_p * v;
        }
    }
    fn time_derivative(&self, tau: f64, x: &[f64], dfdt: &mut [f64]) {
        dfdt.iter_mut().for_each(|d| *d = 0.0);
        dfdt[1] = self.piece.time_derivative(tau, self.piece_arguments(x));
    }
    fn jacobian_directional(&self, tau: f64, x: &[f64], v: &[f64], dj: &mut [f64]) {
        let n = self.n;
        dj.iter_mut().for_each(|d| *d = 0.0);
        let [a_cc, a_pp] = self.piece.curvature(tau, self.piece_arguments(x));
        let vp = Self::dot(&self.output_rows[0], &v[self.servo_offset..]);
        dj[n] = a_cc * v[0];
        for (j, c) in self.output_rows[0].iter().enumerate() {
            dj[n + self.servo_offset + j] = a_pp * vp * c;
        }
    }
    fn jacobian_time_derivative(&self, _tau: f64, _x: &[f64], djdt: &mut [f64]) {
        djdt.iter_mut().for_each(|d| *d = 0.0);
    }
    fn linear_part(&self) -> Option<Vec<f64>> {
        Some(self.linear_matrix())
    }
    fn state_names(&self) -> Vec<String> {
        let mut names = vec!["x_c".to_string(), "v_c".to_string()];
        for (prefix, r) in [("z_k", &self.compensator), ("eta", &self.servo)] {
            names.extend((0..r.order()).map(|i| format!("{prefix}{i}")));
        }
        names
    }
    /// `v_c`, the computed piece's velocity (the physical piece's is an
    /// output of the delayed servo, not a state).
    fn velocity_indices(&self) -> Vec<usize> {
        vec![1]
    }
    fn forcing_period(&self) -> Option<f64> {
        Some(self.piece.forcing_period())
    }
}

/// A split system whose hybrid can run with the exact delay.
pub trait ExactDelayModel: crate::models::SplitSystem {
    /// Its computed piece.
    type Piece: ComputedPiece + Clone + Send + Sync;

    /// Whether the parameters ask for the exact delay (`delay_model = exact`, `τd > 0`).
    fn wants_exact_delay(&self) -> bool {
        self.get_choice("delay_model") == Some("exact")
            && self.get("delay").is_some_and(|d| d > 0.0)
    }

    /// The hybrid with the exact delay.
    ///
    /// # Errors
    /// Out-of-range parameters; as [`ExactDelayHybrid::new`].
    fn exact_delay_hybrid(&self) -> Result<ExactDelayHybrid<Self::Piece>>;
}

impl ExactDelayModel for crate::models::Parameters {
    type Piece = PendulumPiece;
    fn exact_delay_hybrid(&self) -> Result<ExactDelayHybrid<PendulumPiece>> {
        self.reference()?;
        crate::models::parts::refuse_unstable_hybrid(self)?;
        let split = self.interface()?.delay_split();
        ExactDelayHybrid::new(
            PendulumPiece::new(self.l_c, self.gamma, self.forcing()),
            &split,
        )
    }
}

impl ExactDelayModel for crate::models::DuffingParameters {
    type Piece = DuffingPiece;
    /// # Errors
    /// Also for `csi ≠ 0`: the specimen's force loading the actuator is not
    /// part of the delayed servo's realisation here.
    fn exact_delay_hybrid(&self) -> Result<ExactDelayHybrid<DuffingPiece>> {
        self.reference()?;
        if self.csi != 0.0 {
            return Err(Error::invalid(
                "csi",
                crate::models::registry::short(self.csi),
                "0 with --delay-model exact (control-structure interaction is modelled with the Padé delay only)",
            ));
        }
        let split = self.interface()?.delay_split();
        let piece = DuffingPiece {
            m: self.m,
            c: self.c,
            k: self.k,
            k3: self.k3,
            force: self.force,
            omega: self.omega,
        };
        ExactDelayHybrid::new(piece, &split)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::Parameters;

    fn split(p: &Parameters, delay: f64) -> DelaySplit {
        DelaySplit {
            delay,
            ..p.interface().unwrap().delay_split()
        }
    }

    #[test]
    fn the_jacobian_and_its_derivatives_match_finite_differences() {
        let p = Parameters::default();
        let h = ExactDelayHybrid::new(
            PendulumPiece::new(p.l_c, p.gamma, p.forcing()),
            &split(&p, 0.02),
        )
        .unwrap();
        let x = [0.3, -0.2, 0.1, 0.05, -0.04];
        // The companion rows carry coefficients up to ~10⁵ (the servo's poles
        // multiplied out), so the central differences' rounding is ~1e-16 · 10⁵ / 1e-6.
        let e = crate::system::checks::jacobian_fd_error(&h, 0.7, &x);
        assert!(e < 1e-4, "{e}");
        let v = [0.2, 0.1, -0.3, 0.4, 0.5];
        assert!(crate::system::checks::second_derivative_fd_error(&h, 0.7, &x, &v) < 1e-4);
    }
}
