//! The controller's parameters (DESIGN.md, node `rodr_controller`) as one struct with one validation.

use crate::error::{invalid, ControllerError};
use crate::nominal_model::NominalMotorParams;
use crate::trajectory::{JointLimits, TrajectorySpec};
use serde::{Deserialize, Serialize};

/// Largest sampling period accepted, s.
pub const MAX_SIGMA_S: f64 = 1.0;
/// Largest timeout accepted, s.
pub const MAX_TIMEOUT_S: f64 = 3600.0;
/// The longest 0 V hold at stop, s (a launch system kills a node that takes much longer).
pub const MAX_STOP_ZERO_HOLD_S: f64 = 5.0;

/// Default of `rtomndr.lag_s`, s (see [`ControllerParams::rtomndr_lag_s`]).
pub const DEFAULT_RTOMNDR_LAG_S: f64 = 0.0;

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

/// Which control law runs (parameter `controller`, fixed after start).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The paper's RODR law, eq. (34) ([`crate::rodr`]).
    #[default]
    Rodr,
    /// The RTOMNDR comparison law of section 6, reconstructed ([`crate::rtomndr`]).
    Rtomndr,
    /// A model-free PD baseline per joint ([`crate::pd`]).
    Pd,
}

impl ControllerKind {
    /// Every kind, in the order the documentation lists them.
    pub const ALL: [ControllerKind; 3] = [
        ControllerKind::Rodr,
        ControllerKind::Rtomndr,
        ControllerKind::Pd,
    ];

    /// The parameter value: `rodr`, `rtomndr` or `pd`.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Rodr => "rodr",
            ControllerKind::Rtomndr => "rtomndr",
            ControllerKind::Pd => "pd",
        }
    }

    /// The kind named `name`; the error lists the known ones.
    pub fn parse(name: &str) -> Result<ControllerKind, ControllerError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| invalid("controller", format!("`{name}`: not rodr, rtomndr or pd")))
    }
}

/// The PD baseline's gains: V = kp·e + kd·ė per joint (e = q_d − q).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdGains {
    /// V/rad.
    pub kp_v_per_rad: [f64; 2],
    /// V·s/rad.
    pub kd_v_s_per_rad: [f64; 2],
}

impl Default for PdGains {
    /// The naive baseline: V = 500·e + 10·ė.
    fn default() -> Self {
        Self {
            kp_v_per_rad: [500.0; 2],
            kd_v_s_per_rad: [10.0; 2],
        }
    }
}

/// The link data RTOMNDR's nominal model uses for D̂(q) (eq. 56).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NominalLinks {
    /// m̂_i, kg.
    pub mass_kg: [f64; 2],
    /// l̂_i, m.
    pub length_m: [f64; 2],
    /// l̂_ci, m.
    pub com_m: [f64; 2],
    /// Î_i about the centre of mass, kg·m².
    pub inertia_kgm2: [f64; 2],
}

impl Default for NominalLinks {
    /// 0.95 × Table 1 (the same 95 % the paper takes for the nominal motors).
    fn default() -> Self {
        let s = 0.95;
        Self {
            mass_kg: [s * 15.0, s * 6.0],
            length_m: [s * 1.0, s * 1.0],
            com_m: [s * 0.5, s * 0.5],
            inertia_kgm2: [s * 5.0, s * 2.0],
        }
    }
}

