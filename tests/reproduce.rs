//! End-to-end test of `hybridsim reproduce --quick`: every figure's files, the
//! data's shape, the paper's classifications, and the report in a real browser.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Run the quick reproduction once for all tests of this file.
fn output_dir() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_hybridsim"))
            .args(["reproduce", "--quick", "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "reproduce failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        (dir, out)
    })
    .1
}

const FIGURES: [&str; 25] = [
    "fig06", "fig07", "fig08", "fig09", "fig10", "fig11", "fig12", "fig13", "fig14", "fig15",
    "fig16", "fig17", "fig18", "fig19", "fig20", "fig21", "figA22", "figA23", "figA24", "figA25",
    "figA26", "figA27", "figA28", "figA29", "pid",
];

#[test]
fn every_figure_has_csv_svg_and_png_with_finite_data() {
    let out = output_dir();
    for id in FIGURES {
        for ext in ["csv", "svg", "png"] {
            let p = out.join(format!("{id}.{ext}"));
            assert!(
                p.metadata().map(|m| m.len() > 100).unwrap_or(false),
                "{} missing or empty",
                p.display()
            );
        }
        let csv = std::fs::read_to_string(out.join(format!("{id}.csv"))).unwrap();
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some("panel,series,x,y"), "{id}");
        let mut rows = 0;
        for line in lines {
            let fields: Vec<&str> = line.rsplitn(3, ',').collect();
            let (y, x) = (
                fields[0].parse::<f64>().unwrap(),
                fields[1].parse::<f64>().unwrap(),
            );
            assert!(x.is_finite() && y.is_finite(), "{id}: {line}");
            rows += 1;
        }
        assert!(rows > 0, "{id} has no data");
        let png = std::fs::read(out.join(format!("{id}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}

#[test]
fn the_papers_cases_are_classified_as_in_the_paper() {
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(output_dir().join("results.json")).unwrap())
            .unwrap();
    let find = |mu: f64, k_i: f64| {
        results["comparisons"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| {
                (c["mu_bar"].as_f64().unwrap() - mu).abs() < 1e-9
                    && (c["k_i"].as_f64().unwrap() - k_i).abs() < 1e-9
            })
            .unwrap()["result"]["Ok"]
            .clone()
    };
    for (mu, r, h) in [
        (0.7, "periodic", "periodic"),
        (1.2, "chaotic", "chaotic"),
        (2.2, "chaotic", "chaotic"),
        (3.0, "periodic", "chaotic"),
    ] {
        let c = find(mu, 3.0);
        assert_eq!(c["reference"]["classification"], r, "reference at μ̄ = {mu}");
        assert_eq!(c["hybrid"]["classification"], h, "hybrid at μ̄ = {mu}");
    }
    // μ̄ = 1.114 from rest at the horizontal: both periodic, rotating opposite ways,
    // so E2 is large (paper: ≈ 1.3).
    let c = find(1.114, 3.0);
    assert_eq!(c["case"], "periodic-periodic");
    let (wr, wh) = (
        c["reference"]["rotation"].as_f64().unwrap(),
        c["hybrid"]["rotation"].as_f64().unwrap(),
    );
    assert!(
        wr * wh < 0.0 && wr.abs() > 0.1 && wh.abs() > 0.1,
        "rotations {wr}, {wh}"
    );
    assert!(c["errors"]["e2"].as_f64().unwrap() > 1.0);
    // The Ki study, μ̄ = 3.0: the hybrid is chaotic at Ki = 3 and periodic by Ki = 6.
    let ki = results["ki"].as_array().unwrap();
    let class = |k: f64| {
        ki.iter()
            .find(|r| r["mu_bar"] == 3.0 && r["k_i"] == k)
            .unwrap()["hybrid_classification"]
            .clone()
    };
    assert_eq!(class(3.0), "chaotic");
    assert_eq!(class(6.0), "periodic");
    // Every sweep row carries both systems' exponents or a recorded failure.
    for row in results["sweep_ki3"].as_array().unwrap() {
        for sys in ["reference", "hybrid"] {
            let r = &row[sys];
            assert!(r.get("Ok").is_some() || r.get("Err").is_some(), "{row}");
        }
    }
}

/// Regression: Fig. 20 draws μ̄ = 1.114 from three initial
/// states at rest (θ0 = 0, 0.1, −π/2), the −π/2 series being the Ki study's own;
/// Fig. 19 keeps its three μ̄. The claim names each start's level count.
#[test]
fn fig20_draws_three_initial_states_and_its_claim_names_them() {
    let out = output_dir();
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let series = results["ki_initial_states"].as_array().unwrap();
    let starts: Vec<(&str, f64)> = series
        .iter()
        .map(|s| {
            (
                s["start"].as_str().unwrap(),
                s["initial"]["theta0"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        starts,
        vec![
            ("initial", 0.0),
            ("displaced", 0.1),
            ("opposite", -std::f64::consts::FRAC_PI_2)
        ]
    );
    let ki_1114: Vec<&serde_json::Value> = results["ki"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["mu_bar"] == 1.114)
        .collect();
    let opposite: Vec<&serde_json::Value> = series[2]["rows"].as_array().unwrap().iter().collect();
    assert_eq!(opposite, ki_1114, "the −π/2 series is the Ki study's");
    for s in series {
        assert_eq!(s["mu_bar"], 1.114);
        assert_eq!(s["rows"].as_array().unwrap().len(), ki_1114.len());
    }
    let labels = |id: &str| -> std::collections::BTreeSet<String> {
        std::fs::read_to_string(out.join(format!("{id}.csv")))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                // panel,series,x,y with the series quoted if it holds a comma.
                let head = l.rsplitn(3, ',').nth(2).unwrap();
                let series = head.split_once(',').unwrap().1;
                series.trim_matches('"').to_string()
            })
            .collect()
    };
    assert_eq!(labels("fig19").len(), 3);
    let fig20 = labels("fig20");
    assert_eq!(fig20.len(), 5, "{fig20:?}");
    for theta0 in ["θ0 = 0", "θ0 = 0.1", "θ0 = −π/2"] {
        assert!(fig20.contains(&format!("μ̄ = 1.114, {theta0}")), "{fig20:?}");
    }
    let claim = results["claims"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["claim"].as_str().unwrap().starts_with("Fig. 20"))
        .unwrap();
    let ours = claim["ours"].as_str().unwrap();
    for theta0 in ["θ0 = 0:", "θ0 = 0.1:", "θ0 = −π/2:"] {
        assert!(ours.contains(theta0), "{ours}");
    }
}

/// Regression: in the reproduction's comparisons the
/// chaos errors are null unless both are chaotic, and `errors_stderr` has
/// every key of `errors`; the numbers table quotes them with ±.
#[test]
fn comparisons_quote_chaos_errors_only_where_both_are_chaotic() {
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(output_dir().join("results.json")).unwrap())
            .unwrap();
    let mut chaotic = 0;
    for row in results["comparisons"].as_array().unwrap() {
        let c = &row["result"]["Ok"];
        let keys =
            |v: &serde_json::Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
        assert_eq!(keys(&c["errors"]), keys(&c["errors_stderr"]));
        let both = c["case"] == "chaotic-chaotic";
        chaotic += usize::from(both);
        for key in ["lambda1", "lyapunov_dimension"] {
            assert_eq!(c["errors"][key].is_number(), both, "{key} at {row}");
            assert_eq!(c["errors_stderr"][key].is_number(), both, "{key}");
        }
    }
    assert!(chaotic >= 2, "the paper's chaotic cases");
    for n in results["numbers"].as_array().unwrap() {
        let ours = n["ours"].as_str().unwrap();
        assert!(ours.contains(" ± ") || ours == "—", "{n}");
    }
}

/// The numbers inside every `[a %, b %]` after `key` in `s`, in order.
fn percent_pairs(s: &str, key: &str) -> Vec<[f64; 2]> {
    s.match_indices(key)
        .map(|(i, _)| {
            let rest = &s[i + key.len()..];
            let inner = rest.split(']').next().unwrap();
            let (a, b) = inner.split_once(", ").unwrap();
            let num = |t: &str| t.trim_end_matches(" %").parse::<f64>().unwrap();
            [num(a), num(b)]
        })
        .collect()
}

/// The 95 % Wilson interval of k of n as the roots of the score test's
/// quadratic, (n + z²) p² − (2k + z²) p + k²/n = 0 (Wilson 1927).
fn wilson_roots(k: f64, n: f64) -> [f64; 2] {
    let z2 = 1.959963984540054_f64.powi(2);
    let (a, b, c) = (n + z2, -(2.0 * k + z2), k * k / n);
    let d = (b * b - 4.0 * a * c).max(0.0).sqrt();
    [(-b - d) / (2.0 * a), (-b + d) / (2.0 * a)]
}

/// A fraction claim quotes its 95 % Wilson interval beside the paper's band,
/// and its verdict is what the three-state rule gives for those numbers:
/// reproduced if the interval lies inside the band, consistent if they
/// overlap, differs if they are disjoint (both parts of Fig. 16 must hold).
/// The report renders every verdict of results.json, with the legend.
#[test]
fn fraction_claims_are_judged_by_their_wilson_interval_against_the_band() {
    let out = output_dir();
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let claims = results["claims"].as_array().unwrap();
    let rank = |v: &str| {
        ["Differs", "NotChecked", "Consistent", "Reproduced"]
            .iter()
            .position(|x| *x == v)
            .unwrap()
    };
    let mut determined = 0;
    for prefix in ["Fig. 6:", "Fig. 15:", "Fig. 16:", "Fig. 17:", "Fig. 19:"] {
        let found: Vec<&serde_json::Value> = claims
            .iter()
            .filter(|c| c["claim"].as_str().unwrap().starts_with(prefix))
            .collect();
        assert!(!found.is_empty(), "{prefix} missing");
        for c in found {
            let (paper, ours) = (c["paper"].as_str().unwrap(), c["ours"].as_str().unwrap());
            let verdict = c["verdict"].as_str().unwrap();
            let intervals = percent_pairs(ours, "95 % Wilson [");
            let bands = percent_pairs(paper, "band [");
            assert!(
                !intervals.is_empty() && intervals.len() == bands.len(),
                "{c}"
            );
            // The printed interval is rounded outward to whole percent, so it
            // decides a part only where rounding cannot change the state.
            let mut worst = Some(3);
            for ([a, b], [lo, hi]) in intervals.iter().zip(&bands) {
                assert!(0.0 <= *a && a <= b && *b <= 100.0, "{c}");
                let state = if lo <= a && b <= hi {
                    Some(3)
                } else if *b < *lo || *hi < *a {
                    Some(0)
                } else if (*a < lo - 1.0 || *b > hi + 1.0) && a + 1.0 < *hi && *lo < b - 1.0 {
                    Some(2)
                } else {
                    None
                };
                worst = match (worst, state) {
                    (Some(w), Some(s)) => Some(w.min(s)),
                    _ => None,
                };
            }
            let Some(expected) = worst else { continue };
            if prefix == "Fig. 6:" || prefix == "Fig. 19:" {
                // A second, exact condition (mismatches exist; the curve ends lower)
                // can only lower the verdict.
                assert!(rank(verdict) <= expected, "{c}");
            } else {
                assert_eq!(rank(verdict), expected, "{c}");
                determined += 1;
            }
        }
    }
    assert!(determined > 0, "no fraction claim could be checked");
    // The interval itself, recomputed from "P % of N" for Figs. 15 and 17.
    for prefix in ["Fig. 15:", "Fig. 17:"] {
        let c = claims
            .iter()
            .find(|c| c["claim"].as_str().unwrap().starts_with(prefix))
            .unwrap();
        let ours = c["ours"].as_str().unwrap();
        let (pct, rest) = ours.split_once(" % of ").unwrap();
        let n: f64 = rest.split(' ').next().unwrap().parse().unwrap();
        let k = (pct.parse::<f64>().unwrap() * n / 100.0).round();
        let [lo, hi] = wilson_roots(k, n);
        let printed = percent_pairs(ours, "95 % Wilson [")[0];
        assert_eq!(
            printed,
            [(100.0 * lo + 1e-9).floor(), (100.0 * hi - 1e-9).ceil()],
            "{ours}"
        );
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let words = |v: &str| match v {
        "Reproduced" => "reproduced",
        "Consistent" => "consistent",
        "Differs" => "differs",
        _ => "not checked",
    };
    let class = |v: &str| match v {
        "Reproduced" => "v-ok",
        "Consistent" => "v-mid",
        "Differs" => "v-diff",
        _ => "v-none",
    };
    let count = |v: &str| claims.iter().filter(|c| c["verdict"] == v).count();
    let counts = format!(
        "{} reproduced, {} consistent, {} differ, {} not checked",
        count("Reproduced"),
        count("Consistent"),
        count("Differs"),
        count("NotChecked")
    );
    assert!(md.contains(&counts) && html.contains(&counts), "{counts}");
    for v in ["Reproduced", "Consistent", "Differs", "NotChecked"] {
        let rows = format!("| **{}** |", words(v));
        assert_eq!(md.matches(&rows).count(), count(v), "{v} in report.md");
        let cell = format!("<td class=\"verdict {}\">{}</td>", class(v), words(v));
        assert_eq!(html.matches(&cell).count(), count(v), "{v} in report.html");
        assert!(
            md.contains(&format!("- **{}**: ", words(v))),
            "legend of {v}"
        );
    }
    assert!(
        md.contains("95 % Wilson score interval") && html.contains("95 % Wilson score interval")
    );
}

#[test]
fn the_report_renders_in_a_headless_browser_with_every_image() {
    let out = output_dir();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the report must not reference the network"
    );
    for id in FIGURES {
        assert!(
            html.contains(&format!("id=\"fig-{id}\"")),
            "{id} missing from the report"
        );
    }
    let chromium = ["chromium", "chromium-browser"].into_iter().find(|c| {
        Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    });
    let Some(chromium) = chromium else {
        // CI installs Chromium (see .ci/run); elsewhere the browser half is optional.
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have chromium for the browser test"
        );
        eprintln!("chromium not found: skipping the browser half of this test");
        return;
    };
    let profile = tempfile::tempdir().unwrap();
    let o = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            // Any request that tried to leave the machine would fail to resolve.
            "--host-resolver-rules=MAP * ~NOTFOUND",
            &format!("--user-data-dir={}", profile.path().display()),
            "--virtual-time-budget=5000",
            "--dump-dom",
        ])
        .arg(format!("file://{}", out.join("report.html").display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && dom.contains("</html>"),
        "chromium failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let attr = |name: &str| -> usize {
        let key = format!("{name}=\"");
        let start = dom
            .find(&key)
            .unwrap_or_else(|| panic!("{name} not set: the page did not finish loading"))
            + key.len();
        dom[start..].split('"').next().unwrap().parse().unwrap()
    };
    assert_eq!(attr("data-images-broken"), 0);
    assert_eq!(attr("data-images-ok"), html.matches("<img ").count());
    assert!(attr("data-images-ok") >= FIGURES.len());
}

fn run_reproduce(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hybridsim"))
        .arg("reproduce")
        .args(args)
        .output()
        .unwrap()
}

/// Every file of `dir` except run.json (run metadata) and the journal (a
/// checkpoint whose line order follows the threads), by name.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), p))
        .filter(|(n, _)| n != "run.json" && n != "journal.jsonl" && !n.starts_with('.'))
        .map(|(n, p)| (n, std::fs::read(p).unwrap()))
        .collect();
    files.sort();
    files
}

