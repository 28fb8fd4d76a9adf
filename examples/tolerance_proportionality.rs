//! Tolerance proportionality of the solvers on both hybrid models.
//!
//! ```text
//! cargo run --release --example tolerance_proportionality -- [solver ...]
//! ```
//!
//! For the hybrid pendulum (μ̄ = 0.7 periodic, μ̄ = 1.2 chaotic) and the hybrid
//! Duffing oscillator (F = 0.2 periodic, F = 0.5 chaotic, the defaults
//! otherwise), from the rigid rest state: for rtol = atol = tol ∈ {1e-5, …,
//! 1e-11}, the largest error over every state component (θp'' included) at the
//! samples τ = 0, 0.5, 1, … up to the horizon, against Rodas5P at 1e-13
//! (checked against DP5 at 1e-13), divided by tol. The horizon is τ = 100 for
//! the periodic cases and τ = 20 for the chaotic ones, where two runs
//! separate like e^{λ1 τ} and a longer horizon measures chaos, not the solver.

use hybridsim::integrate::{
    make_stepper, sample_at, uniform_times, Solver, StepperOptions, Tolerances, Trajectory,
};
use hybridsim::models::{DuffingParameters, Parameters};
use hybridsim::System;
use std::time::Instant;

fn run<S: System>(
    sys: &S,
    y0: &[f64],
    solver: Solver,
    tol: f64,
    t_end: f64,
) -> (Trajectory, u64, f64) {
    let options = StepperOptions {
        tolerances: Tolerances {
            rtol: tol,
            atol: tol,
        },
        ..StepperOptions::default()
    };
    let times = uniform_times(0.0, t_end, 0.5).expect("grid");
    let start = Instant::now();
    let mut st = make_stepper(solver, sys, 0.0, y0, &[], options).expect("stepper");
    let traj = sample_at(st.as_mut(), &times).expect("integration");
    (traj, st.stats().accepted, start.elapsed().as_secs_f64())
}

fn max_diff(a: &Trajectory, b: &Trajectory) -> f64 {
    (0..a.len())
        .flat_map(|s| {
            a.sample(s)
                .iter()
                .zip(b.sample(s))
                .map(|(x, y)| (x - y).abs())
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max)
}

fn table<S: System>(name: &str, sys: &S, y0: &[f64], t_end: f64, solvers: &[Solver]) {
    let (reference, _, _) = run(sys, y0, Solver::Stiff, 1e-13, t_end);
    let (check, _, _) = run(sys, y0, Solver::Dp5, 1e-13, t_end);
    println!(
        "\n### {name}, τ ≤ {t_end} (reference Rodas5P 1e-13; DP5 1e-13 agrees to {:.1e})\n",
        max_diff(&reference, &check)
    );
    print!("| tol |");
    for s in solvers {
        print!(" {s} err/tol | {s} steps | {s} ms |");
    }
    println!();
    println!("|---|{}", "---|---|---|".repeat(solvers.len()));
    for tol in [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11] {
        print!("| {tol:.0e} |");
        for &s in solvers {
            let (traj, steps, secs) = run(sys, y0, s, tol, t_end);
            print!(
                " {:.2} | {steps} | {:.1} |",
                max_diff(&traj, &reference) / tol,
                secs * 1e3
            );
        }
        println!();
    }
}

fn main() {
    let names: Vec<String> = std::env::args().skip(1).collect();
    let solvers: Vec<Solver> = if names.is_empty() {
        vec![Solver::Stiff, Solver::Exp]
    } else {
        names
            .iter()
            .map(|n| serde_json::from_str(&format!("\"{n}\"")).expect("solver name"))
            .collect()
    };
    for (mu_bar, t_end) in [(0.7, 100.0), (1.2, 20.0)] {
        let sys = Parameters {
            mu_bar,
            ..Parameters::default()
        }
        .hybrid()
        .expect("hybrid");
        let y0 = sys.initial_state(0.0, 0.0);
        table(
            &format!("hybrid pendulum μ̄ = {mu_bar}"),
            &sys,
            &y0,
            t_end,
            &solvers,
        );
    }
    for (force, t_end) in [(0.2, 100.0), (0.5, 20.0)] {
        let sys = DuffingParameters {
            force,
            ..DuffingParameters::default()
        }
        .hybrid()
        .expect("duffing");
        let y0 = vec![0.0; sys.dim()];
        table(
            &format!("hybrid Duffing F = {force}"),
            &sys,
            &y0,
            t_end,
            &solvers,
        );
    }
}
