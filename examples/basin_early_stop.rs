//! A basin map run with and without the early stop, side by side: labels
//! compared cell by cell, stop points and CPU time of each.
//!
//! `basin_early_stop MU N TRANSIENT TAIL [ROUNDS] [early-first]` runs an N × N
//! map at μ̄ = MU (θ0 ∈ [−π, π], θ0′ ∈ [−3, 3]) ROUNDS times each way,
//! alternating (the full horizon first unless `early-first`), on one thread,
//! and prints the CPU seconds of every run and their ratio.
//! `study_basin` is `1.114 101 100 80`; `reproduce`'s `basin` is `1.114 21 200 128`.
use hybridsim::models::Parameters;
use hybridsim::study::basin::{basin_map, BasinSettings, StopReason};

/// CPU seconds of this process so far (every thread).
fn cpu() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec for clock_gettime to fill.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn arg<T: std::str::FromStr>(k: usize, default: T) -> T {
    std::env::args()
        .nth(k)
        .map_or(default, |s| s.parse().ok().expect("a number"))
}

fn main() {
    let mu: f64 = arg(1, 1.114);
    let n: usize = arg(2, 7);
    let transient: usize = arg(3, 100);
    let tail: usize = arg(4, 80);
    let rounds: usize = arg(5, 1);
    let early_first = std::env::args().nth(6).as_deref() == Some("early-first");
    let p = Parameters {
        mu_bar: mu,
        ..Parameters::default()
    };
    let settings = |early_stop| BasinSettings {
        n_theta: n,
        n_omega: n,
        transient_periods: transient,
        tail_periods: tail,
        early_stop,
        ..BasinSettings::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (mut cpu_full, mut cpu_early) = (Vec::new(), Vec::new());
    let mut maps = None;
    for _ in 0..rounds {
        let run = |early| {
            let t = cpu();
            let m = pool.install(|| basin_map(&p, &settings(early), &|_| {}).unwrap());
            (m, cpu() - t)
        };
        let ((full, t_full), (early, t_early)) = if early_first {
            let early = run(true);
            (run(false), early)
        } else {
            let full = run(false);
            (full, run(true))
        };
        println!(
            "CPU: full {t_full:.2} s, early stop {t_early:.2} s, ratio {:.3}",
            t_early / t_full
        );
        cpu_full.push(t_full);
        cpu_early.push(t_early);
        maps = Some((full, early));
    }
    let (full, early) = maps.expect("at least one round");
    let mut differ = 0;
    let (mut stopped, mut runs, mut periods) = (0, 0, 0usize);
    for (f, e) in full.cells.iter().zip(&early.cells) {
        for (a, b) in [(&f.reference, &e.reference), (&f.hybrid, &e.hybrid)] {
            runs += 1;
            periods += b.stopped_at;
            if b.stop_reason == StopReason::Periodic {
                stopped += 1;
            }
            if a.label() != b.label() {
                differ += 1;
                println!(
                    "cell ({}, {}) θ0 = {:.4}, θ0′ = {:.4}: full {} (d = {:?}), early {} at {} (d = {:?})",
                    f.i, f.j, f.theta0, f.omega0, a.label(), a.recurrence_distance, b.label(), b.stopped_at, b.recurrence_distance
                );
            }
        }
    }
    let total: f64 = cpu_full.iter().sum::<f64>();
    let total_early: f64 = cpu_early.iter().sum::<f64>();
    println!(
        "{n}×{n} at μ̄ = {mu}, {transient} + {tail} periods: {differ} of {runs} labels differ; {stopped} runs stopped settled; mean stop at {:.1} periods (cap {}); CPU early/full {:.3} over {rounds} round(s)",
        periods as f64 / runs as f64,
        transient + tail - 1,
        total_early / total
    );
}
