//! A DDS publisher's QoS as the bag records it: ros2-client's profile mapped onto
//! [`bags::qos::QosProfile`], whose [`bags::qos::offered_qos_yaml`] writes rosbag2's
//! `offered_qos_profiles` text.

use bags::qos::{Durability, History, Liveliness, QosProfile, Reliability};
use ros2_client::qos::{
    Durability as RosDurability, History as RosHistory, Liveliness as RosLiveliness,
    Reliability as RosReliability,
};

/// The policies of a ros2-client profile that a bag records.
pub fn from_ros(q: &ros2_client::QosProfile) -> QosProfile {
    QosProfile {
        history: match q.history {
            RosHistory::KeepLast { depth } => {
                History::KeepLast(u32::try_from(depth).unwrap_or(u32::MAX))
            }
            RosHistory::KeepAll => History::KeepAll,
        },
        reliability: match q.reliability {
            RosReliability::Reliable { .. } => Reliability::Reliable,
            RosReliability::BestEffort => Reliability::BestEffort,
        },
        durability: match q.durability {
            RosDurability::Volatile => Durability::Volatile,
            RosDurability::TransientLocal => Durability::TransientLocal,
        },
        deadline: q.deadline,
        lifespan: q.lifespan,
        liveliness: match q.liveliness {
            RosLiveliness::Automatic => Liveliness::Automatic,
            RosLiveliness::ManualByTopic => Liveliness::ManualByTopic,
        },
        liveliness_lease: q.liveliness_lease,
    }
}

/// The `offered_qos_profiles` of a topic with these publishers (one list entry each; `[]` and a
/// newline for none, as the recorder has always written it).
pub fn offered_qos_yaml(profiles: &[ros2_client::QosProfile]) -> String {
    if profiles.is_empty() {
        return "[]\n".to_string();
    }
    let plain: Vec<QosProfile> = profiles.iter().map(from_ros).collect();
    bags::qos::offered_qos_yaml(&plain)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use rodr_ros::qos::{clock_qos, joint_states_qos};
    use serde_yaml::Value;
    use std::time::Duration;

    #[test]
    fn offered_qos_is_rosbag2_v9_yaml() {
        let text = offered_qos_yaml(&[joint_states_qos()]);
        let v: Value = serde_yaml::from_str(&text).unwrap();
        let list = v.as_sequence().unwrap();
        assert_eq!(list.len(), 1);
        let m = &list[0];
        assert_eq!(m["history"], Value::from("keep_last"));
        assert_eq!(m["depth"], Value::from(10));
        assert_eq!(m["reliability"], Value::from("reliable"));
        assert_eq!(m["durability"], Value::from("volatile"));
        assert_eq!(m["liveliness"], Value::from("automatic"));
        assert_eq!(m["avoid_ros_namespace_conventions"], Value::from(false));
        for k in ["deadline", "lifespan", "liveliness_lease_duration"] {
            assert_eq!(m[k]["sec"], Value::from(9_223_372_036u64), "{k}");
            assert_eq!(m[k]["nsec"], Value::from(854_775_807u64), "{k}");
        }
        assert_eq!(text, bags::qos::default_offered_qos_yaml(10));
    }

    #[test]
    fn offered_qos_other_values() {
        let q = ros2_client::QosProfile::subscription_default()
            .durability(RosDurability::TransientLocal)
            .history(RosHistory::KeepAll)
            .deadline(Some(Duration::new(1, 500)));
        let text = offered_qos_yaml(&[q, clock_qos()]);
        let v: Value = serde_yaml::from_str(&text).unwrap();
        let list = v.as_sequence().unwrap();
        assert_eq!(list.len(), 2);
        assert_eq!(list[0]["history"], Value::from("keep_all"));
        assert_eq!(list[0]["reliability"], Value::from("best_effort"));
        assert_eq!(list[0]["durability"], Value::from("transient_local"));
        assert_eq!(list[0]["deadline"]["sec"], Value::from(1));
        assert_eq!(list[0]["deadline"]["nsec"], Value::from(500));
        assert_eq!(list[1]["depth"], Value::from(1));
        assert_eq!(offered_qos_yaml(&[]), "[]\n");
    }
}
