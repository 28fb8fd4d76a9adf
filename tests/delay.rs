//! End-to-end tests of the RTHS tracking indicators in `compare` and `simulate`.

use std::f64::consts::{PI, TAU};
use std::process::{Command, Output};

fn hybridsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hybridsim"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn wrap(x: f64) -> f64 {
    let r = x.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// `100 · RMS(θp − θc)/RMS(θc)` (angles wrapped, trapezoid rule) from `simulate`'s CSV.
fn j2_from_csv(csv: &str) -> f64 {
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, c, p) = (col("tau"), col("theta_c"), col("theta_p"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (mut error, mut norm) = (0.0, 0.0);
    for w in rows.windows(2) {
        let h = w[1][t] - w[0][t];
        let e = |r: &Vec<f64>| wrap(r[p] - r[c]).powi(2);
        let n = |r: &Vec<f64>| wrap(r[c]).powi(2);
        error += 0.5 * h * (e(&w[0]) + e(&w[1]));
        norm += 0.5 * h * (n(&w[0]) + n(&w[1]));
    }
    100.0 * (error / norm).sqrt()
}

fn number_after(text: &str, key: &str) -> f64 {
    let at = text.find(key).unwrap_or_else(|| panic!("{key} in {text}")) + key.len();
    text[at..]
        .trim_start()
        .split(|c: char| c.is_whitespace() || c == ',')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// `compare --json` carries `tracking {j1_delay, j2_rms, j3_peak}` over the
/// L2 window; `simulate --tracking` over the same grid prints the same
/// numbers, and J2 equals its definition recomputed here from the CSV.
#[test]
fn compare_and_simulate_report_the_same_tracking_indicators() {
    let out = hybridsim(&[
        "compare",
        "--mu-bar",
        "0.7",
        "--t-end",
        "540",
        "--transient",
        "100",
        "--l2-time",
        "100",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let tracking = &json["tracking"];
    let get = |k: &str| {
        tracking[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k}: {tracking}"))
    };
    let (j1, j2, j3) = (get("j1_delay"), get("j2_rms"), get("j3_peak"));
    // The physical piece lags the command, by less than half a forcing period.
    assert!(j1 > 0.0 && j1 < PI, "J1 = {j1}");
    assert!(j2 > 0.0 && j3 > 0.0, "J2 = {j2}, J3 = {j3}");

    let sim = hybridsim(&[
        "simulate",
        "--mu-bar",
        "0.7",
        "--system",
        "hybrid",
        "--t-end",
        "100",
        "--dt-out",
        "0.01",
        "--tracking",
    ]);
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let line = String::from_utf8_lossy(&sim.stderr).into_owned();
    assert!(
        line.starts_with("tracking (RTHS J1–J3, tau 0..100)"),
        "{line}"
    );
    // Printed to 6 (J1) and 4 (J2, J3) decimals.
    let close = |a: f64, b: f64, decimals: i32| (a - b).abs() <= 0.5 * 10f64.powi(-decimals);
    assert!(
        close(number_after(&line, "j1_delay ="), j1, 6),
        "{line} vs J1 {j1}"
    );
    assert!(
        close(number_after(&line, "j2_rms ="), j2, 4),
        "{line} vs J2 {j2}"
    );
    assert!(
        close(number_after(&line, "j3_peak ="), j3, 4),
        "{line} vs J3 {j3}"
    );
    let recomputed = j2_from_csv(&String::from_utf8_lossy(&sim.stdout));
    assert!(
        (recomputed - j2).abs() < 1e-6 * j2,
        "J2 {j2} vs {recomputed} from the CSV"
    );

    // The table has its line too.
    let table = hybridsim(&[
        "compare",
        "--mu-bar",
        "0.7",
        "--t-end",
        "540",
        "--transient",
        "100",
        "--l2-time",
        "100",
    ]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(
        text.contains("tracking (RTHS J1–J3, tau 0..100): delay J1 ="),
        "{text}"
    );
}

#[test]
fn tracking_needs_the_hybrid() {
    let out = hybridsim(&[
        "simulate",
        "--system",
        "reference",
        "--tracking",
        "--t-end",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--tracking"), "{err}");
}

fn csv_rows(out: &Output) -> Vec<Vec<f64>> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// `simulate --delay-model exact`: early on, before the delay has fed back
/// through the computed piece, the physical piece is the undelayed run's
/// shifted by τd: `xp(t) ≈ xp0(t − τd)` up to O(τd²) (Duffing: the specimen's
/// force reaches the computed piece only through xp itself).
#[test]
fn the_exact_delay_shifts_the_physical_piece_by_the_delay() {
    let common = [
        "simulate", "--model", "duffing", "--system", "hybrid", "--t-end", "1", "--dt-out", "0.01",
        "--rtol", "1e-10", "--atol", "1e-10",
    ];
    let plain = hybridsim(&common);
    let mut args = common.to_vec();
    args.extend(["--delay", "0.02", "--delay-model", "exact"]);
    let delayed = hybridsim(&args);
    assert!(
        delayed.status.success(),
        "{}",
        String::from_utf8_lossy(&delayed.stderr)
    );
    let (p, d) = (csv_rows(&plain), csv_rows(&delayed));
    assert_eq!(p.len(), 101);
    assert_eq!(d.len(), 101);
    // Columns tau, x_c, v_c, x_p, v_p.
    let (shifted, exact) = (p[98][3], d[100][3]);
    let effect = (p[100][3] - shifted).abs();
    assert!(effect > 1e-3, "the delay is felt: {effect}");
    assert!(
        (exact - shifted).abs() < 0.05 * effect,
        "{exact} vs {shifted} (effect {effect})"
    );
}

#[test]
fn an_exact_delay_beyond_the_horizon_exits_2() {
    let out = hybridsim(&[
        "simulate",
        "--delay",
        "5",
        "--delay-model",
        "exact",
        "--t-end",
        "1",
        // Lc = 0.9: no critical delay, so the horizon is what refuses it.
        "--l-c",
        "0.9",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("horizon") && err.lines().count() == 1, "{err}");
}

/// Past the critical delay of the paper's pendulum (1.086e-3, `hybridsim
/// interface`) every integrating command refuses at once: one line naming
/// the pole and the critical delay, exit 2; a sweep records a failed point.
#[test]
fn a_diverging_delay_is_refused_before_integration() {
    let started = std::time::Instant::now();
    let cases: [&[&str]; 4] = [
        &[
            "compare",
            "--mu-bar",
            "1.2",
            "--delay",
            "0.05",
            "--pade-order",
            "6",
        ],
        &["compare", "--delay", "0.05", "--delay-model", "exact"],
        &["simulate", "--delay", "0.0012"],
        &["simulate", "--delay", "0.02", "--delay-model", "exact"],
    ];
    for args in cases {
        let o = hybridsim(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("unstable hybrid")
                && err.contains("pole at")
                && err.contains("critical delay 0.00108633"),
            "{args:?}: {err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
    assert!(
        started.elapsed().as_secs_f64() < 10.0,
        "{:?}",
        started.elapsed()
    );
    // Below it the hybrid runs.
    let o = hybridsim(&["simulate", "--delay", "0.001", "--t-end", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A sweep across it: the points past it fail, the sweep goes on.
    let dir = tempfile::tempdir().unwrap();
    let o = hybridsim(&[
        "sweep",
        "--param",
        "delay",
        "--values",
        "0.0005,0.002",
        "--t-end",
        "300",
        "--transient",
        "100",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(dir.path().join("sweep.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(rows.len(), 3, "{csv}");
    assert!(!rows[1].contains("unstable_interface"), "{csv}");
    assert!(
        rows[2].contains("unstable_interface") || rows[2].contains("unstable hybrid"),
        "{csv}"
    );
}

/// Regression: `compare --mu-bar 1.2 --delay 0.05 --pade-order 6 --json` and
/// the same with `--delay-model exact` agree in classification and in λ1
/// within 3σ (σ of the difference from the two reported standard errors).
/// At Lc = 0.9, where τd = 0.05 is stable (`hybridsim interface --l-c 0.9
/// --delay 0.05`: no critical delay); at the paper's Lc = 0.6 both are
/// refused (critical delay 1.09e-3). Horizons shortened for the test's time
/// (`--t-end 300 --transient 100 --l2-time 50`: 32 section points; the Padé
/// ODE hybrid, eleven states with its full spectrum, takes most of it).
#[test]
fn compare_with_the_exact_delay_agrees_with_its_pade_approximant() {
    let run = |model: &str| -> serde_json::Value {
        let o = hybridsim(&[
            "compare",
            "--mu-bar",
            "1.2",
            "--l-c",
            "0.9",
            "--delay",
            "0.05",
            "--pade-order",
            "6",
            "--delay-model",
            model,
            "--t-end",
            "300",
            "--transient",
            "100",
            "--l2-time",
            "50",
            "--json",
        ]);
        assert!(
            o.status.success(),
            "{model}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (pade, exact) = (run("pade"), run("exact"));
    let (hp, he) = (&pade["hybrid"], &exact["hybrid"]);
    assert_eq!(hp["classification"], he["classification"], "{hp} {he}");
    assert_eq!(hp["classification"], "chaotic");
    let lambda = |h: &serde_json::Value| {
        (
            h["exponents"][0].as_f64().unwrap(),
            h["exponents_stderr"][0].as_f64().unwrap(),
        )
    };
    let ((lp, sp), (le, se)) = (lambda(hp), lambda(he));
    assert!(sp > 0.0 && se > 0.0 && sp < 0.1 && se < 0.1, "{sp} {se}");
    assert!(
        (lp - le).abs() < 3.0 * sp.hypot(se),
        "λ1 {lp} ± {sp} (Padé) vs {le} ± {se} (exact)"
    );
    // The exact run's own keys: one exponent, no dimension, the same case keys.
    assert_eq!(he["exponents"].as_array().unwrap().len(), 1);
    assert!(exact["errors"]["lyapunov_dimension"].is_null());
    assert_eq!(exact["case"], pade["case"]);
    for key in ["j1_delay", "j2_rms", "j3_peak"] {
        assert!(
            exact["tracking"][key].as_f64().unwrap().is_finite(),
            "{key}"
        );
    }
    // The reference does not see the delay model: bit for bit the same.
    assert_eq!(
        pade["reference"]["exponents"],
        exact["reference"]["exponents"]
    );
}

#[test]
fn compare_refuses_an_exact_delay_beyond_its_horizon() {
    let o = hybridsim(&[
        "compare",
        "--l-c",
        "0.9",
        "--delay",
        "60",
        "--delay-model",
        "exact",
        "--t-end",
        "300",
        "--transient",
        "100",
        "--l2-time",
        "50",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("invalid --delay 60") || err.contains("invalid delay = 60"),
        "{err}"
    );
    assert!(err.contains("horizon 50"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

/// `reproduce --quick --only delay`: the figure's CSV, SVG and PNG, the
/// diverging points named, no NaN.
#[test]
fn reproduce_draws_the_delay_figure() {
    let dir = tempfile::tempdir().unwrap();
    let o = hybridsim(&[
        "reproduce",
        "--quick",
        "--only",
        "delay",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for ext in ["csv", "svg", "png"] {
        let p = dir.path().join(format!("delay.{ext}"));
        assert!(
            p.metadata().map(|m| m.len() > 100).unwrap_or(false),
            "{p:?}"
        );
    }
    let csv = std::fs::read_to_string(dir.path().join("delay.csv")).unwrap();
    assert!(
        csv.contains("hybrid diverges") && csv.contains("critical delay"),
        "{csv}"
    );
    assert!(!csv.to_lowercase().contains("nan"), "{csv}");
}
