//! Flags shared by several commands, and their conversion to library settings.

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use hybridsim::integrate::{Solver, Tolerances};
use hybridsim::models::parameters::parse_config;
use hybridsim::models::Parameters;
use hybridsim::study::simulate::InitialState;
use std::path::PathBuf;

/// Bad input found by the CLI itself (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Model parameters, named after the paper's symbols. Flags override `--config`.
#[derive(Debug, Clone, Args)]
pub struct ModelArgs {
    /// TOML file with parameter values (keys: mu_bar, omega, gamma, l_c, m_a, gamma_a, k_a, k_p, k_i, k_d).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Forcing amplitude μ̄ [default: 1.2].
    #[arg(long, allow_hyphen_values = true)]
    pub mu_bar: Option<f64>,
    /// Forcing frequency Ω > 0 [default: 1].
    #[arg(long, allow_hyphen_values = true)]
    pub omega: Option<f64>,
    /// Damping γ ≥ 0 [default: 0.1].
    #[arg(long, allow_hyphen_values = true)]
    pub gamma: Option<f64>,
    /// Length fraction of the computational piece, Lc ∈ (0, 1) [default: 0.6].
    #[arg(long, allow_hyphen_values = true)]
    pub l_c: Option<f64>,
    /// Actuator mass Ma ≥ 0 [default: 0.5].
    #[arg(long, allow_hyphen_values = true)]
    pub m_a: Option<f64>,
    /// Actuator damping γa ≥ 0 [default: 25].
    #[arg(long, allow_hyphen_values = true)]
    pub gamma_a: Option<f64>,
    /// Actuator stiffness Ka ≥ 0 [default: 12.5].
    #[arg(long, allow_hyphen_values = true)]
    pub k_a: Option<f64>,
    /// Proportional gain Kp ≥ 0 [default: 10].
    #[arg(long, allow_hyphen_values = true)]
    pub k_p: Option<f64>,
    /// Integral gain Ki ≥ 0 [default: 3].
    #[arg(long, allow_hyphen_values = true)]
    pub k_i: Option<f64>,
    /// Derivative gain Kd ≥ 0: PID control, beyond the paper's PI [default: 0].
    #[arg(long, allow_hyphen_values = true)]
    pub k_d: Option<f64>,
}

impl ModelArgs {
    /// Defaults, then the config file, then the flags; validated.
    ///
    /// # Errors
    /// Unreadable or malformed config, unknown keys (with the nearest valid name),
    /// out-of-range values or an unstable interface.
    pub fn parameters(&self) -> Result<Parameters> {
        let mut p = Parameters::default();
        if let Some(path) = &self.config {
            // A missing or unreadable config is the user's input: exit 2.
            let text = std::fs::read_to_string(path).map_err(|e| {
                UsageError(format!("cannot read config file {}: {e}", path.display()))
            })?;
            p = parse_config(&text)
                .with_context(|| format!("in config file {}", path.display()))?;
        }
        let flags = [
            ("mu_bar", self.mu_bar),
            ("omega", self.omega),
            ("gamma", self.gamma),
            ("l_c", self.l_c),
            ("m_a", self.m_a),
            ("gamma_a", self.gamma_a),
            ("k_a", self.k_a),
            ("k_p", self.k_p),
            ("k_i", self.k_i),
            ("k_d", self.k_d),
        ];
        for (name, v) in flags {
            if let Some(v) = v {
                p.set(name, v)?;
            }
        }
        p.validate()?;
        Ok(p)
    }
}

/// Integrator choice and tolerances.
#[derive(Debug, Clone, Args)]
pub struct SolverArgs {
    /// Integrator: `stiff` (Rodas5P, step set by accuracy), `exp` (exponential
    /// Runge–Kutta of stiff order 4, no linear solves) or `dp5` (Dormand–Prince 5(4), the paper's).
    #[arg(long, value_enum, default_value_t = SolverChoice::Stiff)]
    pub solver: SolverChoice,
    /// Relative tolerance, in (0, 1).
    #[arg(long, default_value_t = 1e-7, allow_hyphen_values = true)]
    pub rtol: f64,
    /// Absolute tolerance, in (0, 1).
    #[arg(long, default_value_t = 1e-7, allow_hyphen_values = true)]
    pub atol: f64,
}

/// Solver names on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverChoice {
    /// Rodas5P (default).
    Stiff,
    /// Dormand–Prince 5(4).
    Dp5,
    /// Exponential Runge–Kutta (Hochbruck–Ostermann, stiff order 4).
    #[value(alias = "exprk4")]
    Exp,
}

impl SolverArgs {
    /// Library solver.
    pub fn solver(&self) -> Solver {
        match self.solver {
            SolverChoice::Stiff => Solver::Stiff,
            SolverChoice::Dp5 => Solver::Dp5,
            SolverChoice::Exp => Solver::Exp,
        }
    }
    /// Library tolerances (validated later, with the other settings).
    pub fn tolerances(&self) -> Tolerances {
        Tolerances {
            rtol: self.rtol,
            atol: self.atol,
        }
    }
}

/// Initial state of both systems.
#[derive(Debug, Clone, Args)]
pub struct InitialArgs {
    /// Initial angle θ0 of both systems (θc = θp = θ0 in the hybrid).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub theta0: f64,
    /// Initial angular velocity θ0' of both systems.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub omega0: f64,
    /// Full hybrid initial state, comma-separated (θc, θc', θp, θp', θp''), overriding θ0/θ0'.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "X,..."
    )]
    pub hybrid_state: Option<Vec<f64>>,
}

impl InitialArgs {
    /// Library initial state.
    pub fn initial_state(&self) -> InitialState {
        InitialState {
            theta0: self.theta0,
            omega0: self.omega0,
            hybrid: self.hybrid_state.clone(),
        }
    }
}
