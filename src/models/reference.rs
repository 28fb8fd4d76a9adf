//! The reference (true) pendulum, paper Eq. (23).

use super::Forcing;
use crate::system::System;

/// Damped, driven uniform rod, Eq. (23):
///
/// `θ'' + 3γ θ' + (3/2) sin θ = 3 μ(τ)`, state `y = (θ, θ')`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePendulum {
    /// Non-dimensional damping `γ` (Eq. 22d).
    pub gamma: f64,
    /// Applied moment `μ(τ)`.
    pub forcing: Forcing,
}

impl System for ReferencePendulum {
    fn dim(&self) -> usize {
        2
    }

    #[inline]
    fn rhs(&self, tau: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[1];
        dydt[1] = 3.0 * self.forcing.mu(tau) - 3.0 * self.gamma * y[1] - 1.5 * y[0].sin();
    }

    /// `J = [[0, 1], [−(3/2) cos θ, −3γ]]`; its trace is the constant `−3γ`.
    #[inline]
    fn jacobian(&self, _tau: f64, y: &[f64], jac: &mut [f64]) {
        jac[0] = 0.0;
        jac[1] = 1.0;
        jac[2] = -1.5 * y[0].cos();
        jac[3] = -3.0 * self.gamma;
    }

    fn time_derivative(&self, tau: f64, _y: &[f64], dfdt: &mut [f64]) {
        dfdt[0] = 0.0;
        dfdt[1] = 3.0 * self.forcing.mu_dot(tau);
    }

    fn jacobian_directional(&self, _tau: f64, y: &[f64], v: &[f64], dj: &mut [f64]) {
        dj.iter_mut().for_each(|x| *x = 0.0);
        dj[2] = 1.5 * y[0].sin() * v[0];
    }

    fn jacobian_time_derivative(&self, _tau: f64, _y: &[f64], djdt: &mut [f64]) {
        djdt.iter_mut().for_each(|x| *x = 0.0);
    }

    fn constant_trace(&self) -> Option<f64> {
        Some(-3.0 * self.gamma)
    }

    /// `L = [[0, 1], [0, −3γ]]`: everything but gravity and forcing.
    fn linear_part(&self) -> Option<Vec<f64>> {
        Some(vec![0.0, 1.0, 0.0, -3.0 * self.gamma])
    }

    fn state_names(&self) -> Vec<String> {
        vec!["theta".into(), "omega".into()]
    }

    fn angle_indices(&self) -> Vec<usize> {
        vec![0]
    }

    fn velocity_indices(&self) -> Vec<usize> {
        vec![1]
    }

    fn forcing_period(&self) -> Option<f64> {
        Some(self.forcing.period())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::checks;

    fn pendulum() -> ReferencePendulum {
        ReferencePendulum {
            gamma: 0.1,
            forcing: Forcing {
                mu_bar: 1.2,
                omega: 1.0,
            },
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let p = pendulum();
        for (tau, y) in [(0.3, [0.4, -1.1]), (7.0, [3.0, 2.5]), (-2.0, [-5.0, 0.0])] {
            assert!(checks::jacobian_fd_error(&p, tau, &y) < 1e-8);
            assert!(checks::constant_trace_error(&p, tau, &y) < 1e-15);
            assert!(checks::second_derivative_fd_error(&p, tau, &y, &[0.7, -0.2]) < 1e-7);
        }
    }

    #[test]
    fn small_unforced_oscillation_has_linear_frequency() {
        // Linearised: θ'' + 3γθ' + 1.5 θ = 0; J at rest has trace −3γ and det 1.5.
        let p = ReferencePendulum {
            gamma: 0.1,
            forcing: Forcing {
                mu_bar: 0.0,
                omega: 1.0,
            },
        };
        let mut j = [0.0; 4];
        p.jacobian(0.0, &[0.0, 0.0], &mut j);
        assert!((j[0] + j[3] + 0.3).abs() < 1e-15);
        assert!((j[0] * j[3] - j[1] * j[2] - 1.5).abs() < 1e-15);
    }
}
