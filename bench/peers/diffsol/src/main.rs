//! diffsol peer for `bench/peers/peers.py` (a crate of its own, not built by CI).
//!
//! ```text
//! peer-diffsol traj  METHOD TOL T_END REPS   # METHOD: bdf | tr_bdf2 | esdirk34
//! peer-diffsol check HYBRIDSIM_CSV           # RHS check against `hybridsim simulate`
//! ```
//!
//! Hybrid pendulum, paper Eqs 24–25 (SPEC §2), baseline parameters,
//! μ̄ = 0.7, from rest; state (θc, θc', θp, θp', θp''); rtol = atol = TOL.
//! `traj` integrates over τ ∈ [0, T_END] with dense output at every integer τ
//! (`solve_dense`), timed in-process (best of REPS, problem set-up included,
//! no I/O), and prints one JSON line `{"seconds", "accepted", "rejected",
//! "samples"}` as `examples/peer_timing.rs` does. `check` integrates with
//! diffsol's explicit TSIT45 at 1e-12 and prints the largest difference to the
//! CSV of `hybridsim simulate --system hybrid --mu-bar 0.7 --t-end 50 --dt-out 1
//! --rtol 1e-12 --atol 1e-12` (columns tau, θc, θc', θp, θp', θp'').
use diffsol::{NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod};
use std::time::Instant;

type M = NalgebraMat<f64>;
type Ls = NalgebraLU<f64>;

/// Baseline parameters (SPEC §2): Lc, γ, Ma, γa, Ka, Kp, Ki, Ω; Lp = 1 − Lc.
const LC: f64 = 0.6;
const GAMMA: f64 = 0.1;
const MA: f64 = 0.5;
const GAMMA_A: f64 = 25.0;
const KA: f64 = 12.5;
const KP: f64 = 10.0;
const KI: f64 = 3.0;
const OMEGA: f64 = 1.0;
const MU_BAR: f64 = 0.7;

/// Coefficients of Eqs 24–25.
struct Coefficients {
    /// Lc³/3, coefficient of θc'' in (24).
    a: f64,
    /// Lp³/3 + Lc Lp, coefficient of θp'' in (24).
    b: f64,
    /// Lc²/2, of sin θc in (24).
    gc: f64,
    /// Lp Lc + Lp²/2, of sin θp in (24).
    gp: f64,
    /// Ka Kp + γa Ki, of θc' in (25).
    c1: f64,
    /// γa (1 + Kp), of θp'' in (25).
    p2: f64,
    /// Ka (1 + Kp) + γa Ki, of θp' in (25).
    p1: f64,
    /// Ka Ki, of θp and θc in (25).
    p0: f64,
}

const fn coefficients() -> Coefficients {
    let lp = 1.0 - LC;
    Coefficients {
        a: LC * LC * LC / 3.0,
        b: lp * lp * lp / 3.0 + LC * lp,
        gc: LC * LC / 2.0,
        gp: lp * LC + lp * lp / 2.0,
        c1: KA * KP + GAMMA_A * KI,
        p2: GAMMA_A * (1.0 + KP),
        p1: KA * (1.0 + KP) + GAMMA_A * KI,
        p0: KA * KI,
    }
}

const C: Coefficients = coefficients();

/// Right-hand side: θc'' from (24),
/// θc'' = (μ − B θp'' − γ θc' − Gc sin θc − Gp sin θp) / A, μ = μ̄ cos Ωτ;
/// θp''' from (25),
/// θp''' = (γa Kp θc'' + C1 θc' + Ka Ki θc − P2 θp'' − P1 θp' − P0 θp) / Ma.
fn rhs(x: &[f64], t: f64, y: &mut [f64]) {
    let mu = MU_BAR * (OMEGA * t).cos();
    let acc = (mu - C.b * x[4] - GAMMA * x[1] - C.gc * x[0].sin() - C.gp * x[2].sin()) / C.a;
    y[0] = x[1];
    y[1] = acc;
    y[2] = x[3];
    y[3] = x[4];
    y[4] =
        (GAMMA_A * KP * acc + C.c1 * x[1] + C.p0 * x[0] - C.p2 * x[4] - C.p1 * x[3] - C.p0 * x[2])
            / MA;
}

/// Jacobian of [`rhs`] times `v` (analytic): row 1 is ∂θc''/∂x, row 4 is
/// (γa Kp ∂θc''/∂x + the linear terms of (25)) / Ma.
fn jac_mul(x: &[f64], v: &[f64], y: &mut [f64]) {
    let dacc =
        (-C.gc * x[0].cos() * v[0] - GAMMA * v[1] - C.gp * x[2].cos() * v[2] - C.b * v[4]) / C.a;
    y[0] = v[1];
    y[1] = dacc;
    y[2] = v[3];
    y[3] = v[4];
    y[4] =
        (GAMMA_A * KP * dacc + C.c1 * v[1] + C.p0 * v[0] - C.p2 * v[4] - C.p1 * v[3] - C.p0 * v[2])
            / MA;
}

