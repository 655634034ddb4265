//! The real system's parameters: one serde struct whose defaults are DESIGN.md's plant table.

use crate::arm_dynamics::LinkParams;
use crate::dc_motor::MotorParams;
use crate::disturbance::DisturbanceParams;
use crate::kinematics::ElbowBranch;
use crate::PlantError;
use serde::{Deserialize, Serialize};

/// Initial state: an end point (solved by inverse kinematics) or joint positions; velocity; zero current.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialParams {
    /// P(0), m. Used when `positions_rad` is None.
    pub end_point_m: Option<[f64; 2]>,
    /// q(0), rad. Takes precedence over `end_point_m`.
    pub positions_rad: Option<[f64; 2]>,
    /// q̇(0), rad/s.
    pub velocities_radps: [f64; 2],
    /// Inverse-kinematics branch for `end_point_m`.
    pub elbow: ElbowBranch,
}

impl Default for InitialParams {
    /// Simulation 1: P(0) = [1, 1] m, at rest.
    fn default() -> Self {
        Self {
            end_point_m: Some([1.0, 1.0]),
            positions_rad: None,
            velocities_radps: [0.0, 0.0],
            elbow: ElbowBranch::Q2Positive,
        }
    }
}

/// Integrator settings: the input's time grid, and the RK4 step on it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorParams {
    /// Substeps per σ: the terminal voltage is piecewise constant on this grid (a command may
    /// act from any substep: actuation delay, a real-time plant's commands on arrival).
    pub substeps: u32,
    /// Fixed-step RK4 steps per armature time constant L/R (the fastest of the two motors):
    /// each run of substeps with the same voltage is integrated in the fewest equal steps no
    /// longer than (L/R) / this.
    #[serde(default = "default_steps_per_time_constant")]
    pub steps_per_time_constant: f64,
}

/// The default RK4 steps per armature time constant: with the paper's motors (L/R = 0.625 ms)
/// and σ = 1 ms, 5 steps per period.
pub const DEFAULT_STEPS_PER_TIME_CONSTANT: f64 = 3.0;

/// More RK4 steps per σ than this is refused (a parameter error, not a run that never ends).
pub const MAX_RK4_STEPS_PER_SIGMA: f64 = 100_000.0;

fn default_steps_per_time_constant() -> f64 {
    DEFAULT_STEPS_PER_TIME_CONSTANT
}

impl Default for IntegratorParams {
    fn default() -> Self {
        Self {
            substeps: 10,
            steps_per_time_constant: DEFAULT_STEPS_PER_TIME_CONSTANT,
        }
    }
}

/// All parameters of the simulated arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantParams {
    pub link: LinkParams,
    pub gravity_mps2: f64,
    pub motor: MotorParams,
    /// The limiter of Assumption 3, V.
    pub voltage_limit_v: f64,
    pub disturbance: DisturbanceParams,
    pub initial: InitialParams,
    pub integrator: IntegratorParams,
    /// The sample period σ over which one command is held, s.
    pub sigma_s: f64,
}

impl Default for PlantParams {
    fn default() -> Self {
        Self {
            link: LinkParams::default(),
            gravity_mps2: 9.81,
            motor: MotorParams::default(),
            voltage_limit_v: 40.0,
            disturbance: DisturbanceParams::default(),
            initial: InitialParams::default(),
            integrator: IntegratorParams::default(),
            sigma_s: 0.001,
        }
    }
}

fn invalid(name: &str, reason: impl Into<String>) -> PlantError {
    PlantError::InvalidParameter {
        name: name.to_string(),
        reason: reason.into(),
    }
}

fn positive(name: &str, values: &[f64]) -> Result<(), PlantError> {
    for v in values {
        if !(v.is_finite() && *v > 0.0) {
            return Err(invalid(name, format!("{v} must be finite and > 0")));
        }
    }
    Ok(())
}

fn non_negative(name: &str, values: &[f64]) -> Result<(), PlantError> {
    for v in values {
        if !(v.is_finite() && *v >= 0.0) {
            return Err(invalid(name, format!("{v} must be finite and >= 0")));
        }
    }
    Ok(())
}

fn finite(name: &str, values: &[f64]) -> Result<(), PlantError> {
    for v in values {
        if !v.is_finite() {
            return Err(invalid(name, format!("{v} must be finite")));
        }
    }
    Ok(())
}

impl PlantParams {
    /// The longest RK4 step, s: the armature time constant L/R of the faster motor divided by
    /// `integrator.steps_per_time_constant`.
    pub fn integrator_max_step_s(&self) -> f64 {
        let [l1, l2] = self.motor.inductance_h;
        let [r1, r2] = self.motor.resistance_ohm;
        (l1 / r1).min(l2 / r2) / self.integrator.steps_per_time_constant
    }

    /// Checks every value; the first problem is returned with the parameter's ROS name.
    pub fn validate(&self) -> Result<(), PlantError> {
        positive("link.mass_kg", &self.link.mass_kg)?;
        positive("link.length_m", &self.link.length_m)?;
        non_negative("link.com_m", &self.link.com_m)?;
        non_negative("link.inertia_kgm2", &self.link.inertia_kgm2)?;
        non_negative("gravity_mps2", &[self.gravity_mps2])?;
        positive("motor.back_emf", &self.motor.back_emf)?;
        positive("motor.rotor_inertia", &self.motor.rotor_inertia)?;
        non_negative("motor.rotor_damping", &self.motor.rotor_damping)?;
        positive("motor.gear_ratio", &self.motor.gear_ratio)?;
        positive("motor.resistance_ohm", &self.motor.resistance_ohm)?;
        positive("motor.inductance_h", &self.motor.inductance_h)?;
        positive("motor.torque_constant", &self.motor.torque_constant)?;
        positive("voltage_limit_v", &[self.voltage_limit_v])?;
        non_negative("disturbance.amplitude_v", &[self.disturbance.amplitude_v])?;
        positive("disturbance.hold_s", &[self.disturbance.hold_s])?;
        positive("sigma_s", &[self.sigma_s])?;
        if self.integrator.substeps == 0 {
            return Err(invalid("integrator.substeps", "must be >= 1"));
        }
        let per_tau = self.integrator.steps_per_time_constant;
        if !(per_tau.is_finite() && (0.1..=1000.0).contains(&per_tau)) {
            return Err(invalid(
                "integrator.steps_per_time_constant",
                format!("{per_tau} must lie in [0.1, 1000]"),
            ));
        }
        let steps = self.sigma_s / self.integrator_max_step_s();
        if steps > MAX_RK4_STEPS_PER_SIGMA {
            return Err(invalid(
                "integrator.steps_per_time_constant",
                format!(
                    "the RK4 would take {steps:.0} steps per σ (more than {MAX_RK4_STEPS_PER_SIGMA}): \
                     the armature time constant L/R is too short for σ"
                ),
            ));
        }
        if let Some(p) = self.initial.positions_rad {
            finite("initial.positions_rad", &p)?;
        } else if let Some(p) = self.initial.end_point_m {
            finite("initial.end_point_m", &p)?;
        } else {
            return Err(invalid(
                "initial",
                "set initial.end_point_m or initial.positions_rad",
            ));
        }
        finite("initial.velocities_radps", &self.initial.velocities_radps)?;
        Ok(())
    }
}
