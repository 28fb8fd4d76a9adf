//! `compare` at the defaults (the paper's baseline, τ to 10⁴): the time a user
//! waits for `hybridsim compare`. Goals: ≤ 0.5 s on the 2-core
//! machine, and ≥ 20× faster than `compare --solver dp5`.
//!
//! Each μ̄ is timed with the default solver, with `exp` (the stand-in for a
//! faster default) and with DP5 in the same run, and the ratios DP5 / default
//! and DP5 / exp are printed after the group (ratios of one run are what the
//! shared machine measures reliably).
//!
//! Run: `cargo bench -p hybridsim-bench --bench compare` (DP5 takes tens of seconds per call:
//! `cargo bench -p hybridsim-bench --bench compare -- "mu_bar = 1.2"` for one μ̄).

use criterion::{criterion_group, criterion_main, Criterion};
use hybridsim::integrate::Solver;
use hybridsim::models::Parameters;
use hybridsim::study::compare::{compare, CompareSettings};
use std::time::{Duration, Instant};

/// Median wall time of `runs` calls of `compare` with `solver`.
fn median_seconds(p: &Parameters, solver: Solver, runs: usize) -> f64 {
    let settings = CompareSettings {
        solver,
        ..CompareSettings::default()
    };
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            compare(p, &settings, &|_, _| {}).expect("compare at the defaults");
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[runs / 2]
}

fn bench_compare(c: &mut Criterion) {
    let mut g = c.benchmark_group("compare");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(1));
    for mu_bar in [1.2, 3.0] {
        let p = Parameters {
            mu_bar,
            ..Parameters::default()
        };
        for (name, solver) in [
            ("defaults", CompareSettings::default().solver),
            ("exp", Solver::Exp),
        ] {
            let settings = CompareSettings {
                solver,
                ..CompareSettings::default()
            };
            g.bench_function(format!("{name}, mu_bar = {mu_bar}"), |b| {
                b.iter(|| compare(&p, &settings, &|_, _| {}).unwrap())
            });
        }
    }
    g.finish();
    // DP5 is too slow for criterion's sampling: a median of 3 calls, with the
    // other two solvers re-timed next to it so that the ratios share a load.
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    for mu_bar in [1.2, 3.0] {
        let label = format!("mu_bar = {mu_bar}");
        if !filter.is_empty() && !filter.iter().any(|f| label.contains(f.as_str())) {
            continue;
        }
        let p = Parameters {
            mu_bar,
            ..Parameters::default()
        };
        let default = median_seconds(&p, CompareSettings::default().solver, 3);
        let exp = median_seconds(&p, Solver::Exp, 3);
        let dp5 = median_seconds(&p, Solver::Dp5, 3);
        println!(
            "compare {label}: default {default:.3} s, exp {exp:.3} s, dp5 {dp5:.3} s; dp5/default = {:.1}×, dp5/exp = {:.1}× (goal ≥ 20×), load average {}",
            dp5 / default,
            dp5 / exp,
            std::fs::read_to_string("/proc/loadavg").unwrap_or_default().trim()
        );
    }
}

criterion_group!(benches, bench_compare);
criterion_main!(benches);
