//! Studies: simulations, sweeps and the paper's figures.

pub mod compare;
pub mod simulate;
