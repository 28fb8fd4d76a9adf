//! The interface's parts by name — controller, compensator, actuator, delay
//! model — and the transfer functions of the parts beyond the paper: the
//! filtered PID, the phase-lead and polynomial-extrapolation compensators, the
//! Padé delay and the servo-hydraulic actuator of the RTHS benchmark.
//!
//! **The loop** (see [`Interface`](super::Interface)): the computed piece's
//! motion θc is the command; the compensator `K(s)` turns it into the
//! reference `r = K θc` on the computer; the transfer system — controller
//! `C(s)` and actuator `G(s)` in unity feedback, `T0 = C G/(1 + C G)` —
//! reproduces the reference late by the delay τd:
//!
//! `T(s) = θp/θc = K(s) · e^{−s τd} · T0(s)`.
//!
//! This is the delay model of real-time hybrid testing: the achieved
//! displacement is the command delayed (Horiuchi, Inoue, Konno & Namita 1999,
//! *Earthq. Eng. Struct. Dyn.* 28, 1121–1141, who compensate it by
//! extrapolating the command; Wallace, Wagg & Neild 2005, *Proc. R. Soc. A*
//! 461, 3807–3826, who analyse the resulting delay differential equation).
//! The delay lags the whole servo response, not one signal inside the servo
//! loop, so it cannot destabilise `T0`; what it destabilises is the
//! substructuring loop — computed piece, interface, physical piece — whose
//! critical delay `hybridsim interface` reports. The compensator acts on the
//! command, where RTHS compensators sit.

use super::interface::{Polynomial, TransferFunction};
use super::registry::{Choice, ParameterSet};
use crate::choice_enum;
use crate::error::{Error, Result};

choice_enum! {
    /// The controller of the servo loop.
    pub enum ControllerKind as CONTROLLER ("controller", "the servo controller C(s)") {
        /// `C = Kp`.
        P = "p": "proportional, C = Kp",
        /// `C = Kp + Ki/s` (the paper's; with `k_d > 0` the PID below, as before parts existed).
        Pi = "pi": "proportional-integral, C = Kp + Ki/s (the paper's)",
        /// `C = Kp + Ki/s + Kd s/(1 + s/N)`.
        Pid = "pid": "PID with derivative filter, C = Kp + Ki/s + Kd s/(1 + s/N)",
    }
    default Pi = "pi"
}

choice_enum! {
    /// The compensator shaping the command before the servo loop.
    pub enum CompensatorKind as COMPENSATOR ("compensator", "the command compensator K(s)") {
        /// `K = 1`.
        None = "none": "no compensation, K = 1 (the paper's)",
        /// `K = (1 + a T s)/(1 + T s)`.
        Lead = "lead": "phase lead, K = (1 + a T s)/(1 + T s)",
        /// `K = Σ_{j≤n} (τc s)^j/j! / (1 + τf s)^n`.
        Extrapolation = "extrapolation": "polynomial extrapolation (Horiuchi et al. 1999), K = sum_j (tc s)^j/j! / (1 + tf s)^n",
    }
    default None = "none"
}

choice_enum! {
    /// The actuator (transfer system).
    pub enum ActuatorKind as ACTUATOR ("actuator", "the actuator G(s)") {
        /// `G = (γa s + Ka)/(Ma s² + γa s + Ka)`.
        Smd = "smd": "spring-mass-damper, G = (ga s + Ka)/(Ma s^2 + ga s + Ka) (the paper's)",
        /// `G = Ka/(γa s + Ka)`.
        Massless = "massless": "massless spring driving a damper, first order, G = Ka/(ga s + Ka)",
        /// The servo-hydraulic actuator of the RTHS benchmark.
        RthsBenchmark = "rths-benchmark": "servo-hydraulic RTHS benchmark (Silva et al. 2020), G = a1b0/((s^2 + b1 s + b2)(ks (s + a3) + a2 s))",
    }
    default Smd = "smd"
}

