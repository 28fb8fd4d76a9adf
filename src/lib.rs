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
