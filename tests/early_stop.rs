//! Basin maps that stop a run once its section has settled: `reproduce
//! --quick --only basin,study_basin` with the early stop and with
//! `--full-horizon`, compared cell by cell.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The cap of the quick `basin` map: 100 forcing periods of transient and a tail of 80.
const QUICK_BASIN_CAP: usize = 100 + 80 - 1;
/// The cap of the quick `study_basin` map: 40 + 64.
const QUICK_STUDY_BASIN_CAP: usize = 40 + 64 - 1;

/// Output directories of the two runs, made once for all tests of this file.
fn runs() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static RUNS: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    RUNS.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let run = |name: &str, extra: &[&str]| {
            let out = dir.path().join(name);
            let o = Command::new(env!("CARGO_BIN_EXE_hybridsim"))
                .args([
                    "reproduce",
                    "--quick",
                    "--only",
                    "basin,study_basin",
                    "--out",
                ])
                .arg(&out)
                .args(extra)
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "reproduce {extra:?} failed: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            out
        };
        let early = run("early", &[]);
        let full = run("full", &["--full-horizon"]);
        (dir, early, full)
    })
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap()
}

/// Rows of a figure CSV as `(panel, series, x, y)` and the further fields.
fn rows(csv: &str) -> Vec<(String, Vec<String>)> {
    csv.lines()
        .skip(1)
        .map(|l| {
            // No field of these maps is quoted (labels hold no commas).
            let fields: Vec<&str> = l.split(',').collect();
            (
                fields[..4].join(","),
                fields[4..].iter().map(|s| s.to_string()).collect(),
            )
        })
        .collect()
}

#[test]
fn early_stop_labels_every_cell_of_the_quick_basin_maps_as_the_full_horizon() {
    let (_, early, full) = runs();
    for id in ["basin", "study_basin"] {
        let (e, f) = (
            read(early, &format!("{id}.csv")),
            read(full, &format!("{id}.csv")),
        );
        let (e, f) = (rows(&e), rows(&f));
        assert_eq!(e.len(), f.len(), "{id}");
        assert!(e.len() >= 49, "{id}: {} rows", e.len());
        for ((cell_e, _), (cell_f, more_f)) in e.iter().zip(&f) {
            // Same cell (centre) with the same label, in the same order.
            assert_eq!(cell_e, cell_f, "{id}");
            assert!(more_f.is_empty(), "{id}: {more_f:?}");
        }
    }
    // The figures' summaries (agreement, same and opposite rotation) agree too.
    let notes = |dir: &Path| -> Vec<String> {
        read(dir, "report.md")
            .lines()
            .filter(|l| l.contains("forcing periods of transient"))
            .map(|l| l.split(" A run stops once").next().unwrap().to_string())
            .collect()
    };
    assert_eq!(notes(early), notes(full));
    assert_eq!(notes(early).len(), 2);
}

#[test]
fn periodic_runs_of_the_quick_basin_map_stop_before_the_cap() {
    let (_, early, _) = runs();
    let csv = read(early, "basin.csv");
    assert_eq!(
        csv.lines().next(),
        Some("panel,series,x,y,stopped_at,stop_reason")
    );
    // μ̄ = 1.114 from rigid states: every run of the 7 × 7 map settles on a
    // periodic rotation (reference period 4, hybrid period 2, either way).
    let mut settled = 0;
    for (cell, more) in rows(&csv) {
        let label = cell.split(',').nth(1).unwrap();
        assert!(label.starts_with('P'), "{cell}");
        let at: usize = more[0].parse().unwrap();
        assert_eq!(more[1], "periodic", "{cell}");
        // At least the 48 repeats of the rule after one point, and before the cap.
        assert!(at > 48 && at < QUICK_BASIN_CAP, "{cell}: stopped at {at}");
        settled += 1;
    }
    assert_eq!(settled, 2 * 49);
    // The showcase's quick map has a short horizon: a run that has not
    // settled by its cap is labelled at the cap, as without the early stop.
    let csv = read(early, "study_basin.csv");
    assert_eq!(
        csv.lines().next(),
        Some("panel,series,x,y,reference_stopped_at,reference_stop_reason,hybrid_stopped_at,hybrid_stop_reason")
    );
    let mut reasons = std::collections::BTreeSet::new();
    for (cell, more) in rows(&csv) {
        for pair in more.chunks(2) {
            let at: usize = pair[0].parse().unwrap();
            match pair[1].as_str() {
                "periodic" => assert!(at < QUICK_STUDY_BASIN_CAP, "{cell}: {at}"),
                "cap" => assert_eq!(at, QUICK_STUDY_BASIN_CAP, "{cell}"),
                other => panic!("{cell}: {other}"),
            }
            reasons.insert(pair[1].clone());
        }
    }
    assert_eq!(reasons.len(), 2, "{reasons:?}");
}

#[test]
fn full_horizon_writes_the_basin_data_as_without_the_early_stop() {
    let (_, early, full) = runs();
    for id in ["basin", "study_basin"] {
        assert_eq!(
            read(full, &format!("{id}.csv")).lines().next(),
            Some("panel,series,x,y"),
            "{id}"
        );
    }
    assert!(!read(full, "report.md").contains("A run stops once"));
    assert!(read(early, "report.md").contains("A run stops once"));
    // results.json differs only by the switch in the two maps' settings.
    let json = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&read(dir, "results.json")).unwrap()
    };
    let (mut e, f) = (json(early), json(full));
    assert!(!read(full, "results.json").contains("early_stop"));
    for path in ["/settings/basin", "/settings/showcase/basin"] {
        let map = e.pointer_mut(path).unwrap().as_object_mut().unwrap();
        assert_eq!(
            map.remove("early_stop"),
            Some(serde_json::Value::Bool(true))
        );
    }
    assert_eq!(e, f);
}