choice_enum! {
    /// How the delay `e^{−s τd}` enters the model.
    pub enum DelayModel as DELAY_MODEL ("delay_model", "how the actuator delay is modelled") {
        /// Its Padé approximant of order `K` (a rational part of the loop).
        Pade = "pade": "Pade approximant of order --pade-order, a rational part of T(s)",
        /// The delay itself: the command read τd in the past (method of steps).
        Exact = "exact": "the exact delay, the command read tau_d in the past (method of steps)",
    }
    default Pade = "pade"
}

/// Refuse `delay_model = exact` with `τd > 0` where a model's ODE hybrid is
/// asked for: it realises the delay as its Padé approximant, and an exact
/// delay needs the method-of-steps integrator (the interface's
/// [`DelaySplit`](super::DelaySplit)); never silently the Padé.
///
/// # Errors
/// [`Error::InvalidParameter`] naming `delay_model`.
pub fn refuse_exact_delay<P: ParameterSet>(p: &P) -> Result<()> {
    let exact = p.get_choice("delay_model") == Some(DelayModel::Exact.name());
    if exact && p.get("delay").is_some_and(|d| d > 0.0) {
        return Err(Error::invalid(
            "delay_model",
            "exact",
            "pade for the ODE hybrid, which integrates the delay as its Padé approximant \
             (the exact delay needs the method-of-steps integrator)",
        ));
    }
    Ok(())
}

/// Refuse a hybrid that diverges whatever its state
/// ([`Interface::refuse_unstable_loop`](super::Interface::refuse_unstable_loop)
/// on the model's [`inertial_loop`](super::SplitSystem::inertial_loop)); a
/// model without one is not checked.
///
/// # Errors
/// [`Error::UnstableHybrid`]; as the model's `interface()`.
pub fn refuse_unstable_hybrid<M: super::SplitSystem>(m: &M) -> Result<()> {
    match m.inertial_loop() {
        Some(p) => m.interface()?.refuse_unstable_loop(&p),
        None => Ok(()),
    }
}

/// The diagonal `[K/K]` Padé approximant of `e^{−s τ}`:
/// `P_K(−s τ)/P_K(s τ)`, `P_K(x) = Σ_{j=0}^{K} (2K − j)! K! / ((2K)! j! (K − j)!) x^j`
/// (Baker & Graves-Morris, *Padé Approximants*, 2nd ed., §1.2; Golub & Van
/// Loan, *Matrix Computations*, §9.3.1). All-pass: `|P_K(−iωτ)/P_K(iωτ)| = 1`;
/// its phase error is `O((ωτ)^{2K+1})`. `τ = 0` gives exactly `1/1`.
pub fn pade_delay(tau: f64, order: usize) -> TransferFunction {
    if tau == 0.0 || order == 0 {
        return TransferFunction::one();
    }
    let k = order;
    // c_j = (2K − j)! K! / ((2K)! j! (K − j)!), by the ratio
    // c_{j+1}/c_j = (K − j) / ((2K − j)(j + 1)).
    let mut c = vec![1.0f64; k + 1];
    for j in 0..k {
        c[j + 1] = c[j] * (k - j) as f64 / (((2 * k - j) * (j + 1)) as f64);
    }
    let scaled = |sign: f64| {
        Polynomial::new(
            c.iter()
                .enumerate()
                .map(|(j, cj)| cj * (sign * tau).powi(j as i32))
                .collect(),
        )
    };
    TransferFunction {
        num: scaled(-1.0),
        den: scaled(1.0),
    }
}

/// The phase-lead compensator `K(s) = (1 + a T s)/(1 + T s)` (Ogata, *Modern
/// Control Engineering*, 5th ed., §7-11): for `a > 1` its phase is positive,
/// at most `arcsin((a − 1)/(a + 1))` at `ω = 1/(T√a)`, and for `ωT ≪ 1` it is
/// `≈ (a − 1) T ω`, the phase of a prediction `e^{+s (a−1) T}`: it cancels a
/// delay `τd ≈ (a − 1) T` at low frequencies.
pub fn lead(a: f64, t: f64) -> TransferFunction {
    TransferFunction {
        num: Polynomial::new(vec![1.0, a * t]),
        den: Polynomial::new(vec![1.0, t]),
    }
}

