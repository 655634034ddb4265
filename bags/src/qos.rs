//! The `offered_qos_profiles` channel metadata that rosbag2 writes and `ros2 bag play` reads
//! (docs/notes/mcap-rosbag2.md: rosbag2 v9 writes the policies as strings).

use ros2_client::qos::{Durability as RosDurability, History as RosHistory, WhenFull};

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

/// One publisher's offered QoS, as far as the bag records it. Deadline, lifespan and liveliness
/// lease are infinite and liveliness is automatic (the ROS 2 defaults, which rodr's nodes use).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QosProfile {
    /// History policy and depth.
    pub history: History,
    /// Reliability policy.
    pub reliability: Reliability,
    /// Durability policy.
    pub durability: Durability,
}

impl QosProfile {
    /// Reliable, volatile, keep last `depth`: DESIGN.md's QoS for `/joint_states` and
    /// `/motor_voltages` (depth 10), `/clock` (depth 1).
    pub const fn reliable_volatile(depth: u32) -> QosProfile {
        QosProfile {
            history: History::KeepLast(depth),
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
        }
    }
}

impl QosProfile {
    /// The same policies as a ros2-client profile: deadline, lifespan and liveliness lease
    /// infinite, liveliness automatic; a reliable writer's `WhenFull` (not part of the bag's
    /// record) is [`WhenFull::Fail`], as rodr's own writers use.
    pub fn to_ros(&self) -> ros2_client::QosProfile {
        let q = ros2_client::QosProfile::subscription_default();
        let q = match self.history {
            History::KeepLast(depth) => q.history(RosHistory::KeepLast {
                depth: depth as usize,
            }),
            History::KeepAll => q.history(RosHistory::KeepAll),
        };
        let q = match self.reliability {
            Reliability::Reliable => q.reliability_reliable(WhenFull::Fail),
            Reliability::BestEffort => q.reliability_best_effort(),
        };
        match self.durability {
            Durability::Volatile => q.durability(RosDurability::Volatile),
            Durability::TransientLocal => q.durability(RosDurability::TransientLocal),
        }
    }
}

/// The rosbag2 v9 `offered_qos_profiles` YAML for these profiles (one list entry per publisher),
/// written by [`rodr_ros::qos::offered_qos_yaml_list`]; `[]` for none.
pub fn offered_qos_yaml(profiles: &[QosProfile]) -> String {
    if profiles.is_empty() {
        return "[]".to_owned();
    }
    let ros: Vec<ros2_client::QosProfile> = profiles.iter().map(QosProfile::to_ros).collect();
    rodr_ros::qos::offered_qos_yaml_list(&ros)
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
