//! What a sweep or a study is given reaches every point and its key: the
//! interface's named parts (controller, compensator, actuator) as well as the
//! numbers, fixed or as an axis; input that would fail every point is refused
//! before anything runs; `err_λ1` (Eq. 31) is reported under one premise
//! everywhere (both systems chaotic).

use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_hybridsim");

fn hybridsim(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(args: &[&str]) -> Output {
    let o = hybridsim(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    o
}

/// Assert a one-line usage error (exit 2) containing every one of `parts`.
fn assert_refused(o: &Output, parts: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for p in parts {
        assert!(err.contains(p), "{p:?} not in {err}");
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json_file(p: &Path) -> Value {
    serde_json::from_slice(&fs::read(p).unwrap()).unwrap()
}

/// `interface --json`'s phase and magnitude error at Ω with `flags`.
fn interface_errors(flags: &[&str]) -> (f64, f64) {
    let mut args = vec!["interface", "--json"];
    args.extend(flags);
    let v: Value = serde_json::from_slice(&ok(&args).stdout).unwrap();
    (
        v["magnitude_error"].as_f64().unwrap(),
        v["phase"].as_f64().unwrap(),
    )
}

/// A short chaotic-regime sweep over `k_p` at the given interface flags, into `dir`.
fn short_sweep(dir: &Path, flags: &[&str]) -> Output {
    let mut args = vec![
        "sweep",
        "--param",
        "k_p",
        "--values",
        "10",
        "--t-end",
        "60",
        "--transient",
        "10",
        "--out",
        s(dir),
    ];
    args.extend(flags);
    hybridsim(&args)
}

fn sweep_interface(dir: &Path) -> (f64, f64) {
    let v = json_file(&dir.join("sweep.json"));
    let i = &v["points"][0]["interface"];
    (
        i["magnitude_error"].as_f64().unwrap(),
        i["phase_error"].as_f64().unwrap(),
    )
}

#[test]
fn sweep_passes_the_interface_choices_to_every_point() {
    let tmp = tempfile::tempdir().unwrap();
    let plain = interface_errors(&[]);
    for flags in [
        &["--compensator", "lead"][..],
        &["--controller", "p"],
        &["--actuator", "massless"],
    ] {
        let dir = tmp.path().join(flags[1]);
        let o = short_sweep(&dir, flags);
        assert!(o.status.success(), "{flags:?}: {}", stderr(&o));
        let expected = interface_errors(flags);
        assert_ne!(expected, plain, "{flags:?} changes the interface");
        // The same loop, so the same arithmetic: equal to the last bit.
        assert_eq!(sweep_interface(&dir), expected, "{flags:?}");
        let csv = fs::read_to_string(dir.join("sweep.csv")).unwrap();
        assert!(
            csv.lines().next().unwrap().contains(&flags.join("=")[2..]),
            "{flags:?}: {}",
            csv.lines().next().unwrap()
        );
    }
}

#[test]
fn a_sweep_journal_is_not_reused_across_interfaces() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    assert!(short_sweep(&dir, &[]).status.success());
    let o = short_sweep(&dir, &["--compensator", "lead"]);
    assert_refused(&o, &["--fresh"]);
    let o = short_sweep(&dir, &["--compensator", "lead", "--fresh"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        sweep_interface(&dir),
        interface_errors(&["--compensator", "lead"])
    );
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

/// The rows of `study.csv` as maps from column name to cell.
fn study_rows(dir: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = fs::read_to_string(dir.join("study.csv")).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

const RUN: &str =
    "[run]\nt_end = 60.0\ntransient = 10.0\nmeasures = [\"lambda1\", \"interface\"]\n";

#[test]
fn study_accepts_choice_keys_in_parameters_and_as_an_axis() {
    let tmp = tempfile::tempdir().unwrap();
    let lead = interface_errors(&["--compensator", "lead"]);
    let none = interface_errors(&[]);
    // A fixed choice.
    let file = write(
        tmp.path(),
        "fixed.toml",
        &format!("model = \"pendulum\"\n[parameters]\ncompensator = \"lead\"\n[[axis]]\nname = \"k_p\"\nvalues = [10.0]\n{RUN}"),
    );
    let out = tmp.path().join("fixed");
    ok(&["study", s(&file), "--out", s(&out)]);
    let rows = study_rows(&out);
    let phase: f64 = rows[0]["interface_phase_error"].parse().unwrap();
    assert_eq!(phase, lead.1);
    // A choice as an axis: the CSV names the options, each point has its part.
    let file = write(
        tmp.path(),
        "axis.toml",
        &format!("model = \"pendulum\"\n[[axis]]\nname = \"compensator\"\nvalues = [\"none\", \"lead\"]\n[[axis]]\nname = \"k_p\"\nvalues = [10.0]\n{RUN}"),
    );
    let out = tmp.path().join("axis");
    ok(&["study", s(&file), "--out", s(&out)]);
    let rows = study_rows(&out);
    assert_eq!(rows.len(), 2);
    assert_eq!(
        (
            rows[0]["compensator"].as_str(),
            rows[1]["compensator"].as_str()
        ),
        ("none", "lead")
    );
    let phases: Vec<f64> = rows
        .iter()
        .map(|r| r["interface_phase_error"].parse().unwrap())
        .collect();
    assert_eq!(phases, [none.1, lead.1]);
    // Bad choices are named.
    for (text, part) in [
        (
            "[parameters]\ncompensator = \"leed\"\n",
            "did you mean `lead`",
        ),
        ("[parameters]\ncompensator = 1\n", "must be a string"),
        (
            "[parameters]\nk_p = \"lead\"\n",
            "must be a number, got string",
        ),
    ] {
        let file = write(
            tmp.path(),
            "bad.toml",
            &format!("model = \"pendulum\"\n{text}[[axis]]\nname = \"k_i\"\nvalues = [1.0]\n"),
        );
        assert_refused(
            &hybridsim(&["study", s(&file), "--out", s(&tmp.path().join("bad"))]),
            &[part],
        );
    }
    for (values, part) in [
        ("[\"none\", \"leed\"]", "did you mean `lead`"),
        ("[0.0, 1.0]", "is a choice"),
        ("[\"lead\", \"lead\"]", "appears twice"),
    ] {
        let file = write(
            tmp.path(),
            "bad.toml",
            &format!("model = \"pendulum\"\n[[axis]]\nname = \"compensator\"\nvalues = {values}\n"),
        );
        assert_refused(
            &hybridsim(&["study", s(&file), "--out", s(&tmp.path().join("bad"))]),
            &[part],
        );
    }
}

#[test]
fn an_axis_may_not_override_a_fixed_parameter() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(
        tmp.path(),
        "s.toml",
        "model = \"pendulum\"\n[parameters]\nk_p = 3.0\n[[axis]]\nname = \"k_p\"\nvalues = [8.0, 10.0]\n",
    );
    let out = tmp.path().join("out");
    assert_refused(
        &hybridsim(&["study", s(&file), "--out", s(&out)]),
        &["`k_p` is both a fixed value in [parameters] and an axis"],
    );
    assert!(!out.exists());
}

#[test]
fn studies_that_would_fail_at_every_point_are_refused_before_computing() {
    let tmp = tempfile::tempdir().unwrap();
    let axis =
        |name: &str, values: &str| format!("[[axis]]\nname = \"{name}\"\nvalues = {values}\n");
    for (body, part) in [
        (
            format!(
                "{}[run]\nt_end = 5.0\ntransient = 10.0\n",
                axis("k_p", "[8.0]")
            ),
            "invalid t_end = 5",
        ),
        (
            format!("{}[run]\ntransient = -inf\n", axis("k_p", "[8.0]")),
            "invalid transient = -inf",
        ),
        (
            format!(
                "{}[run]\nt_end = 60.0\ntransient = 10.0\n",
                axis("hybrid_state[9]", "[0.0]")
            ),
            "below the hybrid's dimension 5",
        ),
        (
            format!(
                "{}[run]\nt_end = 60.0\ntransient = 10.0\n",
                axis("pade_order", "[1.5]")
            ),
            "expected an integer in [1, 10]",
        ),
    ] {
        let file = write(
            tmp.path(),
            "s.toml",
            &format!("model = \"pendulum\"\n{body}"),
        );
        let out = tmp.path().join("out");
        assert_refused(&hybridsim(&["study", s(&file), "--out", s(&out)]), &[part]);
        assert!(!out.exists(), "{part}: nothing is written");
    }
    let out = tmp.path().join("sweep");
    assert_refused(
        &hybridsim(&[
            "sweep",
            "--param",
            "pade_order",
            "--values",
            "1.5",
            "--out",
            s(&out),
        ]),
        &["pade_order = 1.5", "an integer in [1, 10]"],
    );
    assert!(!out.exists());
    // A failure at some points only is those points' result: the study runs.
    let file = write(
        tmp.path(),
        "some.toml",
        &format!(
            "model = \"pendulum\"\n[parameters]\nk_p = 0.0\nk_i = 100.0\n{}[run]\nt_end = 60.0\ntransient = 10.0\nmeasures = [\"lambda1\"]\n",
            axis("m_a", "[0.5, 100.0]")
        ),
    );
    let out = tmp.path().join("some");
    ok(&["study", s(&file), "--out", s(&out)]);
    let rows = study_rows(&out);
    assert_eq!(rows[0]["failure_kind"], "");
    assert_eq!(rows[1]["failure_kind"], "hybrid=unstable_interface");
}

#[test]
fn err_lambda1_is_reported_only_where_both_systems_are_chaotic() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    // μ̄ = 0.05: both pendulums settle on the same small periodic swing.
    ok(&[
        "sweep",
        "--param",
        "mu_bar",
        "--values",
        "0.05,1.2",
        "--t-end",
        "300",
        "--transient",
        "100",
        "--out",
        s(&dir),
    ]);
    let v = json_file(&dir.join("sweep.json"));
    let points = v["points"].as_array().unwrap();
    let class = |p: &Value, side: &str| p[side]["Ok"]["classification"].as_str().map(String::from);
    assert_eq!(class(&points[0], "reference").as_deref(), Some("periodic"));
    assert_eq!(class(&points[0], "hybrid").as_deref(), Some("periodic"));
    assert!(points[0]["err_lambda1"].is_null(), "{}", points[0]);
    // `compare` says the same of the same point.
    let c: Value = serde_json::from_slice(
        &ok(&[
            "compare",
            "--mu-bar",
            "0.05",
            "--t-end",
            "300",
            "--transient",
            "100",
            "--l2-time",
            "10",
            "--json",
        ])
        .stdout,
    )
    .unwrap();
    assert!(c["errors"]["lambda1"].is_null(), "{}", c["errors"]);
    // Where both are chaotic it is Eq. 31's relative error of the two λ1.
    assert_eq!(class(&points[1], "reference").as_deref(), Some("chaotic"));
    assert_eq!(class(&points[1], "hybrid").as_deref(), Some("chaotic"));
    let l = |side: &str| points[1][side]["Ok"]["exponents"][0].as_f64().unwrap();
    let e = points[1]["err_lambda1"].as_f64().unwrap();
    assert_eq!(e, ((l("reference") - l("hybrid")) / l("reference")).abs());
}
