//! `hybridsim simulate`.

use super::args::{with_model, InitialArgs, ModelArgs, SolverArgs};
use super::out::Output;
use anyhow::Result;
use clap::{Args, ValueEnum};
use hybridsim::models::exact_delay::ExactDelayModel;
use hybridsim::output::table;
use hybridsim::study::simulate::{
    prepare, prepare_exact_delay, SimulationSettings, StreamError, Streamed, TrackingFeed, Which,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Flags of `simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    solver: SolverArgs,
    #[command(flatten)]
    initial: InitialArgs,
    /// Which system to integrate.
    #[arg(long, value_enum, default_value_t = SystemChoice::Both)]
    system: SystemChoice,
    /// End time τ_end.
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    t_end: f64,
    /// Output interval Δτ_out.
    #[arg(long, default_value_t = 0.1, allow_hyphen_values = true)]
    dt_out: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    format: Format,
    /// Output file (default, or `-`: standard output). Rows are written as they
    /// are computed; a regular file (or a symlink's target) is replaced
    /// atomically at the end, a device or FIFO written in place.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also print the RTHS tracking indicators J1–J3 of the hybrid over the
    /// output grid, one line on stderr (integrates the hybrid a second time).
    #[arg(long)]
    tracking: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum SystemChoice {
    Reference,
    Hybrid,
    Both,
}

impl SystemChoice {
    fn which(self) -> Which {
        match self {
            SystemChoice::Reference => Which::Reference,
            SystemChoice::Hybrid => Which::Hybrid,
            SystemChoice::Both => Which::Both,
        }
    }
}

/// `simulate --delay-model exact`: streamed as the ODE run is (the method
/// of steps keeps one delay window of history; rows are written as they are
/// computed).
fn run_exact_delay(a: &SimulateArgs, choice: super::args::ModelChoice) -> Result<()> {
    let settings = settings_of(a);
    let which = a.system.which();
    check_tracking(a, which)?;
    super::out::check(a.out.as_deref())?;
    let interrupt = interrupt_on_ctrl_c();
    with_model!(choice, p => {
        let prepared = prepare_exact_delay(p, which, &settings)?;
        write_streamed(a, &prepared, &interrupt)?;
    });
    Ok(())
}

fn settings_of(a: &SimulateArgs) -> SimulationSettings {
    SimulationSettings {
        t_start: 0.0,
        t_end: a.t_end,
        dt_out: a.dt_out,
        solver: a.solver.solver(),
        tolerances: a.solver.tolerances(),
        initial: a.initial.initial_state(),
    }
}

fn check_tracking(a: &SimulateArgs, which: Which) -> Result<()> {
    if a.tracking && !which.hybrid() {
        anyhow::bail!(hybridsim::Error::invalid(
            "--tracking",
            "with --system reference",
            "a run that includes the hybrid (--system hybrid or both): J1–J3 are the hybrid's",
        ));
    }
    Ok(())
}

/// Ctrl-C stops at the next step: a file's temporary is removed, the old file kept.
fn interrupt_on_ctrl_c() -> Arc<AtomicBool> {
    let interrupt = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&interrupt);
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    interrupt
}

/// Write the rows as they are computed (the output path checked first),
/// then the tracking indicators if asked for.
fn write_streamed(
    a: &SimulateArgs,
    prepared: &impl Streamed,
    interrupt: &AtomicBool,
) -> Result<()> {
    let mut out = Output::open(a.out.as_deref())?;
    // With CSV the rows' run feeds the tracking indicators too.
    let mut feed = None;
    let result = match a.format {
        Format::Csv if a.tracking => {
            let feed = feed.insert(TrackingFeed::new(prepared)?);
            table::stream_csv_observed(prepared, out.writer(), Some(interrupt), &mut |chunk| {
                feed.feed(chunk)
            })
        }
        Format::Csv => table::stream_csv(prepared, out.writer(), Some(interrupt)),
        Format::Json => table::stream_json(
            prepared,
            out.writer(),
            Some(interrupt),
            table::JSON_IN_MEMORY_NUMBERS,
        ),
    };
    match result {
        Ok(()) => {
            out.finish()?;
            if a.tracking {
                let t = match feed {
                    Some(feed) => feed.finish(prepared, Some(interrupt))?,
                    None => prepared.tracking(Some(interrupt))?,
                };
                super::out::note(&format!(
                    "tracking (RTHS J1–J3, tau 0..{}): j1_delay = {:.6}, j2_rms = {:.4} %, j3_peak = {:.4} %",
                    a.t_end, t.j1_delay, t.j2_rms, t.j3_peak
                ));
            }
            Ok(())
        }
        Err(StreamError::Write(e)) => Err(out.write_error(e)),
        Err(StreamError::Simulation(hybridsim::Error::Interrupted)) => {
            Err(anyhow::Error::new(hybridsim::Error::Interrupted)
                .context("simulate stopped by Ctrl-C"))
        }
        Err(StreamError::Simulation(e)) => Err(e.into()),
        Err(e) => Err(e.into()),
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Format {
    Csv,
    Json,
}

pub fn run(a: SimulateArgs) -> Result<()> {
    // The parameters and the interface first: with `--delay-model exact` the
    // hybrid is the method-of-steps one, which the ODE hybrid's checks refuse.
    let checked = if a.system.which().hybrid() {
        a.model.choice_checked(false)?
    } else {
        a.model.choice_ranges()?
    };
    if with_model!(checked, p => p.wants_exact_delay()) {
        return run_exact_delay(&a, checked);
    }
    let which = a.system.which();
    // The hybrid's checks (the interface, its stability) only when it runs.
    let choice = if which.hybrid() {
        a.model.choice()?
    } else {
        a.model.choice_ranges()?
    };
    let settings = settings_of(&a);
    check_tracking(&a, which)?;
    let interrupt = interrupt_on_ctrl_c();
    with_model!(choice, p => {
        // Input errors first, then the output path, then the run: rows are
        // written as they are computed.
        let prepared = prepare(p, which, &settings)?;
        write_streamed(&a, &prepared, &interrupt)?;
    });
    Ok(())
}
