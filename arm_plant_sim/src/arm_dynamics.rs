//! Rigid two-link elbow arm: D(q) q̈ + C(q, q̇) q̇ + g(q) = τ, eq. (5) with the terms of eq. (56).

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// Link parameters of Table 1 (and gravity).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkParams {
    /// m_i, kg.
    pub mass_kg: [f64; 2],
    /// l_i, m.
    pub length_m: [f64; 2],
    /// l_ci: distance from joint i to the centre of mass of link i, m.
    pub com_m: [f64; 2],
    /// I_i: moment of inertia of link i about its centre of mass, kg·m².
    pub inertia_kgm2: [f64; 2],
}

impl Default for LinkParams {
    /// Table 1.
    fn default() -> Self {
        Self {
            mass_kg: [15.0, 6.0],
            length_m: [1.0, 1.0],
            com_m: [0.5, 0.5],
            inertia_kgm2: [5.0, 2.0],
        }
    }
}

/// The arm's dynamic terms for given link parameters and gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmDynamics {
    pub links: LinkParams,
    pub gravity_mps2: f64,
}

impl ArmDynamics {
    /// m2·l1·lc2, the coupling coefficient that appears in D, C.
    fn coupling(&self) -> f64 {
        self.links.mass_kg[1] * self.links.length_m[0] * self.links.com_m[1]
    }

    /// Inertia matrix D(q), eq. (56).
    pub fn inertia(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        let [m1, m2] = self.links.mass_kg;
        let [l1, _] = self.links.length_m;
        let [lc1, lc2] = self.links.com_m;
        let [i1, i2] = self.links.inertia_kgm2;
        let c2 = q[1].cos();
        let d11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
        let d12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let d22 = m2 * lc2 * lc2 + i2;
        Matrix2::new(d11, d12, d12, d22)
    }

    /// Centripetal and Coriolis matrix C(q, q̇), eq. (56).
    pub fn coriolis(&self, q: &Vector2<f64>, qdot: &Vector2<f64>) -> Matrix2<f64> {
        let h = self.coupling() * q[1].sin();
        Matrix2::new(-h * qdot[1], -h * (qdot[0] + qdot[1]), h * qdot[0], 0.0)
    }

    /// Gravity vector g(q), eq. (56).
    pub fn gravity(&self, q: &Vector2<f64>) -> Vector2<f64> {
        let [m1, m2] = self.links.mass_kg;
        let [l1, _] = self.links.length_m;
        let [lc1, lc2] = self.links.com_m;
        let g = self.gravity_mps2;
        let c12 = (q[0] + q[1]).cos();
        Vector2::new(
            (m1 * lc1 + m2 * l1) * g * q[0].cos() + m2 * lc2 * g * c12,
            m2 * lc2 * g * c12,
        )
    }

    /// Potential energy whose gradient is g(q) (zero with both links horizontal), J.
    pub fn potential_energy(&self, q: &Vector2<f64>) -> f64 {
        let [m1, m2] = self.links.mass_kg;
        let [l1, _] = self.links.length_m;
        let [lc1, lc2] = self.links.com_m;
        let g = self.gravity_mps2;
        (m1 * lc1 + m2 * l1) * g * q[0].sin() + m2 * lc2 * g * (q[0] + q[1]).sin()
    }

    /// The constant coefficients of eq. (56), for [`Eq56Terms::terms`].
    pub fn eq56_terms(&self) -> Eq56Terms {
        Eq56Terms::new(self)
    }

    /// D(q), C(q, q̇)·q̇ and g(q) together, with one `sin_cos` per joint angle (same values as
    /// [`inertia`](Self::inertia), [`coriolis`](Self::coriolis), [`gravity`](Self::gravity) to
    /// rounding).
    pub fn terms(
        &self,
        q: &Vector2<f64>,
        qdot: &Vector2<f64>,
    ) -> (Matrix2<f64>, Vector2<f64>, Vector2<f64>) {
        self.eq56_terms().terms(&JointTrig::of(q), qdot)
    }

    /// Time derivative of D(q) along q̇ (used to check C against D: Ḋ − 2C is skew-symmetric).
    pub fn inertia_rate(&self, q: &Vector2<f64>, qdot: &Vector2<f64>) -> Matrix2<f64> {
        let h = self.coupling() * q[1].sin();
        Matrix2::new(-2.0 * h * qdot[1], -h * qdot[1], -h * qdot[1], 0.0)
    }
}

/// The coefficients of eq. (56) that do not depend on the state, computed once: the
/// integrator's hot path evaluates D, C·q̇ and g from them and a [`JointTrig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eq56Terms {
    /// D11 without its cos q2 part: m1·lc1² + m2·(l1² + lc2²) + I1 + I2.
    d11_0: f64,
    /// D12 without its cos q2 part: m2·lc2² + I2 (also D22).
    d22: f64,
    /// m2·l1·lc2: D11 has 2·this·cos q2, D12 this·cos q2, C ±this·sin q2.
    coupling: f64,
    /// (m1·lc1 + m2·l1)·g, the cos q1 coefficient of g1.
    g_c1: f64,
    /// m2·lc2·g, the cos(q1 + q2) coefficient of g1 and g2.
    g_c12: f64,
}

