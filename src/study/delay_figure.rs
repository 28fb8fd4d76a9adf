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

#[cfg(test)]
mod tests {
    use super::*;

    /// The critical delays are the interface report's (1.086e-3 without,
    /// 4.8e-4 with the default lead: the lead raises the gain at the
    /// crossover), the grid spans past them, and the points past them are
    /// refused (failed points), the others run.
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
    }
}
