//! Helpers shared by the end-to-end tests.

use std::ffi::OsStr;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// Peak resident set in kB of `bin` run with `args` (stdout discarded),
/// asserting that it succeeds: from GNU time's `-v` report when it is
/// installed, else the highest `VmHWM` read from `/proc/PID/status` while
/// the child runs.
pub fn peak_rss_kb<A: AsRef<OsStr> + std::fmt::Debug>(bin: &str, args: &[A]) -> u64 {
    let time = Path::new("/usr/bin/time");
    let gnu_time = time.exists()
        && Command::new(time)
            .args(["-v", "true"])
            .output()
            .is_ok_and(|o| String::from_utf8_lossy(&o.stderr).contains("Maximum resident"));
    if gnu_time {
        let o = Command::new(time)
            .arg("-v")
            .arg(bin)
            .args(args)
            .stdout(Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{args:?}: {err}");
        let line = err
            .lines()
            .find(|l| l.contains("Maximum resident set size"))
            .unwrap();
        return line.rsplit(':').next().unwrap().trim().parse().unwrap();
    }
    let mut child = Command::new(bin)
        .args(args)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let status = PathBuf::from(format!("/proc/{}/status", child.id()));
    let mut peak = 0;
    while child.try_wait().unwrap().is_none() {
        if let Ok(text) = fs::read_to_string(&status) {
            if let Some(kb) = text
                .lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            {
                peak = peak.max(kb);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(child.wait().unwrap().success(), "{args:?}");
    peak
}
