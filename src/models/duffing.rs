//! A Duffing oscillator tested the way real-time hybrid tests are built: the
//! linear mass, damper and spring are computed, the cubic spring is the
//! physical specimen in the lab.
//!
//! **Reference** (the true structure), state `(x, x′)`:
//!
//! `m x″ + c x′ + k x + k3 x³ = F cos(Ω τ)`.
//!
//! **Hybrid**, state `(xc, xc′, xp, xp′, …, xp^(m−1))` with `m = deg Dp`: the
//! computed piece moves under the specimen's measured restoring force,
//!
//! `m xc″ + c xc′ + k xc + k3 xp³ = F cos(Ω τ)`,                      (D1)
//!
//! and the specimen's displacement follows the computed one through the same
//! interface as the pendulum's (paper Eq. 25 with `θ → x`), `Dc(s) xc = Dp(s) xp`,
//! `xp = T(s) xc`. With the interface ideal (`T = 1`, `xp = xc`) (D1) is the
//! reference equation.
//!
//! **Control–structure interaction.** In a real rig the specimen pushes back
//! on the actuator. With the spring–mass–damper actuator driven through its
//! spring and damper by the controller's command `u = C(s)(xc − xp)`,
//! `C = Nc/dc`, the specimen force `f = k3 xp³` loading the actuator mass with
//! weight `w` (the `csi` parameter: 0 = an ideal, unloaded actuator, the
//! pendulum's assumption; 1 = the full force) gives
//!
//! `Ma xp″ + γa (xp′ − u′) + Ka (xp − u) + w f = 0`  ⇒  `Dp(s) xp = Dc(s) xc − w dc(s) f`,
//!
//! so the highest interface derivative is
//!
//! `xp^(m) = (Σ c_i xc^(i) − Σ_{i<m} p_i xp^(i) − w (d₁ ḟ + d₀ f)) / p_m`,
//! `ḟ = 3 k3 xp² xp′`,                                                    (D2)
//!
//! for a controller denominator `dc = d₁ s + d₀` (PI and PID: `dc = s`). For
//! a numerator `Dc` of any degree the interface is realised as for the
//! pendulum ([`HybridPendulum`](super::HybridPendulum)): the states past
//! `xp′` are `y_j = xp^(j) − Σ_{i≥2} h_{j−i} xc^(i)` and only `xc″`, from
//! (D1), enters (no derivative of (D1) is needed). Every state dependence
//! beyond the linear part is through `f` and `ḟ`, which vanish at `xp = 0`:
//! the linear part `L` is the Jacobian there.

#[cfg(feature = "config")]
use super::registry::parse_config_into;
use super::registry::{short, ParameterSet, ParameterSpec, Range, OMEGA};
use super::split::{Coordinate, RigidStart, SplitLayout, SplitSystem};
use super::Interface;
use crate::error::{Error, Result};
use crate::models::hybrid::MAX_STIFFNESS;
use crate::system::System;

const fn structure(
    name: &'static str,
    symbol: &'static str,
    meaning: &'static str,
    default: f64,
    range: Range,
) -> ParameterSpec {
    ParameterSpec {
        name,
        symbol,
        meaning,
        unit: "-",
        default,
        range,
        range_note: "",
        affects_reference: true,
        omit_at_default: false,
    }
}

/// Mass `m`.
pub const MASS: ParameterSpec = structure("m", "m", "mass", 1.0, Range::left_open(0.0, 1e6));
/// Viscous damping `c`.
pub const DAMPING: ParameterSpec =
    structure("c", "c", "viscous damping", 0.3, Range::closed(0.0, 1e6));
