//! The RODR control law: eq. (29) LQ term, eq. (24)-(26) time-delay estimate, eq. (34) final law,
//! V = V_d − U (eq. 17), clipped to ±voltage_limit_v.
//!
//! A plain struct with a `step` method: the sample's time comes in with the sample; no clock, no I/O,
//! no allocation per step.

use crate::command::{applied_voltage, AppliedVoltage, Command, Sample};
use crate::error::ControllerError;
use crate::law::{answer_from_base, ControlLaw, LawBase};
use crate::nominal_model::NominalModel;
use crate::params::{ControllerKind, ControllerParams, LqDesign};
use crate::riccati_gain::RiccatiGain;
use crate::trajectory::{DesiredState, Trajectory, TrajectorySpec};
use nalgebra::{Vector2, Vector4, Vector6};

/// The RODR controller and all its state.
#[derive(Debug, Clone)]
pub struct RodrController {
    /// The parameters, the trajectory, the last sample's time, the samples answered.
    base: LawBase,
    model: NominalModel,
    riccati: RiccatiGain,
    /// `lq_design: delay_augmented`: the gain on [E_k; W_{k-1}].
    augmented: Option<RiccatiGain<6>>,
    /// E_{k-1}.
    e_prev: Vector4<f64>,
    /// U_{k-1} (as fed back, see [`UncertaintyFeedback`]).
    u_prev: Vector2<f64>,
    /// U_{k-2} re-expressed against V_d,k-1 (for a known actuation delay): V_d,k-1 − V_{k-2}.
    u_prev2: Vector2<f64>,
    /// The voltage fed back for k-1 (to form `u_prev2` at the next sample).
    v_prev: Vector2<f64>,
    /// False until a sample was answered (and after [`RodrController::reset_memory`]).
    memory_valid: bool,
    /// ψ̂ of the last step (held over a gap, see [`RodrController::bridge_gap`]).
    psi_prev: Vector2<f64>,
    /// The next step follows a gap: hold ψ̂ instead of estimating it.
    bridging: bool,
    /// W_{k-1} = U_{k-1} + ψ̂_{k-2}: the LQ part of the last command (the augmented design).
    w_prev: Vector2<f64>,
}

impl RodrController {
    /// A controller at k = 0 (p_{-1} = 0, U_0 = 0).
    pub fn new(params: ControllerParams) -> Result<Self, ControllerError> {
        let base = LawBase::new(params)?;
        let params = &base.params;
        let model = NominalModel::new(&params.nominal, params.sigma_s)?;
        let riccati = RiccatiGain::new(model.a, model.b, params.lq.q_diag, params.lq.r_diag)?;
        let augmented = match params.lq_design {
            LqDesign::Paper => None,
            LqDesign::DelayAugmented => Some(RiccatiGain::delay_augmented(
                &model.a,
                &model.b,
                &params.lq,
                params.actuation_delay_s / params.sigma_s,
            )),
        };
        Ok(Self {
            base,
            model,
            riccati,
            augmented,
            e_prev: Vector4::zeros(),
            u_prev: Vector2::zeros(),
            u_prev2: Vector2::zeros(),
            v_prev: Vector2::zeros(),
            memory_valid: false,
            psi_prev: Vector2::zeros(),
            bridging: false,
            w_prev: Vector2::zeros(),
        })
    }

    /// The nominal model.
    pub fn model(&self) -> &NominalModel {
        &self.model
    }

    /// The paper's Riccati recursion (its current gain, convergence, closed-loop eigenvalues);
    /// with `lq_design: delay_augmented` it is not advanced (the augmented one is used).
    pub fn riccati(&self) -> &RiccatiGain {
        &self.riccati
    }

    /// Forgets E_{k-1} and U_{k-1}: the next sample is answered as sample 0 is (U = 0), while the
    /// gain recursion and the trajectory go on. For a restart after a gap in the measurements,
    /// where eq. (24) would otherwise read the whole gap as uncertainty.
    pub fn reset_memory(&mut self) {
        self.memory_valid = false;
    }

    /// The next sample comes after a gap of more than one σ (a lost or late sample): eq. (24)
    /// would read the whole gap as one period of uncertainty, so the next step holds the last
    /// estimate ψ̂ (the lumped uncertainty changes slowly) with the LQ term on the new error,
    /// and estimation resumes from the sample after it. Before any answer this does nothing.
    pub fn bridge_gap(&mut self) {
        self.bridging = self.memory_valid;
    }

    /// Like [`step`](Self::step), from slices in joint-name order (checks their length).
    pub fn step_slices(
        &mut self,
        t_s: f64,
        q_rad: &[f64],
        qdot_radps: &[f64],
    ) -> Result<Command, ControllerError> {
        for (what, v) in [("position", q_rad), ("velocity", qdot_radps)] {
            if v.len() != 2 {
                return Err(ControllerError::WrongSize {
                    what,
                    got: v.len(),
                    expected: 2,
                });
            }
        }
        self.step(&Sample {
            t_s,
            q_rad: Vector2::new(q_rad[0], q_rad[1]),
            qdot_radps: Vector2::new(qdot_radps[0], qdot_radps[1]),
        })
    }

