//! The one error type of `rodr-view`.

use bags::BagError;
use rodr_ros::RosError;

/// Everything `rodr-view` can fail with.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// A bad argument (exit 2).
    #[error("{0}")]
    Usage(String),
    /// The bag cannot be read (exit 2).
    #[error(transparent)]
    Bag(#[from] BagError),
    /// The WebSocket server cannot start, e.g. its port is in use (exit 2).
    #[error("WebSocket server: {0}")]
    Server(String),
    /// The DDS side failed.
    #[error("DDS: {0}")]
    Ros(#[from] RosError),
}

impl ViewError {
    /// What the user must fix before anything can run (exit 2), as against a failure on the way.
    pub fn is_usage(&self) -> bool {
        match self {
            ViewError::Usage(_) | ViewError::Bag(_) | ViewError::Server(_) => true,
            ViewError::Ros(e) => matches!(
                e,
                RosError::Security(_) | RosError::Args(_) | RosError::Env { .. }
            ),
        }
    }
}