/// Linear stiffness `k` (negative: a double well).
pub const STIFFNESS: ParameterSpec = structure(
    "k",
    "k",
    "linear stiffness (computed)",
    -1.0,
    Range::Symmetric(1e6),
);
/// Cubic stiffness `k3` of the specimen.
pub const CUBIC_STIFFNESS: ParameterSpec = structure(
    "k3",
    "k3",
    "cubic stiffness (the physical specimen)",
    1.0,
    Range::Symmetric(1e6),
);
/// Forcing amplitude `F`.
pub const FORCE: ParameterSpec = structure(
    "force",
    "F",
    "forcing amplitude",
    0.5,
    Range::Symmetric(1e6),
);
/// Weight `w` of the specimen force on the actuator (control–structure interaction).
pub const CSI: ParameterSpec = ParameterSpec {
    affects_reference: false,
    ..structure(
        "csi",
        "w",
        "weight of the specimen force loading the actuator (0 none, 1 full)",
        0.0,
        Range::closed(0.0, 1.0),
    )
};

crate::with_interface_parameters!(parameter_struct! {
    /// Parameters of the Duffing hybrid test. `Default` is the classic chaotic
    /// double-well oscillator (Guckenheimer & Holmes, §2.2: `m = 1, c = 0.3,
    /// k = −1, k3 = 1, F = 0.5, Ω = 1.2`) with the pendulum's interface.
    pub struct DuffingParameters {
        /// Mass `m` > 0.
        m: MASS,
        /// Damping `c` ≥ 0.
        c: DAMPING,
        /// Linear stiffness `k`.
        k: STIFFNESS,
        /// Cubic stiffness `k3` (the specimen).
        k3: CUBIC_STIFFNESS,
        /// Forcing amplitude `F`.
        force: FORCE,
        /// Forcing frequency `Ω` > 0.
        omega: DUFFING_OMEGA,
        /// Control–structure interaction weight `w ∈ [0, 1]`.
        csi: CSI,
    }
});

/// Forcing frequency `Ω` of the Duffing oscillator (the shared spec, default 1.2).
pub const DUFFING_OMEGA: ParameterSpec = ParameterSpec {
    default: 1.2,
    ..OMEGA
};

impl DuffingParameters {
    /// The reference oscillator.
    ///
    /// # Errors
    /// Out-of-range parameters.
    pub fn reference(&self) -> Result<DuffingReference> {
        self.validate_ranges()?;
        Ok(DuffingReference {
            m: self.m,
            c: self.c,
            k: self.k,
            k3: self.k3,
            force: self.force,
            omega: self.omega,
        })
    }

    /// The hybrid oscillator, Eqs. (D1)–(D2).
    ///
    /// # Errors
    /// Out-of-range parameters, an unstable or unrealisable interface.
    pub fn hybrid(&self) -> Result<DuffingHybrid> {
        self.validate_ranges()?;
        super::parts::refuse_exact_delay(self)?;
        super::parts::refuse_unstable_hybrid(self)?;
        DuffingHybrid::new(self.reference()?, self.interface()?, self.csi)
    }
}

#[cfg(feature = "config")]
/// Parse a TOML config of Duffing parameters over the defaults.
///
/// # Errors
/// As [`parse_config_into`].
pub fn parse_duffing_config(text: &str) -> Result<DuffingParameters> {
    parse_config_into(text, DuffingParameters::default())
}

impl SplitSystem for DuffingParameters {
    type Reference = DuffingReference;
    type Hybrid = DuffingHybrid;
    const MODEL: &'static str = "duffing";

    /// Ranges, the interface and the limits of the hybrid (the CSI term's
    /// conditions, the stiffness bound), whatever the delay model.
    fn validate(&self) -> Result<()> {
        self.validate_ranges()?;
        DuffingHybrid::new(self.reference()?, self.interface()?, self.csi).map(|_| ())
    }
    fn reference(&self) -> Result<DuffingReference> {
        DuffingParameters::reference(self)
    }
    fn hybrid(&self) -> Result<DuffingHybrid> {
        DuffingParameters::hybrid(self)
    }
    fn interface(&self) -> Result<Interface> {
        DuffingParameters::interface(self)
    }
    fn forcing_frequency(&self) -> f64 {
        self.omega
    }
    /// Reference `(x, x′)`; hybrid `(xc, xc′)` and `(xp, xp′)`, weighted
    /// equally in Eq. (27) (both pieces share the one node of the structure);
    /// positions are lengths.
    fn layout(&self) -> SplitLayout {
        SplitLayout::leading_pairs([0.5, 0.5], Coordinate::Length)
    }
}

