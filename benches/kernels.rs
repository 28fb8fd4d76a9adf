//! Kernel benchmarks: correlation exponent, hybrid Lyapunov spectrum, a μ̄ sweep.
//!
//! ```text
//! cargo bench -p hybridsim-bench --bench kernels
//! ```
//!
//! - `correlation_exponent` on 1600 and 10⁵ Hénon-map points (generated here;
//!   a = 1.4, b = 0.3, 1000 iterations discarded), default settings;
//! - the hybrid pendulum's full Lyapunov spectrum, μ̄ = 1.2, transient 500,
//!   τ = 10⁴ (the `compare` default settings), sample size 10;
//! - a 50-point μ̄ sweep on [0.5, 3.0] (λ1 and λ2 of the hybrid at each point by
//!   `analyse_point` with a short horizon: transient 100, τ_end = 400), over the
//!   rayon pool (2 threads on the reference machine).
//!
//! Numbers are recorded in `bench/RESULTS-kernels.md`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hybridsim::analysis::{
    correlation_exponent, lyapunov_spectrum, CorrelationSettings, LyapunovSettings,
};
use hybridsim::integrate::Solver;
use hybridsim::models::Parameters;
use hybridsim::study::sweep::{analyse_point, par_map, PointSettings};
use std::time::Duration;

fn henon(n: usize) -> Vec<[f64; 2]> {
    let (mut x, mut y) = (0.1, 0.1);
    let mut out = Vec::with_capacity(n);
    for i in 0..n + 1000 {
        let xn = 1.0 - 1.4 * x * x + y;
        y = 0.3 * x;
        x = xn;
        if i >= 1000 {
            out.push([x, y]);
        }
    }
    out
}

fn correlation(c: &mut Criterion) {
    let mut g = c.benchmark_group("correlation exponent (Henon)");
    g.sample_size(10).warm_up_time(Duration::from_secs(1));
    for n in [1600usize, 100_000] {
        let pts = henon(n);
        let settings = CorrelationSettings::default();
        if n > 10_000 {
            g.measurement_time(Duration::from_secs(20));
        }
        g.bench_function(format!("N = {n}"), |b| {
            b.iter(|| correlation_exponent(black_box(&pts), &settings).unwrap())
        });
    }
    g.finish();
}

fn lyapunov(c: &mut Criterion) {
    let p = Parameters {
        mu_bar: 1.2,
        ..Parameters::default()
    };
    let sys = p.hybrid().unwrap();
    let y0 = sys.initial_state(0.0, 0.0);
    let mut g = c.benchmark_group("hybrid Lyapunov spectrum");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(30));
    for solver in [Solver::Exp, Solver::Stiff, Solver::Exprb] {
        let settings = LyapunovSettings {
            solver,
            ..LyapunovSettings::default()
        };
        g.bench_function(format!("mu_bar 1.2, 5 exponents, tau 1e4, {solver}"), |b| {
            b.iter(|| lyapunov_spectrum(&sys, 0.0, &y0, &settings).unwrap())
        });
    }
    g.finish();
}

fn sweep(c: &mut Criterion) {
    let mus: Vec<f64> = (0..50).map(|i| 0.5 + 2.5 * i as f64 / 49.0).collect();
    let settings = PointSettings {
        transient: 100.0,
        t_end: 400.0,
        ..PointSettings::default()
    };
    let mut g = c.benchmark_group("mu_bar sweep");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    g.bench_function("50 points, hybrid, tau_end 400", |b| {
        b.iter(|| {
            par_map(
                &mus,
                |&mu_bar| {
                    let sys = Parameters {
                        mu_bar,
                        ..Parameters::default()
                    }
                    .hybrid()
                    .unwrap();
                    let y0 = sys.initial_state(0.0, 0.0);
                    analyse_point(&sys, &y0, &settings).unwrap().exponents[0]
                },
                &|_, _| {},
            )
        })
    });
    g.finish();
}

criterion_group!(benches, correlation, lyapunov, sweep);
criterion_main!(benches);
