//! Integrator tests on the paper's hybrid pendulum (the model proper, from
//! `models/`): DP5 against Rodas5P in units of the tolerance, the limit of a
//! tight interface, and frozen step/evaluation counts.

use super::test_problems::{hybrid, options};
use super::{integrate_to, make_stepper, sample_at, uniform_times, Solver, StepStats, Trajectory};
use crate::models::{Interface, Parameters};
use crate::system::System;

fn sample<S: System>(sys: &S, y0: &[f64], solver: Solver, tol: f64, times: &[f64]) -> Trajectory {
    let mut st = make_stepper(solver, sys, times[0], y0, &[], options(tol)).unwrap();
    sample_at(st.as_mut(), times).unwrap()
}

/// `max_{samples} |a_i − b_i| / (atol + rtol |b_i|)` for each component `i`
/// (b is the reference).
fn error_in_tolerance_units(a: &Trajectory, b: &Trajectory, tol: f64) -> Vec<f64> {
    let mut out = vec![0.0_f64; a.dim];
    for ((_, x), (_, y)) in a.iter().zip(b.iter()) {
        for i in 0..a.dim {
            out[i] = out[i].max((x[i] - y[i]).abs() / (tol + tol * y[i].abs()));
        }
    }
    out
}

#[test]
fn stiff_and_dp5_agree_on_hybrid_in_tolerance_units() {
    // μ̄ = 0.7 (periodic), τ ∈ [0, 200] sampled every 1 (dense output),
    // rtol = atol = 1e-8, against a DP5 reference at 1e-11; errors per
    // component in units of atol + rtol |y|.
    //
    // Slow states (θc, θc', θp, θp'): measured ≤ 0.005 (DP5) and ≤ 0.008
    // (Rodas5P); bound 0.05 — after 200 time units the global error must stay
    // a small fraction of the local tolerance on this stable orbit. A wrong
    // stage coefficient, a stale Jacobian or a mis-ordered error estimate
    // breaks it by orders of magnitude.
    //
    // θp'' (the stiff interface mode, relaxation time 1/2365): its global error
    // is its last local error, so it sits at the tolerance itself — measured 1.6
    // (DP5) and 1.5 (Rodas5P). Bound √5: the RMS norm over 5 components accepts
    // a step whose error lies in one component of at most √5 tolerance units.
    const SLOW_BOUND: f64 = 0.05;
    let stiff_bound = 5f64.sqrt();
    let sys = hybrid(0.7);
    let y0 = sys.initial_state(0.0, 0.0);
    let times = uniform_times(0.0, 200.0, 1.0).unwrap();
    let reference = sample(&sys, &y0, Solver::Dp5, 1e-11, &times);
    let dp5 = sample(&sys, &y0, Solver::Dp5, 1e-8, &times);
    let stiff = sample(&sys, &y0, Solver::Stiff, 1e-8, &times);
    let e_dp5 = error_in_tolerance_units(&dp5, &reference, 1e-8);
    let e_stiff = error_in_tolerance_units(&stiff, &reference, 1e-8);
    let e_mutual = error_in_tolerance_units(&stiff, &dp5, 1e-8);
    let stiff_ref = error_in_tolerance_units(
        &sample(&sys, &y0, Solver::Stiff, 1e-11, &times),
        &reference,
        1e-8,
    );
    eprintln!("tolerance units per component (θc, θc', θp, θp', θp''):");
    eprintln!("  DP5 1e-8 vs ref      {e_dp5:?}");
    eprintln!("  Rodas5P 1e-8 vs ref  {e_stiff:?}");
    eprintln!("  Rodas5P vs DP5       {e_mutual:?}");
    eprintln!("  Rodas5P 1e-11 vs ref {stiff_ref:?}");
    let check = |name: &str, e: &[f64], factor: f64| {
        for (i, &v) in e.iter().enumerate() {
            let bound = factor * if i < 4 { SLOW_BOUND } else { stiff_bound };
            assert!(v < bound, "{name}, component {i}: {v} ≥ {bound} ({e:?})");
        }
    };
    check("DP5", &e_dp5, 1.0);
    check("Rodas5P", &e_stiff, 1.0);
    // The two solvers' errors add at worst.
    check("Rodas5P vs DP5", &e_mutual, 2.0);
    // The comparison is not vacuous: the reference agrees with an independent
    // Rodas5P reference at 1e-11 to a small fraction of the 1e-8 tolerance.
    assert!(stiff_ref.iter().all(|&v| v < 0.01), "{stiff_ref:?}");
}
/// Largest deviation of the hybrid from the reference on `times`:
/// `max(|θc − θ|, |θp − θ|, |θc' − θ'|, |θp' − θ'|)`.
fn hybrid_reference_deviation(k_p: f64, k_i: f64, times: &[f64]) -> f64 {
    let p = Parameters {
        mu_bar: 0.7,
        k_p,
        k_i,
        ..Parameters::default()
    };
    let interface = Interface::paper(p.m_a, p.gamma_a, p.k_a, k_p, k_i)
        .unwrap_or_else(|e| panic!("Kp = {k_p}, Ki = {k_i} must be Hurwitz: {e}"));
    assert!(interface.poles().iter().all(|s| s.re < 0.0));
    let hyb = p.hybrid().unwrap();
    let reference = p.reference().unwrap();
    let h = sample(
        &hyb,
        &hyb.initial_state(0.0, 0.0),
        Solver::Stiff,
        1e-9,
        times,
    );
    let r = sample(&reference, &[0.0, 0.0], Solver::Stiff, 1e-9, times);
    h.iter()
        .zip(r.iter())
        .map(|((_, x), (_, y))| {
            [x[0] - y[0], x[2] - y[0], x[1] - y[1], x[3] - y[1]]
                .iter()
                .fold(0.0_f64, |m, d| m.max(d.abs()))
        })
        .fold(0.0, f64::max)
}