/// The reference Duffing oscillator `m x″ + c x′ + k x + k3 x³ = F cos(Ω τ)`,
/// state `(x, x′)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DuffingReference {
    /// Mass `m`.
    pub m: f64,
    /// Damping `c`.
    pub c: f64,
    /// Linear stiffness `k`.
    pub k: f64,
    /// Cubic stiffness `k3`.
    pub k3: f64,
    /// Forcing amplitude `F`.
    pub force: f64,
    /// Forcing frequency `Ω`.
    pub omega: f64,
}

impl System for DuffingReference {
    fn dim(&self) -> usize {
        2
    }

    fn rhs(&self, tau: f64, y: &[f64], dydt: &mut [f64]) {
        let x = y[0];
        dydt[0] = y[1];
        dydt[1] = (self.force * (self.omega * tau).cos()
            - self.c * y[1]
            - self.k * x
            - self.k3 * x * x * x)
            / self.m;
    }

    /// `J = [[0, 1], [−(k + 3 k3 x²)/m, −c/m]]`; trace `−c/m`.
    fn jacobian(&self, _tau: f64, y: &[f64], jac: &mut [f64]) {
        jac[0] = 0.0;
        jac[1] = 1.0;
        jac[2] = -(self.k + 3.0 * self.k3 * y[0] * y[0]) / self.m;
        jac[3] = -self.c / self.m;
    }

    fn time_derivative(&self, tau: f64, _y: &[f64], dfdt: &mut [f64]) {
        dfdt[0] = 0.0;
        dfdt[1] = -self.force * self.omega * (self.omega * tau).sin() / self.m;
    }

    fn jacobian_directional(&self, _tau: f64, y: &[f64], v: &[f64], dj: &mut [f64]) {
        dj.iter_mut().for_each(|d| *d = 0.0);
        dj[2] = -6.0 * self.k3 * y[0] * v[0] / self.m;
    }

    fn jacobian_time_derivative(&self, _tau: f64, _y: &[f64], djdt: &mut [f64]) {
        djdt.iter_mut().for_each(|d| *d = 0.0);
    }

    fn constant_trace(&self) -> Option<f64> {
        Some(-self.c / self.m)
    }

    /// `L = [[0, 1], [−k/m, −c/m]]`: everything but the cubic spring and the forcing.
    fn linear_part(&self) -> Option<Vec<f64>> {
        Some(vec![0.0, 1.0, -self.k / self.m, -self.c / self.m])
    }

    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "v".into()]
    }

    fn velocity_indices(&self) -> Vec<usize> {
        vec![1]
    }

    fn forcing_period(&self) -> Option<f64> {
        Some(std::f64::consts::TAU / self.omega)
    }
}

