//! The one error type of the controller crate.

/// Everything that can go wrong at the controller library's boundary.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// A parameter is out of its valid range; `name` is the ROS parameter name.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter { name: String, reason: String },
    /// An input vector has the wrong number of entries.
    #[error("`{what}` has {got} entries, expected {expected}")]
    WrongSize {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    /// A joint state or the sample time is NaN or infinite.
    #[error("non-finite {what} in the sample at t = {t_s} s")]
    NonFiniteSample { what: &'static str, t_s: f64 },
    /// The sample time went backwards.
    #[error("sample time {t_s} s is before the previous sample's {previous_s} s")]
    TimeWentBackwards { t_s: f64, previous_s: f64 },
}

pub(crate) fn invalid(name: &str, reason: impl Into<String>) -> ControllerError {
    ControllerError::InvalidParameter {
        name: name.to_string(),
        reason: reason.into(),
    }
}
