//! Harmonic forcing, paper Eq. (26): `μ(τ) = μ̄ cos(Ω τ)`.

use serde::{Deserialize, Serialize};

/// Harmonic moment `μ(τ) = μ̄ cos(Ω τ)` (Eq. 26).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Forcing {
    /// Non-dimensional amplitude `μ̄`.
    pub mu_bar: f64,
    /// Non-dimensional frequency `Ω`.
    pub omega: f64,
}

impl Forcing {
    /// `μ(τ) = μ̄ cos(Ω τ)`.
    #[inline]
    pub fn mu(&self, tau: f64) -> f64 {
        self.mu_bar * (self.omega * tau).cos()
    }

    /// `dμ/dτ = −μ̄ Ω sin(Ω τ)`.
    #[inline]
    pub fn mu_dot(&self, tau: f64) -> f64 {
        -self.mu_bar * self.omega * (self.omega * tau).sin()
    }

    /// `d²μ/dτ² = −μ̄ Ω² cos(Ω τ)`.
    #[inline]
    pub fn mu_ddot(&self, tau: f64) -> f64 {
        -self.mu_bar * self.omega * self.omega * (self.omega * tau).cos()
    }

    /// Forcing period `T = 2π/Ω`.
    pub fn period(&self) -> f64 {
        std::f64::consts::TAU / self.omega
    }
}