/// The hybrid Duffing oscillator, Eqs. (D1)–(D2) of the module docs, in the
/// general realisation of the interface of [`HybridPendulum`](super::HybridPendulum):
/// state `(xc, xc′, y₀, …, y_{m−1})`, `y_j = xp^(j) − Σ_{i≥2} h_{j−i} xc^(i)`,
/// `ẏ_j = y_{j+1} + h_{j−1} xc″`, and (D2) as
/// `p_m ẏ_{m−1} = c₀ xc + c₁ xc′ + p_m h_{m−2} xc″ − Σ_{j<m} p_j y_j − w (d₁ ḟ + d₀ f)`.
/// (The specimen force enters through `w dc(s)/Dp` of relative degree ≥ 2,
/// so it adds no term to the `y_j`.) `xc″` comes from (D1) alone.
#[derive(Debug, Clone, PartialEq)]
pub struct DuffingHybrid {
    /// The structure (its cubic spring is the specimen).
    pub structure: DuffingReference,
    /// The interface loop.
    pub interface: Interface,
    /// Control–structure interaction weight `w`.
    pub csi: f64,
    n: usize,
    /// `Dc` coefficients `c₀, c₁`.
    d_c: [f64; 2],
    /// `p_m h_{m−2}`, the coefficient of `xc″` in (D2).
    g_last: f64,
    /// `h_{i−3}/σ_{i−2}` for the middle state `i` (`ż_j = (σ_{j+1}/σ_j) z_{j+1}
    /// + (h_{j−1}/σ_j) xc″`, `j = i − 2`), else 0.
    inject: Vec<f64>,
    /// `σ_{j+1}/σ_j` for the middle state `i = j + 2` (1 up to `xp″`).
    shift: Vec<f64>,
    /// `σ_j` ([`Interface::realization_scales`]).
    scales: Vec<f64>,
    /// `p_m h_l`, `l < m` ([`Interface::scaled_markov`]).
    markov: Vec<f64>,
    /// `Dp` coefficients below the leading one times the scales, `p_j σ_j`.
    d_p: Vec<f64>,
    /// Leading coefficient times the last scale, `p_m σ_{m−1}`.
    p_m: f64,
    /// The specimen force's filter `dc(s) = d₀ + d₁ s` (the denominators
    /// upstream of the actuator: controller, compensator, delay).
    d_ctrl: [f64; 2],
}

impl DuffingHybrid {
    /// Build the hybrid from the structure, the interface and the CSI weight.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a CSI term with an actuator other than the
    /// spring–mass–damper or a force filter of degree above 1, or `‖L‖∞` above [`MAX_STIFFNESS`].
    pub fn new(structure: DuffingReference, interface: Interface, csi: f64) -> Result<Self> {
        let m = interface.order();
        let dc = &interface.d_c;
        // The force path: the specimen's force loads the actuator mass, so
        // `Dg xp = Ng ũ − w f` with ũ the delayed command, and closing the loop
        // multiplies `f` by the denominators of K, C and the delay.
        let den = interface
            .compensator
            .transfer_function()
            .den
            .mul(&interface.controller.transfer_function().cancel_origin().den)
            .mul(&interface.delay.transfer_function().den);
        if csi != 0.0 && !matches!(interface.actuator, super::Actuator::SpringMassDamper { .. }) {
            return Err(Error::invalid(
                "csi",
                short(csi),
                "0 unless the actuator is the spring-mass-damper (--actuator smd), the \
                 one whose mass the specimen force is modelled to load",
            ));
        }
        if csi != 0.0 && den.degree() > 1 {
            return Err(Error::invalid(
                "csi",
                short(csi),
                "0 unless the controller's denominator has degree <= 1 (P, PI, PID) \
                 and there is no compensator or delay",
            ));
        }
        // The interface cancels a factor s of a springless actuator (`Ka = 0`);
        // the specimen's force, entering the actuator directly, does not have
        // it: `s (Ma s + γa) xp + w f = γa s u` keeps a pole at s = 0 (a drift
        // under a steady force).
        let actuator = interface.actuator.transfer_function();
        if csi != 0.0 && actuator.cancel_origin() != actuator {
            return Err(Error::invalid(
                "csi",
                short(csi),
                "0 for an actuator without a spring (k_a = 0): the specimen's force \
                 would drift it, a closed-loop pole at s = 0",
            ));
        }
        let markov = interface.scaled_markov();
        let scales = interface.realization_scales();
        let p_m = interface.d_p.coefficient(m);
        let mut inject = vec![0.0; m + 2];
        let mut shift = vec![1.0; m + 2];
        for i in 3..m + 1 {
            inject[i] = markov[i - 3] / p_m / scales[i - 2];
            shift[i] = scales[i - 1] / scales[i - 2];
        }
        let hybrid = DuffingHybrid {
            structure,
            csi,
            n: 2 + m,
            d_c: [dc.coefficient(0), dc.coefficient(1)],
            g_last: markov[m - 2],
            inject,
            shift,
            markov,
            d_p: (0..m)
                .map(|i| interface.d_p.coefficient(i) * scales[i])
                .collect(),
            p_m: p_m * scales[m - 1],
            scales,
            d_ctrl: [den.coefficient(0), den.coefficient(1)],
            interface,
        };
        let l = hybrid.linear_part().unwrap_or_default();
        let norm = (0..hybrid.n)
            .map(|r| {
                l[r * hybrid.n..(r + 1) * hybrid.n]
                    .iter()
                    .map(|v| v.abs())
                    .sum::<f64>()
            })
            .fold(0.0, f64::max);
        if !(norm <= MAX_STIFFNESS) {
            return Err(Error::invalid(
                "interface",
                format!("{norm:.3e} for ‖L‖∞ (Dp(s) = {})", hybrid.interface.d_p),
                "‖L‖∞ <= 1e12, the stiffness hybridsim's solvers are verified to",
            ));
        }
        Ok(hybrid)
    }

