//! `hybridsim compare`.

use super::args::{in_flag_terms, with_model, InitialArgs, ModelArgs, SolverArgs, COMMON_FLAGS};
use super::out::{self, Output};
use super::progress::Progress;
use anyhow::Result;
use clap::Args;
use hybridsim::analysis::TrackingIndicators;
use hybridsim::models::exact_delay::ExactDelayModel;
use hybridsim::models::SplitSystem;
use hybridsim::output::summary::comparison_table;
use hybridsim::study::compare::{
    compare, compare_exact_delay, CompareSettings, DelayedSystemReport, ExactDelayComparison,
    SystemReport,
};
use std::path::PathBuf;

/// Flags of `compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    solver: SolverArgs,
    #[command(flatten)]
    initial: InitialArgs,
    /// End of the run τ_end (paper: 10000); exponents accumulate over τ_end − transient.
    #[arg(long, default_value_t = 10_000.0, allow_hyphen_values = true)]
    t_end: f64,
    /// Transient discarded before measuring.
    #[arg(long, default_value_t = 500.0, allow_hyphen_values = true)]
    transient: f64,
    /// Re-orthonormalisation interval Δτ of the QR method.
    #[arg(
        long,
        visible_alias = "renormalisation-interval",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    delta_tau: f64,
    /// Blocks for the exponents' standard errors.
    #[arg(long, default_value_t = 20, allow_hyphen_values = true)]
    blocks: i64,
    /// Time at which the L2 errors E2 and E2h are reported (paper: 1000).
    #[arg(long, default_value_t = 1000.0, allow_hyphen_values = true)]
    l2_time: f64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Write the output to a file (`-`: standard output; a regular file is
    /// replaced atomically, a device or FIFO written in place).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

/// `compare`'s settings and their flags (see [`in_flag_terms`]).
const COMPARE_FLAGS: [(&str, &str); 3] = [
    ("renormalisation_interval", "--delta-tau"),
    ("blocks", "--blocks"),
    ("l2_time", "--l2-time"),
];

/// The table's line of the RTHS tracking indicators (benchmark J1–J3).
pub(crate) fn tracking_line(t: &TrackingIndicators, window_end: f64) -> String {
    format!(
        "  tracking (RTHS J1–J3, tau 0..{window_end}): delay J1 = {:.6}, RMS error J2 = {:.4} %, peak error J3 = {:.4} %\n",
        t.j1_delay, t.j2_rms, t.j3_peak
    )
}

/// Every parameter of `M` with its flag, `("delay", "--delay")`.
fn model_flags<M: SplitSystem>(_: &M) -> Vec<(&'static str, String)> {
    M::specs().iter().map(|s| (s.name, s.flag())).collect()
}

/// `compare --delay-model exact`'s table: the two systems' λ1 (±σ), type,
/// ν and rotation, the case, err_λ1 and err_ν, E2 and E2h.
fn exact_delay_table<M: SplitSystem>(c: &ExactDelayComparison<M>) -> String {
    let opt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.6}"));
    let row = |name: &str, l: f64, s: f64, kind: String, nu: Option<f64>, rot: Option<f64>| {
        format!(
            "  {name:<22} λ1 = {l:.6} ± {s:.6}  type {kind:<12} ν = {:<10} rotation {}\n",
            opt(nu),
            opt(rot)
        )
    };
    let r: &SystemReport = &c.reference;
    let h: &DelayedSystemReport = &c.hybrid;
    let kind = |k: hybridsim::analysis::RegimeKind, p: Option<usize>| match p {
        Some(n) => format!("{}-{n}", k.as_str()),
        None => k.as_str().to_string(),
    };
    let mut t = format!(
        "compare (hybrid with the exact delay {}, method of steps)\n",
        c.parameters.get("delay").unwrap_or(0.0)
    );
    t.push_str(&row(
        "reference",
        r.exponents[0],
        r.exponents_stderr[0],
        kind(r.classification, r.period),
        r.correlation_exponent,
        r.rotation,
    ));
    t.push_str(&row(
        "hybrid (exact delay)",
        h.exponents[0],
        h.exponents_stderr[0],
        kind(h.classification, h.period),
        h.correlation_exponent,
        h.rotation,
    ));
    t.push_str(&format!("  case {}: {}\n", c.case, c.verdict));
    t.push_str(&format!(
        "  err_λ1 = {} ± {}, err_ν = {} ± {}, E2 = {:.6}, E2h = {:.6} (err_dL: no spectrum of the delay equation)\n",
        opt(c.errors.lambda1),
        opt(c.errors_stderr.lambda1),
        opt(c.errors.correlation_exponent),
        opt(c.errors_stderr.correlation_exponent),
        c.errors.e2,
        c.errors.e2h
    ));
    t
}