    /// Answers sample k with V_k. A refused sample leaves the controller's state untouched.
    pub fn step(&mut self, sample: &Sample) -> Result<Command, ControllerError> {
        let t = sample.t_s;
        let desired = self.base.begin(sample)?;
        let x_d = Vector4::new(
            desired.q_rad[0],
            desired.q_rad[1],
            desired.qdot_radps[0],
            desired.qdot_radps[1],
        );
        let x = Vector4::new(
            sample.q_rad[0],
            sample.q_rad[1],
            sample.qdot_radps[0],
            sample.qdot_radps[1],
        );
        // eq. (16)
        let e = x_d - x;
        // eq. (14)
        let v_d =
            self.model
                .desired_voltage(&desired.q_rad, &desired.qdot_radps, &desired.qddot_radps2);
        // eq. (31)-(32), one recursion step per sample: the LQ term U_1 = −K_k E_k (eq. 29).
        let u_lq = self.lq_term(&e);
        let (u, psi) = if !self.memory_valid {
            // U_0 = 0 (section 4)
            (Vector2::zeros(), Vector2::zeros())
        } else if self.bridging {
            // After a gap: the last ψ̂ held, eq. (34) with it.
            (u_lq - self.psi_prev, self.psi_prev)
        } else {
            // eq. (24): Bψ_{k-1} = E_k − A E_{k-1} − B U_{k-1}; ψ_{k-1} by least squares.
            // With an actuation delay d, the last period saw V_{k-2} over d and V_{k-1} after it.
            let alpha = self.base.params.actuation_delay_s / self.base.params.sigma_s;
            let u_last = self.u_prev * (1.0 - alpha) + self.u_prev2 * alpha;
            let b_psi = e - self.model.a * self.e_prev - self.model.b * u_last;
            let psi = self.model.b_pinv * b_psi;
            // eq. (29) U_1 = −K_k E_k; eq. (25) U_2 = −ψ_{k-1}; together eq. (34) solved for U_k.
            (u_lq - psi, psi)
        };
        let p = &self.base.params;
        let AppliedVoltage {
            voltage_v,
            saturated,
            u: _,
            psi,
            u_fed_back,
        } = applied_voltage(&v_d, u, psi, p.voltage_limit_v, p.uncertainty_feedback);
        // For the next sample: V_d,k − V_{k-1} (the part of the period under the older command).
        // Before the first command, and after a restart (the node commands 0 V while the state
        // is stale; a driver's watchdog gives 0 V), the driver held 0 V: V_d,k − 0.
        let u_prev2 = if self.memory_valid {
            v_d - self.v_prev
        } else {
            v_d
        };
        let v_prev = v_d - u_fed_back;
        let memory_finite = [u_fed_back, u_prev2, v_prev]
            .iter()
            .all(|m| m.iter().all(|x| x.is_finite()))
            && e.iter().all(|x| x.is_finite());
        self.e_prev = e;
        self.u_prev = u_fed_back;
        self.u_prev2 = u_prev2;
        self.v_prev = v_prev;
        self.base.answered(t);
        // A non-finite memory (an overflow in extreme states) is forgotten: the next sample
        // restarts as sample 0 does, rather than carrying NaN forward.
        self.memory_valid = memory_finite;
        self.psi_prev = psi;
        self.bridging = false;
        self.w_prev = if memory_finite {
            u_fed_back + psi
        } else {
            Vector2::zeros()
        };
        Ok(Command {
            voltage_v,
            desired,
            saturated,
            lumped_uncertainty_v: psi,
            gain_converged: self.gain_converged(),
        })
    }
}

impl RodrController {
    /// U_1 = −K_k E_k (eq. 29), or −K_k [E_k; W_{k-1}] with the delay-augmented gain.
    /// (Only the recursion in use is advanced.)
    fn lq_term(&mut self, e: &Vector4<f64>) -> Vector2<f64> {
        match self.augmented.as_mut() {
            None => -(*self.riccati.advance() * e),
            Some(aug) => {
                let z = Vector6::new(e[0], e[1], e[2], e[3], self.w_prev[0], self.w_prev[1]);
                -(*aug.advance() * z)
            }
        }
    }

    /// True once the gain in use has converged.
    fn gain_converged(&self) -> bool {
        self.augmented
            .as_ref()
            .map_or(self.riccati.is_converged(), RiccatiGain::is_converged)
    }
}

impl ControlLaw for RodrController {
    answer_from_base!();

    fn kind(&self) -> ControllerKind {
        ControllerKind::Rodr
    }
    fn step(&mut self, sample: &Sample) -> Result<Command, ControllerError> {
        RodrController::step(self, sample)
    }
    fn reset_memory(&mut self) {
        RodrController::reset_memory(self)
    }
    fn bridge_gap(&mut self) {
        RodrController::bridge_gap(self)
    }
}
