//! Permanent-magnet DC motors with gears, eq. (1)-(4) and Table 2 (one per joint, diagonal matrices).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Motor and gear parameters. Table 2 gives K_b, J_m, B_m and 1/r; R, L and K_m are the values
/// DESIGN.md fixes (PUMA 560 joints 2 and 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorParams {
    /// K_b, back-emf constant, V·s/rad.
    pub back_emf: [f64; 2],
    /// J_m, rotor inertia, kg·m².
    pub rotor_inertia: [f64; 2],
    /// B_m, rotor damping, N·m·s/rad.
    pub rotor_damping: [f64; 2],
    /// r with q = r·θ_m (eq. 3).
    pub gear_ratio: [f64; 2],
    /// R, armature resistance, Ω.
    pub resistance_ohm: [f64; 2],
    /// L, armature inductance, H.
    pub inductance_h: [f64; 2],
    /// K_m, torque constant, N·m/A.
    pub torque_constant: [f64; 2],
}

impl Default for MotorParams {
    fn default() -> Self {
        Self {
            back_emf: [0.26, 0.26],
            rotor_inertia: [0.0002, 0.0002],
            rotor_damping: [0.000817, 0.00138],
            gear_ratio: [1.0 / 107.82, 1.0 / 53.7063],
            resistance_ohm: [1.6, 1.6],
            inductance_h: [0.001, 0.001],
            torque_constant: [0.26, 0.26],
        }
    }
}

impl MotorParams {
    /// Armature current derivative from eq. (1): L İ_a = v − R I_a − K_b θ̇_m, with θ̇_m = q̇ / r
    /// (eq. 3); the plant's hot path keeps the constants in a [`MotorTerms`].
    pub fn current_rate(
        &self,
        terminal_voltage_v: &Vector2<f64>,
        current_a: &Vector2<f64>,
        qdot: &Vector2<f64>,
    ) -> Vector2<f64> {
        MotorTerms::new(self).current_rate(terminal_voltage_v, current_a, qdot)
    }

    /// Motor torque τ_m = K_m I_a (eq. 2).
    pub fn torque(&self, current_a: &Vector2<f64>) -> Vector2<f64> {
        Vector2::from_fn(|i, _| self.torque_constant[i] * current_a[i])
    }

    /// Motor torque seen at the joint, K_m·I_a / r, N·m (the `effort` of /joint_states).
    pub fn joint_torque(&self, current_a: &Vector2<f64>) -> Vector2<f64> {
        Vector2::from_fn(|i, _| self.torque_constant[i] * current_a[i] / self.gear_ratio[i])
    }

    /// Rotor inertia reflected to the joint, J_m / r², kg·m².
    pub fn reflected_inertia(&self) -> Vector2<f64> {
        Vector2::from_fn(|i, _| self.rotor_inertia[i] / (self.gear_ratio[i] * self.gear_ratio[i]))
    }

    /// Rotor damping reflected to the joint, B_m / r², N·m·s/rad.
    pub fn reflected_damping(&self) -> Vector2<f64> {
        Vector2::from_fn(|i, _| self.rotor_damping[i] / (self.gear_ratio[i] * self.gear_ratio[i]))
    }
}

/// The motor constants as the integrator uses them, computed once (products, not divisions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorTerms {
    /// 1/L, 1/H.
    inv_inductance: Vector2<f64>,
    /// R, Ω.
    resistance_ohm: Vector2<f64>,
    /// K_b/r: back emf per joint speed (θ̇_m = q̇/r, eq. 3), V·s/rad.
    back_emf_joint: Vector2<f64>,
    /// K_m/r: motor torque at the joint per ampere, N·m/A.
    pub torque_joint: Vector2<f64>,
    /// J_m/r², kg·m².
    pub reflected_inertia: Vector2<f64>,
    /// B_m/r², N·m·s/rad.
    pub reflected_damping: Vector2<f64>,
}

impl MotorTerms {
    /// The constants of `motor`.
    pub fn new(motor: &MotorParams) -> Self {
        let per_joint = |k: [f64; 2]| Vector2::from_fn(|i, _| k[i] / motor.gear_ratio[i]);
        Self {
            inv_inductance: Vector2::from_fn(|i, _| 1.0 / motor.inductance_h[i]),
            resistance_ohm: Vector2::from(motor.resistance_ohm),
            back_emf_joint: per_joint(motor.back_emf),
            torque_joint: per_joint(motor.torque_constant),
            reflected_inertia: motor.reflected_inertia(),
            reflected_damping: motor.reflected_damping(),
        }
    }

    /// İ_a of eq. (1): (v − R I_a − (K_b/r) q̇) / L.
    #[inline]
    pub fn current_rate(
        &self,
        terminal_voltage_v: &Vector2<f64>,
        current_a: &Vector2<f64>,
        qdot: &Vector2<f64>,
    ) -> Vector2<f64> {
        (terminal_voltage_v
            - self.resistance_ohm.component_mul(current_a)
            - self.back_emf_joint.component_mul(qdot))
        .component_mul(&self.inv_inductance)
    }

    /// Power converted to mechanical, K_b·θ̇_m·I_a = (K_b/r)·q̇·I_a (a term of eq. 37), W.
    #[inline]
    pub fn mechanical_power_w(
        &self,
        current_a: &Vector2<f64>,
        qdot: &Vector2<f64>,
    ) -> Vector2<f64> {
        self.back_emf_joint
            .component_mul(qdot)
            .component_mul(current_a)
    }

    /// Winding losses R·I_a² (a term of eq. 37), W.
    #[inline]
    pub fn resistive_power_w(&self, current_a: &Vector2<f64>) -> Vector2<f64> {
        self.resistance_ohm
            .component_mul(current_a)
            .component_mul(current_a)
    }
}
