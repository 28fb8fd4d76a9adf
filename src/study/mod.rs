//! Studies: sweeps and the paper's figures.