impl NominalLinks {
    fn validate(&self) -> Result<(), ControllerError> {
        for (name, v) in [
            ("rtomndr.link_mass_kg", self.mass_kg),
            ("rtomndr.link_length_m", self.length_m),
            ("rtomndr.link_com_m", self.com_m),
            ("rtomndr.link_inertia_kgm2", self.inertia_kgm2),
        ] {
            if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                return Err(invalid(name, format!("{x} must be finite and > 0")));
            }
        }
        Ok(())
    }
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
    /// The range every trajectory must stay in.
    pub joint_limits: JointLimits,
    /// The control law.
    pub controller: ControllerKind,
    /// `controller: pd` gains.
    pub pd: PdGains,
    /// `controller: rtomndr` link data for D̂(q).
    pub rtomndr_links: NominalLinks,
    /// `controller: rtomndr`: the lag (0 ≤ lag ≤ σ) after which a command acts, which the
    /// deadbeat gain then knows, s. The default 0 is the reconstruction of the paper's law, which
    /// has no lag model and chatters at the limit against the armature's unmodelled
    /// L/R = 0.625 ms; [`crate::armature_lag`] gives the rule for a lag-aware value (0.415 ms for
    /// Table 2's motors at σ = 1 ms) and tells RODR the same through [`Self::know_lag`].
    pub rtomndr_lag_s: f64,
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
            joint_limits: JointLimits::default(),
            controller: ControllerKind::Rodr,
            pd: PdGains::default(),
            rtomndr_links: NominalLinks::default(),
            rtomndr_lag_s: DEFAULT_RTOMNDR_LAG_S,
        }
    }
}

impl ControllerParams {
    /// A warning when the nominal model's V_d (eq. 14) for `built` (this trajectory, built)
    /// exceeds `voltage_limit_v` somewhere on its period: no law can follow it without
    /// saturating. `None` when it stays inside (or the model cannot be built).
    pub fn nominal_voltage_warning(&self, built: &crate::trajectory::Trajectory) -> Option<String> {
        let model = crate::nominal_model::NominalModel::new(&self.nominal, self.sigma_s).ok()?;
        let peak = model.peak_desired_voltage_v(built, self.trajectory.period_s());
        let over: Vec<String> = (0..2)
            .filter(|&j| peak[j] > self.voltage_limit_v)
            .map(|j| format!("joint {} needs up to {:.1} V", j + 1, peak[j]))
            .collect();
        (!over.is_empty()).then(|| {
            format!(
                "the nominal model's V_d for this trajectory exceeds voltage_limit_v = {} V: {} \
                 (the arm will saturate; slow the trajectory down)",
                self.voltage_limit_v,
                over.join(", ")
            )
        })
    }

    fn check_joint_limits(&self) -> Result<(), ControllerError> {
        let l = &self.joint_limits;
        for i in 0..2 {
            if !(l.lower_rad[i].is_finite() && l.upper_rad[i].is_finite())
                || l.lower_rad[i] >= l.upper_rad[i]
            {
                return Err(invalid(
                    "joint_limits.lower_rad",
                    format!(
                        "joint {}: [{}, {}] must be finite with lower < upper (joint_limits.upper_rad)",
                        i + 1,
                        l.lower_rad[i],
                        l.upper_rad[i]
                    ),
                ));
            }
        }
        Ok(())
    }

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
        self.check_joint_limits()?;
        let built = self.trajectory.build()?;
        crate::trajectory::check_followable(
            &self.trajectory,
            &built,
            self.sigma_s,
            &self.joint_limits,
        )?;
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
                    "{} must lie in [0, sigma_s = {}] (with controller rtomndr; >= 0 otherwise)",
                    self.actuation_delay_s, self.sigma_s
                ),
            ));
        }
        for (name, gains) in [
            ("pd.kp", self.pd.kp_v_per_rad),
            ("pd.kd", self.pd.kd_v_s_per_rad),
        ] {
            if let Some(x) = gains.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                return Err(invalid(name, format!("{x} must be finite and >= 0")));
            }
        }
        // The lag is RTOMNDR's alone: another law runs at any σ whatever it says.
        let lag_ok = self.rtomndr_lag_s.is_finite()
            && self.rtomndr_lag_s >= 0.0
            && (self.controller != ControllerKind::Rtomndr || self.rtomndr_lag_s <= self.sigma_s);
        if !lag_ok {
            return Err(invalid(
                "rtomndr.lag_s",
                format!(
                    "{} must lie in [0, sigma_s = {}] (with controller rtomndr; >= 0 otherwise)",
                    self.rtomndr_lag_s, self.sigma_s
                ),
            ));
        }
        self.rtomndr_links.validate()
    }
}