/// The polynomial-extrapolation delay compensator in continuous time:
/// `K(s) = (Σ_{j=0}^{n} (τc s)^j / j!) / (1 + τf s)^n`.
///
/// Horiuchi et al. (1999, *Earthq. Eng. Struct. Dyn.* 28, 1121–1141) send
/// the actuator the command extrapolated τc ahead by the degree-`n` Lagrange
/// polynomial through the last `n + 1` samples. As the sample interval tends
/// to 0 that polynomial tends to the degree-`n` Taylor polynomial of the
/// command at the present time, so the extrapolation tends to
/// `Σ_{j≤n} τc^j θc^(j)/j!`, whose transfer function is the truncated series
/// of the predictor `e^{+s τc}`. That is improper (it differentiates `n`
/// times); the `n`-fold low-pass `(1 + τf s)^{−n}` makes it proper, as the
/// derivative filter makes a PID proper, at the cost of a lag `≈ n τf ω`:
/// the net low-frequency phase lead is `≈ (τc − n τf) ω`.
pub fn extrapolation(tau_c: f64, order: usize, tau_f: f64) -> TransferFunction {
    let mut num = vec![1.0f64; order + 1];
    for j in 1..=order {
        num[j] = num[j - 1] * tau_c / j as f64;
    }
    let filter = Polynomial::new(vec![1.0, tau_f]);
    let mut den = Polynomial::new(vec![1.0]);
    for _ in 0..order {
        den = den.mul(&filter);
    }
    TransferFunction {
        num: Polynomial::new(num),
        den,
    }
}

/// The servo-hydraulic actuator of the RTHS benchmark (Silva, Gomez,
/// Maghareh, Dyke, Spencer, *Mech. Syst. Signal Process.* 135 (2020) 106381;
/// the model of Maghareh, Silva & Dyke, MSSP 100 (2018) 398–414), from the
/// valve command to the piston displacement against a specimen of stiffness
/// `ks`, in physical time `t` (seconds):
///
/// servo-valve `a1β0/(s² + β1 s + β2)`, actuator `1/(s + a3)` closed by the
/// control–structure interaction `a2 s` (the specimen's velocity feeding back
/// into the chamber pressure), the force acting on `ks`:
///
/// `G(s_t) = a1β0 / ((s_t² + β1 s_t + β2)(ks (s_t + a3) + a2 s_t))`.
///
/// **Time scaling.** The hybrid runs in the non-dimensional time
/// `τ = t √(g/ℓ)` (paper Eq. 22a), so `s_t = s_τ / t_u` with the time unit
/// `t_u = √(ℓ/g)` seconds (`rths_time_unit`, 0.3193 s for ℓ = 1 m).
/// Multiplying numerator and denominator by `t_u³`:
///
/// `G(s_τ) = a1β0 t_u³ / ((s_τ² + β1 t_u s_τ + β2 t_u²)((ks + a2) s_τ + ks a3 t_u))`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RthsActuator {
    /// Servo-valve gain product `a1β0` (s⁻³ · m/V, as published).
    pub a1_beta0: f64,
    /// Servo-valve damping coefficient `β1` (s⁻¹).
    pub beta1: f64,
    /// Servo-valve stiffness coefficient `β2` (s⁻²).
    pub beta2: f64,
    /// Control–structure interaction coefficient `a2` (N/m).
    pub a2: f64,
    /// Actuator leakage coefficient `a3` (s⁻¹).
    pub a3: f64,
    /// Specimen stiffness `ks` (N/m).
    pub k_s: f64,
    /// Seconds per unit of non-dimensional time, `t_u = √(ℓ/g)`.
    pub time_unit: f64,
}

