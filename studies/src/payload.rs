//! A payload at the end point: the real arm carries a point mass the controller does not know.
//!
//! `arm_plant_sim::arm_dynamics` uses, for link 2, its mass m2, the distance lc2 from joint 2 to
//! its centre of mass, and its inertia I2 about that centre (eq. 56: D22 = m2·lc2² + I2, the
//! coupling m2·l1·lc2, gravity m2·lc2·g). A point mass mp at the end point (distance l2 from
//! joint 2) makes link 2 a rigid body with
//!
//! - m2' = m2 + mp,
//! - lc2' = (m2·lc2 + mp·l2) / (m2 + mp) (first moment kept),
//! - I2' = I2 + m2·(lc2' − lc2)² + mp·(l2 − lc2')² (parallel axis theorem about the new centre),
//!
//! so that m2'·lc2' = m2·lc2 + mp·l2 and m2'·lc2'² + I2' = m2·lc2² + I2 + mp·l2² (the inertia
//! about joint 2): every term of eq. (56) gets exactly the point mass's contribution. Link 1 is
//! unchanged (its terms involve m2 only through m2·l1, which the new m2' covers).

use arm_plant_sim::arm_dynamics::LinkParams;

/// Link parameters of the arm carrying `payload_kg` at its end point (0 = unchanged).
pub fn with_payload(link: LinkParams, payload_kg: f64) -> LinkParams {
    if payload_kg == 0.0 {
        return link;
    }
    let (m2, c2, i2, l2) = (
        link.mass_kg[1],
        link.com_m[1],
        link.inertia_kgm2[1],
        link.length_m[1],
    );
    let mp = payload_kg;
    let m = m2 + mp;
    let c = (m2 * c2 + mp * l2) / m;
    let i = i2 + m2 * (c - c2).powi(2) + mp * (l2 - c).powi(2);
    let mut out = link;
    out.mass_kg[1] = m;
    out.com_m[1] = c;
    out.inertia_kgm2[1] = i;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use arm_plant_sim::arm_dynamics::ArmDynamics;
    use nalgebra::Vector2;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn zero_payload_is_the_identity() {
        let l = LinkParams::default();
        assert_eq!(with_payload(l, 0.0), l);
    }

    #[test]
    fn mass_first_and_second_moments_are_those_of_the_point_mass() {
        let l = LinkParams::default();
        for mp in [0.1, 1.0, 2.5, 5.0, 50.0] {
            let p = with_payload(l, mp);
            let (m2, c2, i2, l2) = (l.mass_kg[1], l.com_m[1], l.inertia_kgm2[1], l.length_m[1]);
            assert!(close(p.mass_kg[1], m2 + mp));
            assert!(close(p.mass_kg[1] * p.com_m[1], m2 * c2 + mp * l2));
            let about_joint = |m: f64, c: f64, i: f64| m * c * c + i;
            assert!(close(
                about_joint(p.mass_kg[1], p.com_m[1], p.inertia_kgm2[1]),
                about_joint(m2, c2, i2) + mp * l2 * l2
            ));
            assert!(p.com_m[1] > c2 && p.com_m[1] < l2);
            assert_eq!(p.mass_kg[0], l.mass_kg[0]);
            assert_eq!(p.com_m[0], l.com_m[0]);
            assert_eq!(p.inertia_kgm2[0], l.inertia_kgm2[0]);
            assert_eq!(p.length_m, l.length_m);
        }
    }

    /// The dynamics of the arm with the payload equal the bare arm's plus those of a point
    /// mass at the end point, P = (l1 c1 + l2 c12, l1 s1 + l2 s12): D_p = J^T mp J, g_p = mp g
    /// ∂y/∂q.
    #[test]
    fn dynamics_gain_exactly_the_point_mass_terms() {
        let l = LinkParams::default();
        let mp = 3.0;
        let g = 9.81;
        let bare = ArmDynamics {
            links: l,
            gravity_mps2: g,
        };
        let loaded = ArmDynamics {
            links: with_payload(l, mp),
            gravity_mps2: g,
        };
        let [l1, l2] = l.length_m;
        for (a, b) in [(0.0_f64, 0.0_f64), (0.3, 1.2), (-1.0, 2.5), (2.0, -0.7)] {
            let q = Vector2::new(a, b);
            let (s1, c1) = a.sin_cos();
            let (s12, c12) = (a + b).sin_cos();
            let j = nalgebra::Matrix2::new(
                -l1 * s1 - l2 * s12,
                -l2 * s12,
                l1 * c1 + l2 * c12,
                l2 * c12,
            );
            let d_point = j.transpose() * j * mp;
            let d = loaded.inertia(&q) - bare.inertia(&q);
            let g_point = Vector2::new(l1 * c1 + l2 * c12, l2 * c12) * (mp * g);
            let gv = loaded.gravity(&q) - bare.gravity(&q);
            for k in 0..4 {
                assert!(
                    (d[k] - d_point[k]).abs() < 1e-9,
                    "D at {q:?}: {d} vs {d_point}"
                );
            }
            for k in 0..2 {
                assert!((gv[k] - g_point[k]).abs() < 1e-9, "g at {q:?}");
            }
        }
    }
}
