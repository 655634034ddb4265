//! RTOMNDR: the Robust Time-Optimal Minimum-Norm Discrete Repetitive control that section 6
//! (Simulation 3) compares RODR with, reconstructed from the paper's description of its ref. [19]
//! (the reference itself is not available; docs/RTOMNDR.md gives the equations and the words):
//! - "a linear discrete time-variant nominal model ... dependent on the manipulator dynamics and
//!   motors' parameters": eq. (7)-(12) with the nominal inertia Ĵ(q) = R̂K̂⁻¹(Ĵ_m r̂⁻¹ + r̂ D̂(q))
//!   (D̂ of eq. 56 from [`crate::params::NominalLinks`], at the measured q_k) instead of
//!   R̂K̂⁻¹Ĵ_m r̂⁻¹: M_k, N_k, A_k = I + σM_k, B_k = σN_k (eq. 18 at q_k), V_d by eq. (14) of
//!   the same model; gravity and Coriolis are left to the estimate;
//! - "a robust time-delay controller ... to compensate differences between the actual system and
//!   nominal model": eq. (24) with the model of sample k−1, B_{k-1}ψ̂ = E_k − A_{k-1}E_{k-1} −
//!   B_{k-1}U_{k-1}, by least squares;
//! - "a time-optimal minimum-norm controller ... to locate the poles of discrete system at the
//!   origin": the two-step deadbeat E_{k+2} = A_k²E_k + [A_kB_k, B_k][U_k; U_{k+1}] = 0, a
//!   square system with a unique (hence minimum-norm) solution, solved by LU, its first block
//!   applied (U_k = −K_k E_k − ψ̂).

use crate::command::{applied_voltage, AppliedVoltage, Command, Sample};
use crate::error::ControllerError;
use crate::law::{answer_from_base, ControlLaw, LawBase};
use crate::params::{ControllerKind, ControllerParams, NominalLinks};
use crate::trajectory::{DesiredState, Trajectory, TrajectorySpec};
use nalgebra::{Matrix2, Matrix2x4, Matrix4, Matrix4x2, SMatrix, Vector2, Vector4, Vector6};

/// The time-variant nominal model at one q: the 2×2 inertia Ĵ(q) and damping B̂ of
/// Ĵ(q) q̈ + B̂ q̇ + ψ = V, and its discrete A, B (eq. 18).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VariantModel {
    /// Ĵ(q) = R̂K̂⁻¹(Ĵ_m r̂⁻¹ + r̂ D̂(q)).
    pub inertia: Matrix2<f64>,
    /// B̂ = R̂K̂⁻¹B̂_m r̂⁻¹ + K̂_b r̂⁻¹ (diagonal).
    pub damping: Matrix2<f64>,
    /// A = I + σM(q), M = [0 I; 0 −Ĵ⁻¹B̂].
    pub a: Matrix4<f64>,
    /// B = σN(q), N = [0; Ĵ⁻¹].
    pub b: Matrix4x2<f64>,
}

/// D̂(q) of eq. (56).
pub fn nominal_arm_inertia(links: &NominalLinks, q2_rad: f64) -> Matrix2<f64> {
    let [m1, m2] = links.mass_kg;
    let [l1, _] = links.length_m;
    let [lc1, lc2] = links.com_m;
    let [i1, i2] = links.inertia_kgm2;
    let c2 = q2_rad.cos();
    let d11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
    let d12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
    let d22 = m2 * lc2 * lc2 + i2;
    Matrix2::new(d11, d12, d12, d22)
}

impl VariantModel {
    /// The model at joint positions `q`; `None` when Ĵ(q) is singular.
    pub fn at(params: &ControllerParams, q: &Vector2<f64>) -> Option<VariantModel> {
        let n = &params.nominal;
        let rk = Matrix2::from_diagonal(&Vector2::new(
            n.resistance_ohm[0] / n.torque_constant[0],
            n.resistance_ohm[1] / n.torque_constant[1],
        ));
        let r = Matrix2::from_diagonal(&Vector2::from(n.gear_ratio));
        let jm_over_r = Matrix2::from_diagonal(&Vector2::new(
            n.rotor_inertia[0] / n.gear_ratio[0],
            n.rotor_inertia[1] / n.gear_ratio[1],
        ));
        let inertia = rk * (jm_over_r + r * nominal_arm_inertia(&params.rtomndr_links, q[1]));
        let damping = Matrix2::from_diagonal(&Vector2::new(
            rk[(0, 0)] * n.rotor_damping[0] / n.gear_ratio[0] + n.back_emf[0] / n.gear_ratio[0],
            rk[(1, 1)] * n.rotor_damping[1] / n.gear_ratio[1] + n.back_emf[1] / n.gear_ratio[1],
        ));
        let inv = inertia.try_inverse()?;
        let sigma = params.sigma_s;
        let mut a = Matrix4::identity();
        a.fixed_view_mut::<2, 2>(0, 2)
            .copy_from(&(Matrix2::identity() * sigma));
        a.fixed_view_mut::<2, 2>(2, 2)
            .copy_from(&(Matrix2::identity() - inv * damping * sigma));
        let mut b = Matrix4x2::zeros();
        b.fixed_view_mut::<2, 2>(2, 0).copy_from(&(inv * sigma));
        Some(VariantModel {
            inertia,
            damping,
            a,
            b,
        })
    }

