//! A hybrid test as the paper frames it (Section 3): a structure whose true
//! response is computable (the **reference** system), and the same structure
//! split into a computed piece and a physical piece joined by an interface
//! (the **hybrid** system). Every study — `compare`, sweeps, basin maps, the L2
//! errors of Eqs. (27) and (34) — is written once over [`SplitSystem`]; the
//! pendulum ([`Parameters`](super::Parameters)) and the Duffing oscillator
//! ([`DuffingParameters`](super::DuffingParameters)) are two implementations.

use super::registry::ParameterSet;
use super::Interface;
use crate::error::Result;
use crate::system::System;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// What a state's position coordinate is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Coordinate {
    /// An angle: wrapped to (−π, π] in sections and normalisers, compared by
    /// the smallest angular distance (paper, after Eq. 27).
    Angle,
    /// A length (or any unbounded coordinate): compared as it is.
    Length,
}

/// The (position, velocity) components of one piece in a state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Piece {
    /// Index of the position.
    pub position: usize,
    /// Index of the velocity.
    pub velocity: usize,
}

/// Which state components the comparisons read (Eqs. 27, 34 and the paper's
/// (θ, θ′) section projections), and how.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SplitLayout {
    /// The reference system's response.
    pub reference: Piece,
    /// The hybrid's computed piece (the paper's θc).
    pub computed: Piece,
    /// The hybrid's physical piece (the paper's θp).
    pub physical: Piece,
    /// Weights of the computed and physical piece in Eq. (27) (the pendulum's `Lc`, `Lp`).
    pub weights: [f64; 2],
    /// Whether the positions are angles or lengths.
    pub coordinate: Coordinate,
}

impl SplitLayout {
    /// The layout of a two-state reference `(x, x′)` and a hybrid state
    /// starting `(xc, xc′, xp, xp′, …)`, as both built-in models have.
    pub const fn leading_pairs(weights: [f64; 2], coordinate: Coordinate) -> Self {
        SplitLayout {
            reference: Piece {
                position: 0,
                velocity: 1,
            },
            computed: Piece {
                position: 0,
                velocity: 1,
            },
            physical: Piece {
                position: 2,
                velocity: 3,
            },
            weights,
            coordinate,
        }
    }
}

/// A hybrid system whose state can start "rigid": both pieces at the same
/// position and velocity, the interface's higher derivatives at rest.
pub trait RigidStart: System {
    /// The default state with both pieces at `(position, velocity)`; with an
    /// actuator delay, the state a rig at rest at `position` before `τ = 0`
    /// leaves, the computed piece starting with `velocity`
    /// ([`Interface::delayed_rest_start`](super::Interface::delayed_rest_start)):
    /// the physical piece still executes the command of `τ = −τd`.
    fn rigid_start(&self, position: f64, velocity: f64) -> Vec<f64>;
}