/// `|T(iΩ) − 1|` at the forcing frequency Ω = 1 for the paper's interface with gains `(Kp, Ki)`.
fn interface_error(k_p: f64, k_i: f64) -> f64 {
    let t = Interface::paper(0.5, 25.0, 12.5, k_p, k_i)
        .unwrap()
        .closed_loop()
        .eval(num_complex::Complex64::new(0.0, 1.0));
    (t - 1.0).norm()
}

#[test]
fn tight_interface_makes_hybrid_approach_reference() {
    // θp = T(s) θc with T − 1 = −s (Ma s² + γa s + Ka)/Dp(s): at the forcing
    // frequency |T(i) − 1| ≈ 0.09, 9e-3, 9e-4, 9e-5 for (Kp, Ki) = (10, 3),
    // (100, 30), (1000, 300), (10⁴, 3000) — the interface error falls like 1/Kp.
    // On a stable periodic orbit (μ̄ = 0.7) the hybrid is a small perturbation
    // of the reference, so its deviation (max over τ ∈ [0, 100] of |θc − θ|,
    // |θp − θ|, |θc' − θ'|, |θp' − θ'|) must fall in proportion. Rodas5P is
    // L-stable, so the fast interface pole (≈ −2.3e6 at Kp = 10⁴) costs it
    // nothing; DP5 would need ≈ 10⁸ steps.
    //
    // Required: (i) monotone, at least 3× per decade of gain (measured ≈ 9–10×);
    // (ii) first order: the sensitivity deviation / |T(i) − 1| is the same for
    // all four loops within 10 % (measured 7.46 ± 0.3 %; a regime change, e.g.
    // landing on another attractor, breaks it); (iii) the tightest loop is within 1e-3 rad
    // (0.06°) of the reference, against O(1) swings of the pendulum.
    let times = uniform_times(0.0, 100.0, 0.25).unwrap();
    let gains = [(10.0, 3.0), (100.0, 30.0), (1000.0, 300.0), (1e4, 3000.0)];
    let deviations: Vec<f64> = gains
        .iter()
        .map(|&(k_p, k_i)| hybrid_reference_deviation(k_p, k_i, &times))
        .collect();
    let sensitivities: Vec<f64> = gains
        .iter()
        .zip(&deviations)
        .map(|(&(k_p, k_i), d)| d / interface_error(k_p, k_i))
        .collect();
    eprintln!("gains {gains:?}\n  deviations {deviations:?}\n  sensitivities {sensitivities:?}");
    for w in deviations.windows(2) {
        assert!(w[1] < w[0] / 3.0, "not shrinking: {deviations:?}");
    }
    let (lo, hi) = sensitivities
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), &s| {
            (lo.min(s), hi.max(s))
        });
    assert!(hi / lo < 1.1, "not first order: {sensitivities:?}");
    assert!(deviations[3] < 1e-3, "final deviation {deviations:?}");
}

/// Work of one run of `solver` on the hybrid at μ̄ = 0.7 over τ ∈ [0, 100], tol 1e-7.
fn work_snapshot(solver: Solver) -> StepStats {
    let sys = hybrid(0.7);
    let mut st = make_stepper(
        solver,
        &sys,
        0.0,
        &sys.initial_state(0.0, 0.0),
        &[],
        options(1e-7),
    )
    .unwrap();
    integrate_to(st.as_mut(), 100.0).unwrap();
    st.stats()
}

// Snapshots of step control: any change to the controller, error norm,
// initial step or tableau shows here. Update the numbers deliberately (and say
// why in the commit); a change of a few steps can also come from a different
// platform libm (sin/cos) and is harmless.

#[test]
fn rodas5p_work_snapshot_hybrid_mu_0_7() {
    assert_eq!(
        work_snapshot(Solver::Stiff),
        StepStats {
            accepted: 3468,
            rejected: 143,
            rhs_evals: 28746,
            jacobian_evals: 3468,
            factorizations: 3611,
            linear_solves: 28888,
            matrix_functions: 0,
        }
    );
}