    /// `xc″` from (D1) and the specimen force `f = k3 xp³`.
    #[inline]
    fn computed_acceleration(&self, tau: f64, x: &[f64]) -> (f64, f64) {
        let s = &self.structure;
        let f = s.k3 * x[2] * x[2] * x[2];
        let a = (s.force * (s.omega * tau).cos() - s.c * x[1] - s.k * x[0] - f) / s.m;
        (a, f)
    }

    /// `∂f/∂xp = 3 k3 xp²` and `∂ḟ/∂xp = 6 k3 xp xp′` (`ḟ = 3 k3 xp² xp′`,
    /// whose `∂/∂xp′` is the first).
    #[inline]
    fn force_gradients(&self, x: &[f64]) -> (f64, f64) {
        let k3 = self.structure.k3;
        (3.0 * k3 * x[2] * x[2], 6.0 * k3 * x[2] * x[3])
    }
}

impl RigidStart for DuffingHybrid {
    /// `xc = xp = x0`, `xc′ = xp′ = v0` at `τ = 0`, the specimen's higher
    /// derivatives at rest and the computed piece's beyond `xc″` (from (D1)):
    /// `y_j = −h_{j−2} xc″(0)` (0 for the paper's interface).
    ///
    /// With an actuator delay (`τd > 0`) the state a rig at rest before
    /// `τ = 0` leaves instead, the history of the exact delay
    /// ([`Interface::delayed_rest_start`](super::Interface::delayed_rest_start)).
    fn rigid_start(&self, position: f64, velocity: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.n];
        x[0] = position;
        x[1] = velocity;
        if self.interface.delay.tau > 0.0 {
            x[2..].copy_from_slice(&self.interface.delayed_rest_start(
                position,
                velocity,
                &self.markov,
                &self.scales,
            ));
            return x;
        }
        x[2] = position;
        x[3] = velocity;
        if self.n > 4 && self.markov.iter().any(|&g| g != 0.0) {
            let (a, _) = self.computed_acceleration(0.0, &x);
            let p_m = self.interface.d_p.coefficient(self.n - 2);
            for (j, slot) in x.iter_mut().enumerate().skip(4) {
                let h = self.markov[j - 4] / p_m;
                if h != 0.0 {
                    *slot = -h * a / self.scales[j - 2];
                }
            }
        }
        x
    }
}

impl System for DuffingHybrid {
    fn dim(&self) -> usize {
        self.n
    }

