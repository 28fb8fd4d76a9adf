//! The models: reference and hybrid pendulum, their interface, and test systems.

pub mod forcing;
pub mod hybrid;
pub mod interface;
pub mod lorenz;
pub mod parameters;
pub mod reference;

pub use forcing::Forcing;
pub use hybrid::HybridPendulum;
pub use interface::{
    Actuator, Controller, Interface, InterfaceError, Polynomial, TransferFunction,
};
pub use lorenz::Lorenz;
pub use parameters::Parameters;
pub use reference::ReferencePendulum;
