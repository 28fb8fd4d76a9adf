//! Timing of the integration alone, for `bench/peers/peers.py`.
//!
//! ```text
//! peer_timing solvers                      # JSON list of every solver name
//! peer_timing traj  SOLVER TOL T_END REPS
//! peer_timing lyap  SOLVER TOL TRANSIENT HORIZON EXPONENTS
//! ```
//!
//! SOLVER is any name `Solver` deserializes from (its serde names, the ones
//! `--solver` takes), so a new variant is accepted and listed without an edit
//! here. `traj`: hybrid pendulum at the paper baseline, μ̄ = 0.7, from rest;
//! samples the state at every integer τ by dense output (as the Python peers
//! do with `t_eval`), prints one JSON line with the best-of-REPS wall time of
//! the integration and the samples. `lyap`: `lyapunov_spectrum` (discrete QR,
//! Δτ = 1, defaults otherwise) of the hybrid at μ̄ = 0.7, prints the exponents
//! and the wall time.
use hybridsim::analysis::{lyapunov_spectrum, LyapunovSettings};
use hybridsim::integrate::{
    make_stepper, sample_at, uniform_times, Solver, StepperOptions, Tolerances,
};
use hybridsim::models::Parameters;
use std::time::Instant;

/// The solver named `s`, by `Solver`'s own serde names.
fn solver(s: &str) -> Result<Solver, serde_json::Error> {
    serde_json::from_value(serde_json::Value::String(s.to_owned()))
}

/// Every solver name: serde's error for an unknown variant lists them all
/// ("unknown variant `…`, expected one of `a`, `b`, …"), so the list follows
/// the enum.
fn solver_names() -> Vec<String> {
    let message = solver("")
        .expect_err("the empty name is no solver")
        .to_string();
    let listed = message.split("expected").nth(1).unwrap_or("");
    let names: Vec<String> = listed
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .collect();
    assert!(
        names.iter().all(|n| solver(n).is_ok()),
        "solver names from {message:?}"
    );
    names
}

/// Argument `i` parsed, or a one-line message and exit code 2.
fn arg<T: std::str::FromStr>(a: &[String], i: usize, name: &str) -> T {
    a.get(i).and_then(|s| s.parse().ok()).unwrap_or_else(|| {
        eprintln!("peer_timing: bad or missing {name}");
        std::process::exit(2)
    })
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.first().map(String::as_str) == Some("solvers") {
        println!("{}", serde_json::json!(solver_names()));
        return;
    }
    if a.len() < 3 {
        eprintln!("usage: peer_timing solvers | traj SOLVER TOL T_END REPS | lyap SOLVER TOL TRANSIENT HORIZON [EXPONENTS]");
        std::process::exit(2);
    }
    let chosen = solver(&a[1]).unwrap_or_else(|e| {
        eprintln!("peer_timing: solver {:?}: {e}", a[1]);
        std::process::exit(2)
    });
    let mu_bar: f64 = std::env::var("MU_BAR").map_or(0.7, |v| v.parse().unwrap());
    let p = Parameters {
        mu_bar,
        ..Parameters::default()
    };
    let sys = p.hybrid().unwrap();
    let y0 = sys.initial_state(0.0, 0.0);
    let tol: f64 = arg(&a, 2, "TOL");
    let tolerances = Tolerances {
        rtol: tol,
        atol: tol,
    };
    match a[0].as_str() {
        "traj" => {
            let t_end: f64 = arg(&a, 3, "T_END");
            let reps: usize = arg(&a, 4, "REPS");
            let times = uniform_times(0.0, t_end, 1.0).unwrap();
            let options = StepperOptions {
                tolerances,
                ..StepperOptions::default()
            };
            let mut best = f64::INFINITY;
            let mut out = None;
            for _ in 0..reps {
                let start = Instant::now();
                let mut st = make_stepper(chosen, &sys, 0.0, &y0, &[], options).unwrap();
                let tr = sample_at(st.as_mut(), &times).unwrap();
                best = best.min(start.elapsed().as_secs_f64());
                out = Some((tr, st.stats()));
            }
            let (tr, stats) = out.unwrap();
            let samples: Vec<Vec<f64>> = (0..tr.len()).map(|i| tr.sample(i).to_vec()).collect();
            println!(
                "{}",
                serde_json::json!({"seconds": best, "accepted": stats.accepted,
                    "rejected": stats.rejected, "rhs_evals": stats.rhs_evals,
                    "samples": samples})
            );
        }
        "lyap" => {
            let transient: f64 = arg(&a, 3, "TRANSIENT");
            let horizon: f64 = arg(&a, 4, "HORIZON");
            let settings = LyapunovSettings {
                solver: chosen,
                tolerances,
                transient,
                t_end: transient + horizon,
                exponents: (a.len() > 5).then(|| arg(&a, 5, "EXPONENTS")),
                ..LyapunovSettings::default()
            };
            let start = Instant::now();
            let l = lyapunov_spectrum(&sys, 0.0, &y0, &settings).unwrap();
            let secs = start.elapsed().as_secs_f64();
            println!(
                "{}",
                serde_json::json!({"seconds": secs, "exponents": l.exponents,
                    "stderr": l.exponents_stderr, "accepted": l.stats.accepted,
                    "rejected": l.stats.rejected, "matrix_functions": l.stats.matrix_functions})
            );
        }
        _ => {
            eprintln!("peer_timing: mode {:?}: solvers | traj | lyap", a[0]);
            std::process::exit(2)
        }
    }
}
