//! Output hardening, end to end: `--out`
//! leaves devices, FIFOs and symlinks in place; `simulate` streams with
//! memory flat in the number of rows; a failed write to stderr never panics
//! and one to stdout is an error naming it; temporary files never stay behind.

mod common;

use std::fs;
use std::io::Read;
use std::os::unix::fs::{symlink, FileTypeExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_hybridsim");

fn hybridsim(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A short run of both systems (41 rows).
const SHORT: [&str; 5] = ["simulate", "--t-end", "4", "--dt-out", "0.1"];

fn short_with(extra: &[&str]) -> Vec<String> {
    SHORT.iter().chain(extra).map(|s| s.to_string()).collect()
}

fn run_short(extra: &[&str]) -> Output {
    Command::new(BIN).args(short_with(extra)).output().unwrap()
}

/// Names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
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

#[test]
fn out_replaces_whatever_is_at_the_path() {
    let expected = run_short(&[]);
    assert!(expected.status.success());
    let csv = expected.stdout;
    assert_eq!(csv.iter().filter(|&&b| b == b'\n').count(), 4 + 1 + 41);

    // `--out -` is standard output.
    let o = run_short(&["--out", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(o.stdout, csv);

    // /dev/null stays a character device (only its type is checked).
    let o = run_short(&["--out", "/dev/null"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());

    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();

    // A FIFO is written through to its reader and stays a FIFO.
    let fifo = d.join("pipe");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || fs::read(fifo).unwrap())
    };
    let o = run_short(&["--out", fifo.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(reader.join().unwrap(), csv);
    assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());

    // A symlink to a file: the target is replaced, the link stays.
    fs::create_dir(d.join("data")).unwrap();
    fs::write(d.join("data/run.csv"), "old").unwrap();
    symlink("data/run.csv", d.join("link")).unwrap();
    let o = run_short(&["--out", d.join("link").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(fs::symlink_metadata(d.join("link")).unwrap().is_symlink());
    assert_eq!(fs::read(d.join("data/run.csv")).unwrap(), csv);

    // A dangling symlink: its target is created, the link stays.
    symlink("data/new.csv", d.join("dangling")).unwrap();
    let o = run_short(&["--out", d.join("dangling").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(fs::symlink_metadata(d.join("dangling"))
        .unwrap()
        .is_symlink());
    assert_eq!(fs::read(d.join("data/new.csv")).unwrap(), csv);

    // A loop: one line, exit 2, for simulate and (before computing) compare.
    symlink("loop_b", d.join("loop_a")).unwrap();
    symlink("loop_a", d.join("loop_b")).unwrap();
    let lp = d.join("loop_a");
    let o = run_short(&["--out", lp.to_str().unwrap()]);
    assert_error(&o, 2, &["cannot write", "loop_a", "symbolic links"]);
    let start = Instant::now();
    let o = hybridsim(&["compare", "--out", lp.to_str().unwrap()]);
    assert_error(&o, 2, &["cannot write", "loop_a", "symbolic links"]);
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "compare computed first"
    );
    // A directory, or a missing one, is refused the same way.
    let o = run_short(&["--out", d.join("data").to_str().unwrap()]);
    assert_error(&o, 2, &["cannot write", "Is a directory"]);
    let o = run_short(&["--out", d.join("nowhere/x.csv").to_str().unwrap()]);
    assert_error(&o, 2, &["cannot write", "No such file or directory"]);

    let mut left = names(d);
    left.retain(|n| n.contains(".tmp-"));
    assert!(left.is_empty(), "{left:?}");
    assert!(names(&d.join("data")).iter().all(|n| !n.contains(".tmp-")));

    // compare also writes through a symlink (JSON, short run).
    symlink("data/cmp.json", d.join("cmp")).unwrap();
    let o = hybridsim(&[
        "compare",
        "--t-end",
        "60",
        "--transient",
        "10",
        "--delta-tau",
        "1",
        "--blocks",
        "2",
        "--l2-time",
        "20",
        "--json",
        "--out",
        d.join("cmp").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(fs::symlink_metadata(d.join("cmp")).unwrap().is_symlink());
    let v: serde_json::Value =
        serde_json::from_slice(&fs::read(d.join("data/cmp.json")).unwrap()).unwrap();
    assert!(v.is_object());
}

/// Peak resident set of `args` in kB ([`common::peak_rss_kb`]).
fn peak_rss_kb(args: &[&str]) -> u64 {
    common::peak_rss_kb(BIN, args)
}

/// Regression: 1e6 rows took 220 MB (CSV) and 177 MB (JSON) against 7 MB for
/// 1e4, and `--t-end 1e9 --dt-out 10` aborted allocating 1.6 GB. Streamed,
/// the peak stays within a few MB of a run of 100 times fewer rows.
#[test]
fn out_of_memory_on_valid_input() {
    for format in ["csv", "json"] {
        let peak = |t_end: &str| {
            peak_rss_kb(&[
                "simulate",
                "--system",
                "reference",
                "--t-end",
                t_end,
                "--dt-out",
                "0.01",
                "--format",
                format,
            ])
        };
        let (small, large) = (peak("100"), peak("10000"));
        eprintln!("{format}: peak RSS {small} kB for 1e4 rows, {large} kB for 1e6 rows");
        assert!(large < small + 8_000, "{format}: {small} kB → {large} kB");
    }
    // Both systems, CSV: the case of the report (rows side by side).
    let both = peak_rss_kb(&["simulate", "--t-end", "2000", "--dt-out", "0.01"]);
    eprintln!("both systems, 2e5 rows: {both} kB");
    assert!(both < 40_000, "{both} kB");
}

fn dev_full() -> Stdio {
    Stdio::from(
        fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap(),
    )
}

#[test]
fn panic_when_stderr_cannot_be_written() {
    // stderr on a full device: success stays exit 0, bad input exit 2.
    let o = Command::new(BIN)
        .args(SHORT)
        .stderr(dev_full())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert!(!o.stdout.is_empty());
    let o = Command::new(BIN)
        .args(["simulate", "--t-end", "-1"])
        .stderr(dev_full())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));

    // stderr a pipe whose reader is gone (EPIPE on every write).
    let mut child = Command::new(BIN)
        .args(["simulate", "--t-end", "-1"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    assert_eq!(child.wait().unwrap().code(), Some(2));

    // A successful reproduce prints on stderr at its end.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = Command::new(BIN)
        .args(["reproduce", "--quick", "--only", "fig08", "--out"])
        .arg(&out)
        .stderr(dev_full())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert!(out.join("report.html").exists());

    // stdout on a full device: one line naming stdout, exit 1.
    let o = Command::new(BIN)
        .args(SHORT)
        .stdout(dev_full())
        .output()
        .unwrap();
    assert_error(
        &o,
        1,
        &["cannot write to stdout", "No space left on device"],
    );
    let o = Command::new(BIN)
        .arg("params")
        .stdout(dev_full())
        .output()
        .unwrap();
    assert_error(&o, 1, &["cannot write to stdout"]);

    // stdout closed (`>&-`): not exit 0 with the output lost.
    for cmd in ["simulate --t-end 4 --dt-out 0.1", "params", "--help"] {
        let o = Command::new("sh")
            .arg("-c")
            .arg(format!("exec \"$0\" {cmd} >&-"))
            .arg(BIN)
            .output()
            .unwrap();
        assert_error(&o, 1, &["cannot write to stdout", "Bad file descriptor"]);
    }
    // …while a command that writes nothing to stdout runs as usual.
    let o = Command::new("sh")
        .arg("-c")
        .arg("exec \"$0\" simulate --t-end 4 --out \"$1\" >&-")
        .arg(BIN)
        .arg(dir.path().join("x.csv"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("x.csv").exists());
    // And stdout on /dev/null, opened read-write as some launchers do, is fine.
    let o = Command::new("sh")
        .arg("-c")
        .arg("exec \"$0\" simulate --t-end 4 1<>/dev/null")
        .arg(BIN)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A process id that is not running: a child that has exited.
fn dead_pid() -> u32 {
    let mut child = Command::new("true").spawn().unwrap();
    let pid = child.id();
    child.wait().unwrap();
    pid
}

/// A 64 kB tmpfs, unmounted on drop (before its mount point's directory is
/// removed); `None` unless mounting works (root).
struct TinyFs {
    mnt: PathBuf,
    _dir: tempfile::TempDir,
}

impl TinyFs {
    fn mount() -> Option<TinyFs> {
        let dir = tempfile::tempdir().ok()?;
        let mnt = dir.path().join("mnt");
        fs::create_dir(&mnt).ok()?;
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
            .arg(&mnt)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then_some(TinyFs { mnt, _dir: dir })
    }
}

impl Drop for TinyFs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.mnt).status();
    }
}

#[test]
fn temporary_files_left_behind() {
    // Stale temporaries of a dead process are removed by reproduce, those of
    // a running one (this test) kept.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    fs::create_dir(&out).unwrap();
    let (dead, live) = (dead_pid(), std::process::id());
    let stale = [
        format!(".results.json.tmp-{dead}"),
        format!(".fig08.png.tmp-{dead}"),
    ];
    let kept = format!(".fig08.svg.tmp-{live}");
    for n in stale.iter().chain([&kept]) {
        fs::write(out.join(n), vec![0u8; 1000]).unwrap();
    }
    let o = Command::new(BIN)
        .args(["reproduce", "--quick", "--only", "fig08", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let left: Vec<String> = names(&out)
        .into_iter()
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert_eq!(left, [kept]);

    // simulate --out removes the stale temporaries of its own file.
    let target = dir.path().join("run.csv");
    let stale = dir.path().join(format!(".run.csv.tmp-{dead}"));
    fs::write(&stale, "x").unwrap();
    let o = run_short(&["--out", target.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stale.exists());

    // A full disk: the write fails (exit 1, one line), the old file stays,
    // no temporary is left, and a later small write still succeeds.
    let Some(tiny) = TinyFs::mount() else {
        eprintln!("skipped the full-disk case: cannot mount a tmpfs (not root)");
        return;
    };
    let path = tiny.mnt.join("big.csv");
    fs::write(&path, "old").unwrap();
    for _ in 0..3 {
        let o = Command::new(BIN)
            .args(["simulate", "--t-end", "100", "--dt-out", "0.01", "--out"])
            .arg(&path)
            .output()
            .unwrap();
        assert_error(
            &o,
            1,
            &["cannot write", "big.csv", "No space left on device"],
        );
        assert_eq!(names(&tiny.mnt), ["big.csv"]);
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
    }
    let small = tiny.mnt.join("small.csv");
    let o = run_short(&["--out", small.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut text = String::new();
    fs::File::open(&small)
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    assert!(text.starts_with("# hybridsim simulate"));
}
