//! A run as the figures and the report read it: its topic names ([`RunTopics`]), the channels a
//! bag holds of them, the link lengths from its metadata, and the end point of eq. (58).

use crate::error::{BagError, Result};
use crate::reader::Bag;
use crate::topics;

/// Topic names of a run (DESIGN.md, "Topics"; remappable).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunTopics {
    /// `sensor_msgs/msg/JointState` from the plant.
    pub joint_states: String,
    /// `std_msgs/msg/Float64MultiArray` from the controller.
    pub motor_voltages: String,
    /// `sensor_msgs/msg/JointState` with q_d, q̇_d, stamped like the state it answers.
    pub reference: String,
}

impl Default for RunTopics {
    fn default() -> Self {
        RunTopics {
            joint_states: topics::JOINT_STATES.to_owned(),
            motor_voltages: topics::MOTOR_VOLTAGES.to_owned(),
            reference: topics::REFERENCE.to_owned(),
        }
    }
}

/// Link lengths used when the bag's metadata gives none (DESIGN.md plant table: [1, 1] m).
pub const DEFAULT_LINK_LENGTHS: [f64; 2] = [1.0, 1.0];

/// End point P of the two-link arm, eq. (58):
/// P = [l1 cos q1 + l2 cos(q1+q2), l1 sin q1 + l2 sin(q1+q2)].
pub fn end_point(q: [f64; 2], l: [f64; 2]) -> [f64; 2] {
    [
        l[0] * q[0].cos() + l[1] * (q[0] + q[1]).cos(),
        l[0] * q[0].sin() + l[1] * (q[0] + q[1]).sin(),
    ]
}

/// Parses "[1, 1]", "1,1", "1 1" or a JSON array into two numbers.
fn parse_pair(s: &str) -> Option<[f64; 2]> {
    let inner = s.trim().trim_start_matches('[').trim_end_matches(']');
    let v: Vec<f64> = inner
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|p| !p.is_empty())
        .map(str::parse)
        .collect::<std::result::Result<_, _>>()
        .ok()?;
    match v.as_slice() {
        [a, b] if a.is_finite() && b.is_finite() && *a > 0.0 && *b > 0.0 => Some([*a, *b]),
        _ => None,
    }
}

/// Link lengths from the bag's metadata: any key `link.length_m` (or ending in
/// `.link.length_m`, e.g. `arm_plant_sim.link.length_m`) holding two positive numbers.
pub fn link_lengths_from_metadata(bag: &Bag) -> Option<[f64; 2]> {
    bag.metadata().iter().find_map(|m| {
        m.entries.iter().find_map(|(k, v)| {
            (k == "link.length_m" || k.ends_with(".link.length_m") || k.ends_with("/link.length_m"))
                .then(|| parse_pair(v))
                .flatten()
        })
    })
}

/// The run's topics that the bag holds, joint states first; a bag without joint states is an
/// error (the figures and the report need them).
pub fn run_channels<'t>(bag: &Bag, topics: &'t RunTopics) -> Result<Vec<&'t str>> {
    if bag.channel(&topics.joint_states).is_none() {
        return Err(BagError::MissingData(format!(
            "the bag has no {} topic (joint states)",
            topics.joint_states
        )));
    }
    Ok([
        &topics.joint_states,
        &topics.reference,
        &topics.motor_voltages,
    ]
    .into_iter()
    .filter(|t| bag.channel(t).is_some())
    .map(String::as_str)
    .collect())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn end_point_of_eq58() {
        let p = end_point([0.0, std::f64::consts::FRAC_PI_2], [1.0, 1.0]);
        assert!((p[0] - 1.0).abs() < 1e-15 && (p[1] - 1.0).abs() < 1e-15);
        let p = end_point([std::f64::consts::FRAC_PI_2, 0.0], [2.0, 0.5]);
        assert!(p[0].abs() < 1e-15 && (p[1] - 2.5).abs() < 1e-15);
    }

    #[test]
    fn pairs_parse() {
        assert_eq!(parse_pair("[1, 1]"), Some([1.0, 1.0]));
        assert_eq!(parse_pair("[0.5,2.0]"), Some([0.5, 2.0]));
        assert_eq!(parse_pair("0.5 2"), Some([0.5, 2.0]));
        assert_eq!(parse_pair("[1]"), None);
        assert_eq!(parse_pair("[1, -1]"), None);
        assert_eq!(parse_pair("abc"), None);
    }
}