/// Regression: report.html and report.md held the wall time and the
/// thread count, so they differed after a resume and across --jobs.
#[test]
fn reports_are_identical_across_jobs_resumes_and_reruns() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let only = ["--quick", "--only", "fig08,fig19"];
    for (out, jobs) in [(&a, "1"), (&b, "2")] {
        let o =
            run_reproduce(&[&only[..], &["--jobs", jobs, "--out", out.to_str().unwrap()]].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let first = outputs(&a);
    assert!(first.iter().any(|(n, _)| n == "report.md"));
    assert_eq!(first, outputs(&b), "--jobs 1 against --jobs 2");
    // A rerun into the same directory resumes from the journal.
    let o = run_reproduce(&[&only[..], &["--jobs", "2", "--out", a.to_str().unwrap()]].concat());
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("reused"));
    assert_eq!(first, outputs(&a), "a resumed run against the first");
    let md = String::from_utf8(std::fs::read(a.join("report.md")).unwrap()).unwrap();
    assert!(md.contains("run.json") && !md.contains("run time"));
}

fn sigint(child: &std::process::Child) {
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -INT failed");
}

/// Every line of a journal is a JSON object; point lines carry a checksum.
fn assert_journal_is_valid(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    for (k, line) in text.lines().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line)
            .unwrap_or_else(|e| panic!("journal line {k} is not JSON ({e}): {line}"));
        assert!(k == 0 || v.get("sum").is_some(), "line {k} has no checksum");
    }
    assert!(text.is_empty() || text.ends_with('\n'));
}

