//! Studies: simulations, sweeps and the paper's figures.

pub mod simulate;
