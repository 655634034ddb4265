//! Real-time tracking measured from the ground truth: every joint state the plant published (its
//! true state at the instant of its stamp) against the desired path q_d at that same instant.
//!
//! The controller stamps each `/rodr_controller/reference` with the ROS-time instant its q_d, q̇_d
//! are evaluated for. q_d at a state's stamp is the cubic Hermite interpolation of the two
//! references around it (exact at a reference's own stamp, O(Δt⁴) between them), so a state the
//! controller did not answer is still measured, and a controller whose time runs off the plant's
//! shows as error instead of being hidden by pairing. States outside the references' span are
//! left out (before the controller's first answer, after its last).
//!
//! The voltage of a row is the newest command the recorder had received before the next joint
//! state (the command in force over the period that follows), or the previous row's.

use nalgebra::Vector2;

use crate::recorded::{self, Recorded};

/// One sample of a real-time run: t from the first reference's stamp, q, q_d at the same
/// instant, the command in force.
pub type Row = (f64, Vector2<f64>, Vector2<f64>, Vector2<f64>);

/// A reference as the interpolation needs it.
#[derive(Debug, Clone, Copy)]
struct Knot {
    stamp_ns: i64,
    q_rad: [f64; 2],
    qdot_radps: [f64; 2],
}

/// Cubic Hermite interpolation of q between knots `a` and `b` at `t_ns` (a ≤ t ≤ b).
fn hermite(a: &Knot, b: &Knot, t_ns: i64) -> [f64; 2] {
    let h = (b.stamp_ns - a.stamp_ns) as f64 * 1e-9;
    if h <= 0.0 {
        return a.q_rad;
    }
    let s = (t_ns - a.stamp_ns) as f64 * 1e-9 / h;
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    std::array::from_fn(|j| {
        h00 * a.q_rad[j] + h10 * h * a.qdot_radps[j] + h01 * b.q_rad[j] + h11 * h * b.qdot_radps[j]
    })
}

/// The references sorted by stamp, one per stamp (the newest wins).
fn knots(rec: &Recorded, joint_names: &[String]) -> Vec<Knot> {
    let mut knots: Vec<Knot> = rec
        .references
        .iter()
        .filter_map(|r| recorded::extract(joint_names, &r.msg).ok())
        .map(|m| Knot {
            stamp_ns: m.stamp_ns,
            q_rad: m.q_rad,
            qdot_radps: m.qdot_radps,
        })
        .collect();
    knots.sort_by_key(|k| k.stamp_ns);
    knots.dedup_by_key(|k| k.stamp_ns);
    knots
}

/// q_d at `t_ns`, or None outside the knots' span.
fn desired_at(knots: &[Knot], t_ns: i64) -> Option<[f64; 2]> {
    let i = knots.partition_point(|k| k.stamp_ns <= t_ns);
    let a = knots.get(i.checked_sub(1)?)?;
    if a.stamp_ns == t_ns {
        return Some(a.q_rad);
    }
    let b = knots.get(i)?;
    Some(hermite(a, b, t_ns))
}

/// Rows of a real-time run (see the module doc); the number of joint states left out goes to
/// `left_out`.
pub fn realtime_rows(rec: &Recorded, joint_names: &[String], left_out: &mut u64) -> Vec<Row> {
    let knots = knots(rec, joint_names);
    let Some(origin) = knots.first().map(|k| k.stamp_ns) else {
        *left_out += rec.states.len() as u64;
        return Vec::new();
    };
    let mut rows = Vec::with_capacity(rec.states.len());
    let mut vi = 0usize;
    let mut v_in_force: Option<Vector2<f64>> = None;
    for (i, s) in rec.states.iter().enumerate() {
        let next_log = rec.states.get(i + 1).map_or(u64::MAX, |n| n.log_time_ns);
        while let Some(v) = rec.voltages.get(vi).filter(|v| v.log_time_ns < next_log) {
            if let [v1, v2] = v.msg.data[..] {
                v_in_force = Some(Vector2::new(v1, v2));
            }
            vi += 1;
        }
        let m = recorded::extract(joint_names, &s.msg).ok();
        let q_d = m.and_then(|m| desired_at(&knots, m.stamp_ns));
        match (m, q_d, v_in_force) {
            (Some(m), Some(q_d), Some(v)) => rows.push((
                (m.stamp_ns - origin) as f64 * 1e-9,
                Vector2::from(m.q_rad),
                Vector2::from(q_d),
                v,
            )),
            _ => *left_out += 1,
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    fn knot(t_s: f64, f: impl Fn(f64) -> (f64, f64)) -> Knot {
        let (q, qd) = f(t_s);
        Knot {
            stamp_ns: (t_s * 1e9).round() as i64,
            q_rad: [q, -q],
            qdot_radps: [qd, -qd],
        }
    }

    #[test]
    fn hermite_is_exact_at_knots_and_close_between() {
        let path = |t: f64| ((2.0 * t).sin(), 2.0 * (2.0 * t).cos());
        let knots: Vec<Knot> = (0..100).map(|i| knot(i as f64 * 1e-3, path)).collect();
        assert_eq!(desired_at(&knots, knots[7].stamp_ns), Some(knots[7].q_rad));
        let t = 0.0305;
        let q = desired_at(&knots, (t * 1e9) as i64).expect("inside the span");
        assert!(
            (q[0] - path(t).0).abs() < 1e-12,
            "{} vs {}",
            q[0],
            path(t).0
        );
        assert!((q[1] + path(t).0).abs() < 1e-12);
        assert_eq!(desired_at(&knots, -1), None);
        assert_eq!(desired_at(&knots, knots[99].stamp_ns + 1), None);
    }
}
