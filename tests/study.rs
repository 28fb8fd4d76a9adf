//! End-to-end tests of `hybridsim study` and `hybridsim merge`: rows against
//! per-point analyses, shards merged against the unsharded run, refusals,
//! a SIGKILLed run resumed, thread-count independence.

use hybridsim::analysis::RegimeKind;
use hybridsim::models::Parameters;
use hybridsim::study::compare::relative_error;
use hybridsim::study::sweep::{analyse_point, PointSettings};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hybridsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hybridsim"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> Output {
    let o = hybridsim(args);
    assert!(
        o.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// A 4 × 3 study over μ̄ × Ki at a short horizon.
const GRID: &str = r#"model = "pendulum"
[[axis]]
name = "mu_bar"
values = [0.7, 1.0, 1.2, 1.5]
[[axis]]
name = "k_i"
values = [1.0, 3.0, 10.0]
[run]
t_end = 300.0
transient = 50.0
measures = ["lambda1", "classification", "err_lambda1", "interface"]
"#;

/// A smaller 3 × 2 study (shards, resume, threads).
const SMALL: &str = r#"model = "pendulum"
[[axis]]
name = "mu_bar"
values = [0.8, 1.2, 1.6]
[[axis]]
name = "k_p"
values = [5.0, 10.0]
[run]
t_end = 200.0
transient = 40.0
measures = ["lambda1", "classification", "err_lambda1", "err_dl"]
"#;

fn write_study(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_two_d_study_equals_its_points_analysed_one_by_one() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_study(dir.path(), "s.toml", GRID);
    let out = dir.path().join("out");
    ok(&["study", s(&file), "--out", s(&out)]);
    let csv = String::from_utf8(read(&out.join("study.csv"))).unwrap();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 12);
    let settings = PointSettings {
        t_end: 300.0,
        transient: 50.0,
        ..PointSettings::default()
    };
    let mut k = 0;
    for mu_bar in [0.7, 1.0, 1.2, 1.5] {
        for k_i in [1.0, 3.0, 10.0] {
            let row = &rows[k];
            assert_eq!(row[col("index")], k.to_string());
            assert_eq!(row[col("mu_bar")].parse::<f64>().unwrap(), mu_bar);
            assert_eq!(row[col("k_i")].parse::<f64>().unwrap(), k_i);
            let p = Parameters {
                mu_bar,
                k_i,
                ..Parameters::default()
            };
            let r = analyse_point(&p.reference().unwrap(), &[0.0, 0.0], &settings).unwrap();
            let h = p.hybrid().unwrap();
            let hr = analyse_point(&h, &h.initial_state(0.0, 0.0), &settings).unwrap();
            let num = |c: &str| row[col(c)].parse::<f64>().unwrap();
            assert_eq!(num("reference_lambda1"), r.exponents[0], "point {k}");
            assert_eq!(num("reference_lambda1_stderr"), r.exponents_stderr[0]);
            assert_eq!(num("hybrid_lambda1"), hr.exponents[0], "point {k}");
            assert_eq!(num("hybrid_lambda1_stderr"), hr.exponents_stderr[0]);
            assert_eq!(
                row[col("reference_classification")],
                r.classification.to_string()
            );
            assert_eq!(
                row[col("hybrid_classification")],
                hr.classification.to_string()
            );
            // Eq. 31 where both are chaotic, empty elsewhere (as `compare`).
            let both_chaotic =
                (r.classification, hr.classification) == (RegimeKind::Chaotic, RegimeKind::Chaotic);
            assert_eq!(
                row[col("err_lambda1")].parse::<f64>().ok(),
                both_chaotic.then(|| relative_error(r.exponents[0], hr.exponents[0]))
            );
            let i = p.interface().unwrap().error_at(p.omega);
            assert_eq!(num("interface_magnitude_error"), i.magnitude_error);
            assert_eq!(num("interface_phase_error"), i.phase_error);
            let verdict = match (r.classification, hr.classification) {
                (RegimeKind::Periodic, RegimeKind::Periodic) => "both_periodic",
                (RegimeKind::Chaotic, RegimeKind::Chaotic) => "both_chaotic",
                (RegimeKind::Undetermined, _) | (_, RegimeKind::Undetermined) => "undetermined",
                _ => "mismatch",
            };
            assert_eq!(row[col("verdict")], verdict);
            k += 1;
        }
    }
    // The 2-D outputs: the verdict map and a map per measure, and the page.
    for f in [
        "map_verdict.svg",
        "map_verdict.png",
        "map_err_lambda1.png",
        "map_hybrid_lambda1.svg",
        "study.html",
        "study.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let json: serde_json::Value = serde_json::from_slice(&read(&out.join("study.json"))).unwrap();
    assert_eq!(json["points"].as_array().unwrap().len(), 12);
    let html = String::from_utf8(read(&out.join("study.html"))).unwrap();
    assert!(html.contains("data:image/png;base64,") && html.contains("Failed points (0)"));
}

#[test]
fn shards_merged_equal_the_unsharded_run_and_bad_merges_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_study(dir.path(), "s.toml", SMALL);
    let whole = dir.path().join("whole");
    ok(&["study", s(&file), "--out", s(&whole), "--jobs", "2"]);
    let shard = |i: usize| dir.path().join(format!("shard{i}"));
    for i in 1..=3 {
        let o = ok(&[
            "study",
            s(&file),
            "--out",
            s(&shard(i)),
            "--shard",
            &format!("{i}/3"),
            "--jobs",
            "1",
        ]);
        assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("shard {i}/3: 2 of 6 points")));
        assert!(!shard(i).join("study.csv").exists());
    }
    let merged = dir.path().join("merged");
    ok(&[
        "merge",
        s(&shard(3)),
        s(&shard(1)),
        s(&shard(2)),
        "--out",
        s(&merged),
    ]);
    for f in ["study.csv", "study.json", "map_verdict.svg"] {
        assert_eq!(read(&whole.join(f)), read(&merged.join(f)), "{f}");
    }
    // A missing shard: exit 2, naming it.
    let o = hybridsim(&[
        "merge",
        s(&shard(1)),
        s(&shard(3)),
        "--out",
        s(&dir.path().join("m2")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("missing shard 2/3"), "{err}");
    // A shard of another study (another horizon): exit 2, naming it.
    let other = write_study(
        dir.path(),
        "other.toml",
        &SMALL.replace("t_end = 200.0", "t_end = 150.0"),
    );
    let foreign = dir.path().join("foreign");
    ok(&["study", s(&other), "--out", s(&foreign), "--shard", "2/3"]);
    let o = hybridsim(&[
        "merge",
        s(&shard(1)),
        s(&foreign),
        s(&shard(3)),
        "--out",
        s(&dir.path().join("m3")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("shard 2/3 in") && err.contains("belongs to another study"),
        "{err}"
    );
    assert!(err.contains("foreign"), "{err}");
}

#[test]
fn a_sigkilled_study_resumes_to_the_same_bytes_and_threads_do_not_matter() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_study(dir.path(), "s.toml", SMALL);
    let one = dir.path().join("one");
    ok(&["study", s(&file), "--out", s(&one), "--jobs", "1"]);
    let two = dir.path().join("two");
    ok(&["study", s(&file), "--out", s(&two), "--jobs", "2"]);
    for f in ["study.csv", "study.json", "map_verdict.png", "study.html"] {
        assert_eq!(read(&one.join(f)), read(&two.join(f)), "{f}");
    }
    // Kill at a moment that varies from run to run, then rerun the same command.
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let delay = 10 + u64::from(nanos % 300);
    let killed = dir.path().join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_hybridsim"))
        .args(["study", s(&file), "--out", s(&killed), "--jobs", "2"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(delay));
    let _ = child.kill();
    let _ = child.wait();
    ok(&["study", s(&file), "--out", s(&killed), "--jobs", "2"]);
    for f in ["study.csv", "study.json", "map_verdict.png", "study.html"] {
        assert_eq!(
            read(&one.join(f)),
            read(&killed.join(f)),
            "{f} after a kill at {delay} ms"
        );
    }
    // Other settings in the same directory are refused unless --fresh.
    let other = write_study(
        dir.path(),
        "other.toml",
        &SMALL.replace("t_end = 200.0", "t_end = 150.0"),
    );
    let o = hybridsim(&["study", s(&other), "--out", s(&one)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--fresh"));
}

#[test]
fn bad_study_files_and_flags_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cases = [
        (GRID.replace("t_end", "t_edn"), "did you mean `t_end`"),
        (
            GRID.replace("name = \"k_i\"", "name = \"ki\""),
            "did you mean `k_i`",
        ),
        (
            GRID.replace("\"interface\"", "\"interfase\""),
            "did you mean `interface`",
        ),
        (GRID.replace("[1.0, 3.0, 10.0]", "[1.0, -3.0]"), "k_i"),
        (
            GRID.replace("[1.0, 3.0, 10.0]", "[3.0, 1.0]"),
            "must increase",
        ),
        ("model = \"pendulum\"\n".to_string(), "one or two [[axis]]"),
    ];
    for (k, (text, needle)) in cases.iter().enumerate() {
        let file = write_study(dir.path(), &format!("bad{k}.toml"), text);
        let o = hybridsim(&["study", s(&file), "--out", s(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {k}: {err}");
        assert!(err.contains(needle), "case {k}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "case {k}: {err}");
    }
    let file = write_study(dir.path(), "good.toml", GRID);
    let o = hybridsim(&["study", s(&file), "--out", s(&out), "--shard", "4/3"]);
    assert_eq!(o.status.code(), Some(2));
    let o = hybridsim(&["merge", s(dir.path()), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not a study shard"));
    let example = ok(&["study", "--example"]);
    let text = String::from_utf8(example.stdout).unwrap();
    assert!(hybridsim::study::spec::StudySpec::parse(&text).is_ok());
}

/// A 1 × 1 μ̄ × Ki study measuring the tracking indicators over a short window.
const TRACKING: &str = r#"model = "pendulum"
[[axis]]
name = "mu_bar"
values = [1.2]
[[axis]]
name = "k_i"
values = [3.0]
[run]
t_end = 60.0
transient = 10.0
solver = "stiff"
rtol = 1e-7
atol = 1e-7
l2_time = 40.0
measures = ["e2", "tracking"]
"#;

#[test]
fn the_tracking_measure_equals_the_compare_path_indicators_bit_for_bit() {
    use hybridsim::integrate::{Solver, Tolerances};
    use hybridsim::study::compare::{l2_errors_and_tracking, CompareSettings};
    let dir = tempfile::tempdir().unwrap();
    let file = write_study(dir.path(), "t.toml", TRACKING);
    let out = dir.path().join("out");
    ok(&["study", s(&file), "--out", s(&out)]);
    let p = Parameters {
        mu_bar: 1.2,
        k_i: 3.0,
        ..Parameters::default()
    };
    let settings = CompareSettings {
        solver: Solver::Stiff,
        tolerances: Tolerances {
            rtol: 1e-7,
            atol: 1e-7,
        },
        l2_time: 40.0,
        ..CompareSettings::default()
    };
    let (e2, _, t) = l2_errors_and_tracking(&p, &settings).unwrap();
    // The indicators are not trivial at this point (a lagging physical piece).
    assert!(t.j1_delay > 0.0 && t.j2_rms > 0.0 && t.j3_peak >= t.j2_rms);
    let csv = String::from_utf8(read(&out.join("study.csv"))).unwrap();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    let num = |name: &str| {
        let c = header.iter().position(|h| *h == name).unwrap();
        row[c].parse::<f64>().unwrap()
    };
    assert_eq!(num("j1_delay"), t.j1_delay);
    assert_eq!(num("j2_rms"), t.j2_rms);
    assert_eq!(num("j3_peak"), t.j3_peak);
    assert_eq!(num("e2"), e2);
    let json: serde_json::Value = serde_json::from_slice(&read(&out.join("study.json"))).unwrap();
    let tracking = &json["points"][0]["tracking"]["Ok"];
    assert_eq!(tracking["j1_delay"].as_f64(), Some(t.j1_delay));
    assert_eq!(tracking["j2_rms"].as_f64(), Some(t.j2_rms));
    assert_eq!(tracking["j3_peak"].as_f64(), Some(t.j3_peak));
    for f in ["map_j1_delay.svg", "map_j2_rms.png", "map_j3_peak.svg"] {
        assert!(out.join(f).is_file(), "{f}");
    }
}
