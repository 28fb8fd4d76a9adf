//! Butcher tableaux as data (stub; filled in by the integrator work).