impl RthsActuator {
    /// `G(s_τ)` in the model's non-dimensional time (see the type's docs).
    pub fn transfer_function(&self) -> TransferFunction {
        let t = self.time_unit;
        let valve = Polynomial::new(vec![self.beta2 * t * t, self.beta1 * t, 1.0]);
        let piston = Polynomial::new(vec![self.k_s * self.a3 * t, self.k_s + self.a2]);
        TransferFunction {
            num: Polynomial::new(vec![self.a1_beta0 * t * t * t]),
            den: valve.mul(&piston),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    #[test]
    fn choice_names_round_trip_and_suggest() {
        for &k in ControllerKind::ALL {
            assert_eq!(ControllerKind::parse(k.name()).unwrap(), k);
        }
        assert_eq!(ActuatorKind::RthsBenchmark.name(), "rths-benchmark");
        assert_eq!(ControllerKind::default().name(), CONTROLLER.default);
        assert_eq!(CompensatorKind::default().name(), COMPENSATOR.default);
        assert_eq!(ActuatorKind::default().name(), ACTUATOR.default);
        assert_eq!(DelayModel::default().name(), DELAY_MODEL.default);
        let e = ActuatorKind::parse("rths-benchmrk")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("invalid actuator = rths-benchmrk")
                && e.contains("did you mean `rths-benchmark`"),
            "{e}"
        );
    }

    /// The phase of the Padé approximant matches `−ωτd` to 1e-6 at
    /// `ωτd ≤ 1` for order ≥ 4, and its magnitude is 1 (all-pass).
    #[test]
    fn pade_phase_matches_the_delay_for_order_four_and_up() {
        for order in 4..=10 {
            for tau in [0.02, 0.5, 3.0] {
                let p = pade_delay(tau, order);
                for x in [0.01, 0.1, 0.5, 0.9, 1.0] {
                    let omega = x / tau;
                    let v = p.eval(Complex64::new(0.0, omega));
                    assert!((v.norm() - 1.0).abs() < 1e-13, "{order} {tau} {x}");
                    let err = (v.arg() + omega * tau).abs();
                    assert!(err < 1e-6, "order {order}, ωτ = {x}: phase error {err:e}");
                }
            }
        }
        // Order 1 is (1 − sτ/2)/(1 + sτ/2), by hand.
        let p = pade_delay(0.2, 1);
        assert_eq!(p.num.coefficients, vec![1.0, -0.1]);
        assert_eq!(p.den.coefficients, vec![1.0, 0.1]);
        // Order 2: (1 − x/2 + x²/12)/(1 + x/2 + x²/12).
        let p = pade_delay(1.0, 2);
        assert_eq!(p.den.coefficients, vec![1.0, 0.5, 1.0 / 12.0]);
        // The approximation improves with the order: order 3 misses 1e-6 at ωτ = 1.
        let v = pade_delay(1.0, 3).eval(Complex64::new(0.0, 1.0));
        assert!((v.arg() + 1.0).abs() > 1e-6);
        assert_eq!(pade_delay(0.0, 6), TransferFunction::one());
    }

    #[test]
    fn compensators_lead_as_their_formulas_say() {
        // Lead: phase arctan(aTω) − arctan(Tω), by hand at a = 3, T = 0.1, ω = 2.
        let k = lead(3.0, 0.1).eval(Complex64::new(0.0, 2.0));
        let expect = (0.6f64).atan() - (0.2f64).atan();
        assert!((k.arg() - expect).abs() < 1e-15);
        // Extrapolation, n = 2: (1 + τc s + τc² s²/2)/(1 + τf s)², by hand.
        let e = extrapolation(0.04, 2, 0.005);
        assert_eq!(e.num.coefficients, vec![1.0, 0.04, 0.04 * 0.04 / 2.0]);
        assert_eq!(e.den.coefficients, vec![1.0, 0.01, 0.005 * 0.005]);
        // Low-frequency phase lead ≈ (τc − n τf) ω.
        let w = 1e-3;
        let phase = e.eval(Complex64::new(0.0, w)).arg();
        assert!(
            (phase / w - (0.04 - 2.0 * 0.005)).abs() < 1e-6,
            "{}",
            phase / w
        );
    }
}