    fn rhs(&self, tau: f64, x: &[f64], dxdt: &mut [f64]) {
        let n = self.n;
        let s = &self.structure;
        let (a_c, f) = self.computed_acceleration(tau, x);
        let mut top = self.d_c[0] * x[0] + self.d_c[1] * x[1] + self.g_last * a_c;
        for (i, p) in self.d_p.iter().enumerate() {
            top -= p * x[2 + i];
        }
        if self.csi != 0.0 {
            let f_dot = 3.0 * s.k3 * x[2] * x[2] * x[3];
            top -= self.csi * (self.d_ctrl[1] * f_dot + self.d_ctrl[0] * f);
        }
        dxdt[0] = x[1];
        dxdt[1] = a_c;
        dxdt[2..n - 1].copy_from_slice(&x[3..n]);
        for i in 3..n - 1 {
            if self.shift[i] != 1.0 {
                dxdt[i] *= self.shift[i];
            }
            if self.inject[i] != 0.0 {
                dxdt[i] += self.inject[i] * a_c;
            }
        }
        dxdt[n - 1] = top / self.p_m;
    }

    /// Rows 0 and the shift rows are constant; row 1 is `∇xc″`, the middle
    /// rows add `h ∇xc″`, row n−1 is `∇ẏ_{m−1}`.
    fn jacobian(&self, _tau: f64, x: &[f64], jac: &mut [f64]) {
        let n = self.n;
        let s = &self.structure;
        let (g, h) = self.force_gradients(x);
        jac[..n * n].iter_mut().for_each(|v| *v = 0.0);
        jac[1] = 1.0;
        for i in 2..n - 1 {
            jac[i * n + i + 1] = self.shift[i];
        }
        // ∇xc″ = (−k e₀ − c e₁ − g e₂)/m.
        let grad_a = [-s.k / s.m, -s.c / s.m, -g / s.m];
        jac[n..n + 3].copy_from_slice(&grad_a);
        for i in 3..n - 1 {
            for (j, ga) in grad_a.iter().enumerate() {
                jac[i * n + j] += self.inject[i] * ga;
            }
        }
        let row = &mut jac[(n - 1) * n..];
        row[0] = self.d_c[0];
        row[1] = self.d_c[1];
        for j in 0..3 {
            row[j] += self.g_last * grad_a[j];
        }
        for (i, p) in self.d_p.iter().enumerate() {
            row[2 + i] -= p;
        }
        if self.csi != 0.0 {
            // ∇(d₁ ḟ + d₀ f) = (d₁ h + d₀ g) e₂ + d₁ g e₃.
            row[2] -= self.csi * (self.d_ctrl[1] * h + self.d_ctrl[0] * g);
            row[3] -= self.csi * self.d_ctrl[1] * g;
        }
        row.iter_mut().for_each(|v| *v /= self.p_m);
    }

    /// `∂f/∂τ`: the forcing enters `xc″` and, through it, the middle rows and `ẏ_{m−1}`.
    fn time_derivative(&self, tau: f64, _x: &[f64], dfdt: &mut [f64]) {
        let n = self.n;
        let s = &self.structure;
        dfdt[..n].iter_mut().for_each(|v| *v = 0.0);
        let a_t = -s.force * s.omega * (s.omega * tau).sin() / s.m;
        dfdt[1] = a_t;
        for i in 3..n - 1 {
            dfdt[i] = self.inject[i] * a_t;
        }
        dfdt[n - 1] = self.g_last * a_t / self.p_m;
    }

