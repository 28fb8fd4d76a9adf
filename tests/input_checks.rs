//! Input files, output directories and argument messages, end to end: files
//! a user names are read only if regular and at most 16 MiB; `reproduce
//! --out` refuses what it cannot write with exit 2; missing arguments,
//! logarithmic grids, Ctrl-C in `sweep`, and messages that name the flag
//! typed with its valid range and print numbers short.

use std::fs;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_hybridsim");

/// Run with a deadline of a minute: a run that blocks (a FIFO with no
/// writer) is killed and fails the test instead of hanging it.
fn hybridsim(args: &[&str]) -> Output {
    hybridsim_within(args, Duration::from_secs(60))
}

fn hybridsim_within(args: &[&str], limit: Duration) -> Output {
    let child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary runs");
    wait_at_most(child, limit, args)
}

fn wait_at_most(mut child: Child, limit: Duration, what: &[&str]) -> Output {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!(
                "`hybridsim {}` still running after {limit:?}",
                what.join(" ")
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Assert a one-line error with `code` that contains every one of `parts`.
fn assert_error(o: &Output, code: i32, parts: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.starts_with("error: "), "{err}");
    for p in parts {
        assert!(err.contains(p), "{p:?} not in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

/// The longest run of digits in `text`.
fn longest_digit_run(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().unwrap().success();
    assert!(ok, "mkfifo {}", path.display());
}

#[test]
fn input_files_must_be_regular_files_of_at_most_16_mib() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fifo = d.join("pipe");
    mkfifo(&fifo);
    let fifo = fifo.to_str().unwrap();
    // 17 MiB, sparse: refused by its size, before it is read.
    let big = d.join("big.toml");
    fs::File::create(&big).unwrap().set_len(17 << 20).unwrap();
    let big = big.to_str().unwrap();
    let start = Instant::now();
    for (args, parts) in [
        (
            vec!["study", "/dev/zero"],
            vec!["cannot read study file /dev/zero: it is a character device; expected a regular file"],
        ),
        (
            vec!["simulate", "--config", "/dev/zero"],
            vec!["cannot read config file /dev/zero: it is a character device; expected a regular file"],
        ),
        (
            vec!["study", fifo],
            vec!["cannot read study file", "it is a FIFO; expected a regular file"],
        ),
        (
            vec!["compare", "--config", fifo],
            vec!["cannot read config file", "it is a FIFO; expected a regular file"],
        ),
        (
            vec!["study", big],
            vec!["it is larger than the limit of 16 MiB (17825792 bytes)"],
        ),
        (
            vec!["simulate", "--config", big],
            vec!["cannot read config file", "larger than the limit of 16 MiB"],
        ),
        (
            vec!["study", d.to_str().unwrap()],
            vec!["it is a directory; expected a regular file"],
        ),
    ] {
        // A short deadline: a reader without a limit takes gigabytes a second.
        assert_error(&hybridsim_within(&args, Duration::from_secs(5)), 2, &parts);
    }
    // Refused at once, not after reading gigabytes or waiting for a writer.
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "{:?}",
        start.elapsed()
    );

    // A shard directory whose shard.json is a FIFO is not a shard.
    let shard = d.join("shard");
    fs::create_dir(&shard).unwrap();
    mkfifo(&shard.join("shard.json"));
    let o = hybridsim(&[
        "merge",
        shard.to_str().unwrap(),
        "--out",
        d.join("m").to_str().unwrap(),
    ]);
    assert_error(&o, 2, &["is not a study shard", "it is a FIFO"]);

    // A regular config below the limit is read as before.
    let ok = d.join("ok.toml");
    fs::write(&ok, "mu_bar = 0.7\n").unwrap();
    let o = hybridsim(&["simulate", "--config", ok.to_str().unwrap(), "--t-end", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn reproduce_refuses_an_out_it_cannot_write_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file");
    fs::write(&file, "x").unwrap();
    let file = file.to_str().unwrap();
    let under_file = format!("{file}/sub");
    let run = |out: &str| hybridsim(&["reproduce", "--quick", "--only", "fig6", "--out", out]);
    assert_error(
        &run(file),
        2,
        &[&format!(
            "invalid --out {file}: it is a file; expected a directory"
        )],
    );
    assert_error(
        &run(&under_file),
        2,
        &[&format!(
            "invalid --out {under_file}: cannot create the directory"
        )],
    );
    // /proc takes no new directories, even for root.
    let o = run("/proc/hybridsim-out");
    assert_error(
        &o,
        2,
        &["invalid --out /proc/hybridsim-out: cannot create the directory"],
    );
    // An existing directory that takes no new files: /sys/kernel, read-only
    // even for root; without root, one whose permission bits say so.
    let ro = if Path::new("/sys/kernel").is_dir() {
        Some("/sys/kernel".to_string())
    } else {
        None
    };
    // SAFETY: `geteuid` only reads the process's effective user id.
    let root = unsafe { libc::geteuid() } == 0;
    let locked = dir.path().join("locked");
    fs::create_dir(&locked).unwrap();
    let mut dirs: Vec<String> = ro.into_iter().collect();
    if !root {
        use std::os::unix::fs::PermissionsExt;
        fs::set_permissions(&locked, fs::Permissions::from_mode(0o555)).unwrap();
        dirs.push(locked.to_str().unwrap().to_string());
    }
    for d in &dirs {
        let o = run(d);
        assert_error(
            &o,
            2,
            &[&format!("invalid --out {d}: cannot create files in it")],
        );
        // The OS error once, not repeated by the chain of causes.
        assert_eq!(stderr(&o).matches("(os error").count(), 1, "{}", stderr(&o));
    }
    // A journal that cannot be opened (here a directory in its place) is
    // named with its OS error once.
    let out = dir.path().join("journal-dir");
    fs::create_dir_all(out.join("journal.jsonl")).unwrap();
    let o = run(out.to_str().unwrap());
    let err = stderr(&o);
    assert!(err.contains("journal.jsonl: "), "{err}");
    assert_eq!(err.matches("(os error").count(), 1, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn missing_required_arguments_are_named() {
    for (args, named) in [
        (vec!["merge"], "<DIRS>..."),
        (vec!["sweep", "--values", "1"], "--param <PARAM>"),
        (vec!["sweep", "--param", "k_p"], "--values <VALUES>"),
        (vec!["sweep"], "--param <PARAM>, --values <VALUES>"),
    ] {
        let o = hybridsim(&args);
        assert_error(
            &o,
            2,
            &[&format!(
                "error: the following required arguments were not provided: {named} (see --help)"
            )],
        );
    }
}

#[test]
fn log_grids_span_ends_whose_ratio_overflows() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let o = hybridsim(&[
        "sweep",
        "--param",
        "k_p",
        "--log",
        "--values",
        "1e-320:1:3",
        "--t-end",
        "20",
        "--transient",
        "5",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = fs::read_to_string(out.join("sweep.csv")).unwrap();
    let values: Vec<&str> = csv
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(values.len(), 3, "{csv}");
    let v: Vec<f64> = values.iter().map(|s| s.parse().unwrap()).collect();
    // The ends as typed, the middle their geometric mean (1e-320 is
    // subnormal: as stored it is 9.99989e-321, and sqrt of that, not 1e-160).
    assert_eq!((v[0], v[2]), (1e-320, 1.0));
    let mean = f64::sqrt(1e-320);
    assert!(((v[1] - mean) / mean).abs() < 1e-12, "{values:?}");
    // Written short: 1e-320 is `1e-320`, not 321 digits.
    assert_eq!(values[0], "1e-320");
    assert!(values[1].len() <= 25, "{values:?}");
    // A bad count names --values, numbers short.
    let o = hybridsim(&["sweep", "--param", "k_p", "--log", "--values", "1e-320:1:0"]);
    assert_error(
        &o,
        2,
        &["invalid --values 1e-320:1:0: expected a count from 1 to 10000"],
    );
}

fn journal_lines(path: &Path) -> usize {
    fs::read_to_string(path).map_or(0, |t| t.lines().count())
}

#[test]
fn sweep_stops_on_ctrl_c_with_exit_130_and_resumes_from_its_journal() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let journal = out.join("journal.jsonl");
    let args = [
        "sweep",
        "--param",
        "k_d",
        "--values",
        "0:0.5:60",
        "--t-end",
        "1500",
        "--transient",
        "100",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    let child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The header and two points journaled.
    let start = Instant::now();
    while journal_lines(&journal) < 3 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no points journaled"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let sent = Instant::now();
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -INT failed");
    let o = wait_at_most(child, Duration::from_secs(30), &args);
    assert_error(
        &o,
        130,
        &[
            "stopped by Ctrl-C with",
            "journal.jsonl",
            "rerun the same command to resume",
        ],
    );
    // A point in flight finishes, or the watchdog exits after its grace.
    assert!(
        sent.elapsed() < Duration::from_secs(10),
        "{:?}",
        sent.elapsed()
    );
    let kept = journal_lines(&journal) - 1;
    assert!((2..60).contains(&kept), "{kept} points");
    assert!(!out.join("sweep.csv").exists());
    // Every journal line is whole JSON.
    for line in fs::read_to_string(&journal).unwrap().lines() {
        serde_json::from_str::<serde_json::Value>(line).unwrap();
    }
    // The same command resumes: the journaled points are reused. (Shorter
    // wait: only the run's start is checked, then it is stopped again.)
    let child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while journal_lines(&journal) < kept + 2 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "resumed run journals nothing"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let o = wait_at_most(child, Duration::from_secs(30), &args);
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(journal_lines(&journal) - 1 > kept);
}

#[test]
fn errors_name_the_flag_typed_with_its_valid_range() {
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["simulate", "--k-d", "1", "--n-d", "3e-308", "--t-end", "1"],
            "invalid --n-d 3e-308: expected a number > 0 or inf large enough that `k_p`/N, \
             `k_i`/N and 1/N are finite: at least max(1, |`k_p`|, |`k_i`|)/1.7976931348623157e308 = \
             5.562684646e-308",
        ),
        (
            // Subnormal: refused before the bound above is computed.
            vec!["simulate", "--k-d", "1", "--n-d", "1e-320", "--t-end", "1"],
            "invalid --n-d 1e-320: expected 0 or a normal floating-point number",
        ),
        (
            vec!["compare", "--omega", "1e-320"],
            "invalid --omega 1e-320: expected at least 2π/(--t-end − --transient) = \
             0.0006613879271: the Poincaré section needs one forcing period 2π/Ω after the \
             transient (2π/Ω = inf)",
        ),
        (
            vec!["compare", "--omega", "0.001", "--t-end", "1000"],
            "invalid --omega 0.001: expected at least 2π/(--t-end − --transient) = \
             0.01256637061",
        ),
        (
            vec!["compare", "--blocks", "-1"],
            "invalid --blocks -1: expected an integer >= 2",
        ),
        (
            vec!["compare", "--blocks", "0"],
            "invalid --blocks 0: expected an integer >= 2",
        ),
    ];
    for (args, expected) in &cases {
        let start = Instant::now();
        let o = hybridsim(args);
        assert_error(&o, 2, &[&format!("error: {expected}")]);
        // Refused before integrating (the forcing period used to be found
        // too long only after the exponents, 15 s later).
        assert!(start.elapsed() < Duration::from_secs(10), "{args:?}");
    }

    // A short delay: the message names --delay and the shortest delay the
    // stiffness bound allows, which is accepted while 2 % less is not.
    let o = hybridsim(&["simulate", "--delay", "1e-12", "--t-end", "1"]);
    assert_error(
        &o,
        2,
        &["error: invalid --delay 1e-12: expected 0 or at least "],
    );
    let err = stderr(&o);
    assert!(err.contains("‖L‖∞ = 6.885e13 > 1e12"), "{err}");
    let least: f64 = err
        .split("at least ")
        .nth(1)
        .and_then(|s| s.split(':').next())
        .unwrap()
        .parse()
        .unwrap();
    let at = |d: f64| hybridsim(&["simulate", "--delay", &d.to_string(), "--t-end", "1"]);
    assert!(
        at(least).status.success(),
        "--delay {least}: {}",
        stderr(&at(least))
    );
    let below = at(least * 0.98);
    assert_error(&below, 2, &["invalid --delay"]);
}

#[test]
fn messages_and_bode_data_print_numbers_short() {
    for (args, part) in [
        (
            vec!["interface", "--omega-min", "1e308"],
            "invalid --omega-max 10000: expected a number > --omega-min 1e308 and at most 1e12",
        ),
        (
            vec!["interface", "--omega-max", "-1e308"],
            "invalid --omega-max -1e308: expected",
        ),
    ] {
        let o = hybridsim(&args);
        assert_error(&o, 2, &[part]);
        assert!(longest_digit_run(&stderr(&o)) < 20, "{}", stderr(&o));
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bode");
    let o = hybridsim(&[
        "interface",
        "--omega-min",
        "1e-60",
        "--omega-max",
        "1e-50",
        "--points",
        "11",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = fs::read_to_string(out.join("bode.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("omega,magnitude,magnitude_db,phase"));
    let omegas: Vec<f64> = lines
        .map(|l| {
            for cell in l.split(',') {
                assert!(cell.len() <= 25, "{cell}");
                assert!(cell.parse::<f64>().unwrap().is_finite(), "{cell}");
            }
            l.split(',').next().unwrap().parse().unwrap()
        })
        .collect();
    // 11 points a decade apart from 1e-60 to 1e-50.
    assert_eq!(omegas.len(), 11);
    for (k, w) in omegas.iter().enumerate() {
        let expected = 10f64.powi(k as i32 - 60);
        assert!(((w - expected) / expected).abs() < 1e-12, "{w:e}");
    }
}
