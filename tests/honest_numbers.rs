//! Error measures only where their premise holds, each with its uncertainty,
//! end to end through `hybridsim compare`.

use std::process::Command;

fn compare(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_hybridsim"))
        .arg("compare")
        .args(args)
        .output()
        .expect("binary runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

fn compare_json(mu_bar: &str) -> serde_json::Value {
    serde_json::from_str(&compare(&["--json", "--mu-bar", mu_bar])).unwrap()
}

const RELATIVE: [&str; 3] = ["lambda1", "lyapunov_dimension", "correlation_exponent"];

/// Regression (item 13): `errors_stderr` sits beside `errors` with every key of
/// it; the chaos measures' standard errors are positive and propagated as
/// `σ² = (σ_q̂/q)² + (q̂ σ_q/q²)²`; E2 and E2h, deterministic, have none.
#[test]
fn errors_stderr_has_every_key_of_errors_at_mu_1_2() {
    let v = compare_json("1.2");
    assert_eq!(v["case"], "chaotic-chaotic");
    let errors = v["errors"].as_object().unwrap();
    let stderr = v["errors_stderr"].as_object().unwrap();
    let keys =
        |m: &serde_json::Map<String, serde_json::Value>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(keys(errors), keys(stderr));
    for key in RELATIVE {
        let (e, s) = (errors[key].as_f64().unwrap(), stderr[key].as_f64().unwrap());
        assert!(
            e.is_finite() && s > 0.0 && s < e.max(0.05),
            "{key}: {e} ± {s}"
        );
    }
    assert!(stderr["e2"].is_null() && stderr["e2h"].is_null());
    // err_λ1's standard error from the two block standard errors.
    let get = |sys: &str, k: &str| v[sys][k][0].as_f64().unwrap();
    let (q, sq) = (
        get("reference", "exponents"),
        get("reference", "exponents_stderr"),
    );
    let (qh, sqh) = (
        get("hybrid", "exponents"),
        get("hybrid", "exponents_stderr"),
    );
    let expected = ((sqh / q).powi(2) + (qh * sq / (q * q)).powi(2)).sqrt();
    let s = stderr["lambda1"].as_f64().unwrap();
    assert!((s - expected).abs() < 1e-12 * expected, "{s} vs {expected}");
    // err_ν's uncertainty includes ν's spread over fit windows.
    for sys in ["reference", "hybrid"] {
        let r = &v[sys];
        let range = r["correlation_exponent_window_range"].as_array().unwrap();
        let (lo, hi) = (range[0].as_f64().unwrap(), range[1].as_f64().unwrap());
        let u = r["correlation_exponent_uncertainty"].as_f64().unwrap();
        let total = r["correlation_exponent_total_uncertainty"]
            .as_f64()
            .unwrap();
        assert!((total - u.hypot(0.5 * (hi - lo))).abs() < 1e-15, "{sys}");
    }
    let table = compare(&["--mu-bar", "1.2", "--t-end", "3000"]);
    let line = table.lines().find(|l| l.contains("err_lambda1")).unwrap();
    assert_eq!(line.matches('±').count(), 3, "{line}");
}

/// Regression (item 12): at μ̄ = 1.114 both systems are periodic, so Eqs. 31–33
/// do not apply (err_λ1 used to print 3.13): the JSON has nulls, the table "—".
#[test]
fn errors_are_null_where_both_are_periodic_at_mu_1_114() {
    let v = compare_json("1.114");
    assert_eq!(v["case"], "periodic-periodic");
    for key in RELATIVE {
        assert!(v["errors"][key].is_null(), "{key}: {}", v["errors"][key]);
        assert!(v["errors_stderr"][key].is_null(), "{key}");
    }
    assert!(v["errors"]["e2"].as_f64().unwrap() > 0.0);
    let table = compare(&["--mu-bar", "1.114", "--t-end", "3000"]);
    let line = table.lines().find(|l| l.contains("err_lambda1")).unwrap();
    assert!(
        line.contains("err_lambda1 = —, err_dL = —, err_nu = —"),
        "{line}"
    );
}
