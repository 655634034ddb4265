//! End-point kinematics of the two-link arm: P = [l1 cos q1 + l2 cos(q1+q2), l1 sin q1 + l2 sin(q1+q2)]
//! (the form of eq. 58).

use crate::PlantError;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Which of the two inverse-kinematics solutions to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ElbowBranch {
    /// q2 ≥ 0 (the default: P = [1, 1] gives q = [0, π/2]).
    #[default]
    Q2Positive,
    /// q2 ≤ 0.
    Q2Negative,
}

/// End point P(q), m.
pub fn forward(length_m: [f64; 2], q: &Vector2<f64>) -> Vector2<f64> {
    let [l1, l2] = length_m;
    Vector2::new(
        l1 * q[0].cos() + l2 * (q[0] + q[1]).cos(),
        l1 * q[0].sin() + l2 * (q[0] + q[1]).sin(),
    )
}

/// Joint angles that put the end point at `p`, on the chosen elbow branch.
pub fn inverse(
    length_m: [f64; 2],
    p: &Vector2<f64>,
    branch: ElbowBranch,
) -> Result<Vector2<f64>, PlantError> {
    let [l1, l2] = length_m;
    let r2 = p.norm_squared();
    let (min_m, max_m) = ((l1 - l2).abs(), l1 + l2);
    let r = r2.sqrt();
    if !(r.is_finite() && r >= min_m - 1e-12 && r <= max_m + 1e-12) {
        return Err(PlantError::Unreachable {
            x_m: p[0],
            y_m: p[1],
            min_m,
            max_m,
        });
    }
    let c2 = ((r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
    let q2 = match branch {
        ElbowBranch::Q2Positive => c2.acos(),
        ElbowBranch::Q2Negative => -c2.acos(),
    };
    let q1 = p[1].atan2(p[0]) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
    Ok(Vector2::new(q1, q2))
}
