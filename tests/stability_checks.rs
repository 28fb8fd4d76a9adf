//! End-to-end tests of the stability checks, the poles `interface` reports,
//! and the step budget and velocity bound that end a diverging run.

use num_complex::Complex64;
use std::process::{Command, Output};

fn hybridsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hybridsim"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = hybridsim(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).expect("JSON")
}

/// A usage error: exit 2, one line on stderr, no panic.
fn refused(args: &[&str]) -> String {
    let o = hybridsim(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(
        err.starts_with("error: ") && !err.contains("panicked"),
        "{err}"
    );
    err
}

/// The number `N` in "... after N steps" of a budget or velocity message.
fn steps_taken(message: &str) -> u64 {
    let head = message
        .split(" steps")
        .next()
        .and_then(|h| h.rsplit("after ").next())
        .unwrap_or("");
    head.parse()
        .unwrap_or_else(|_| panic!("no step count in {message}"))
}

/// The least step budget of any run (`hybridsim::integrate::MIN_STEP_BUDGET`).
const STEP_FLOOR: u64 = 1_000_000;

/// The poles of `interface --json` as complex numbers.
fn poles(v: &serde_json::Value) -> Vec<Complex64> {
    v["poles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Complex64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

/// `|p(z)| / Σ|a_j||z|^j` for descending coefficients `a`: the backward
/// error of `z` as a root of `p`.
fn relative_residual(descending: &[f64], z: Complex64) -> f64 {
    let (mut p, mut scale) = (Complex64::new(0.0, 0.0), 0.0);
    for &a in descending {
        p = p * z + a;
        scale = scale * z.norm() + a.abs();
    }
    p.norm() / scale
}

fn descending(v: &serde_json::Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// A Padé delay far past the critical one (1.086e-3): the realised hybrid
/// runs away (|θc′| past 10⁶ by τ ≈ 15) and used to crawl for minutes; now
/// each command ends on its velocity bound with exit 2, naming `--delay`,
/// within the least step budget. A delay whose loop is unstable is refused
/// before any step however large it is, in either delay model.
#[test]
fn a_runaway_delayed_hybrid_ends_on_its_velocity_bound_within_the_step_floor() {
    for delay in ["200", "1e6"] {
        let err = refused(&[
            "simulate", "--delay", delay, "--t-end", "100", "--system", "hybrid",
        ]);
        assert!(err.contains("velocity beyond its bound"), "{err}");
        assert!(err.contains("--delay"), "{err}");
        let steps = steps_taken(&err);
        assert!(
            steps > 0 && steps < STEP_FLOOR,
            "{delay}: {steps} steps: {err}"
        );
    }
    let err = refused(&["compare", "--delay", "1000"]);
    assert!(err.contains("velocity beyond its bound"), "{err}");
    assert!(steps_taken(&err) < STEP_FLOOR, "{err}");
    // A sweep records the point as failed, with the same stop.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let o = hybridsim(&[
        "sweep",
        "--param",
        "delay",
        "--values",
        "200",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    let table = String::from_utf8_lossy(&o.stdout);
    let line = table
        .lines()
        .find(|l| l.contains("hybrid failed"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(line.contains("velocity beyond its bound"), "{line}");
    assert!(steps_taken(line) < STEP_FLOOR, "{line}");
    // Unstable loops: refused at once with their pole, right of the axis.
    for args in [
        vec!["simulate", "--delay", "100", "--system", "hybrid"],
        vec![
            "simulate",
            "--delay",
            "1e6",
            "--delay-model",
            "exact",
            "--t-end",
            "2e6",
            "--system",
            "hybrid",
        ],
    ] {
        let err = refused(&args);
        assert!(err.contains("unstable hybrid"), "{err}");
        assert!(err.contains("critical delay 0.00108633"), "{err}");
        let pole = err
            .split("has a pole at ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .unwrap();
        assert!(!pole.starts_with('-') && !pole.contains("NaN"), "{err}");
    }
}

/// A forcing frequency of 10⁶ (the top of its range) over `compare`'s
/// τ = 10⁴ holds 1.6·10⁹ periods: at the Nyquist rate of two steps each,
/// 3.18·10⁹ steps, beyond the budget of 10⁸ (10⁵ per unit of τ, capped).
/// Refused before the first step (it used to take 7 s per unit of τ), with
/// exit 2, the steps and the budget stated, `--omega` and `--t-end` named.
#[test]
fn a_forcing_frequency_of_a_million_is_refused_against_the_step_budget() {
    let err = refused(&["compare", "--omega", "1e6"]);
    let needed = 2.0 * 1e4 * 1e6 / std::f64::consts::TAU;
    assert!(
        err.contains(&format!("needs at least {needed:.2e} steps")),
        "{needed:.2e}: {err}"
    );
    assert!(err.contains("step budget of 100000000"), "{err}");
    assert!(err.contains("--omega") && err.contains("--t-end"), "{err}");
    // Over τ = 1 the budget floor of 10⁶ holds its 3.2·10⁵ Nyquist steps.
    let o = hybridsim(&[
        "simulate",
        "--omega",
        "1e6",
        "--t-end",
        "1",
        "--system",
        "reference",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// `γ = 0` (no damping) gives the loop `1 + T P∞` an exact root at `s = 0`:
/// the neutral rigid mode, not a divergence. Both systems run, and the
/// reference alone does not look at the interface at all (not even one the
/// hybrid could not realise).
#[test]
fn zero_damping_is_a_neutral_mode_and_the_reference_ignores_the_interface() {
    for system in ["reference", "hybrid", "both"] {
        let o = hybridsim(&[
            "simulate", "--gamma", "0", "--system", system, "--t-end", "2", "--dt-out", "1",
        ]);
        assert!(o.status.success(), "{system}: {}", stderr(&o));
        let rows = String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| !l.starts_with('#'))
            .count();
        assert_eq!(rows, 4, "{system}: header and τ = 0, 1, 2");
    }
    let v = json(&["interface", "--json", "--gamma", "0"]);
    assert_eq!(v["stable"], true, "{v}");
    assert_eq!(v["hybrid_stable"], true, "{v}");
    assert!(v["critical_delay"].as_f64().unwrap() > 0.0, "{v}");
    // Ki = Ka = 0 is a first-order loop the hybrid cannot carry; the
    // reference runs regardless.
    let o = hybridsim(&[
        "simulate",
        "--system",
        "reference",
        "--k-i",
        "0",
        "--k-a",
        "0",
        "--t-end",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = refused(&[
        "simulate", "--system", "hybrid", "--k-i", "0", "--k-a", "0", "--t-end", "1",
    ]);
    assert!(err.contains("k_i = 0"), "{err}");
}

/// The poles `interface` prints are roots of `Dp` to a few roundings, in
/// conjugate pairs, however far apart: a lead time of 1e-20 puts one at
/// −1e20 beside the paper's three; a PID with `Kd = N = 1e6` has a slow
/// conjugate pair in the left half-plane and one pole at −5e13. A subnormal
/// lead time is refused, naming its flag, never reported as `NaN` "stable".
#[test]
fn interface_poles_are_roots_of_dp_in_conjugate_pairs_across_twenty_decades() {
    let v = json(&[
        "interface",
        "--json",
        "--compensator",
        "lead",
        "--lead-time",
        "1e-20",
    ]);
    let dp = descending(&v, "denominator");
    let z = poles(&v);
    assert_eq!(z.len(), 4);
    // Dp = (1 + T s)(0.5 s³ + 275 s² + 212.5 s + 37.5): −1/T and the paper's poles.
    let paper = [0.5, 275.0, 212.5, 37.5];
    assert!(
        (z[3] - Complex64::new(-1e20, 0.0)).norm() < 1e-12 * 1e20,
        "{z:?}"
    );
    for p in &z[..3] {
        assert!(relative_residual(&paper, *p) < 1e-14, "{p} of {z:?}");
        assert!(p.im == 0.0 && p.re < 0.0, "{p}");
    }
    for p in &z {
        assert!(relative_residual(&dp, *p) < 1e-14, "{p} of {z:?}");
    }
    assert_eq!(v["stable"], true);

    let v = json(&[
        "interface",
        "--json",
        "--controller",
        "pid",
        "--k-d",
        "1e6",
        "--n-d",
        "1e6",
    ]);
    let dp = descending(&v, "denominator");
    let z = poles(&v);
    for p in &z {
        assert!(relative_residual(&dp, *p) < 1e-14, "{p} of {z:?}");
        assert!(p.re < 0.0, "{p} of {z:?}");
        assert!(z.contains(&p.conj()), "{p} has no conjugate in {z:?}");
    }
    assert_eq!(z.iter().filter(|p| p.im != 0.0).count(), 2, "{z:?}");
    assert_eq!(v["stable"], true);

    let err = refused(&[
        "interface",
        "--compensator",
        "lead",
        "--lead-time",
        "1e-320",
    ]);
    assert!(err.contains("invalid --lead-time 1e-320"), "{err}");
}

/// Bode data are finite at every frequency allowed, up to the stated cap
/// of 1e12; beyond it `--omega-max` is refused, naming the cap.
#[test]
fn bode_data_are_finite_up_to_the_stated_frequency_cap() {
    let err = refused(&["interface", "--omega-max", "1e100"]);
    assert!(
        err.contains("invalid --omega-max 1e100") && err.contains("at most 1e12"),
        "{err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bode");
    for extra in [&[][..], &["--delay", "0.0005", "--pade-order", "10"][..]] {
        let mut args = vec![
            "interface",
            "--omega-max",
            "1e12",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = hybridsim(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let csv = std::fs::read_to_string(out.join("bode.csv")).unwrap();
        let rows: Vec<Vec<f64>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 400);
        for r in &rows {
            assert!(r.iter().all(|x| x.is_finite()), "{extra:?}: {r:?}");
        }
        // A proper T(s) falls off: |T| at 1e12 is far below 1.
        assert!(rows[399][1] < 1e-9, "{:?}", rows[399]);
    }
}

/// Past the critical delay `interface` reports the loop with its delay: the
/// phase margin negative by the turns the delay lags (`PM/ω = critical
/// delay − delay`), the equivalent delay positive, the hybrid unstable.
#[test]
fn past_the_critical_delay_the_interface_reports_the_delayed_loop() {
    let v = json(&[
        "interface",
        "--json",
        "--delay",
        "200",
        "--delay-model",
        "exact",
    ]);
    let critical = v["critical_delay"].as_f64().unwrap();
    let spare = v["phase_margin"].as_f64().unwrap() / v["gain_crossover"].as_f64().unwrap();
    assert!(
        (spare - (critical - 200.0)).abs() < 1e-9 * 200.0,
        "{spare} vs {}",
        critical - 200.0
    );
    assert_eq!(v["hybrid_stable"], false);
    // arg T(i) = arg T0(i) − 200: the paper's servo loop lags 0.0263752 rad at Ω = 1.
    let s = Complex64::new(0.0, 1.0);
    let c = (10.0 * s + 3.0) / s;
    let g = (25.0 * s + 12.5) / (0.5 * s * s + 25.0 * s + 12.5);
    let t0 = c * g / (1.0 + c * g);
    let equivalent = v["equivalent_delay"].as_f64().unwrap();
    assert!(
        (equivalent - (200.0 - t0.arg())).abs() < 1e-9,
        "{equivalent}"
    );
    // The Padé model's phase is bounded by its order: at most 6π of lag.
    let v = json(&["interface", "--json", "--delay", "200"]);
    let equivalent = v["equivalent_delay"].as_f64().unwrap();
    assert!(
        equivalent > 0.0 && equivalent < 6.0 * std::f64::consts::PI,
        "{equivalent}"
    );
    assert!(v["phase_margin"].as_f64().unwrap() < 0.0, "{v}");
}
