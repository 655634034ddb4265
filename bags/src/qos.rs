//! The `offered_qos_profiles` channel metadata that rosbag2 writes and `ros2 bag play` reads
//! (docs/notes/mcap-rosbag2.md: rosbag2 v9 writes the policies as strings).

use std::time::Duration;

/// History policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum History {
    /// Keep the last `depth` samples.
    KeepLast(u32),
    /// Keep all samples.
    KeepAll,
}

/// Reliability policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reliability {
    /// Reliable.
    Reliable,
    /// Best effort.
    BestEffort,
}

/// Durability policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    /// Volatile.
    Volatile,
    /// Transient local (late joiners get the history).
    TransientLocal,
}

/// Liveliness policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Liveliness {
    /// Asserted by the middleware.
    Automatic,
    /// Asserted by the publisher, per topic.
    ManualByTopic,
}

/// One publisher's offered QoS, as the bag records it. A duration of `None` is infinite (the ROS
/// 2 default, which rodr's nodes use).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QosProfile {
    /// History policy and depth.
    pub history: History,
    /// Reliability policy.
    pub reliability: Reliability,
    /// Durability policy.
    pub durability: Durability,
    /// Deadline.
    pub deadline: Option<Duration>,
    /// Lifespan.
    pub lifespan: Option<Duration>,
    /// Liveliness policy.
    pub liveliness: Liveliness,
    /// Liveliness lease duration.
    pub liveliness_lease: Option<Duration>,
}

impl QosProfile {
    /// Reliable, volatile, keep last `depth`: DESIGN.md's QoS for `/joint_states` and
    /// `/motor_voltages` (depth 10), `/clock` (depth 1).
    pub const fn reliable_volatile(depth: u32) -> QosProfile {
        QosProfile {
            history: History::KeepLast(depth),
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            deadline: None,
            lifespan: None,
            liveliness: Liveliness::Automatic,
            liveliness_lease: None,
        }
    }
}

/// rosbag2's infinite duration.
const INFINITE: (u64, u32) = (9_223_372_036, 854_775_807);

fn duration_yaml(key: &str, d: Option<Duration>) -> String {
    let (sec, nsec) = d.map_or(INFINITE, |d| (d.as_secs(), d.subsec_nanos()));
    format!("  {key}:\n    sec: {sec}\n    nsec: {nsec}\n")
}

/// The rosbag2 v9 (Jazzy) `offered_qos_profiles` YAML for these profiles: a list with one map per
/// publisher, enum values as strings (`keep_last`, `reliable`, `volatile`, `automatic`),
/// infinite durations as `sec: 9223372036, nsec: 854775807`; `[]` for none.
pub fn offered_qos_yaml(profiles: &[QosProfile]) -> String {
    if profiles.is_empty() {
        return "[]".to_owned();
    }
    let mut out = String::new();
    for qos in profiles {
        let (history, depth) = match qos.history {
            History::KeepLast(depth) => ("keep_last", depth),
            History::KeepAll => ("keep_all", 0),
        };
        let reliability = match qos.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        };
        let durability = match qos.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient_local",
        };
        let liveliness = match qos.liveliness {
            Liveliness::Automatic => "automatic",
            Liveliness::ManualByTopic => "manual_by_topic",
        };
        out.push_str(&format!(
            "- history: {history}\n  depth: {depth}\n  reliability: {reliability}\n  \
             durability: {durability}\n"
        ));
        out.push_str(&duration_yaml("deadline", qos.deadline));
        out.push_str(&duration_yaml("lifespan", qos.lifespan));
        out.push_str(&format!("  liveliness: {liveliness}\n"));
        out.push_str(&duration_yaml(
            "liveliness_lease_duration",
            qos.liveliness_lease,
        ));
        out.push_str("  avoid_ros_namespace_conventions: false\n");
    }
    out
}

/// The YAML for one reliable, volatile, keep-last-`depth` publisher.
pub fn default_offered_qos_yaml(depth: u32) -> String {
    offered_qos_yaml(&[QosProfile::reliable_volatile(depth)])
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn yaml_parses_and_has_the_v9_fields() {
        let y = offered_qos_yaml(&[
            QosProfile::reliable_volatile(10),
            QosProfile {
                history: History::KeepAll,
                reliability: Reliability::BestEffort,
                durability: Durability::TransientLocal,
                deadline: Some(Duration::new(1, 500)),
                ..QosProfile::reliable_volatile(0)
            },
        ]);
        let v: serde_yaml::Value = serde_yaml::from_str(&y).unwrap();
        let list = v.as_sequence().unwrap();
        assert_eq!(list.len(), 2);
        assert_eq!(list[0]["history"].as_str(), Some("keep_last"));
        assert_eq!(list[0]["depth"].as_u64(), Some(10));
        assert_eq!(list[0]["reliability"].as_str(), Some("reliable"));
        assert_eq!(list[0]["durability"].as_str(), Some("volatile"));
        assert_eq!(list[0]["deadline"]["sec"].as_i64(), Some(9_223_372_036));
        assert_eq!(list[0]["lifespan"]["nsec"].as_u64(), Some(854_775_807));
        assert_eq!(list[0]["liveliness"].as_str(), Some("automatic"));
        assert_eq!(
            list[0]["avoid_ros_namespace_conventions"].as_bool(),
            Some(false)
        );
        assert_eq!(list[1]["history"].as_str(), Some("keep_all"));
        assert_eq!(list[1]["reliability"].as_str(), Some("best_effort"));
        assert_eq!(list[1]["durability"].as_str(), Some("transient_local"));
        assert_eq!(list[1]["deadline"]["sec"].as_u64(), Some(1));
        assert_eq!(list[1]["deadline"]["nsec"].as_u64(), Some(500));
        assert_eq!(offered_qos_yaml(&[]), "[]");
    }

    #[test]
    fn default_yaml_is_rosbag2_v9_text() {
        let inf = "    sec: 9223372036\n    nsec: 854775807\n";
        let want = format!(
            "- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n  \
             deadline:\n{inf}  lifespan:\n{inf}  liveliness: automatic\n  \
             liveliness_lease_duration:\n{inf}  avoid_ros_namespace_conventions: false\n"
        );
        assert_eq!(default_offered_qos_yaml(10), want);
    }
}
