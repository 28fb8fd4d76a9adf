//! The models: reference and hybrid pendulum, their interface, and test systems.
