//! The classical robustness condition of time-delay estimation, evaluated for a scenario: the
//! check behind any claim that RODR holds or breaks "because of" its estimate.
//!
//! Time-delay control (K. Youcef-Toumi and O. Ito, "A time delay controller for systems with
//! unknown dynamics", ASME J. Dyn. Sys., Meas., Control 112(1), 1990) estimates the lumped
//! uncertainty from the last sample's response, as eq. (24) does. Its condition is
//! ‖I − Ĝ⁻¹G(q)‖ < 1 for every q reached, with G(q) the plant's true input gain (V → q̈) and Ĝ
//! the nominal one: in discrete time, with a command that acts at once and q frozen, eq. (24)-(26)
//! give U_k = (I − ρ)U_{k-1} + … with ρ = Ĝ⁻¹G(q), whose convergence needs the spectral radius of
//! I − ρ below 1 (the norm form is sufficient for that); this module checks the spectral form.
//! The paper's section 5 assumes ψ bounded and does not state it.
//!
//! Here Ĝ = diag(r̂K̂/(Ĵ_m R̂)) is RODR's (eq. 12, motors only) and
//! G(q) = [R K⁻¹ (J_m r⁻¹ + r D(q))]⁻¹ the arm's (eq. 1-5, 56, back-EMF and damping aside).

use crate::offline::Scenario;
use arm_plant_sim::arm_dynamics::ArmDynamics;
use nalgebra::{Matrix2, Vector2};

/// ρ(q) = Ĝ⁻¹G(q) for the scenario's nominal model and plant at joint positions `q`
/// (`None` if the arm's inertia is singular there).
pub fn input_gain_ratio(s: &Scenario, q: &Vector2<f64>) -> Option<Matrix2<f64>> {
    let n = &s.controller.nominal;
    let m = &s.plant.motor;
    let nominal_gain = Matrix2::from_diagonal(&Vector2::from_fn(|i, _| {
        n.gear_ratio[i] * n.torque_constant[i] / (n.rotor_inertia[i] * n.resistance_ohm[i])
    }));
    let arm = ArmDynamics {
        links: s.plant.link,
        gravity_mps2: s.plant.gravity_mps2,
    };
    let r = Matrix2::from_diagonal(&Vector2::from(m.gear_ratio));
    let jm_over_r = Matrix2::from_diagonal(&Vector2::from_fn(|i, _| {
        m.rotor_inertia[i] / m.gear_ratio[i]
    }));
    let r_over_k = Matrix2::from_diagonal(&Vector2::from_fn(|i, _| {
        m.resistance_ohm[i] / m.torque_constant[i]
    }));
    let true_gain = (r_over_k * (jm_over_r + r * arm.inertia(q))).try_inverse()?;
    Some(nominal_gain.try_inverse()? * true_gain)
}

/// The largest spectral radius of I − ρ(q) over q2 in [−π, π] (D depends on q2 only), and the
/// range of ρ's eigenvalues there. The condition holds when the radius is below 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TdeMargin {
    pub spectral_radius_max: f64,
    pub rho_eigenvalue_min: f64,
    pub rho_eigenvalue_max: f64,
}

impl TdeMargin {
    pub fn holds(&self) -> bool {
        self.spectral_radius_max < 1.0
    }
}

/// [`TdeMargin`] of the scenario, on 721 values of q2.
pub fn tde_margin(s: &Scenario) -> Option<TdeMargin> {
    let mut out = TdeMargin {
        spectral_radius_max: 0.0,
        rho_eigenvalue_min: f64::INFINITY,
        rho_eigenvalue_max: f64::NEG_INFINITY,
    };
    for i in 0..=720 {
        let q2 = -std::f64::consts::PI + i as f64 * std::f64::consts::PI / 360.0;
        let rho = input_gain_ratio(s, &Vector2::new(0.0, q2))?;
        for ev in rho.complex_eigenvalues().iter() {
            out.rho_eigenvalue_min = out.rho_eigenvalue_min.min(ev.re);
            out.rho_eigenvalue_max = out.rho_eigenvalue_max.max(ev.re);
        }
        let radius = (Matrix2::identity() - rho)
            .complex_eigenvalues()
            .iter()
            .map(|e| e.norm())
            .fold(0.0, f64::max);
        out.spectral_radius_max = out.spectral_radius_max.max(radius);
    }
    Some(out)
}
