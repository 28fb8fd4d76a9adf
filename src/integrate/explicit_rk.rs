//! Explicit embedded Runge–Kutta engine (stub).
use super::{StepStats, Stepper, StepperOptions};
use crate::error::IntegrationError;
use crate::system::System;

/// Dormand–Prince 5(4) (stub).
pub struct Dopri5<S: System> {
    _system: S,
}

impl<S: System> Dopri5<S> {
    /// Stub constructor.
    pub fn new(
        system: S,
        _t0: f64,
        y0: &[f64],
        tangent0: &[f64],
        options: StepperOptions,
    ) -> Result<Self, IntegrationError> {
        super::validate(system.dim(), y0, tangent0, &options)?;
        Err(IntegrationError::InvalidSetting {
            name: "solver",
            value: "dp5".into(),
            expected: "not implemented yet",
        })
    }
}

impl<S: System> Stepper for Dopri5<S> {
    fn dim(&self) -> usize {
        0
    }
    fn tangent_columns(&self) -> usize {
        0
    }
    fn t(&self) -> f64 {
        0.0
    }
    fn t_prev(&self) -> f64 {
        0.0
    }
    fn state(&self) -> &[f64] {
        &[]
    }
    fn tangent(&self) -> &[f64] {
        &[]
    }
    fn set_tangent(&mut self, _tangent: &[f64]) {}
    fn step(&mut self, _t_limit: f64) -> Result<(), IntegrationError> {
        Ok(())
    }
    fn interpolate(&self, _t: f64, _out: &mut [f64]) {}
    fn stats(&self) -> StepStats {
        StepStats::default()
    }
    fn max_steps(&self) -> u64 {
        0
    }
}
