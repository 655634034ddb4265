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

    /// D(q), C(q, q̇)·q̇ and g(q) together, with each trigonometric function evaluated once (the
    /// integrator's hot path; same values as [`inertia`](Self::inertia), [`coriolis`](Self::coriolis),
    /// [`gravity`](Self::gravity)).
    #[inline]
    pub fn terms(
        &self,
        q: &Vector2<f64>,
        qdot: &Vector2<f64>,
    ) -> (Matrix2<f64>, Vector2<f64>, Vector2<f64>) {
        let [m1, m2] = self.links.mass_kg;
        let [l1, _] = self.links.length_m;
        let [lc1, lc2] = self.links.com_m;
        let [i1, i2] = self.links.inertia_kgm2;
        let g = self.gravity_mps2;
        let (s2, c2) = q[1].sin_cos();
        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        let d11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
        let d12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let d22 = m2 * lc2 * lc2 + i2;
        let h = self.coupling() * s2;
        let c_qdot = Vector2::new(
            -h * qdot[1] * qdot[0] - h * (qdot[0] + qdot[1]) * qdot[1],
            h * qdot[0] * qdot[0],
        );
        let grav = Vector2::new(
            (m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12,
            m2 * lc2 * g * c12,
        );
        (Matrix2::new(d11, d12, d12, d22), c_qdot, grav)
    }

    /// Time derivative of D(q) along q̇ (used to check C against D: Ḋ − 2C is skew-symmetric).
    pub fn inertia_rate(&self, q: &Vector2<f64>, qdot: &Vector2<f64>) -> Matrix2<f64> {
        let h = self.coupling() * q[1].sin();
        Matrix2::new(-2.0 * h * qdot[1], -h * qdot[1], -h * qdot[1], 0.0)
    }
}
