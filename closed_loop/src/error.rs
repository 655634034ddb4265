//! The one error type of the closed-loop crate.

use rodr_controller::ControllerError;

/// Everything that can go wrong in a closed-loop run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClosedLoopError {
    /// The law refused its parameters or a sample.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// A scenario name that is not known.
    #[error("unknown scenario `{0}` (known: paper-sim1, paper-sim2, paper-sim3)")]
    UnknownScenario(String),
    /// The simulated plant refused its parameters or diverged.
    #[error("plant: {0}")]
    Plant(String),
}

/// A run parameter out of its range (named as its ROS parameter or command-line option).
pub(crate) fn invalid(name: &str, reason: impl Into<String>) -> ClosedLoopError {
    ClosedLoopError::Controller(ControllerError::InvalidParameter {
        name: name.to_string(),
        reason: reason.into(),
    })
}
