//! `hybridsim interface`'s outputs: the report as text, the Bode data as CSV
//! and as a two-panel figure (magnitude and phase).

use crate::analysis::frequency::{BodePoint, InterfaceReport, MarginLoop};
use crate::models::registry::short;
use crate::output::csv_number;
use crate::output::plot::{Figure, Panel, Series};
use std::fmt::Write as _;

/// A polynomial from descending coefficients, in `s`.
fn polynomial(descending: &[f64]) -> String {
    let ascending: Vec<f64> = descending.iter().rev().copied().collect();
    crate::models::Polynomial::new(ascending).to_string()
}

/// `v` to six significant digits, short.
fn six(v: f64) -> String {
    short(format!("{v:.5e}").parse().unwrap_or(v))
}

fn optional(v: Option<f64>, unit: &str) -> String {
    v.map_or_else(|| "none".to_string(), |x| format!("{}{unit}", six(x)))
}

/// The report as aligned text lines.
pub fn report_text(r: &InterfaceReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "T(s) = ({}) / ({})",
        polynomial(&r.numerator),
        polynomial(&r.denominator)
    );
    let poles: Vec<String> = r
        .poles
        .iter()
        .map(|[re, im]| {
            if *im == 0.0 {
                six(*re)
            } else {
                format!(
                    "{}{}{}i",
                    six(*re),
                    if *im < 0.0 { "-" } else { "+" },
                    six(im.abs())
                )
            }
        })
        .collect();
    let _ = writeln!(
        out,
        "poles: {} ({})",
        poles.join(", "),
        if r.stable { "stable" } else { "UNSTABLE" }
    );
    let delay = if r.delay > 0.0 {
        format!(" (delay {} as {})", short(r.delay), r.delay_model)
    } else {
        String::new()
    };
    let _ = writeln!(out, "at the forcing frequency Ω = {}{delay}:", six(r.omega));
    let _ = writeln!(out, "  |T(iΩ)| - 1       {}", six(r.magnitude_error));
    let _ = writeln!(out, "  arg T(iΩ)         {} rad", six(r.phase));
    let _ = writeln!(out, "  equivalent delay  {}", six(r.equivalent_delay));
    let which = match r.margin_loop {
        MarginLoop::Hybrid => "hybrid loop T(s) P(s) (interface and linearised physical piece)",
        MarginLoop::Servo => "servo loop C(s) G(s)",
    };
    let _ = writeln!(out, "margins of the {which}:");
    let _ = writeln!(
        out,
        "  gain margin       {} (at ω = {})",
        optional(r.gain_margin, ""),
        optional(r.phase_crossover, "")
    );
    let _ = writeln!(
        out,
        "  phase margin      {} (at ω = {})",
        optional(r.phase_margin, " rad"),
        optional(r.gain_crossover, "")
    );
    let _ = writeln!(
        out,
        "  critical delay    {}",
        optional(r.critical_delay, "")
    );
    if let Some(stable) = r.hybrid_stable {
        let _ = writeln!(
            out,
            "  hybrid at rest    {}",
            if stable {
                "stable"
            } else {
                "UNSTABLE (delay past the critical one)"
            }
        );
    }
    let _ = writeln!(
        out,
        "servo loop C(s) G(s): gain margin {}, phase margin {}",
        optional(r.servo_gain_margin, ""),
        optional(r.servo_phase_margin, " rad")
    );
    out
}

/// Bode data as CSV: `omega,magnitude,magnitude_db,phase` (phase in rad,
/// unwrapped), numbers as [`csv_number`] writes them.
pub fn bode_csv(points: &[BodePoint]) -> String {
    let mut out = String::from("omega,magnitude,magnitude_db,phase\n");
    for p in points {
        let _ = writeln!(
            out,
            "{},{},{},{}",
            csv_number(p.omega),
            csv_number(p.magnitude),
            csv_number(p.magnitude_db),
            csv_number(p.phase)
        );
    }
    out
}

/// The Bode diagram of `T(iω)`: magnitude (dB) and phase (rad) against `ω`, log axes.
pub fn bode_figure(points: &[BodePoint], title: &str) -> Figure {
    let magnitude: Vec<(f64, f64)> = points.iter().map(|p| (p.omega, p.magnitude_db)).collect();
    let phase: Vec<(f64, f64)> = points.iter().map(|p| (p.omega, p.phase)).collect();
    Figure::new(
        "bode",
        title,
        vec![
            Panel::xy("ω", "|T(iω)| (dB)", vec![Series::line("T(iω)", magnitude)])
                .with_title("magnitude")
                .with_log_x(),
            Panel::xy("ω", "arg T(iω) (rad)", vec![Series::line("T(iω)", phase)])
                .with_title("phase")
                .with_log_x(),
        ],
    )
}
