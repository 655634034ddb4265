//! The full electrically driven arm, state [q, q̇, I_a], integrated by fixed-step RK4 with the
//! voltage held over each period σ (zero-order hold).
//!
//! The terminal voltage is piecewise constant on a grid of `integrator.substeps` per σ; each run
//! of substeps with one voltage is integrated in the fewest equal RK4 steps no longer than
//! (L/R) / `integrator.steps_per_time_constant` ([`PlantParams::integrator_max_step_s`]): the
//! step follows the stiffest mode, the armature's, not the input's grid.
//!
//! Motor side, eq. (1)-(4); arm side, eq. (5). Dividing eq. (4) by r and eliminating τ:
//! (D(q) + J_m r⁻²) q̈ = K_m r⁻¹ I_a − (B_m r⁻² + C(q, q̇)) q̇ − g(q), the symmetric form of eq. (6).

use crate::arm_dynamics::{ArmDynamics, Eq56Terms, JointTrig};
use crate::dc_motor::MotorTerms;
use crate::disturbance::Disturbance;
use crate::kinematics;
use crate::voltage_limiter::{Limited, VoltageLimiter};
use crate::{PlantError, PlantParams};
use nalgebra::{Matrix2, SVector, Vector2};

/// The physical state of the arm at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// q, rad.
    pub q_rad: Vector2<f64>,
    /// q̇, rad/s.
    pub qdot_radps: Vector2<f64>,
    /// I_a, A.
    pub current_a: Vector2<f64>,
}

/// Energy integrals over the run, per motor (eq. 37-39), J.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyLedger {
    /// ∫ v·I_a dt: electrical energy in at the terminals (after the disturbance).
    pub electrical_in_j: Vector2<f64>,
    /// ∫ R·I_a² dt: winding losses.
    pub resistive_loss_j: Vector2<f64>,
    /// ∫ K_b·θ̇_m·I_a dt: converted to mechanical power.
    pub mechanical_j: Vector2<f64>,
}

/// Integration state: q (0..2), q̇ (2..4), I_a (4..6), energy integrals (6..12).
type X = SVector<f64, 12>;

/// The simulated arm.
#[derive(Debug, Clone)]
pub struct ArmPlant {
    params: PlantParams,
    arm: ArmDynamics,
    limiter: VoltageLimiter,
    disturbance: Disturbance,
    x: X,
    /// Number of periods σ integrated so far; t = step·σ.
    step: u64,
    electrical_open: bool,
    /// The constants of eq. (56) and of the motors, computed once.
    eq56: Eq56Terms,
    motor: MotorTerms,
    /// The longest RK4 step, s.
    max_step_s: f64,
}

