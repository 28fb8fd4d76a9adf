//! Drivers over a [`Stepper`](super::Stepper): integrate to a time, sample at given times (stub).
use super::{StepStats, Stepper};
use crate::error::IntegrationError;

/// Samples of a trajectory (stub).
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    /// Sample times.
    pub t: Vec<f64>,
    /// States, row per sample, flattened (`n` values each).
    pub y: Vec<f64>,
    /// State dimension.
    pub dim: usize,
    /// Work counters.
    pub stats: StepStats,
}

/// Advance `stepper` to exactly `t_end` (stub).
pub fn integrate_to(_stepper: &mut dyn Stepper, _t_end: f64) -> Result<(), IntegrationError> {
    Ok(())
}

/// Sample the state at the (monotone) `times` (stub).
pub fn sample_at(
    _stepper: &mut dyn Stepper,
    _times: &[f64],
) -> Result<Trajectory, IntegrationError> {
    Ok(Trajectory::default())
}
