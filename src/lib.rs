//! # hybridsim
//!
//! Hybrid simulation theory for nonlinear systems, after *Hybrid simulation
//! theory for a classical nonlinear dynamical system* (the paper; see
//! `README.md`). A reference pendulum (Eq. 23) is compared with a hybrid
//! pendulum (Eqs. 24–25): the rod split into a computational and a physical
//! piece joined by a spring–mass–damper actuator under PI control.
//!
//! Pipeline: config → [`models`] → [`integrate`] → samples → [`analysis`] →
//! results → [`output`].
#![deny(missing_docs)]
// `!(x > 0.0)` is used on purpose: unlike `x <= 0.0` it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops mirror the formulas (sums over i, j) in the numerical kernels.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod error;
pub mod integrate;
pub mod linalg;
pub mod models;
pub mod output;
pub mod study;
pub mod system;

pub use error::{Error, IntegrationError, Result};
pub use system::System;
