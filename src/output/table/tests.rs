use super::*;
use crate::integrate::Solver;
use crate::models::{DuffingParameters, Parameters};
use crate::study::simulate::{prepare, simulate, InitialState, CHUNK_TIMES};
use std::sync::atomic::Ordering;

/// Runs long enough for several chunks, with and without `t_end` on the grid.
fn settings() -> Vec<SimulationSettings> {
    let base = SimulationSettings {
        initial: InitialState {
            theta0: 0.3,
            omega0: -0.2,
            hybrid: None,
        },
        ..SimulationSettings::default()
    };
    vec![
        SimulationSettings {
            t_end: 1.05,
            dt_out: 0.1,
            ..base.clone()
        },
        SimulationSettings {
            t_end: 25.0,
            dt_out: 0.002,
            solver: Solver::Dp5,
            ..base.clone()
        },
        SimulationSettings {
            t_end: 30.0,
            dt_out: 0.003,
            ..base
        },
    ]
}

const WHICH: [Which; 3] = [Which::Both, Which::Reference, Which::Hybrid];

fn in_memory_json<M: Serialize>(sim: &Simulation<M>) -> Vec<u8> {
    let mut v = serde_json::to_vec(&to_json(sim)).unwrap();
    v.push(b'\n');
    v
}

/// Streamed, the CSV bytes stay those of the in-memory writer.
#[test]
fn streamed_csv_is_byte_identical_to_the_in_memory_csv() {
    for s in settings() {
        assert!(s.output_len() > CHUNK_TIMES || s.t_end < 2.0);
        for which in WHICH {
            let p = Parameters::default();
            let mut old = Vec::new();
            write_csv(&simulate(&p, which, &s).unwrap(), &mut old).unwrap();
            let mut new = Vec::new();
            stream_csv(&prepare(&p, which, &s).unwrap(), &mut new, None).unwrap();
            assert!(old == new, "{which:?} {s:?}");
            let rows = old.iter().filter(|&&b| b == b'\n').count();
            let comments = if which == Which::Both { 4 } else { 3 };
            assert_eq!(rows, comments + 1 + s.output_len());
        }
    }
    let d = DuffingParameters::default();
    let s = &settings()[2];
    let mut old = Vec::new();
    write_csv(&simulate(&d, Which::Both, s).unwrap(), &mut old).unwrap();
    let mut new = Vec::new();
    stream_csv(&prepare(&d, Which::Both, s).unwrap(), &mut new, None).unwrap();
    assert!(old == new);
}

/// The JSON in memory (small runs) and column by column (large runs, here
/// forced with a limit of 0) are the bytes of `to_json`; the Duffing
/// model's columns (`v`, `x`) sort after `stats`, so its stats come from a pass of their own.
#[test]
fn streamed_json_is_byte_identical_to_the_in_memory_json() {
    let check = |old: Vec<u8>, run: &dyn Fn(usize) -> Vec<u8>| {
        assert!(old == run(usize::MAX));
        assert!(old == run(0), "{}", String::from_utf8_lossy(&run(0)));
        let v: Value = serde_json::from_slice(&old).unwrap();
        assert!(v["settings"].is_object());
    };
    for s in settings() {
        for which in WHICH {
            let p = Parameters::default();
            let prepared = prepare(&p, which, &s).unwrap();
            check(
                in_memory_json(&simulate(&p, which, &s).unwrap()),
                &|limit| {
                    let mut out = Vec::new();
                    stream_json(&prepared, &mut out, None, limit).unwrap();
                    out
                },
            );
        }
    }
    let d = DuffingParameters::default();
    let s = &settings()[1];
    let prepared = prepare(&d, Which::Both, s).unwrap();
    check(
        in_memory_json(&simulate(&d, Which::Both, s).unwrap()),
        &|limit| {
            let mut out = Vec::new();
            stream_json(&prepared, &mut out, None, limit).unwrap();
            out
        },
    );
}

/// A writer that counts lines and the largest single write and, on the
/// first row after the 5 header lines, raises `stop`: the run must then stop
/// at its next chunk.
struct Recorder<'a> {
    lines: usize,
    largest: usize,
    stop: &'a AtomicBool,
}

impl Write for Recorder<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.largest = self.largest.max(buf.len());
        self.lines += buf.iter().filter(|&&b| b == b'\n').count();
        if self.lines > 5 {
            self.stop.store(true, Ordering::SeqCst);
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// Regression: `simulate` held every sample (and the whole CSV) in memory.
/// Streamed, rows reach the writer while later chunks are not yet computed,
/// one row per write, and each chunk holds at most `CHUNK_TIMES` times.
#[test]
fn out_of_memory_on_valid_input() {
    let p = Parameters::default();
    let s = SimulationSettings {
        t_end: 1e4,
        dt_out: 0.01,
        ..SimulationSettings::default()
    };
    let prepared = prepare(&p, Which::Both, &s).unwrap();
    assert_eq!(s.output_len(), 1_000_001);

    // Rows are written before the run ends: stopping at the first write
    // leaves one chunk computed of 245,
    // written one row at a time.
    let stop = AtomicBool::new(false);
    let mut rec = Recorder {
        lines: 0,
        largest: 0,
        stop: &stop,
    };
    let e = stream_csv(&prepared, &mut rec, Some(&stop)).unwrap_err();
    assert!(
        matches!(e, StreamError::Simulation(crate::Error::Interrupted)),
        "{e}"
    );
    assert_eq!(
        rec.lines,
        5 + CHUNK_TIMES,
        "4 comment lines, the header, one chunk"
    );
    // One line per write: the longest is the parameter comment (every
    // registry parameter with its value, a few hundred bytes), never a chunk.
    assert!(rec.largest < 1024, "{} bytes in one write", rec.largest);

    // Every chunk is bounded, and together they are the grid.
    let mut sizes = Vec::new();
    let short = SimulationSettings {
        t_end: 100.0,
        ..s.clone()
    };
    prepare(&p, Which::Both, &short)
        .unwrap()
        .run(Which::Both, None, |c| {
            assert_eq!(c.reference.len(), 2 * c.times.len());
            assert_eq!(c.hybrid.len(), 5 * c.times.len());
            sizes.push(c.times.len());
            Ok(())
        })
        .unwrap();
    assert!(sizes.iter().all(|&n| n <= CHUNK_TIMES));
    assert_eq!(sizes.iter().sum::<usize>(), short.output_len());
    assert_eq!(sizes.len(), short.output_len().div_ceil(CHUNK_TIMES));
}

/// A failing writer stops the run with the I/O error itself (so a closed
/// pipe stays recognisable), not with a simulation error.
#[test]
fn write_errors_keep_their_io_error() {
    struct Broken;
    impl Write for Broken {
        fn write(&mut self, _: &[u8]) -> io::Result<usize> {
            Err(io::ErrorKind::BrokenPipe.into())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }
    let p = Parameters::default();
    let prepared = prepare(&p, Which::Reference, &SimulationSettings::default()).unwrap();
    for e in [
        stream_csv(&prepared, &mut Broken, None).unwrap_err(),
        stream_json(&prepared, &mut Broken, None, 0).unwrap_err(),
    ] {
        match e {
            StreamError::Write(e) => assert_eq!(e.kind(), io::ErrorKind::BrokenPipe),
            e => panic!("{e}"),
        }
    }
}