impl ArmPlant {
    /// A plant at its initial state (t = 0).
    pub fn new(params: PlantParams) -> Result<Self, PlantError> {
        params.validate()?;
        let q0 = match (params.initial.positions_rad, params.initial.end_point_m) {
            (Some(q), _) => Vector2::from(q),
            (None, Some(p)) => kinematics::inverse(
                params.link.length_m,
                &Vector2::from(p),
                params.initial.elbow,
            )?,
            (None, None) => {
                return Err(PlantError::InvalidParameter {
                    name: "initial".into(),
                    reason: "no initial state".into(),
                })
            }
        };
        let mut x = X::zeros();
        x.fixed_rows_mut::<2>(0).copy_from(&q0);
        x.fixed_rows_mut::<2>(2)
            .copy_from(&Vector2::from(params.initial.velocities_radps));
        let arm = ArmDynamics {
            links: params.link,
            gravity_mps2: params.gravity_mps2,
        };
        Ok(Self {
            arm,
            limiter: VoltageLimiter::new(params.voltage_limit_v),
            disturbance: Disturbance::new(params.disturbance),
            params,
            x,
            step: 0,
            electrical_open: false,
            eq56: arm.eq56_terms(),
            motor: MotorTerms::new(&params.motor),
            max_step_s: params.integrator_max_step_s(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// The arm's dynamic terms.
    pub fn arm(&self) -> &ArmDynamics {
        &self.arm
    }

    /// Current time t = step·σ, s.
    pub fn time_s(&self) -> f64 {
        self.step as f64 * self.params.sigma_s
    }

    /// The state now.
    pub fn state(&self) -> PlantState {
        PlantState {
            q_rad: self.x.fixed_rows::<2>(0).into(),
            qdot_radps: self.x.fixed_rows::<2>(2).into(),
            current_a: self.x.fixed_rows::<2>(4).into(),
        }
    }

    /// Motor torque at the joints, K_m·I_a/r, N·m.
    pub fn joint_effort_nm(&self) -> Vector2<f64> {
        self.params.motor.joint_torque(&self.state().current_a)
    }

    /// End point P, m (eq. 58).
    pub fn end_point_m(&self) -> Vector2<f64> {
        kinematics::forward(self.params.link.length_m, &self.state().q_rad)
    }

    /// Energy integrals since t = 0.
    pub fn energy(&self) -> EnergyLedger {
        EnergyLedger {
            electrical_in_j: self.x.fixed_rows::<2>(6).into(),
            resistive_loss_j: self.x.fixed_rows::<2>(8).into(),
            mechanical_j: self.x.fixed_rows::<2>(10).into(),
        }
    }

    /// Kinetic (arm and rotors) plus potential energy, J.
    pub fn mechanical_energy_j(&self) -> f64 {
        let s = self.state();
        let m = self.arm.inertia(&s.q_rad)
            + Matrix2::from_diagonal(&self.params.motor.reflected_inertia());
        0.5 * s.qdot_radps.dot(&(m * s.qdot_radps)) + self.arm.potential_energy(&s.q_rad)
    }

    /// Magnetic energy ½·L·I², per motor, J.
    pub fn magnetic_energy_j(&self) -> Vector2<f64> {
        let i = self.state().current_a;
        Vector2::from_fn(|k, _| 0.5 * self.params.motor.inductance_h[k] * i[k] * i[k])
    }

    /// Open the armature circuits (I_a ≡ 0): free mechanical motion, for energy checks.
    pub fn set_electrical_open(&mut self, open: bool) {
        self.electrical_open = open;
        if open {
            self.x.fixed_rows_mut::<2>(4).fill(0.0);
        }
    }

    /// State derivative for a terminal voltage held constant, with the sines and cosines of
    /// q = x[0..2] given. Inlined into [`rk4_step`](Self::rk4_step): its stages then pass
    /// their values in registers, not through memory.
    #[inline(always)]
    fn derivative(&self, x: &X, trig: &JointTrig, terminal_v: &Vector2<f64>) -> X {
        let qdot: Vector2<f64> = x.fixed_rows::<2>(2).into();
        let current: Vector2<f64> = x.fixed_rows::<2>(4).into();
        let current_rate = if self.electrical_open {
            Vector2::zeros()
        } else {
            self.motor.current_rate(terminal_v, &current, &qdot)
        };
        let (d, c_qdot, gravity) = self.eq56.terms(trig, &qdot);
        let inertia = d + Matrix2::from_diagonal(&self.motor.reflected_inertia);
        let drive = self.motor.torque_joint.component_mul(&current)
            - self.motor.reflected_damping.component_mul(&qdot)
            - c_qdot
            - gravity;
        let mut dx = X::zeros();
        dx.fixed_rows_mut::<2>(0).copy_from(&qdot);
        dx.fixed_rows_mut::<2>(2)
            .copy_from(&solve_spd2(&inertia, &drive));
        dx.fixed_rows_mut::<2>(4).copy_from(&current_rate);
        dx.fixed_rows_mut::<2>(6)
            .copy_from(&terminal_v.component_mul(&current));
        dx.fixed_rows_mut::<2>(8)
            .copy_from(&self.motor.resistive_power_w(&current));
        dx.fixed_rows_mut::<2>(10)
            .copy_from(&self.motor.mechanical_power_w(&current, &qdot));
        dx
    }

    /// One classical RK4 step of length h. Every stage takes the sines and cosines of its q from
    /// those at the period's start, q0 ([`JointTrig::shifted`]): one `sin_cos` per angle and σ.
    #[inline(always)]
    fn rk4_step(&self, x: &X, q0: &Vector2<f64>, trig0: &JointTrig, v: &Vector2<f64>, h: f64) -> X {
        let k1 = self.stage(x, q0, trig0, v);
        let k2 = self.stage(&(x + k1 * (0.5 * h)), q0, trig0, v);
        let k3 = self.stage(&(x + k2 * (0.5 * h)), q0, trig0, v);
        let k4 = self.stage(&(x + k3 * h), q0, trig0, v);
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
    }

    /// The derivative at one RK4 stage x, its trigonometric values shifted from those at q0.
    #[inline(always)]
    fn stage(&self, x: &X, q0: &Vector2<f64>, trig0: &JointTrig, v: &Vector2<f64>) -> X {
        self.derivative(x, &trig0.shifted(q0, &joint_angles(x)), v)
    }

    /// Integrates one period σ with the command held (zero-order hold): the command passes the
    /// limiter, the disturbance is subtracted at the terminals (eq. 6), RK4 with `substeps` steps.
    /// Returns what the limiter did.
    pub fn advance(&mut self, command_v: &Vector2<f64>) -> Result<Limited, PlantError> {
        let (applied, limited) = self.limiter.apply(command_v);
        self.advance_substeps(|_| applied)?;
        Ok(limited)
    }

    /// Integrates one period with `before` (V_{k-1}) over the first `delay_substeps` substeps
    /// and `now` (V_k) after them: a lockstep or offline actuation delay
    /// ([`crate::actuation`]); 0 substeps is [`advance`](Self::advance).
    pub fn advance_delayed(
        &mut self,
        before: &Vector2<f64>,
        now: &Vector2<f64>,
        delay_substeps: u32,
    ) -> Result<(), PlantError> {
        if delay_substeps == 0 {
            self.advance(now).map(|_| ())
        } else {
            let (before, now) = (*before, *now);
            self.advance_substeps(|j| if j < delay_substeps { before } else { now })
        }
    }

    /// Integrates one period σ with the voltage of each substep j (0..substeps) given by
    /// `command_v(j)` (called once per j, in order), each passed through the limiter: for a
    /// driver-like plant that applies a command from the moment it arrives (to the substep,
    /// σ/substeps). Runs of substeps with the same terminal voltage are integrated as one piece.
    pub fn advance_substeps(
        &mut self,
        mut command_v: impl FnMut(u32) -> Vector2<f64>,
    ) -> Result<(), PlantError> {
        let substeps = self.params.integrator.substeps;
        let h_sub = self.params.sigma_s / f64::from(substeps);
        let q0 = joint_angles(&self.x);
        let trig0 = JointTrig::of(&q0);
        let mut start = 0;
        let mut v = self.terminal_v(0, command_v(0));
        while start < substeps {
            let mut end = start + 1;
            let mut next_v = v;
            while end < substeps {
                next_v = self.terminal_v(end, command_v(end));
                if next_v != v {
                    break;
                }
                end += 1;
            }
            self.integrate_piece(&q0, &trig0, &v, end - start, h_sub);
            (start, v) = (end, next_v);
        }
        self.step += 1;
        if self.x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(PlantError::NonFiniteState { t_s: self.time_s() })
        }
    }

    /// The terminal voltage over substep j of this period: the command through the limiter,
    /// less the disturbance at the substep's start (eq. 6).
    fn terminal_v(&mut self, j: u32, command_v: Vector2<f64>) -> Vector2<f64> {
        let substeps = self.params.integrator.substeps;
        let t_sub = (self.step as f64 + f64::from(j) / f64::from(substeps)) * self.params.sigma_s;
        let (applied, _) = self.limiter.apply(&command_v);
        applied - self.disturbance.at(t_sub)
    }

    /// Integrates `count` substeps of length `h_sub` under one terminal voltage, in the fewest
    /// equal RK4 steps no longer than the maximum step (steps of exactly `h_sub` when that
    /// fewest number is `count`).
    fn integrate_piece(
        &mut self,
        q0: &Vector2<f64>,
        trig0: &JointTrig,
        v: &Vector2<f64>,
        count: u32,
        h_sub: f64,
    ) {
        let length_s = f64::from(count) * h_sub;
        let steps = rk4_steps(length_s, self.max_step_s);
        let h = if steps == count {
            h_sub
        } else {
            length_s / f64::from(steps)
        };
        for _ in 0..steps {
            self.x = self.rk4_step(&self.x, q0, trig0, v, h);
        }
    }
}

/// The fewest equal steps no longer than `max_step_s` that cover `length_s` (at least one; a
/// length within 1e-9 relative of a multiple of the step takes that multiple).
fn rk4_steps(length_s: f64, max_step_s: f64) -> u32 {
    let steps = (length_s / max_step_s * (1.0 - 1e-9)).ceil();
    if steps >= f64::from(u32::MAX) {
        u32::MAX
    } else {
        (steps as u32).max(1)
    }
}

/// q, the first two entries of the integration state.
#[inline]
fn joint_angles(x: &X) -> Vector2<f64> {
    x.fixed_rows::<2>(0).into()
}

/// Solves m·x = b for a symmetric positive definite 2×2 m (closed form). The one division
/// depends on m alone (on q), not on b, so it need not wait for b.
#[inline(always)]
fn solve_spd2(m: &Matrix2<f64>, b: &Vector2<f64>) -> Vector2<f64> {
    let inv_det = 1.0 / (m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)]);
    Vector2::new(
        (m[(1, 1)] * b[0] - m[(0, 1)] * b[1]) * inv_det,
        (m[(0, 0)] * b[1] - m[(1, 0)] * b[0]) * inv_det,
    )
}
