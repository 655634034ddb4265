//! The one error type of the crate.

/// Everything that can go wrong at the plant library's boundary.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A parameter is out of its valid range.
    #[error("invalid plant parameter `{name}`: {reason}")]
    InvalidParameter { name: String, reason: String },
    /// The initial end point cannot be reached by the arm.
    #[error("end point ({x_m}, {y_m}) m is out of reach (|P| must lie in [{min_m}, {max_m}] m)")]
    Unreachable {
        x_m: f64,
        y_m: f64,
        min_m: f64,
        max_m: f64,
    },
    /// An input vector has the wrong number of entries.
    #[error("`{what}` has {got} entries, expected {expected}")]
    WrongSize {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    /// The integrated state stopped being finite (should never happen with limited voltages).
    #[error("plant state became non-finite at t = {t_s} s")]
    NonFiniteState { t_s: f64 },
}
