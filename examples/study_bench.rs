//! Throughput and memory of a 2-D design study through the whole pipeline
//! (engine, journal, streamed study.csv/study.json, maps, study.html).
//!
//! `study_bench N JOBS [T_END] [TRANSIENT]` runs an n × n study (n = ⌈√N⌉)
//! over μ̄ ∈ [0.5, 3.5] × Ki ∈ [0.5, 10] in a temporary directory on JOBS
//! threads and prints points per second. Defaults: the per-point horizon of
//! a study file without [run] (τ to 2500 after 500). Peak memory:
//! `/usr/bin/time -v target/release/examples/study_bench 10000 2 20 0`
//! (and `100`), "Maximum resident set size".
use hybridsim::output::study::StudyWriter;
use hybridsim::study::journal::StudyJournal;
use hybridsim::study::run::{run_study, Shard, StudyControl};
use hybridsim::study::simulate::InitialState;
use hybridsim::study::spec::{Axis, Measure, RunSpec, StudySpec};
use std::time::Instant;

fn arg<T: std::str::FromStr>(k: usize, default: T) -> T {
    std::env::args()
        .nth(k)
        .map_or(default, |s| s.parse().ok().expect("a number"))
}

fn main() {
    let points: usize = arg(1, 16);
    let jobs: usize = arg(2, 1);
    let t_end: f64 = arg(3, 2500.0);
    let transient: f64 = arg(4, 500.0);
    let n = (points as f64).sqrt().ceil() as usize;
    let grid = |a: f64, b: f64| hybridsim::study::design::linear_grid(a, b, n).unwrap();
    let spec = StudySpec {
        model: "pendulum".into(),
        parameters: Vec::new(),
        initial: InitialState::default(),
        axes: vec![
            Axis::numbers("mu_bar", grid(0.5, 3.5)),
            Axis::numbers("k_i", grid(0.5, 10.0)),
        ],
        run: RunSpec {
            t_end,
            transient,
            measures: vec![
                Measure::Lambda1,
                Measure::Classification,
                Measure::ErrLambda1,
            ],
            ..RunSpec::default()
        },
    };
    let dir = std::env::temp_dir().join(format!("study_bench_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let journal = StudyJournal::open(
        &dir.join("journal.jsonl"),
        &spec.key(),
        spec.points(),
        true,
        false,
    )
    .unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .unwrap();
    let start = Instant::now();
    let mut writer = StudyWriter::create(&spec, &dir).unwrap();
    let control = StudyControl {
        journal: Some(&journal),
        interrupt: None,
    };
    pool.install(|| {
        run_study(&spec, Shard::ALL, control, &|_, _| {}, &mut |p| {
            writer.push(p)
        })
        .unwrap()
    });
    writer.finish().unwrap();
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "{} points ({n} × {n}), {jobs} thread(s), t_end {t_end}: {seconds:.2} s, {:.3} points/s",
        spec.points(),
        spec.points() as f64 / seconds
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
