//! Memory flat in the length of a run, end to end: `simulate` with the exact
//! delay streams its rows, `simulate --tracking` and `compare`'s L2 errors
//! and tracking indicators accumulate sample by sample. Each command's peak
//! resident set is measured at two sizes ten times apart; kept in memory,
//! the samples would take ~80–200 bytes each, so the larger run would peak
//! 8–20 MB above the smaller one (at least twice its few MB).

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_hybridsim");

/// Peak resident set of `args` in kB ([`common::peak_rss_kb`]).
fn peak_rss_kb(args: &[String]) -> u64 {
    common::peak_rss_kb(BIN, args)
}

/// The peaks of `command` with `{}` in `args` replaced by `small` and by
/// `large` (ten times more samples), asserting that they differ by at most
/// a quarter.
fn assert_flat(args: &[&str], small: &str, large: &str) {
    let with = |size: &str| -> Vec<String> {
        args.iter()
            .map(|a| if *a == "{}" { size } else { a }.to_string())
            .collect()
    };
    let (a, b) = (peak_rss_kb(&with(small)), peak_rss_kb(&with(large)));
    let ratio = b as f64 / a as f64;
    assert!(
        ratio < 1.25,
        "{args:?}: {a} kB at {small}, {b} kB at {large} (ratio {ratio:.2})"
    );
}

/// The exact delay's rows are written as they are computed (10⁴ and 10⁵
/// rows), in CSV and in JSON (streamed by state variable above its in-memory size).
#[test]
fn the_exact_delay_simulation_streams_its_rows() {
    for format in ["csv", "json"] {
        assert_flat(
            &[
                "simulate",
                "--l-c",
                "0.9",
                "--delay",
                "0.05",
                "--delay-model",
                "exact",
                "--dt-out",
                "0.01",
                "--t-end",
                "{}",
                "--format",
                format,
            ],
            "100",
            "1000",
        );
    }
}

/// J1–J3 over 10⁴ and 10⁵ output times take the same memory, for the
/// ODE hybrid (the pendulum's angles and the Duffing model's lengths) and
/// the exact delay's.
#[test]
fn the_tracking_indicators_are_accumulated_on_the_fly() {
    let cases: [&[&str]; 3] = [
        &["--model", "pendulum"],
        &["--model", "duffing"],
        &["--l-c", "0.9", "--delay", "0.05", "--delay-model", "exact"],
    ];
    for case in cases {
        let mut args = vec!["simulate", "--system", "hybrid", "--tracking"];
        args.extend_from_slice(case);
        args.extend_from_slice(&["--dt-out", "0.01", "--t-end", "{}"]);
        assert_flat(&args, "100", "1000");
    }
}

/// `compare`'s L2 errors (Eq. 27) and tracking over 10⁴ and 10⁵ quadrature
/// samples take the same memory, with the ODE hybrid and the exact delay.
#[test]
fn the_l2_errors_are_accumulated_on_the_fly() {
    let cases: [&[&str]; 2] = [
        &[],
        &["--l-c", "0.9", "--delay", "0.05", "--delay-model", "exact"],
    ];
    for case in cases {
        let mut args = vec!["compare", "--t-end", "100", "--transient", "10"];
        args.extend_from_slice(case);
        args.extend_from_slice(&["--l2-time", "{}", "--json"]);
        assert_flat(&args, "100", "1000");
    }
}