fn spawn_reproduce(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_hybridsim"))
        .arg("reproduce")
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Regression: Ctrl-C during the stages after the λ1 sweeps (here the
/// basin map, the only stage of `--only basin`) was swallowed and the run
/// exited 0. It now exits 130 within a second with the journal intact.
#[test]
fn ctrl_c_in_a_late_stage_exits_130_within_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut child =
        spawn_reproduce(&["--quick", "--only", "basin", "--out", out.to_str().unwrap()]);
    // The basin map alone takes several seconds; by now it is running.
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "finished before Ctrl-C"
    );
    let t = std::time::Instant::now();
    sigint(&child);
    let status = child.wait().unwrap();
    let took = t.elapsed().as_secs_f64();
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert_eq!(status.code(), Some(130), "{stderr}");
    assert!(took < 1.0, "took {took} s to stop");
    assert!(stderr.contains("Ctrl-C"), "{stderr}");
    assert!(!out.join("report.html").exists());
    assert_journal_is_valid(&out.join("journal.jsonl"));
}

/// Regression: two runs into one directory both exited 0 with their
/// journal lines interleaved. The second now exits 2 naming the directory
/// and the first's process id; the journal stays valid JSON lines.
#[test]
fn a_second_run_into_the_same_directory_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let args = ["--quick", "--out", out.to_str().unwrap()];
    let mut first = spawn_reproduce(&args);
    std::thread::sleep(std::time::Duration::from_millis(300));
    let second = run_reproduce(&args);
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(out.to_str().unwrap()), "{stderr}");
    assert!(
        stderr.contains(&format!("process {}", first.id())),
        "{stderr}"
    );
    // Stop the first (Ctrl-C) once it has journaled some points.
    std::thread::sleep(std::time::Duration::from_secs(3));
    sigint(&first);
    let status = first.wait().unwrap();
    assert!(matches!(status.code(), Some(0 | 130)), "{status:?}");
    assert_journal_is_valid(&out.join("journal.jsonl"));
}

/// `--no-showcases` skips the two showcase studies (their figures
/// are absent) and keeps the paper's figures.
#[test]
fn no_showcases_skips_the_two_showcase_studies() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = run_reproduce(&[
        "--quick",
        "--no-showcases",
        "--only",
        "fig08,study_verdict,study_basin",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("fig08.csv").is_file());
    for id in ["study_verdict", "study_basin"] {
        assert!(!out.join(format!("{id}.csv")).exists(), "{id} was made");
    }
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert!(run["figures_wall_time_s"].as_f64().unwrap() >= 0.0);
}
