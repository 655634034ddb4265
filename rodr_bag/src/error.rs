//! The one error type of `rodr-bag`: the bag library's, the DDS side's, and what only recording
//! and playing can meet.

use bags::BagError;
use rodr_ros::RosError;

/// Everything `rodr-bag` can fail with.
#[derive(Debug, thiserror::Error)]
pub enum RodrBagError {
    /// Reading, writing or analysing a bag ([`bags`]).
    #[error(transparent)]
    Bag(#[from] BagError),
    /// The DDS side (context, node, endpoints, parameter services) failed.
    #[error("DDS: {0}")]
    Ros(#[from] RosError),
    /// `play --wait-for-readers`: the readers did not come.
    #[error("{0}")]
    NoReaders(String),
    /// A recording that holds no message at all.
    #[error("nothing was recorded: {0}")]
    NothingRecorded(String),
}

impl RodrBagError {
    /// A bad command-line value ([`BagError::Usage`]).
    pub fn usage(msg: String) -> RodrBagError {
        RodrBagError::Bag(BagError::Usage(msg))
    }
}

/// Result with [`RodrBagError`].
pub type Result<T, E = RodrBagError> = std::result::Result<T, E>;
