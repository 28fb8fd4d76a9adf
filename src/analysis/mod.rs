//! The paper's measures, one module per quantity.
