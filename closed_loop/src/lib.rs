//! A control law and the simulated arm in one process, no DDS: the house's closed loop, above
//! its two siblings `rodr_controller` (the laws) and `arm_plant_sim` (the arm).
//!
//! - [`offline`]: the paper's scenarios and the offline runner (sample k: the plant's state at
//!   t_k = k·σ to the law, whose V_k the plant holds over [t_k, t_k + σ)); the lockstep node pair
//!   does exactly this over DDS and gives the same bits.
//! - [`knowledge`]: what every law is told of the actuator's lag ([`LagModel`]), the same for
//!   each, and RODR's Q scale.
//! - [`tde_condition`]: the classical robustness condition of time-delay estimation for a
//!   scenario's nominal model and arm.
//! - [`run_summary`]: the run figures of DESIGN.md, shared by the offline runner, `rodr-bag
//!   report` and the studies.
//!
//! The binary `rodr-offline` runs a scenario from the command line.

pub mod error;
pub mod knowledge;
pub mod offline;
pub mod run_summary;
pub mod tde_condition;

pub use error::ClosedLoopError;
pub use knowledge::LagModel;
pub use offline::{run, scenario, Scenario, SCENARIOS};
pub use run_summary::{RunInfo, RunSummary, SummaryBuilder};