pub fn run(a: CompareArgs) -> Result<()> {
    // With `--delay-model exact` the hybrid is the method-of-steps one,
    // which the ODE hybrid's checks refuse; its own run checks it.
    let checked = a.model.choice_checked(false)?;
    let exact = with_model!(checked, p => p.wants_exact_delay());
    let choice = if exact { checked } else { a.model.choice()? };
    let settings = CompareSettings {
        solver: a.solver.solver(),
        tolerances: a.solver.tolerances(),
        initial: a.initial.initial_state(),
        transient: a.transient,
        t_end: a.t_end,
        renormalisation_interval: a.delta_tau,
        // A negative count is refused below, as fewer than two blocks are.
        blocks: usize::try_from(a.blocks).unwrap_or(0),
        l2_time: a.l2_time,
        ..CompareSettings::default()
    };
    settings
        .tolerances
        .validate()
        .and_then(|()| settings.validate())
        .map_err(|e| match e {
            // The count as typed, not the 0 a negative one became.
            hybridsim::Error::InvalidParameter { name, expected, .. } if name == "blocks" => {
                hybridsim::Error::InvalidParameter {
                    name,
                    value: a.blocks.to_string(),
                    expected,
                }
            }
            e => e,
        })
        .map_err(|e| in_flag_terms(e.into(), &[&COMMON_FLAGS, &COMPARE_FLAGS]))?;
    // The forcing period against the horizon, before any integration.
    with_model!(choice, p => {
        let flags = model_flags(p);
        let flags: Vec<(&str, &str)> = flags.iter().map(|(n, f)| (*n, f.as_str())).collect();
        settings
            .validate_for_frequency(p.forcing_frequency())
            .map_err(|e| in_flag_terms(e.into(), &[&flags, &COMMON_FLAGS, &COMPARE_FLAGS]))?;
    });
    out::check(a.out.as_deref())?;
    let progress = Progress::new();
    let text = with_model!(choice, p => {
        if exact {
            let result =
                compare_exact_delay(p, &settings, &|stage, f| progress.set_fraction(stage, f));
            progress.finish();
            // Its own checks (the delay against the horizon) name the flags.
            let flags = model_flags(p);
            let flags: Vec<(&str, &str)> = flags.iter().map(|(n, f)| (*n, f.as_str())).collect();
            let result = result
                .map_err(|e| in_flag_terms(e.into(), &[&flags, &COMMON_FLAGS, &COMPARE_FLAGS]))?;
            let text = if a.json {
                let mut s = serde_json::to_string_pretty(&result)?;
                s.push('\n');
                s
            } else {
                let mut table = exact_delay_table(&result);
                table.push_str(&tracking_line(&result.tracking, settings.l2_time));
                table
            };
            return Output::open(a.out.as_deref())?.write_and_finish(text.as_bytes());
        }
        let result = compare(p, &settings, &|stage, f| progress.set_fraction(stage, f));
        progress.finish();
        let result = result?;
        if a.json {
            let mut s = serde_json::to_string_pretty(&result)?;
            s.push('\n');
            s
        } else {
            let mut table = comparison_table(&result);
            table.push_str(&tracking_line(&result.tracking, settings.l2_time));
            table
        }
    });
    Output::open(a.out.as_deref())?.write_and_finish(text.as_bytes())
}
