//! The electrically driven two-link elbow arm of the RODR paper (sections 2 and 6) as a pure library:
//! no I/O, no clock. Time advances only when [`ArmPlant::advance`] is called with the held voltage.
//!
//! - [`arm_dynamics`]: D(q), C(q, q̇), g(q) of eq. (56) with Table 1.
//! - [`dc_motor`]: permanent-magnet DC motors with inductance, eq. (1)-(4), Table 2.
//! - [`voltage_limiter`]: the limiter of Assumption 3, a wrapper that any command passes through.
//! - [`disturbance`]: the external disturbance ξ of eq. (6), seedable and platform independent.
//! - [`kinematics`]: forward (eq. 58) and inverse kinematics of the end point.
//! - [`plant`]: the full state [q, q̇, I_a], integrated by fixed-step RK4 with a zero-order hold.
//! - [`ros_params`] (feature `params`): the node's ROS parameters and their mapping onto
//!   [`PlantParams`], the one home the node and `rodr-bag` both read.
//!
//! With `--no-default-features` the library has no ROS 2 or DDS dependency.

pub mod actuation;
pub mod arm_dynamics;
pub mod dc_motor;
pub mod disturbance;
pub mod error;
pub mod kinematics;
pub mod params;
pub mod plant;
#[cfg(feature = "params")]
pub mod ros_params;
pub mod voltage_limiter;

pub use error::PlantError;
pub use params::PlantParams;
pub use plant::{ArmPlant, PlantState};
pub use voltage_limiter::VoltageLimiter;
