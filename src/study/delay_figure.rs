//! Ours, not the paper's: how the actuator delay `τd` degrades the hybrid at
//! μ̄ = 1.2 — λ1 of the reference and the hybrid and `err_λ1` (Eq. 31)
//! against `τd`, from no delay to past the critical delay, with and without
//! phase-lead compensation (`reproduce`'s figure `delay`).
//!
//! Each curve is a [`design_sweep`] over the registry parameter `delay` (the
//! Padé model, the parts' `pade_order`), so a point past the critical delay
//! is a failed point: the hybrid is refused before integration
//! ([`Interface::refuse_unstable_loop`](crate::models::Interface::refuse_unstable_loop)),
//! and the figure shows it as "diverges", not as a number. The critical
//! delays drawn are those of the same criterion, the delay-free loop of the
//! interface and the physical piece's inertia ([`DelayedLoop::critical_delay`]).

use crate::error::Result;
use crate::models::registry::ParameterSet;
use crate::models::{DelayedLoop, Parameters, SplitSystem};
use crate::output::figures::FigureEntry;
use crate::output::plot::{Figure, Legend, Panel, Series, Style};
use crate::study::design::{design_sweep, DesignSweep};
use crate::study::simulate::InitialState;
use crate::study::sweep::PointSettings;
use serde::Serialize;

/// μ̄ of the figure (the paper's first chaotic showcase, Section 4.2).
pub const DELAY_MU_BAR: f64 = 1.2;

/// The delays of the figure: `0` to `2.5·10⁻³` (past the paper interface's
/// critical delay, `1.09·10⁻³`), 26 values, 11 with `quick`.
pub fn delay_values(quick: bool) -> Vec<f64> {
    let count = if quick { 11 } else { 26 };
    (0..count)
        .map(|k| 2.5e-3 * k as f64 / (count - 1) as f64)
        .collect()
}

/// The two delay sweeps and their critical delays.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelayFigure {
    /// μ̄ of every point.
    pub mu_bar: f64,
    /// Critical delay of the interface without compensation (`None`: none).
    pub critical_delay: Option<f64>,
    /// Critical delay with the phase-lead compensator.
    pub critical_delay_lead: Option<f64>,
    /// The sweep without compensation.
    pub plain: DesignSweep<Parameters>,
    /// The sweep with the phase-lead compensator (the registry's `lead_ratio`, `lead_time`).
    pub lead: DesignSweep<Parameters>,
}

/// The critical delay of `p`'s hybrid (delay set to 0): the smallest `τd`
/// at which its loop with the physical piece's inertia loses stability.
///
/// # Errors
/// As [`Parameters::interface`].
pub fn critical_delay_of(p: &Parameters) -> Result<Option<f64>> {
    let mut free = *p;
    free.set("delay", 0.0)?;
    let Some(inertial) = free.inertial_loop() else {
        return Ok(None);
    };
    let interface = free.interface()?;
    let l: DelayedLoop = interface.delayed_loop(&inertial);
    Ok(l.critical_delay())
}

