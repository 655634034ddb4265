//! The one error type of the ROS 2 glue.

use crate::{security, RosArgsError};

/// Errors of this crate (argument errors are wrapped from [`RosArgsError`]).
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// Bad ROS arguments.
    #[error(transparent)]
    Args(#[from] RosArgsError),
    /// A bad environment variable.
    #[error("environment variable {var}={value:?}: {reason}")]
    Env {
        /// The variable.
        var: String,
        /// Its value.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A parameter value that is refused.
    #[error("parameter '{name}' (value from {origin}): {reason}")]
    Parameter {
        /// The parameter.
        name: String,
        /// Where the value came from.
        origin: String,
        /// Why it is refused.
        reason: String,
    },
    /// A `-p` for a parameter the node does not have.
    #[error("'{name}' given with -p is not a parameter of node {node} (its parameters: {known})")]
    UndeclaredParameter {
        /// The name given.
        name: String,
        /// The node.
        node: String,
        /// The declared names.
        known: String,
    },
    /// An invalid node, topic or type name.
    #[error("invalid name: {0}")]
    Name(String),
    /// The security configuration cannot be used (exit 2: never run unsecured instead).
    #[error(transparent)]
    Security(#[from] security::SecurityError),
    /// Creating a DDS entity failed.
    #[error("DDS: {0}")]
    Dds(String),
    /// Creating the node failed.
    #[error("cannot create the node: {0}")]
    Node(String),
    /// Installing a signal handler failed.
    #[error("cannot install a signal handler: {0}")]
    Signal(#[source] std::io::Error),
    /// Starting a thread failed.
    #[error("cannot start a thread: {0}")]
    Thread(#[source] std::io::Error),
    /// Taking a sample failed.
    #[error("read: {0}")]
    Read(String),
    /// Publishing failed.
    #[error("write: {0}")]
    Write(String),
    /// A non-blocking reliable publish found the send window full; the sample was not sent.
    #[error("write would block: the reliable send window is full (sample dropped)")]
    WouldBlock,
    /// A serialized message that cannot be used.
    #[error("raw message: {0}")]
    RawEncoding(String),
}
