//! Robust Optimal Discrete Repetitive (RODR) control of electrically driven robot arms, after the
//! paper's sections 2-4, as a pure library: no I/O, no clock, no middleware. Every call takes the
//! sample (its time and joint state) and returns the command.
//!
//! - [`nominal_model`]: the discrete LTI model of the motors only, eq. (9)-(18), and V_d of eq. (14).
//! - [`riccati_gain`]: the time-varying LQ gain, eq. (31)-(32), from p_{-1} = 0.
//! - [`rodr`]: the time-delay estimate of the lumped uncertainty, eq. (24)-(26), and the law, eq. (34).
//! - [`trajectory`]: desired trajectories (harmonic, periodic spline) and run-time blends.
//! - [`command`]: the [`Sample`] a law takes and the [`Command`] it gives, and the clip.
//! - [`law`]: the seam every law sits behind ([`ControlLaw`]); [`builder`]: the law the
//!   parameters name.
//! - [`armature_lag`]: the rule that turns a known delay and the armature's L/R into the one lag
//!   a law may be told, and [`ControllerParams::know_lag`], which tells every law the same.
//! - [`lockstep_rules`]: which joint states a lockstep controller answers, and how.
//! - [`ros_params`] (feature `params`): the node's ROS parameters and their mapping onto
//!   [`ControllerParams`], the one home the node and `rodr-bag` both read.
//!
//! With `--no-default-features` the library depends on nalgebra, serde and thiserror only: no
//! ROS 2, no DDS, no simulator (CI checks the dependency tree). The closed loop with the
//! simulated arm is the crate above both, `closed_loop`.

pub mod armature_lag;
pub mod builder;
pub mod command;
pub mod error;
pub mod law;
pub mod lockstep_rules;
pub mod nominal_model;
pub mod params;
pub mod pd;
pub mod riccati_gain;
pub mod rodr;
#[cfg(feature = "params")]
pub mod ros_params;
pub mod rtomndr;
pub mod sample_stream;
pub mod sampling;
pub mod trajectory;

pub use builder::build;
pub use command::{Command, Sample};
pub use error::ControllerError;
pub use law::{ControlLaw, Controller};
pub use params::{
    ControllerKind, ControllerParams, LqDesign, LqWeights, NominalLinks, PdGains,
    UncertaintyFeedback,
};
pub use rodr::RodrController;
pub use trajectory::{DesiredState, JointLimits, TrajectorySpec};