    /// Only `g = 3 k3 xp²` and `h = 6 k3 xp xp′` vary: `dg = 6 k3 xp v₂`,
    /// `dh = 6 k3 (xp′ v₂ + xp v₃)`.
    fn jacobian_directional(&self, _tau: f64, x: &[f64], v: &[f64], dj: &mut [f64]) {
        let n = self.n;
        let s = &self.structure;
        dj[..n * n].iter_mut().for_each(|d| *d = 0.0);
        let dg = 6.0 * s.k3 * x[2] * v[2];
        let dh = 6.0 * s.k3 * (x[3] * v[2] + x[2] * v[3]);
        dj[n + 2] = -dg / s.m;
        for i in 3..n - 1 {
            dj[i * n + 2] = self.inject[i] * dj[n + 2];
        }
        let row = &mut dj[(n - 1) * n..];
        row[2] = -self.g_last * dg / s.m;
        if self.csi != 0.0 {
            row[2] -= self.csi * (self.d_ctrl[1] * dh + self.d_ctrl[0] * dg);
            row[3] -= self.csi * self.d_ctrl[1] * dg;
        }
        row.iter_mut().for_each(|d| *d /= self.p_m);
    }

    fn jacobian_time_derivative(&self, _tau: f64, _x: &[f64], djdt: &mut [f64]) {
        djdt.iter_mut().for_each(|d| *d = 0.0);
    }

    /// The diagonal of `L`, constant unless `m = 2` puts `xp′` last and the
    /// CSI term `w d₁ ḟ` makes that diagonal entry state-dependent.
    fn constant_trace(&self) -> Option<f64> {
        let n = self.n;
        let varies = n == 4 && self.csi != 0.0 && self.d_ctrl[1] != 0.0 && self.structure.k3 != 0.0;
        if varies {
            return None;
        }
        let mut jac = vec![0.0; n * n];
        self.jacobian(0.0, &vec![0.0; n], &mut jac);
        Some((0..n).map(|i| jac[i * n + i]).sum())
    }

    /// The Jacobian at `xp = 0`, where `f`, `ḟ` and their gradients vanish.
    fn linear_part(&self) -> Option<Vec<f64>> {
        let n = self.n;
        let mut l = vec![0.0; n * n];
        self.jacobian(0.0, &vec![0.0; n], &mut l);
        Some(l)
    }

    /// `x_c, v_c, x_p, v_p`, then `x_p_d{j}` while `y_j = xp^(j)`, `eta_p_d{j}` otherwise.
    fn state_names(&self) -> Vec<String> {
        let mut names: Vec<String> = vec!["x_c".into(), "v_c".into(), "x_p".into(), "v_p".into()];
        for j in 2..self.n - 2 {
            let exact = self.markov[..=j - 2].iter().all(|&g| g == 0.0) && self.scales[j] == 1.0;
            names.push(if exact {
                format!("x_p_d{j}")
            } else {
                format!("eta_p_d{j}")
            });
        }
        names
    }

    /// `v_c` and `v_p` (the layout's pieces).
    fn velocity_indices(&self) -> Vec<usize> {
        vec![1, 3]
    }