/// A structure, its reference system and its hybrid split (paper Section 3).
///
/// Parameters are accessed by their registry names ([`ParameterSet`]); the
/// implementing type is the model's parameter struct.
pub trait SplitSystem:
    ParameterSet + Serialize + DeserializeOwned + std::fmt::Debug + PartialEq + Send + Sync + 'static
{
    /// The reference (true, unsplit) system.
    type Reference: System + Send + Sync;
    /// The hybrid system: computed piece + interface + physical piece.
    type Hybrid: RigidStart + Send + Sync;

    /// The model's name on the command line and in study files (`pendulum`).
    const MODEL: &'static str;

    /// Check every parameter's range and that the interface loop is stable.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::Error::InvalidParameter),
    /// [`Error::UnstableInterface`](crate::Error::UnstableInterface).
    fn validate(&self) -> Result<()>;

    /// Build the reference system.
    ///
    /// # Errors
    /// Out-of-range parameters.
    fn reference(&self) -> Result<Self::Reference>;

    /// Build the hybrid system.
    ///
    /// # Errors
    /// Out-of-range parameters, an unstable or unrealisable interface.
    fn hybrid(&self) -> Result<Self::Hybrid>;

    /// The interface loop `θp = T(s) θc`.
    ///
    /// # Errors
    /// As [`Interface::new`].
    fn interface(&self) -> Result<Interface>;

    /// The linearised physical piece's feedback on the computed piece, `P(s)`:
    /// linearised at rest, the hybrid's characteristic equation is
    /// `1 + T(s) P(s) = 0`, the loop whose margins and critical delay
    /// `hybridsim interface` reports. `None` where the linearisation
    /// decouples the pieces (then the servo loop is reported).
    fn physical_loop(&self) -> Option<super::TransferFunction> {
        None
    }

    /// The part of [`SplitSystem::physical_loop`] that holds for every state
    /// (the pendulum's: inertia and damping, gravity dropped), `P∞(s)`: an
    /// unstable `1 + T(s) P∞(s)` diverges from almost every start and is
    /// refused before integration ([`Interface::refuse_unstable_loop`]).
    /// `None` where the pieces' coupling is state-dependent only.
    fn inertial_loop(&self) -> Option<super::TransferFunction> {
        None
    }

    /// The forcing frequency `Ω` (sections are stroboscopic at `2π/Ω`).
    fn forcing_frequency(&self) -> f64;

    /// Which components the comparisons read.
    fn layout(&self) -> SplitLayout;

    /// The reference's state at `(position, velocity)`.
    fn reference_start(&self, position: f64, velocity: f64) -> Vec<f64> {
        vec![position, velocity]
    }

    /// Whether the reference system depends on parameter `name` (from the registry).
    fn affects_reference(name: &str) -> bool {
        Self::spec(name).is_some_and(|s| s.affects_reference)
    }
}

/// A model's entry in the list of models: its name, what it is and its registry.
#[derive(Debug, Clone, Copy)]
pub struct ModelInfo {
    /// Name (`pendulum`, `duffing`).
    pub name: &'static str,
    /// One line on what it is.
    pub about: &'static str,
    /// Its parameters.
    pub parameters: &'static [super::registry::ParameterSpec],
    /// Its choice parameters (the interface's named parts).
    pub choices: &'static [super::registry::ChoiceSpec],
}

/// Every model this crate implements; the first is the default.
pub const MODELS: [ModelInfo; 2] = [
    ModelInfo {
        name: <super::Parameters as SplitSystem>::MODEL,
        about: "the paper's pendulum: rod split at Lc, spring-mass-damper actuator under PI(D) control",
        parameters: super::Parameters::PARAMETERS,
        choices: super::Parameters::CHOICES,
    },
    ModelInfo {
        name: <super::DuffingParameters as SplitSystem>::MODEL,
        about: "Duffing oscillator: linear mass, damper and spring computed, cubic spring the physical specimen",
        parameters: super::DuffingParameters::PARAMETERS,
        choices: super::DuffingParameters::CHOICES,
    },
];

/// The model called `name`.
///
/// # Errors
/// [`Error::InvalidParameter`](crate::Error::InvalidParameter) naming the valid models
/// and the nearest one.
pub fn model_info(name: &str) -> Result<&'static ModelInfo> {
    MODELS.iter().find(|m| m.name == name).ok_or_else(|| {
        let names: Vec<&str> = MODELS.iter().map(|m| m.name).collect();
        crate::Error::invalid(
            "model",
            name,
            format!(
                "one of {} (did you mean `{}`?)",
                names.join(", "),
                super::registry::nearest_name(name, &names)
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{DuffingParameters, Parameters};

    /// The velocities the drivers bound are the layout's, and no position.
    fn velocities_are_the_layouts<M: SplitSystem>(m: &M) {
        let layout = m.layout();
        assert_eq!(
            m.reference().unwrap().velocity_indices(),
            vec![layout.reference.velocity]
        );
        assert_eq!(
            m.hybrid().unwrap().velocity_indices(),
            vec![layout.computed.velocity, layout.physical.velocity]
        );
    }

    #[test]
    fn each_model_bounds_the_velocities_of_its_layout() {
        velocities_are_the_layouts(&Parameters::default());
        velocities_are_the_layouts(&DuffingParameters::default());
    }
}