/// Both sweeps over `delays` from `base` (μ̄ set to [`DELAY_MU_BAR`]), the
/// points in parallel; `progress(done, total)` over both.
///
/// # Errors
/// As [`design_sweep`] (a point past the critical delay is a failed point,
/// not an error).
pub fn delay_figure(
    base: &Parameters,
    delays: &[f64],
    point: &PointSettings,
    initial: &InitialState,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<DelayFigure> {
    let plain_base = Parameters {
        mu_bar: DELAY_MU_BAR,
        ..*base
    };
    let mut lead_base = plain_base;
    lead_base.set_choice("compensator", "lead")?;
    let n = delays.len();
    let plain = design_sweep(&plain_base, "delay", delays, point, initial, &|d, _| {
        progress(d, 2 * n)
    })?;
    let lead = design_sweep(&lead_base, "delay", delays, point, initial, &|d, _| {
        progress(n + d, 2 * n)
    })?;
    Ok(DelayFigure {
        mu_bar: DELAY_MU_BAR,
        critical_delay: critical_delay_of(&plain_base)?,
        critical_delay_lead: critical_delay_of(&lead_base)?,
        plain,
        lead,
    })
}

/// A sweep's figure data: `(τd, λ̂1)` and `(τd, err_λ1)` of the hybrid
/// points that ran, and the `τd` of those refused as diverging.
struct DelaySeries {
    lambda: Vec<(f64, f64)>,
    error: Vec<(f64, f64)>,
    diverges: Vec<f64>,
}

fn series_of(sweep: &DesignSweep<Parameters>) -> DelaySeries {
    let mut lambda = Vec::new();
    let mut error = Vec::new();
    let mut diverges = Vec::new();
    for p in &sweep.points {
        match &p.hybrid {
            Ok(h) => {
                lambda.push((p.value, h.exponents[0]));
                if let Some(e) = p.err_lambda1 {
                    error.push((p.value, e));
                }
            }
            Err(_) => diverges.push(p.value),
        }
    }
    DelaySeries {
        lambda,
        error,
        diverges,
    }
}

/// The figure: left λ1 of the reference and of the hybrid without and with
/// lead against `τd`, right `err_λ1`; the critical delays as dashed vertical
/// lines; the refused points as crosses on the panel's top edge, labelled
/// "diverges" (their y is only where they are drawn).
pub fn delay_figure_entry(d: &DelayFigure, caption: &str) -> FigureEntry {
    let DelaySeries {
        lambda: plain_lambda,
        error: plain_error,
        diverges: plain_diverges,
    } = series_of(&d.plain);
    let DelaySeries {
        lambda: lead_lambda,
        error: lead_error,
        diverges: lead_diverges,
    } = series_of(&d.lead);
    let reference: Vec<(f64, f64)> = d
        .plain
        .points
        .iter()
        .filter_map(|p| Some((p.value, p.reference.as_ref().ok()?.exponents[0])))
        .collect();
    let top = |values: &[&[(f64, f64)]]| {
        let hi = values
            .iter()
            .flat_map(|v| v.iter().map(|p| p.1))
            .fold(0.0f64, f64::max);
        if hi > 0.0 {
            1.15 * hi
        } else {
            1.0
        }
    };
    let lambda_top = top(&[&plain_lambda, &lead_lambda, &reference]);
    let error_top = top(&[&plain_error, &lead_error]);
    let verticals = |y_top: f64| {
        let mut s = Vec::new();
        for (label, c, colour) in [
            ("critical delay", d.critical_delay, 1),
            ("critical delay, lead", d.critical_delay_lead, 2),
        ] {
            if let Some(c) = c {
                s.push(
                    Series::line(label, vec![(c, 0.0), (c, y_top)])
                        .with_colour(colour)
                        .with_style(Style::Dashed),
                );
            }
        }
        s
    };
    let diverging = |label: &str, xs: &[f64], y: f64, colour: usize| {
        Series::points(label, xs.iter().map(|&x| (x, y)).collect(), 5).with_colour(colour)
    };
    let mut left = vec![
        Series::line("reference", reference).with_colour(0),
        Series::points("hybrid", plain_lambda, 4).with_colour(1),
        Series::points("hybrid, lead", lead_lambda, 4).with_colour(2),
    ];
    left.push(diverging("hybrid diverges", &plain_diverges, lambda_top, 1));
    left.push(diverging(
        "hybrid, lead, diverges",
        &lead_diverges,
        0.95 * lambda_top,
        2,
    ));
    left.extend(verticals(lambda_top));
    let mut right = vec![
        Series::points("hybrid", plain_error, 4).with_colour(1),
        Series::points("hybrid, lead", lead_error, 4).with_colour(2),
    ];
    right.push(diverging("hybrid diverges", &plain_diverges, error_top, 1));
    right.push(diverging(
        "hybrid, lead, diverges",
        &lead_diverges,
        0.95 * error_top,
        2,
    ));
    right.extend(verticals(error_top));
    let figure = Figure::new(
        "delay",
        format!(
            "Ours: λ₁ and err_λ₁ against the actuator delay τd, μ̄ = {}",
            d.mu_bar
        ),
        vec![
            // Past the critical delays the panels hold only the top row of
            // "diverges" marks: the legend goes below them.
            Panel::xy("τd", "λ₁", left)
                .with_title("λ₁")
                .with_legend(Legend::LowerRight),
            Panel::xy("τd", "err_λ₁", right)
                .with_title("err_λ₁")
                .with_legend(Legend::LowerRight),
        ],
    );
    let critical = |c: Option<f64>| c.map_or("none".to_string(), |c| format!("{c:.4e}"));
    let ran = |s: &DesignSweep<Parameters>| s.points.iter().filter(|p| p.hybrid.is_ok()).count();
    let t = &d.plain.settings;
    FigureEntry {
        figure,
        caption: caption.into(),
        notes: format!(
            "{} delays from 0 to {}; the delay as its Padé approximant of order {}; lead compensator a = {}, T = {}. Critical delay {} without and {} with lead (the loop of the interface and the physical piece's inertia); past it the hybrid is refused before integration as diverging ({} of {} points without lead ran, {} with lead). Each run τ to {} after a transient of {} (the λ1 sweeps' settings), ±1σ from {} blocks.",
            d.plain.points.len(),
            d.plain.points.last().map_or(0.0, |p| p.value),
            d.plain.base.get("pade_order").unwrap_or(0.0),
            d.lead.base.get("lead_ratio").unwrap_or(f64::NAN),
            d.lead.base.get("lead_time").unwrap_or(f64::NAN),
            critical(d.critical_delay),
            critical(d.critical_delay_lead),
            ran(&d.plain),
            d.plain.points.len(),
            ran(&d.lead),
            t.t_end,
            t.transient,
            t.blocks,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The critical delays are the interface report's (1.086e-3 without,
    /// 4.8e-4 with the default lead: the lead raises the gain at the
    /// crossover), the grid spans past them, and the points past them are
    /// "diverges" in the figure, the others numbers.
    #[test]
    fn points_past_the_critical_delay_diverge_and_the_rest_run() {
        let point = PointSettings {
            t_end: 150.0,
            transient: 50.0,
            blocks: 5,
            ..PointSettings::default()
        };
        let delays = [0.0, 4e-4, 6e-4, 2e-3];
        let d = delay_figure(
            &Parameters::default(),
            &delays,
            &point,
            &InitialState::default(),
            &|_, _| {},
        )
        .unwrap();
        let c = d.critical_delay.unwrap();
        assert!((c - 1.08633e-3).abs() < 1e-8, "{c}");
        let cl = d.critical_delay_lead.unwrap();
        assert!(cl > 4e-4 && cl < 6e-4, "{cl}");
        assert!(*delay_values(true).last().unwrap() > 2.0 * c);
        let ran = |s: &DesignSweep<Parameters>| -> Vec<bool> {
            s.points.iter().map(|p| p.hybrid.is_ok()).collect()
        };
        assert_eq!(ran(&d.plain), [true, true, true, false]);
        assert_eq!(ran(&d.lead), [true, true, false, false]);
        let failed = d.plain.points[3].hybrid.as_ref().unwrap_err();
        assert!(failed.message.contains("unstable hybrid"), "{failed:?}");
        let entry = delay_figure_entry(&d, "caption");
        let csv = crate::output::plot::csv_string(&entry.figure);
        assert!(csv.contains("hybrid diverges,0.002,"), "{csv}");
        assert!(
            csv.contains("hybrid, lead, diverges\",0.0006,")
                || csv.contains("hybrid, lead, diverges,0.0006,"),
            "{csv}"
        );
        assert!(!csv.contains("NaN"));
    }
}
