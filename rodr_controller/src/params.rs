//! The controller's parameters (DESIGN.md, node `rodr_controller`) as one struct with one validation.

use crate::error::{invalid, ControllerError};
use crate::nominal_model::NominalMotorParams;
use crate::trajectory::TrajectorySpec;
use serde::{Deserialize, Serialize};

/// Largest sampling period accepted, s.
pub const MAX_SIGMA_S: f64 = 1.0;
/// Largest timeout accepted, s.
pub const MAX_TIMEOUT_S: f64 = 3600.0;
/// The longest 0 V hold at stop, s (a launch system kills a node that takes much longer).
pub const MAX_STOP_ZERO_HOLD_S: f64 = 5.0;

/// The LQ weights of eq. (30): Q = diag(q_diag), R = diag(r_diag).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LqWeights {
    pub q_diag: [f64; 4],
    pub r_diag: [f64; 2],
}

impl Default for LqWeights {
    /// Section 6: Q = 1e8·I, R = I.
    fn default() -> Self {
        Self {
            q_diag: [1e8; 4],
            r_diag: [1.0; 2],
        }
    }
}

/// Which U_{k-1} the time-delay estimate (eq. 24) feeds back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UncertaintyFeedback {
    /// U_{k-1} = V_d,k-1 − V_{k-1} with V_{k-1} the voltage actually sent, after the clip. This is
    /// the physical choice: E_k responded to that voltage, so eq. (24) then measures Bψ_{k-1}
    /// correctly, and saturation cannot wind the estimate up.
    #[default]
    Applied,
    /// U_{k-1} as computed by eq. (34) before the clip (the paper's algebra, ignoring the limiter).
    Unclipped,
}

/// The model the LQ gain (eq. 31-32) is designed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LqDesign {
    /// The paper's: eq. (18)'s A, B (the command acts at once).
    #[default]
    Paper,
    /// E_k augmented with the previous command's LQ part W_{k-1}: with δ = actuation_delay_s/σ,
    /// E_{k+1} = A E_k + (1−δ) B W_k + δ B W_{k-1}, so the gain knows that part of its command
    /// acts only in the next period (δ = 1: one whole sample late, a `next_tick` driver).
    DelayAugmented,
}

/// All controller parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// σ, s.
    pub sigma_s: f64,
    pub lq: LqWeights,
    /// The controller clips its command to ±this, V.
    pub voltage_limit_v: f64,
    /// Joint names, in the order of the command's entries.
    pub joint_names: Vec<String>,
    /// The nominal model of eq. (9).
    pub nominal: NominalMotorParams,
    pub trajectory: TrajectorySpec,
    /// Blend time for a trajectory change at run time, s.
    pub blend_s: f64,
    /// Real-time mode: a joint state older than this commands 0 V, s.
    pub state_timeout_s: f64,
    /// At stop, both modes keep publishing 0 V every σ for this long before the writer is
    /// dropped, so the reliable protocol can repair a lost 0 V (s; 0 = one 0 V only).
    pub stop_zero_hold_s: f64,
    pub uncertainty_feedback: UncertaintyFeedback,
    /// Known delay d from the sample to the moment its command acts, s (0 ≤ d ≤ σ). The time-delay
    /// estimate then books the last period's input as V_{k-2} over d and V_{k-1} over σ − d
    /// instead of V_{k-1} over the whole period (the paper's d = 0). For real-time loops.
    pub actuation_delay_s: f64,
    /// The model the LQ gain is designed on.
    pub lq_design: LqDesign,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            sigma_s: 0.001,
            lq: LqWeights::default(),
            voltage_limit_v: 40.0,
            joint_names: vec!["joint1".into(), "joint2".into()],
            nominal: NominalMotorParams::default(),
            trajectory: TrajectorySpec::default(),
            blend_s: 2.0,
            state_timeout_s: 0.05,
            stop_zero_hold_s: 0.3,
            uncertainty_feedback: UncertaintyFeedback::Applied,
            actuation_delay_s: 0.0,
            lq_design: LqDesign::Paper,
        }
    }
}

impl ControllerParams {
    /// Checks every value; the error names the ROS parameter.
    pub fn validate(&self) -> Result<(), ControllerError> {
        if !(self.sigma_s.is_finite() && self.sigma_s > 0.0 && self.sigma_s <= MAX_SIGMA_S) {
            return Err(invalid(
                "sigma_s",
                format!("{} must be in (0, {MAX_SIGMA_S}] s", self.sigma_s),
            ));
        }
        if let Some(v) = self
            .lq
            .q_diag
            .iter()
            .find(|v| !(v.is_finite() && **v > 0.0))
        {
            return Err(invalid(
                "lq.q_diag",
                format!("{v}: Q must be positive definite (every entry finite and > 0)"),
            ));
        }
        if let Some(v) = self
            .lq
            .r_diag
            .iter()
            .find(|v| !(v.is_finite() && **v > 0.0))
        {
            return Err(invalid(
                "lq.r_diag",
                format!("{v}: R must be positive definite (every entry finite and > 0)"),
            ));
        }
        if !(self.voltage_limit_v.is_finite() && self.voltage_limit_v > 0.0) {
            return Err(invalid(
                "voltage_limit_v",
                format!("{} must be finite and > 0", self.voltage_limit_v),
            ));
        }
        if self.joint_names.len() != 2 {
            return Err(invalid(
                "joint_names",
                format!(
                    "{} names given, the arm has 2 joints",
                    self.joint_names.len()
                ),
            ));
        }
        if self.joint_names.iter().any(|n| n.is_empty())
            || self.joint_names[0] == self.joint_names[1]
        {
            return Err(invalid(
                "joint_names",
                "names must be non-empty and distinct",
            ));
        }
        self.nominal.validate()?;
        self.trajectory.build()?;
        if !(self.blend_s.is_finite() && self.blend_s >= 0.0) {
            return Err(invalid(
                "trajectory.blend_s",
                format!("{} must be finite and >= 0", self.blend_s),
            ));
        }
        if !(self.state_timeout_s.is_finite()
            && self.state_timeout_s > 0.0
            && self.state_timeout_s <= MAX_TIMEOUT_S)
        {
            return Err(invalid(
                "state_timeout_s",
                format!("{} must be in (0, {MAX_TIMEOUT_S}] s", self.state_timeout_s),
            ));
        }
        if !(self.stop_zero_hold_s.is_finite()
            && self.stop_zero_hold_s >= 0.0
            && self.stop_zero_hold_s <= MAX_STOP_ZERO_HOLD_S)
        {
            return Err(invalid(
                "stop_zero_hold_s",
                format!(
                    "{} must be in [0, {MAX_STOP_ZERO_HOLD_S}] s",
                    self.stop_zero_hold_s
                ),
            ));
        }
        if !(self.actuation_delay_s.is_finite()
            && self.actuation_delay_s >= 0.0
            && self.actuation_delay_s <= self.sigma_s)
        {
            return Err(invalid(
                "actuation_delay_s",
                format!(
                    "{} must lie in [0, sigma_s = {}]",
                    self.actuation_delay_s, self.sigma_s
                ),
            ));
        }
        Ok(())
    }
}