    /// V_d by eq. (14) of this model: with N = [0; Ĵ⁻¹] the least-squares solution is exact,
    /// V_d = Ĵ q̈_d + B̂ q̇_d.
    pub fn desired_voltage(&self, desired: &DesiredState) -> Vector2<f64> {
        self.inertia * desired.qddot_radps2 + self.damping * desired.qdot_radps
    }

    /// ψ̂ from B ψ̂ = `b_psi` by least squares: B = σ[0; Ĵ⁻¹], so ψ̂ = Ĵ·(lower half)/σ.
    pub fn solve_b(&self, b_psi: &Vector4<f64>, sigma_s: f64) -> Vector2<f64> {
        self.inertia * Vector2::new(b_psi[2], b_psi[3]) / sigma_s
    }

    /// The deadbeat gain K: the first block of [AB, B]⁻¹A², so that U = −K E puts both
    /// closed-loop pole pairs at the origin: (A − BK)² = 0. [AB, B] is square and regular
    /// wherever Ĵ(q) is, so the solution is unique (the minimum-norm one) and an LU solve
    /// gives it; `None` when it is singular.
    pub fn deadbeat_gain(&self) -> Option<Matrix2x4<f64>> {
        let mut g = Matrix4::zeros();
        g.fixed_view_mut::<4, 2>(0, 0).copy_from(&(self.a * self.b));
        g.fixed_view_mut::<4, 2>(0, 2).copy_from(&self.b);
        let k_both = g.lu().solve(&(self.a * self.a))?;
        Some(k_both.fixed_view::<2, 4>(0, 0).into_owned())
    }
}

/// The lag-aware variant's gain: with δ = lag/σ the command acts as (1−δ)W_k + δW_{k-1}
/// (E_{k+1} = A E_k + (1−δ)B W_k + δB W_{k-1}); on z = [E_k; W_{k-1}] the three-step deadbeat
/// z_{k+3} = Ā³z + [Ā²B̄, ĀB̄, B̄][W_k; W_{k+1}; W_{k+2}] = 0 (a square system, regular for
/// δ < 1 wherever Ĵ(q) is: its unique solution by LU), first block.
pub fn lagged_deadbeat_gain(model: &VariantModel, delta: f64) -> Option<SMatrix<f64, 2, 6>> {
    let mut a = SMatrix::<f64, 6, 6>::zeros();
    a.fixed_view_mut::<4, 4>(0, 0).copy_from(&model.a);
    a.fixed_view_mut::<4, 2>(0, 4).copy_from(&(model.b * delta));
    let mut b = SMatrix::<f64, 6, 2>::zeros();
    b.fixed_view_mut::<4, 2>(0, 0)
        .copy_from(&(model.b * (1.0 - delta)));
    b.fixed_view_mut::<2, 2>(4, 0)
        .copy_from(&Matrix2::identity());
    let mut g = SMatrix::<f64, 6, 6>::zeros();
    g.fixed_view_mut::<6, 2>(0, 0).copy_from(&(a * a * b));
    g.fixed_view_mut::<6, 2>(0, 2).copy_from(&(a * b));
    g.fixed_view_mut::<6, 2>(0, 4).copy_from(&b);
    let k_all = g.lu().solve(&(a * a * a))?;
    Some(k_all.fixed_view::<2, 6>(0, 0).into_owned())
}

/// What the law keeps of sample k−1.
#[derive(Debug, Clone, Copy)]
struct Memory {
    /// E_{k-1}.
    e: Vector4<f64>,
    /// U_{k-1} as fed back, and U_{k-2} re-expressed against V_d,k-1: V_d,k-1 − V_{k-2} (the
    /// voltage that acted over the first δ of the last period, in that period's error
    /// coordinates, as RODR books it).
    u: Vector2<f64>,
    u2: Vector2<f64>,
    /// V_{k-1}, the voltage fed back (V_d,k-1 − U_{k-1}).
    v: Vector2<f64>,
    /// W_{k-1} = U_{k-1} + ψ̂_{k-2}: the deadbeat part of the last command.
    w: Vector2<f64>,
    /// The model of sample k−1.
    model: VariantModel,
}

