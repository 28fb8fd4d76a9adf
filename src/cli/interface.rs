//! `hybridsim interface`: the interface's transfer function, poles, errors
//! at the forcing frequency, margins, critical delay and Bode data.

use super::args::{prepare_output_dir, with_model, ModelArgs, UsageError};
use super::out::Output;
use anyhow::{Context, Result};
use clap::Args;
use hybridsim::analysis::frequency::{
    bode, interface_report, log_frequencies, Scan, MAX_BODE_FREQUENCY,
};
use hybridsim::models::registry::short;
use hybridsim::models::{Interface, SplitSystem};
use hybridsim::output::bode::{bode_csv, bode_figure, report_text};
use std::path::PathBuf;

/// Flags of `interface`.
#[derive(Debug, Args)]
pub struct InterfaceArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Print the report as JSON (keys: numerator, denominator, poles, stable,
    /// magnitude_error, phase, equivalent_delay, gain_margin, phase_margin,
    /// critical_delay, omega, …).
    #[arg(long)]
    json: bool,
    /// Also write interface.json, bode.csv, bode.svg and bode.png into DIR.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Lowest frequency of the Bode data.
    #[arg(long, default_value_t = 1e-2, allow_hyphen_values = true)]
    omega_min: f64,
    /// Highest frequency of the Bode data, at most 1e12.
    #[arg(long, default_value_t = 1e4, allow_hyphen_values = true)]
    omega_max: f64,
    /// Number of Bode frequencies (log-spaced), 2 to 100000.
    #[arg(long, default_value_t = 400)]
    points: usize,
}

/// The report, the Bode data and the figure's title for model `p`.
fn report_of<M: SplitSystem>(
    p: &M,
    a: &InterfaceArgs,
) -> Result<(
    hybridsim::analysis::frequency::InterfaceReport,
    Vec<hybridsim::analysis::frequency::BodePoint>,
    String,
)> {
    // Errors name the flags (`--pade-order`), as the other commands' do.
    let flags: Vec<(&str, String)> = M::specs().iter().map(|s| (s.name, s.flag())).collect();
    let flags: Vec<(&str, &str)> = flags.iter().map(|(n, f)| (*n, f.as_str())).collect();
    let named = |e: hybridsim::Error| super::args::in_flag_terms(e.into(), &[&flags]);
    let parts = hybridsim::models::InterfaceParts::from_parameters(p).map_err(named)?;
    let interface = Interface::from_parts_any_stability(parts).map_err(named)?;
    let physical = p.physical_loop();
    let report = interface_report(
        &interface,
        physical.as_ref(),
        p.forcing_frequency(),
        &Scan::default(),
    );
    let omegas = log_frequencies(a.omega_min, a.omega_max, a.points);
    let points = bode(|w| interface.frequency_response(w), &omegas);
    if let Some(p) = points
        .iter()
        .find(|p| !(p.magnitude_db.is_finite() && p.phase.is_finite()))
    {
        return Err(UsageError(format!(
            "invalid --omega-max {}: T(iω) is not representable in floating point at ω = {} \
             (|T| = {}); lower --omega-max",
            short(a.omega_max),
            short(p.omega),
            short(p.magnitude)
        ))
        .into());
    }
    Ok((
        report,
        points,
        format!("Interface T(iω), --model {}", M::MODEL),
    ))
}

pub fn run(a: InterfaceArgs) -> Result<()> {
    if !(a.omega_min > 0.0 && a.omega_min.is_finite()) {
        return Err(UsageError(format!(
            "invalid --omega-min {}: expected a finite number > 0",
            short(a.omega_min)
        ))
        .into());
    }
    if !(a.omega_max > a.omega_min && a.omega_max <= MAX_BODE_FREQUENCY) {
        return Err(UsageError(format!(
            "invalid --omega-max {}: expected a number > --omega-min {} and at most {}",
            short(a.omega_max),
            short(a.omega_min),
            short(MAX_BODE_FREQUENCY)
        ))
        .into());
    }
    if !(2..=100_000).contains(&a.points) {
        return Err(UsageError(format!(
            "invalid --points {}: expected 2 to 100000",
            a.points
        ))
        .into());
    }
    let choice = a.model.choice_ranges()?;
    let (report, points, title) = with_model!(choice, p => report_of(p, &a)?);
    let mut json = serde_json::to_string_pretty(&report)?;
    json.push('\n');
    if let Some(dir) = &a.out {
        prepare_output_dir(dir)?;
        let write = |name: &str, bytes: &[u8]| -> Result<()> {
            let path = dir.join(name);
            hybridsim::output::write_atomically(&path, bytes)
                .with_context(|| format!("cannot write {}", path.display()))
        };
        write("interface.json", json.as_bytes())?;
        write("bode.csv", bode_csv(&points).as_bytes())?;
        let fig = bode_figure(&points, &title);
        hybridsim::output::plot::render_svg(&fig, &dir.join("bode.svg"))?;
        hybridsim::output::plot::render_png(&fig, &dir.join("bode.png"))?;
    }
    let text = if a.json { json } else { report_text(&report) };
    Output::open(None)?.write_and_finish(text.as_bytes())
}
