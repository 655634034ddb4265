//! The discrete LTI nominal model of the motors only (section 2): M, N of eq. (12), A = I + σM and
//! B = σN of eq. (18), and the desired voltage V_d of eq. (14). No manipulator term enters.

use crate::error::{invalid, ControllerError};
use nalgebra::{Matrix2x4, Matrix4, Matrix4x2, Vector2, Vector4};
use serde::{Deserialize, Serialize};

/// Nominal motor parameters (the hats of eq. 9), per joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NominalMotorParams {
    /// R̂_a, Ω.
    pub resistance_ohm: [f64; 2],
    /// K̂_m, N·m/A.
    pub torque_constant: [f64; 2],
    /// K̂_b, V·s/rad.
    pub back_emf: [f64; 2],
    /// Ĵ_m, kg·m².
    pub rotor_inertia: [f64; 2],
    /// B̂_m, N·m·s/rad.
    pub rotor_damping: [f64; 2],
    /// r̂ with q = r·θ_m.
    pub gear_ratio: [f64; 2],
}

impl Default for NominalMotorParams {
    /// 0.95 × the real values of DESIGN.md (section 6: "95% of the real one").
    fn default() -> Self {
        let s = 0.95;
        Self {
            resistance_ohm: [s * 1.6, s * 1.6],
            torque_constant: [s * 0.26, s * 0.26],
            back_emf: [s * 0.26, s * 0.26],
            rotor_inertia: [s * 0.0002, s * 0.0002],
            rotor_damping: [s * 0.000817, s * 0.00138],
            gear_ratio: [s / 107.82, s / 53.7063],
        }
    }
}

impl NominalMotorParams {
    /// Checks that every value is usable (positive, finite; damping may be 0).
    pub fn validate(&self) -> Result<(), ControllerError> {
        let positive: [(&str, &[f64; 2]); 5] = [
            ("nominal.resistance_ohm", &self.resistance_ohm),
            ("nominal.torque_constant", &self.torque_constant),
            ("nominal.back_emf", &self.back_emf),
            ("nominal.rotor_inertia", &self.rotor_inertia),
            ("nominal.gear_ratio", &self.gear_ratio),
        ];
        for (name, values) in positive {
            if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return Err(invalid(name, format!("{v} must be finite and > 0")));
            }
        }
        if let Some(v) = self
            .rotor_damping
            .iter()
            .find(|v| !(v.is_finite() && **v >= 0.0))
        {
            return Err(invalid(
                "nominal.rotor_damping",
                format!("{v} must be finite and >= 0"),
            ));
        }
        Ok(())
    }
}

/// The nominal model: continuous (M, N) and discrete (A, B) matrices and their pseudo-inverses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalModel {
    pub sigma_s: f64,
    /// State matrix M of eq. (12).
    pub m: Matrix4<f64>,
    /// Input matrix N of eq. (12).
    pub n: Matrix4x2<f64>,
    /// A = I + σM, eq. (18).
    pub a: Matrix4<f64>,
    /// B = σN, eq. (18).
    pub b: Matrix4x2<f64>,
    /// (NᵀN)⁻¹Nᵀ, the least-squares inverse of eq. (14).
    pub n_pinv: Matrix2x4<f64>,
    /// (BᵀB)⁻¹Bᵀ, used to solve eq. (34) for U_k.
    pub b_pinv: Matrix2x4<f64>,
}

impl NominalModel {
    /// Builds the model for a sampling period σ.
    pub fn new(params: &NominalMotorParams, sigma_s: f64) -> Result<Self, ControllerError> {
        params.validate()?;
        if !(sigma_s.is_finite() && sigma_s > 0.0) {
            return Err(invalid(
                "sigma_s",
                format!("{sigma_s} must be finite and > 0"),
            ));
        }
        let mut m = Matrix4::zeros();
        let mut n = Matrix4x2::zeros();
        for i in 0..2 {
            let r = params.gear_ratio[i];
            let jm = params.rotor_inertia[i];
            let km = params.torque_constant[i];
            let ra = params.resistance_ohm[i];
            // r̂ Ĵ⁻¹ K̂ R̂⁻¹, the lower block of N (eq. 12).
            let input_gain = r * km / (jm * ra);
            // r̂ Ĵ⁻¹ K̂ R̂⁻¹ (R̂ K̂⁻¹ B̂ r̂⁻¹ + K̂_b r̂⁻¹), the velocity block of M (eq. 12).
            let velocity_gain =
                input_gain * (ra * params.rotor_damping[i] / (km * r) + params.back_emf[i] / r);
            m[(i, 2 + i)] = 1.0;
            m[(2 + i, 2 + i)] = -velocity_gain;
            n[(2 + i, i)] = input_gain;
        }
        let a = Matrix4::identity() + m * sigma_s;
        let b = n * sigma_s;
        let n_pinv = pseudo_inverse(&n)?;
        let b_pinv = pseudo_inverse(&b)?;
        Ok(Self {
            sigma_s,
            m,
            n,
            a,
            b,
            n_pinv,
            b_pinv,
        })
    }

    /// Desired voltage V_d = (NᵀN)⁻¹Nᵀ(Ẋ_d − M X_d), eq. (14), with X_d = [q_d, q̇_d].
    pub fn desired_voltage(
        &self,
        q_d: &Vector2<f64>,
        qdot_d: &Vector2<f64>,
        qddot_d: &Vector2<f64>,
    ) -> Vector2<f64> {
        let x_d = Vector4::new(q_d[0], q_d[1], qdot_d[0], qdot_d[1]);
        let xdot_d = Vector4::new(qdot_d[0], qdot_d[1], qddot_d[0], qddot_d[1]);
        self.n_pinv * (xdot_d - self.m * x_d)
    }

    /// The largest |V_d| (eq. 14) per joint that `trajectory` asks for over `period_s`
    /// (at [`crate::trajectory::period_check_times`]), V.
    pub fn peak_desired_voltage_v(
        &self,
        trajectory: &crate::trajectory::Trajectory,
        period_s: f64,
    ) -> [f64; 2] {
        let mut peak = [0.0f64; 2];
        for t_s in crate::trajectory::period_check_times(period_s) {
            let d = trajectory.sample(t_s);
            let v = self.desired_voltage(&d.q_rad, &d.qdot_radps, &d.qddot_radps2);
            for j in 0..2 {
                peak[j] = peak[j].max(v[j].abs());
            }
        }
        peak
    }
}

fn pseudo_inverse(n: &Matrix4x2<f64>) -> Result<Matrix2x4<f64>, ControllerError> {
    let ntn = n.transpose() * n;
    let inv = ntn
        .try_inverse()
        .ok_or_else(|| invalid("nominal", "input matrix N has no full column rank"))?;
    Ok(inv * n.transpose())
}