/// The RTOMNDR law and its memory.
#[derive(Debug, Clone)]
pub struct RtomndrController {
    base: LawBase,
    memory: Option<Memory>,
    psi_prev: Vector2<f64>,
    bridging: bool,
}

impl RtomndrController {
    /// The law at k = 0.
    pub fn new(params: ControllerParams) -> Result<Self, ControllerError> {
        Ok(Self {
            base: LawBase::new(params)?,
            memory: None,
            psi_prev: Vector2::zeros(),
            bridging: false,
        })
    }

    /// δ = rtomndr.lag_s / σ: the part of a period the command acts late.
    fn delta(&self) -> f64 {
        self.base.params.rtomndr_lag_s / self.base.params.sigma_s
    }

    /// ψ̂_{k-1} by eq. (24) with the model of k−1 (zero at the first sample; held over a gap);
    /// with a lag the last period saw (1−δ)U_{k-1} + δU_{k-2}.
    fn lumped_uncertainty(&self, e: &Vector4<f64>) -> Vector2<f64> {
        match &self.memory {
            None => Vector2::zeros(),
            Some(_) if self.bridging => self.psi_prev,
            Some(m) => {
                let delta = self.delta();
                let u_last = if delta > 0.0 {
                    m.u * (1.0 - delta) + m.u2 * delta
                } else {
                    m.u
                };
                let b_psi = e - m.model.a * m.e - m.model.b * u_last;
                m.model.solve_b(&b_psi, self.base.params.sigma_s)
            }
        }
    }

    /// W_k = −K E_k (two-step deadbeat), or −K [E_k; W_{k-1}] with a lag (three steps).
    fn deadbeat_term(&self, model: &VariantModel, e: &Vector4<f64>) -> Option<Vector2<f64>> {
        let delta = self.delta();
        if delta > 0.0 {
            let w_prev = self.memory.map_or(Vector2::zeros(), |m| m.w);
            let z = Vector6::new(e[0], e[1], e[2], e[3], w_prev[0], w_prev[1]);
            Some(-(lagged_deadbeat_gain(model, delta)? * z))
        } else {
            Some(-(model.deadbeat_gain()? * e))
        }
    }

    /// The answer when the nominal inertia is singular (link data far from any arm): 0 V and
    /// the memory forgotten.
    fn zero_command(&mut self, t_s: f64, desired: DesiredState) -> Command {
        self.memory = None;
        self.base.answered(t_s);
        Command {
            voltage_v: Vector2::zeros(),
            desired,
            saturated: [false; 2],
            lumped_uncertainty_v: Vector2::zeros(),
            gain_converged: false,
        }
    }
}

fn state(q: &Vector2<f64>, qdot: &Vector2<f64>) -> Vector4<f64> {
    Vector4::new(q[0], q[1], qdot[0], qdot[1])
}

impl ControlLaw for RtomndrController {
    answer_from_base!();

    fn kind(&self) -> ControllerKind {
        ControllerKind::Rtomndr
    }
    fn step(&mut self, sample: &Sample) -> Result<Command, ControllerError> {
        let desired = self.base.begin(sample)?;
        let e =
            state(&desired.q_rad, &desired.qdot_radps) - state(&sample.q_rad, &sample.qdot_radps);
        let Some(model) = VariantModel::at(&self.base.params, &sample.q_rad) else {
            return Ok(self.zero_command(sample.t_s, desired));
        };
        let Some(w) = self.deadbeat_term(&model, &e) else {
            return Ok(self.zero_command(sample.t_s, desired));
        };
        let v_d = model.desired_voltage(&desired);
        let psi = self.lumped_uncertainty(&e);
        let u = w - psi;
        let finite = (v_d - u).iter().all(|x| x.is_finite());
        let p = &self.base.params;
        let AppliedVoltage {
            voltage_v,
            saturated,
            u: _,
            psi,
            u_fed_back,
        } = applied_voltage(&v_d, u, psi, p.voltage_limit_v, p.uncertainty_feedback);
        // Before the first command (and after a restart) the driver held 0 V.
        let u2 = v_d - self.memory.map_or(Vector2::zeros(), |m| m.v);
        self.memory = (finite && u_fed_back.iter().all(|x| x.is_finite())).then_some(Memory {
            e,
            u: u_fed_back,
            u2,
            v: v_d - u_fed_back,
            w: u_fed_back + psi,
            model,
        });
        self.psi_prev = psi;
        self.bridging = false;
        self.base.answered(sample.t_s);
        Ok(Command {
            voltage_v,
            desired,
            saturated,
            lumped_uncertainty_v: psi,
            gain_converged: true,
        })
    }
    fn reset_memory(&mut self) {
        self.memory = None;
    }
    fn bridge_gap(&mut self) {
        self.bridging = self.memory.is_some();
    }
}