    fn forcing_period(&self) -> Option<f64> {
        self.structure.forcing_period()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::checks;

    fn states(n: usize) -> Vec<(f64, Vec<f64>)> {
        let base = [0.7, -0.4, 0.65, -0.3, 1.5, -2.0];
        vec![
            (0.3, base[..n].to_vec()),
            (5.1, base[..n].iter().map(|v| -2.0 * v).collect()),
        ]
    }

    #[test]
    fn jacobians_match_finite_differences_for_pi_pid_massless_and_csi() {
        for (k_d, m_a, csi) in [
            (0.0, 0.5, 0.0),
            (0.2, 0.5, 0.0),
            (0.0, 0.0, 0.0),
            (0.0, 0.5, 1.0),
            (0.2, 0.0, 0.7),
        ] {
            let p = DuffingParameters {
                k_d,
                m_a,
                csi,
                ..DuffingParameters::default()
            };
            let h = p.hybrid().unwrap();
            for (tau, y) in states(h.dim()) {
                let v: Vec<f64> = (0..h.dim()).map(|i| 0.3 - 0.1 * i as f64).collect();
                assert!(
                    checks::jacobian_fd_error(&h, tau, &y) < 1e-7,
                    "{k_d} {m_a} {csi}"
                );
                assert!(
                    checks::second_derivative_fd_error(&h, tau, &y, &v) < 1e-6,
                    "{k_d} {m_a} {csi}"
                );
                if h.constant_trace().is_some() {
                    assert!(checks::constant_trace_error(&h, tau, &y) < 1e-9);
                }
            }
        }
        let r = DuffingParameters::default().reference().unwrap();
        for (tau, y) in states(2) {
            assert!(checks::jacobian_fd_error(&r, tau, &y) < 1e-8);
            assert!(checks::second_derivative_fd_error(&r, tau, &y, &[0.4, -0.9]) < 1e-7);
            assert!(checks::constant_trace_error(&r, tau, &y) < 1e-15);
        }
    }

    #[test]
    fn a_rigid_hybrid_state_reduces_to_the_reference_equation() {
        // With xp = xc, (D1) is the reference's acceleration.
        let p = DuffingParameters::default();
        let (r, h) = (p.reference().unwrap(), p.hybrid().unwrap());
        let x = h.rigid_start(0.8, -0.2);
        let (mut fr, mut fh) = (vec![0.0; 2], vec![0.0; h.dim()]);
        r.rhs(1.7, &[0.8, -0.2], &mut fr);
        h.rhs(1.7, &x, &mut fh);
        assert_eq!(fr[..], fh[..2]);
    }

    /// The realised interface is `T(s)` (as the pendulum's test, with the
    /// linear part at `xp = 0` and the forcing as input): `H_p/H_c = Dc/Dp`
    /// and `(m s² + c s + k) H_c = 1` (D1 without the specimen). PI, PID
    /// (`h₀ ≠ 0`), and PID behind a phase lead with a Padé delay.
    #[test]
    fn the_realised_interface_is_t_of_s() {
        use crate::models::hybrid::tests::moment_response;
        use crate::models::CompensatorKind;
        use num_complex::Complex64;
        let cases = [
            DuffingParameters::default(),
            DuffingParameters {
                k_d: 0.2,
                ..DuffingParameters::default()
            },
            DuffingParameters {
                k_d: 0.01,
                compensator: CompensatorKind::Lead,
                delay: 0.05,
                pade_order: 3.0,
                ..DuffingParameters::default()
            },
        ];
        for p in cases {
            let h = p.hybrid().unwrap();
            let n = h.dim();
            let l = h.linear_part().unwrap();
            let tau = 0.7;
            let mut ft = vec![0.0; n];
            h.time_derivative(tau, &vec![0.0; n], &mut ft);
            // ∂f/∂τ = σ d(F cos Ωτ)/dτ.
            let dforce = -p.force * p.omega * (p.omega * tau).sin();
            let sigma: Vec<f64> = ft.iter().map(|v| v / dforce).collect();
            let t = h.interface.closed_loop();
            for s in [Complex64::new(0.0, 0.5), Complex64::new(-0.3, 4.0)] {
                let x = moment_response(&l, &sigma, s);
                let err = (x[2] / x[0] - t.eval(s)).norm() / t.eval(s).norm();
                assert!(err < 1e-10, "{p:?} at {s}: {err:e}");
                let d1 = (p.m * s * s + p.c * s + p.k) * x[0] - 1.0;
                assert!(d1.norm() < 1e-10, "{d1}");
            }
        }
    }

    #[test]
    fn registry_names_are_the_contract() {
        let names = DuffingParameters::names();
        for name in [
            "m", "c", "k", "k3", "force", "omega", "m_a", "gamma_a", "k_a", "k_p", "k_i", "k_d",
        ] {
            assert!(names.contains(&name), "{name}");
        }
        let e = parse_duffing_config("k33 = 1").unwrap_err().to_string();
        assert!(e.contains("did you mean `k3`"), "{e}");
    }
}
