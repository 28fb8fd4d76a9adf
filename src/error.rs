//! Typed errors of the library. The binary adds context with `anyhow`.

use thiserror::Error;

/// Failure of a time integration, with the time and state where it happened.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum IntegrationError {
    /// The step-size controller asked for a step below the floor `h_min`.
    #[error("step size underflow at tau = {tau}: h = {h:e} below {h_min:e} (state {state:?})")]
    StepSizeTooSmall {
        /// Time of the failure.
        tau: f64,
        /// Step size that was requested.
        h: f64,
        /// Smallest step size allowed.
        h_min: f64,
        /// State at `tau`.
        state: Vec<f64>,
    },
    /// More accepted + rejected steps than `max_steps`.
    #[error("too many steps ({max_steps}) before reaching tau = {target} (stopped at tau = {tau}, state {state:?})")]
    TooManySteps {
        /// Time reached.
        tau: f64,
        /// Time that was to be reached.
        target: f64,
        /// The step budget.
        max_steps: u64,
        /// State at `tau`.
        state: Vec<f64>,
    },
    /// An explicit method's stability bound alone needs more steps than the
    /// budget: refused before stepping, instead of running for hours.
    #[error("an explicit method needs at least {steps_needed:.2e} steps from tau = {tau} to tau = {target}, more than the budget of {max_steps}: its stable step is at most {step_bound:.2e} for this system's Jacobian trace; use the stiff solver")]
    BeyondStabilityBudget {
        /// Time of the start.
        tau: f64,
        /// Time that was to be reached.
        target: f64,
        /// Lower bound on the steps, `|target − tau| / step_bound`.
        steps_needed: f64,
        /// The step budget.
        max_steps: u64,
        /// Upper bound on a stable step ([`crate::integrate::Stepper::stable_step_bound`]).
        step_bound: f64,
    },
    /// The pace so far projects far more steps than the budget (stopped early).
    #[error("stopped at tau = {tau} after {taken} steps: at this pace reaching tau = {target} takes about {projected:.1e} steps, over ten times the budget of {max_steps}; shorten the run or use gentler parameters")]
    PaceBeyondBudget {
        /// Time reached.
        tau: f64,
        /// Time that was to be reached.
        target: f64,
        /// Steps taken so far.
        taken: u64,
        /// Linear extrapolation of the steps to `target`.
        projected: f64,
        /// The step budget.
        max_steps: u64,
    },
    /// The state (or a stage) became NaN or infinite.
    #[error("non-finite state at tau = {tau} (state {state:?})")]
    NonFiniteState {
        /// Time of the failure.
        tau: f64,
        /// Last finite state.
        state: Vec<f64>,
    },
    /// The iteration matrix `I − hγJ` was singular, or a Newton iteration diverged.
    #[error("linear solve failed at tau = {tau} with h = {h:e} (state {state:?})")]
    LinearSolveFailed {
        /// Time of the failure.
        tau: f64,
        /// Step size tried.
        h: f64,
        /// State at `tau`.
        state: Vec<f64>,
    },
    /// Invalid integrator settings (tolerances, initial state size, ...).
    #[error("invalid integrator setting {name} = {value}: {expected}")]
    InvalidSetting {
        /// Name of the setting.
        name: &'static str,
        /// Offending value, formatted.
        value: String,
        /// What is allowed.
        expected: &'static str,
    },
}

/// Any error of the library.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A model or analysis parameter is out of its valid range.
    #[error("invalid {name} = {value}: expected {expected}")]
    InvalidParameter {
        /// Parameter name as the user spells it (e.g. `l_c`).
        name: String,
        /// Offending value, formatted.
        value: String,
        /// The valid range, in words.
        expected: String,
    },
    /// The closed interface loop is unstable (`Dp(s)` not Hurwitz).
    #[error("unstable interface: Dp(s) = {polynomial} has a root with Re >= 0 ({root}); choose gains that make it Hurwitz")]
    UnstableInterface {
        /// The characteristic polynomial, formatted.
        polynomial: String,
        /// The offending root, formatted.
        root: String,
    },
    /// An integration failed.
    #[error(transparent)]
    Integration(#[from] IntegrationError),
    /// An analysis could not be carried out on the data given.
    #[error("{analysis}: {reason}")]
    Analysis {
        /// Which analysis.
        analysis: &'static str,
        /// Why.
        reason: String,
    },
    /// A config file could not be read as parameters (malformed TOML,
    /// unknown key, non-numeric value).
    #[error("{reason}")]
    Config {
        /// What is wrong, with the nearest valid key for an unknown one.
        reason: String,
    },
    /// The run was asked to stop (e.g. Ctrl-C) before it finished; completed
    /// points are in the journal, if one was given.
    #[error("interrupted")]
    Interrupted,
    /// A figure, table or report could not be rendered or written.
    #[error("cannot write {}: {reason}", path.display())]
    Output {
        /// The file that was to be written.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(
        name: impl Into<String>,
        value: impl ToString,
        expected: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            name: name.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

/// Result alias of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;
