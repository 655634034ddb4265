//! A model-free PD baseline per joint, the floor every claim is measured against:
//! V_i = kp_i·e_i + kd_i·ė_i with e = q_d − q, clipped to ±voltage_limit_v. No model, no
//! memory: a gap or a reset changes nothing.

use crate::command::{clip, Command, Sample};
use crate::error::ControllerError;
use crate::law::{answer_from_base, ControlLaw, LawBase};
use crate::params::{ControllerKind, ControllerParams};
use crate::trajectory::{DesiredState, Trajectory, TrajectorySpec};
use nalgebra::Vector2;

/// The PD law and its trajectory.
#[derive(Debug, Clone)]
pub struct PdController {
    base: LawBase,
}

impl PdController {
    /// A PD law with `params.pd`.
    pub fn new(params: ControllerParams) -> Result<Self, ControllerError> {
        Ok(Self {
            base: LawBase::new(params)?,
        })
    }
}

impl ControlLaw for PdController {
    answer_from_base!();

    fn kind(&self) -> ControllerKind {
        ControllerKind::Pd
    }
    fn step(&mut self, sample: &Sample) -> Result<Command, ControllerError> {
        let desired = self.base.begin(sample)?;
        let e = desired.q_rad - sample.q_rad;
        let e_dot = desired.qdot_radps - sample.qdot_radps;
        let gains = &self.base.params.pd;
        let v = Vector2::from(gains.kp_v_per_rad).component_mul(&e)
            + Vector2::from(gains.kd_v_s_per_rad).component_mul(&e_dot);
        let (voltage_v, saturated) = clip(&v, self.base.params.voltage_limit_v);
        self.base.answered(sample.t_s);
        Ok(Command {
            voltage_v,
            desired,
            saturated,
            lumped_uncertainty_v: Vector2::zeros(),
            gain_converged: true,
        })
    }
    fn reset_memory(&mut self) {}
    fn bridge_gap(&mut self) {}
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_voltage_is_kp_e_plus_kd_edot_clipped() {
        let mut p = ControllerParams::default();
        p.pd.kp_v_per_rad = [100.0, 200.0];
        p.pd.kd_v_s_per_rad = [3.0, 4.0];
        let mut pd = PdController::new(p).unwrap();
        let d = pd.desired_at(0.25);
        let q = [d.q_rad[0] - 0.01, d.q_rad[1] + 0.5];
        let qd = [d.qdot_radps[0] + 2.0, d.qdot_radps[1]];
        let cmd = pd
            .step(&Sample {
                t_s: 0.25,
                q_rad: q.into(),
                qdot_radps: qd.into(),
            })
            .unwrap();
        // Joint 1: 100·0.01 + 3·(−2) = −5 V; joint 2: 200·(−0.5) + 0 = −100 → −40 V.
        assert!((cmd.voltage_v[0] - (-5.0)).abs() < 1e-9, "{cmd:?}");
        assert_eq!(cmd.voltage_v[1], -40.0);
        assert_eq!(cmd.saturated, [false, true]);
        assert_eq!(pd.samples(), 1);
        // Time must go forward.
        assert!(pd
            .step(&Sample {
                t_s: 0.25,
                q_rad: q.into(),
                qdot_radps: qd.into(),
            })
            .is_err());
    }

    #[test]
    fn negative_or_nan_gains_are_refused_by_name() {
        let mut p = ControllerParams::default();
        p.pd.kd_v_s_per_rad = [f64::NAN, 1.0];
        let e = PdController::new(p).unwrap_err().to_string();
        assert!(e.contains("pd.kd"), "{e}");
    }
}
