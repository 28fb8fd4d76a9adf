//! Criterion benchmarks of the integrators on the paper's hybrid pendulum.
//!
//! ```text
//! cargo bench -p hybridsim-bench --bench solvers
//! ```
//!
//! - one right-hand side + Jacobian evaluation of the hybrid (the unit of work
//!   of a Rosenbrock step);
//! - the hybrid trajectory τ ∈ [0, 10⁴] at rtol = atol = 1e-7 (the paper's
//!   setting) with DP5, Rodas5P and the exponential Runge–Kutta method, from
//!   the rest state, μ̄ = 1.2 (equal tolerance, not equal accuracy: at this
//!   tolerance the exponential method's global error is the largest).
//!
//! Sample sizes are kept small (DP5 takes ≈ 8.9 M steps per run) so that the
//! whole bench finishes in a few minutes. For accuracy at equal work see
//! `examples/work_precision.rs` and `bench/RESULTS-solvers.md`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hybridsim::integrate::{integrate_to, make_stepper, Solver, StepperOptions, Tolerances};
use hybridsim::models::Parameters;
use hybridsim::System;
use std::time::Duration;

fn evaluations(c: &mut Criterion) {
    let sys = Parameters::default().hybrid().unwrap();
    let y = [0.3, -0.7, 0.25, 0.4, -1.1];
    let (mut f, mut j) = ([0.0; 5], [0.0; 25]);
    c.bench_function("hybrid rhs + jacobian", |b| {
        b.iter(|| {
            sys.rhs(black_box(0.7), black_box(&y), &mut f);
            sys.jacobian(black_box(0.7), black_box(&y), &mut j);
            black_box((&f, &j));
        })
    });
}

fn trajectories(c: &mut Criterion) {
    let sys = Parameters::default().hybrid().unwrap();
    let y0 = sys.initial_state(0.0, 0.0);
    let options = StepperOptions {
        tolerances: Tolerances {
            rtol: 1e-7,
            atol: 1e-7,
        },
        ..StepperOptions::default()
    };
    let mut group = c.benchmark_group("hybrid tau 1e4 tol 1e-7");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(30));
    for solver in [Solver::Exp, Solver::Stiff, Solver::Dp5] {
        group.bench_function(solver.to_string(), |b| {
            b.iter(|| {
                let mut st = make_stepper(solver, &sys, 0.0, &y0, &[], options).unwrap();
                integrate_to(st.as_mut(), 1e4).unwrap();
                black_box(st.stats())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, evaluations, trajectories);
criterion_main!(benches);
