//! The paper's measures, one module per quantity. Analyses never print, plot or touch files.

pub mod lyapunov;
pub mod poincare;

pub use lyapunov::{lyapunov_spectrum, LastExponent, LyapunovSettings, LyapunovSpectrum, QrMethod};