impl Eq56Terms {
    /// The coefficients for an arm.
    pub fn new(arm: &ArmDynamics) -> Self {
        let [m1, m2] = arm.links.mass_kg;
        let [l1, _] = arm.links.length_m;
        let [lc1, lc2] = arm.links.com_m;
        let [i1, i2] = arm.links.inertia_kgm2;
        let g = arm.gravity_mps2;
        Self {
            d11_0: m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2) + i1 + i2,
            d22: m2 * lc2 * lc2 + i2,
            coupling: arm.coupling(),
            g_c1: (m1 * lc1 + m2 * l1) * g,
            g_c12: m2 * lc2 * g,
        }
    }

    /// D(q), C(q, q̇)·q̇ and g(q) of eq. (56), from the sines and cosines of q.
    #[inline]
    pub fn terms(
        &self,
        trig: &JointTrig,
        qdot: &Vector2<f64>,
    ) -> (Matrix2<f64>, Vector2<f64>, Vector2<f64>) {
        let (_, c12) = trig.sum();
        let d12 = self.d22 + self.coupling * trig.c2;
        let d11 = self.d11_0 + 2.0 * self.coupling * trig.c2;
        let h = self.coupling * trig.s2;
        let c_qdot = Vector2::new(
            -h * qdot[1] * qdot[0] - h * (qdot[0] + qdot[1]) * qdot[1],
            h * qdot[0] * qdot[0],
        );
        let gravity = Vector2::new(self.g_c1 * trig.c1 + self.g_c12 * c12, self.g_c12 * c12);
        (Matrix2::new(d11, d12, d12, self.d22), c_qdot, gravity)
    }
}

/// Largest angle step, rad, that [`JointTrig::shifted`] takes by its series; a larger one is
/// evaluated directly. The integrator's stages step from q at the start of the period σ:
/// by at most σ·|q̇|, a few 1e-3 rad in the paper's runs (σ = 1 ms).
pub const SERIES_STEP_MAX_RAD: f64 = 1.0 / 64.0;

/// sin and cos of q1 and q2: every trigonometric value of eq. (56) follows from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTrig {
    pub s1: f64,
    pub c1: f64,
    pub s2: f64,
    pub c2: f64,
}

impl JointTrig {
    /// One `sin_cos` per joint angle.
    #[inline]
    pub fn of(q: &Vector2<f64>) -> Self {
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        Self { s1, c1, s2, c2 }
    }

    /// sin(q1 + q2), cos(q1 + q2) by the angle-sum identities.
    #[inline]
    pub fn sum(&self) -> (f64, f64) {
        (
            self.s1 * self.c2 + self.c1 * self.s2,
            self.c1 * self.c2 - self.s1 * self.s2,
        )
    }

    /// The values at q from those at q0 (`self`), for a small step δ = q − q0 (an RK4 stage from
    /// the period's start): the angle-sum identities with sin δ and cos δ − 1 by their series.
    /// A step larger than [`SERIES_STEP_MAX_RAD`] is evaluated directly ([`of`](Self::of)).
    #[inline]
    pub fn shifted(&self, q0: &Vector2<f64>, q: &Vector2<f64>) -> Self {
        let d = q - q0;
        if d.amax() > SERIES_STEP_MAX_RAD {
            return Self::of(q);
        }
        let (s1, c1) = rotate(self.s1, self.c1, d[0]);
        let (s2, c2) = rotate(self.s2, self.c2, d[1]);
        Self { s1, c1, s2, c2 }
    }
}

/// sin(a + δ), cos(a + δ) from s = sin a, c = cos a and a small δ (|δ| ≤ 1/64):
/// sin(a + δ) = s + (s·(cos δ − 1) + c·sin δ), cos(a + δ) = c + (c·(cos δ − 1) − s·sin δ).
/// The Taylor series stop at δ⁷ and δ⁸: the next terms are below 1e-20 of sin δ and cos δ − 1.
#[inline]
fn rotate(s: f64, c: f64, d: f64) -> (f64, f64) {
    const SIN: [f64; 3] = [-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0];
    const COS_M1: [f64; 4] = [-1.0 / 2.0, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0];
    let d2 = d * d;
    let sin_d = d + d * d2 * (SIN[0] + d2 * (SIN[1] + d2 * SIN[2]));
    let cos_d_m1 = d2 * (COS_M1[0] + d2 * (COS_M1[1] + d2 * (COS_M1[2] + d2 * COS_M1[3])));
    (
        s + (s * cos_d_m1 + c * sin_d),
        c + (c * cos_d_m1 - s * sin_d),
    )
}