#[test]
fn dp5_work_snapshot_hybrid_mu_0_7() {
    assert_eq!(
        work_snapshot(Solver::Dp5),
        StepStats {
            accepted: 89219,
            rejected: 90,
            rhs_evals: 535856,
            jacobian_evals: 0,
            factorizations: 0,
            linear_solves: 0,
            matrix_functions: 0,
        }
    );
}

/// Largest slow-state deviation (θc, θc', θp, θp') of the exponential method at
/// tol 1e-7 from Rodas5P at 1e-11 on τ ∈ [0, 3], for actuator mass `m_a`.
fn exponential_error_at_actuator_mass(m_a: f64) -> f64 {
    let sys = Parameters {
        m_a,
        ..Parameters::default()
    }
    .hybrid()
    .unwrap();
    let y0 = sys.initial_state(0.0, 0.0);
    let times = uniform_times(0.0, 3.0, 0.5).unwrap();
    let reference = sample(&sys, &y0, Solver::Stiff, 1e-11, &times);
    let exp = sample(&sys, &y0, Solver::Exp, 1e-7, &times);
    exp.iter()
        .zip(reference.iter())
        .flat_map(|((_, a), (_, b))| (0..4).map(move |i| (a[i] - b[i]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn fast_interface_edge_of_the_envelope() {
    // Ma = 2e-9 puts ‖L‖∞ at 8.1e11, just inside `MAX_STIFFNESS`. The
    // exponential method treats gravity explicitly, and its coupling into the
    // interface row grows like 1/Ma; inside the envelope its error must stay
    // within the bound that held at the paper's Ma = 0.5 before the fast mode
    // was set in closed form (2e-5). Measured 2.0e-8 at Ma = 0.5
    // and 6.2e-6 at Ma = 2e-9 (one fast mode, λ = −5.9e11; why the edge is
    // 300× worse than the paper's Ma is not analysed); before: 6.9e-6 and
    // 1.6e-5, and outside, at Ma = 3e-10, 1.6e-4.
    let fast = Parameters {
        m_a: 2e-9,
        ..Parameters::default()
    }
    .hybrid()
    .unwrap();
    let norm = fast.linear_part_norm();
    assert!(
        norm > 0.5 * crate::models::hybrid::MAX_STIFFNESS
            && norm <= crate::models::hybrid::MAX_STIFFNESS,
        "{norm:e}"
    );
    let paper = exponential_error_at_actuator_mass(0.5);
    let edge = exponential_error_at_actuator_mass(2e-9);
    eprintln!("exp error: Ma = 0.5 → {paper:.2e}, Ma = 2e-9 → {edge:.2e}");
    assert!(paper < 1e-7, "{paper:e}");
    assert!(edge < 2e-5, "{edge:e} vs {paper:e}");
}

#[test]
fn dp5_stability_bound_is_a_lower_bound_and_refuses_hopeless_spans() {
    // Paper parameters: DP5 is stability-limited on the −2365 mode, and the
    // bound from the trace, R n / |tr J| = 4·5/2366 = 8.5e-3, must not exceed
    // the steps it actually takes (measured mean step ≈ 1.4e-3).
    let sys = hybrid(0.7);
    let y0 = sys.initial_state(0.0, 0.0);
    let mut st = make_stepper(Solver::Dp5, &sys, 0.0, &y0, &[], options(1e-7)).unwrap();
    let bound = st.stable_step_bound().unwrap();
    assert!((bound - 20.0 / sys.jacobian_trace().abs()).abs() < 1e-15);
    integrate_to(st.as_mut(), 200.0).unwrap();
    let steps = st.stats().accepted + st.stats().rejected;
    assert!(steps as f64 >= 200.0 / bound, "{steps} < {}", 200.0 / bound);
    // Ma = 1e-6 (|tr J| = 1.2e9): at least 1.8e8 steps to τ = 3, over the
    // budget of 1e8; refused before the first step.
    let stiff = Parameters {
        m_a: 1e-6,
        ..Parameters::default()
    }
    .hybrid()
    .unwrap();
    let mut st = make_stepper(Solver::Dp5, &stiff, 0.0, &y0, &[], options(1e-7)).unwrap();
    let err = integrate_to(st.as_mut(), 3.0).unwrap_err();
    assert!(
        matches!(
            err,
            crate::error::IntegrationError::BeyondStabilityBudget { .. }
        ),
        "{err}"
    );
    assert_eq!(st.stats().accepted + st.stats().rejected, 0);
    // The implicit solvers have no such bound.
    let st = make_stepper(Solver::Stiff, &stiff, 0.0, &y0, &[], options(1e-7)).unwrap();
    assert!(st.stable_step_bound().is_none());
}