type Samples = Vec<[f64; 5]>;

/// The methods [`run`] knows.
const METHODS: [&str; 4] = ["bdf", "tr_bdf2", "esdirk34", "tsit45"];

/// Integrate over `times` (first 0) with `method`; samples, accepted steps, rejected steps.
fn run(method: &str, tol: f64, times: &[f64]) -> Result<(Samples, usize, usize), String> {
    let mut problem = OdeBuilder::<M>::new()
        .rtol(tol)
        .atol([tol])
        .rhs_implicit(
            |x, _p, t, y| rhs(x, t, y),
            |x, _p, _t, v, y| jac_mul(x, v, y),
        )
        .init(|_p, _t, y| y.fill(0.0), 5)
        .build()
        .map_err(|e| e.to_string())?;
    problem.ode_options.max_number_timesteps = usize::MAX;
    let t_eval = &times[1..];
    macro_rules! go {
        ($solver:expr) => {{
            let mut s = $solver.map_err(|e| e.to_string())?;
            let (ys, _) = s.solve_dense(t_eval).map_err(|e| e.to_string())?;
            let st = s.get_statistics().clone();
            (ys, st.number_of_steps, st.number_of_error_test_failures)
        }};
    }
    let (ys, accepted, rejected) = match method {
        "bdf" => go!(problem.bdf::<Ls>()),
        "tr_bdf2" => go!(problem.tr_bdf2::<Ls>()),
        "esdirk34" => go!(problem.esdirk34::<Ls>()),
        "tsit45" => go!(problem.tsit45()),
        _ => {
            return Err(format!(
                "method {method:?}: bdf | tr_bdf2 | esdirk34 | tsit45"
            ))
        }
    };
    let mut out = vec![[0.0; 5]];
    for j in 0..t_eval.len() {
        out.push(std::array::from_fn(|i| ys[(i, j)]));
    }
    Ok((out, accepted, rejected))
}

fn parse<T: std::str::FromStr>(a: &[String], i: usize, name: &str) -> T {
    a.get(i).and_then(|s| s.parse().ok()).unwrap_or_else(|| {
        eprintln!("peer-diffsol: bad or missing {name}");
        std::process::exit(2)
    })
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    match a.first().map(String::as_str) {
        Some("traj") => {
            let method: String = parse(&a, 1, "METHOD");
            if !METHODS.contains(&method.as_str()) {
                eprintln!("peer-diffsol: method {method:?}: one of {METHODS:?}");
                std::process::exit(2)
            }
            let tol: f64 = parse(&a, 2, "TOL");
            let t_end: f64 = parse(&a, 3, "T_END");
            let reps: usize = parse(&a, 4, "REPS");
            let times: Vec<f64> = (0..=t_end.round() as usize).map(|i| i as f64).collect();
            let mut best = f64::INFINITY;
            let mut out = None;
            for _ in 0..reps.max(1) {
                let start = Instant::now();
                let r = run(&method, tol, &times).unwrap_or_else(|e| {
                    eprintln!("peer-diffsol: {e}");
                    std::process::exit(1)
                });
                best = best.min(start.elapsed().as_secs_f64());
                out = Some(r);
            }
            let (samples, accepted, rejected) = out.expect("at least one repetition");
            println!(
                "{}",
                serde_json::json!({"seconds": best, "accepted": accepted,
                    "rejected": rejected, "samples": samples})
            );
        }
        Some("check") => {
            let path: String = parse(&a, 1, "HYBRIDSIM_CSV");
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
                eprintln!("peer-diffsol: {path}: {e}");
                std::process::exit(2)
            });
            let rows: Vec<Vec<f64>> = text
                .lines()
                .filter(|l| !l.is_empty() && !l.starts_with('#') && !l.starts_with("tau"))
                .map(|l| l.split(',').map(|v| v.trim().parse().ok()).collect())
                .collect::<Option<Vec<Vec<f64>>>>()
                .filter(|rows| !rows.is_empty() && rows.iter().all(|r| r.len() == 6))
                .unwrap_or_else(|| {
                    eprintln!("peer-diffsol: {path}: not a 6-column hybridsim CSV");
                    std::process::exit(2)
                });
            let times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
            let (mine, _, _) = run("tsit45", 1e-12, &times).unwrap_or_else(|e| {
                eprintln!("peer-diffsol: {e}");
                std::process::exit(1)
            });
            let diff = rows
                .iter()
                .zip(&mine)
                .flat_map(|(r, m)| (0..5).map(move |i| (r[i + 1] - m[i]).abs()))
                .fold(0.0, f64::max);
            println!("{}", serde_json::json!({"rhs_check_max_diff_tau50": diff}));
        }
        _ => {
            eprintln!("usage: peer-diffsol traj METHOD TOL T_END REPS | check HYBRIDSIM_CSV");
            std::process::exit(2)
        }
    }
}
