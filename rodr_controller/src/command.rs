//! What a control law takes and gives: the [`Sample`] of the measured joint state (with its
//! time) and the [`Command`], clipped to the voltage limit (Assumption 3) by [`clip`].

use crate::error::ControllerError;
use crate::params::UncertaintyFeedback;
use crate::trajectory::DesiredState;
use nalgebra::Vector2;

/// One sample of the measured joint state, in joint-name order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// t_k, s.
    pub t_s: f64,
    pub q_rad: Vector2<f64>,
    pub qdot_radps: Vector2<f64>,
}

/// The controller's answer to one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// V_k after the clip: finite and within ±voltage_limit_v, V.
    pub voltage_v: Vector2<f64>,
    /// q_d, q̇_d, q̈_d at t_k.
    pub desired: DesiredState,
    /// Motors whose voltage was clipped.
    pub saturated: [bool; 2],
    /// Estimate of the lumped uncertainty ψ_{k-1} (least-squares solution of eq. 24), V.
    pub lumped_uncertainty_v: Vector2<f64>,
    /// True once K_k has converged.
    pub gain_converged: bool,
}

/// Clips to ±limit; a non-finite entry becomes 0 V (never sent to a motor).
pub fn clip(v: &Vector2<f64>, limit_v: f64) -> (Vector2<f64>, [bool; 2]) {
    let mut out = Vector2::zeros();
    let mut sat = [false; 2];
    for i in 0..2 {
        out[i] = if v[i].is_finite() {
            if v[i].abs() >= limit_v {
                sat[i] = true;
            }
            v[i].clamp(-limit_v, limit_v)
        } else {
            0.0
        };
    }
    (out, sat)
}

/// The voltage a law with a time-delay estimate sends, and the U it feeds back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AppliedVoltage {
    /// V_k after the clip, V.
    pub voltage_v: Vector2<f64>,
    /// Motors whose voltage was clipped.
    pub saturated: [bool; 2],
    /// U_k (0 after an overflow).
    pub u: Vector2<f64>,
    /// ψ̂ (0 after an overflow).
    pub psi: Vector2<f64>,
    /// The U_k the next estimate uses (see [`UncertaintyFeedback`]).
    pub u_fed_back: Vector2<f64>,
}

/// eq. (17): V = V_d − U, then the law's own clip (Assumption 3). An overflow (states far outside
/// anything physical, a non-finite V) restarts the law as at sample 0 (U = ψ̂ = 0) rather than
/// sending the limiter a NaN.
pub(crate) fn applied_voltage(
    v_d: &Vector2<f64>,
    u: Vector2<f64>,
    psi: Vector2<f64>,
    limit_v: f64,
    feedback: UncertaintyFeedback,
) -> AppliedVoltage {
    let (u, psi) = if (v_d - u).iter().all(|x| x.is_finite()) {
        (u, psi)
    } else {
        (Vector2::zeros(), Vector2::zeros())
    };
    let (voltage_v, saturated) = clip(&(v_d - u), limit_v);
    let u_fed_back = match feedback {
        UncertaintyFeedback::Applied => v_d - voltage_v,
        UncertaintyFeedback::Unclipped => u,
    };
    AppliedVoltage {
        voltage_v,
        saturated,
        u,
        psi,
        u_fed_back,
    }
}

/// Refuses a sample with a non-finite entry, or one not after `last_t_s`.
pub(crate) fn check_sample(sample: &Sample, last_t_s: Option<f64>) -> Result<(), ControllerError> {
    let t = sample.t_s;
    if !t.is_finite() {
        return Err(ControllerError::NonFiniteSample {
            what: "time",
            t_s: t,
        });
    }
    if !sample.q_rad.iter().all(|v| v.is_finite()) {
        return Err(ControllerError::NonFiniteSample {
            what: "position",
            t_s: t,
        });
    }
    if !sample.qdot_radps.iter().all(|v| v.is_finite()) {
        return Err(ControllerError::NonFiniteSample {
            what: "velocity",
            t_s: t,
        });
    }
    match last_t_s {
        Some(previous_s) if t <= previous_s => {
            Err(ControllerError::TimeWentBackwards { t_s: t, previous_s })
        }
        _ => Ok(()),
    }
}
