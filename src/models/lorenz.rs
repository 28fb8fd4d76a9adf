//! The Lorenz system, for validating the Lyapunov analyses.

use crate::system::System;

/// Lorenz (1963): `x' = σ(y − x)`, `y' = x(ρ − z) − y`, `z' = x y − β z`.
///
/// Classical parameters σ = 10, ρ = 28, β = 8/3 have Lyapunov exponents
/// ≈ (0.9056, 0, −14.5723) (Sprott, *Chaos and Time-Series Analysis*, 2003).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lorenz {
    /// Prandtl number σ.
    pub sigma: f64,
    /// Rayleigh number ρ.
    pub rho: f64,
    /// Geometric factor β.
    pub beta: f64,
}

impl Default for Lorenz {
    fn default() -> Self {
        Lorenz {
            sigma: 10.0,
            rho: 28.0,
            beta: 8.0 / 3.0,
        }
    }
}

impl System for Lorenz {
    fn dim(&self) -> usize {
        3
    }

    fn rhs(&self, _tau: f64, y: &[f64], d: &mut [f64]) {
        d[0] = self.sigma * (y[1] - y[0]);
        d[1] = y[0] * (self.rho - y[2]) - y[1];
        d[2] = y[0] * y[1] - self.beta * y[2];
    }

    /// Trace `−σ − 1 − β` is constant (−13.6667 classically).
    fn jacobian(&self, _tau: f64, y: &[f64], j: &mut [f64]) {
        j.copy_from_slice(&[
            -self.sigma,
            self.sigma,
            0.0,
            self.rho - y[2],
            -1.0,
            -y[0],
            y[1],
            y[0],
            -self.beta,
        ]);
    }

    fn constant_trace(&self) -> Option<f64> {
        Some(-self.sigma - 1.0 - self.beta)
    }

    fn time_derivative(&self, _tau: f64, _y: &[f64], dfdt: &mut [f64]) {
        dfdt.iter_mut().for_each(|d| *d = 0.0);
    }

    fn jacobian_directional(&self, _tau: f64, _y: &[f64], v: &[f64], dj: &mut [f64]) {
        dj.copy_from_slice(&[0.0, 0.0, 0.0, -v[2], 0.0, -v[0], v[1], v[0], 0.0]);
    }

    fn jacobian_time_derivative(&self, _tau: f64, _y: &[f64], djdt: &mut [f64]) {
        djdt.iter_mut().for_each(|d| *d = 0.0);
    }

    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "y".into(), "z".into()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::checks;

    #[test]
    fn derivatives_match_finite_differences() {
        let l = Lorenz::default();
        let y = [1.0, -2.0, 20.0];
        assert!(checks::jacobian_fd_error(&l, 0.0, &y) < 1e-8);
        assert!(checks::constant_trace_error(&l, 0.0, &y) < 1e-12);
        assert!(checks::second_derivative_fd_error(&l, 0.0, &y, &[0.5, 1.0, -2.0]) < 1e-7);
    }
}
