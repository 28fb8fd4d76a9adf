//! `compare` at the defaults (the paper's baseline, τ to 10⁴): the time a user
//! waits for `hybridsim compare`. Goal: under 30 s on the 2-core machine.
//!
//! Run: `cargo bench --bench compare`.

use criterion::{criterion_group, criterion_main, Criterion};
use hybridsim::models::Parameters;
use hybridsim::study::compare::{compare, CompareSettings};
use std::time::Duration;

fn bench_compare(c: &mut Criterion) {
    let mut g = c.benchmark_group("compare");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(40))
        .warm_up_time(Duration::from_secs(1));
    for mu_bar in [1.2, 3.0] {
        let p = Parameters {
            mu_bar,
            ..Parameters::default()
        };
        g.bench_function(format!("defaults, mu_bar = {mu_bar}"), |b| {
            b.iter(|| compare(&p, &CompareSettings::default(), &|_, _| {}).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench_compare);
criterion_main!(benches);
