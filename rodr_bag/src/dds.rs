//! DDS pieces shared by `record` and `play`: the topic table, ROS ↔ DDS names, QoS from a bag's
//! `offered_qos_profiles`. The player's raw writer is [`rodr_ros::RawPublisher`] (it reports
//! its matched readers and waits for acknowledgements).

use std::time::Duration;

use msgs::{Clock, Float64MultiArray, JointState, Log, ParameterEvent, RosMessage};
use rodr_ros::qos;
use ros2_client::{
    qos::{Durability, History, Reliability, WhenFull},
    QosProfile,
};
use rustdds::discovery::DiscoveredWriterData;

/// `/parameter_events` as ros2-client offers it: reliable, transient local, keep last 1.
pub const fn parameter_events_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `/rosout` as ros2-client offers it: reliable, transient local, keep last 1, lifespan 10 s.
pub const fn rosout_qos() -> QosProfile {
    parameter_events_qos().lifespan(Some(Duration::from_secs(10)))
}

/// A topic the recorder knows: name, ROS type, the QoS its publishers offer and the QoS the
/// recorder reads it with.
#[derive(Debug, Clone)]
pub struct KnownTopic {
    /// ROS name.
    pub name: &'static str,
    /// ROS type `pkg/msg/Type`.
    pub ros_type: &'static str,
    /// What the publishers offer (DESIGN.md topic table; ros2-client for the last two).
    pub qos: QosProfile,
    /// What the recorder's reader requests: no more than any usual writer offers
    /// (`/parameter_events` volatile: rclcpp and rclpy offer it volatile).
    pub reader_qos: QosProfile,
}

impl KnownTopic {
    fn new(name: &'static str, ros_type: &'static str, qos: QosProfile) -> Self {
        KnownTopic {
            name,
            ros_type,
            reader_qos: qos.clone(),
            qos,
        }
    }
}

/// The topics `rodr-bag record` records by default (DESIGN.md, "Topics").
pub fn default_topics() -> Vec<KnownTopic> {
    let mut parameter_events = KnownTopic::new(
        "/parameter_events",
        ParameterEvent::ROS_TYPE,
        parameter_events_qos(),
    );
    parameter_events.reader_qos = parameter_events_qos().durability(Durability::Volatile);
    vec![
        KnownTopic::new(
            bags::topics::JOINT_STATES,
            JointState::ROS_TYPE,
            qos::joint_states_qos(),
        ),
        KnownTopic::new(
            bags::topics::MOTOR_VOLTAGES,
            Float64MultiArray::ROS_TYPE,
            qos::motor_voltages_qos(),
        ),
        KnownTopic::new(bags::topics::CLOCK, Clock::ROS_TYPE, qos::clock_qos()),
        KnownTopic::new(
            bags::topics::REFERENCE,
            JointState::ROS_TYPE,
            qos::reference_qos(),
        ),
        parameter_events,
        KnownTopic::new("/rosout", Log::ROS_TYPE, rosout_qos()),
    ]
}

/// ROS name → DDS topic name: `/joint_states` → `rt/joint_states`.
pub fn dds_topic_name(ros_name: &str) -> String {
    format!("rt/{}", ros_name.trim_start_matches('/'))
}

/// Why a reader with `reader` QoS cannot match the discovered writer `w` (DDS's request/offer
/// rule for reliability and durability), if it cannot.
pub fn incompatible(reader: &QosProfile, w: &DiscoveredWriterData) -> Option<String> {
    let d = &w.publication_topic_data;
    let writer_reliable = matches!(
        d.reliability,
        Some(rustdds::policy::Reliability::Reliable { .. })
    );
    if is_reliable(reader) && !writer_reliable {
        return Some("best effort to this reliable reader".to_owned());
    }
    let writer_durable = !matches!(
        d.durability,
        None | Some(rustdds::policy::Durability::Volatile)
    );
    if reader.durability != Durability::Volatile && !writer_durable {
        return Some("volatile to this transient-local reader".to_owned());
    }
    None
}

/// DDS topic name → ROS name: `rt/joint_states` → `/joint_states`; `None` for services
/// (`rq/`, `rr/`) and DDS-only topics.
pub fn ros_topic_name(dds_name: &str) -> Option<String> {
    if let Some(rest) = dds_name.strip_prefix("rt/") {
        return Some(format!("/{rest}"));
    }
    (dds_name.starts_with('/') && dds_name.len() > 1).then(|| dds_name.to_owned())
}

/// DDS type name → ROS type: `sensor_msgs::msg::dds_::JointState_` → `sensor_msgs/msg/JointState`.
pub fn ros_type_name(dds_type: &str) -> Option<String> {
    let parts: Vec<&str> = dds_type.split("::").collect();
    match parts.as_slice() {
        [pkg, "msg", "dds_", name] if !pkg.is_empty() && name.len() > 1 => {
            Some(format!("{pkg}/msg/{}", name.strip_suffix('_')?))
        }
        _ => None,
    }
}

fn yaml_int(v: &serde_yaml::Value) -> Option<i64> {
    v.as_i64()
}

/// The QoS to republish a topic with, from its `offered_qos_profiles` (rosbag2 v9 strings or
/// the older integers; the first profile): reliability, durability, history and depth. Writers
/// never block ([`WhenFull::Fail`]: the player retries). Without usable YAML: reliable,
/// volatile, keep last 10 (DESIGN.md's topic QoS).
pub fn qos_from_offered(yaml: Option<&str>) -> QosProfile {
    let default = qos::joint_states_qos();
    let Some(text) = yaml else { return default };
    let Ok(v) = serde_yaml::from_str::<serde_yaml::Value>(text) else {
        return default;
    };
    let Some(p) = v.as_sequence().and_then(|s| s.first()) else {
        return default;
    };
    let mut q = default;
    let word = |k: &str| {
        p.get(k)
            .and_then(|x| x.as_str())
            .map(str::to_ascii_lowercase)
    };
    let num = |k: &str| p.get(k).and_then(yaml_int);
    match (word("reliability").as_deref(), num("reliability")) {
        (Some("best_effort"), _) | (_, Some(2)) => q = q.reliability_best_effort(),
        _ => {}
    }
    match (word("durability").as_deref(), num("durability")) {
        (Some("transient_local"), _) | (_, Some(1)) => q = q.durability(Durability::TransientLocal),
        _ => {}
    }
    let depth = num("depth")
        .and_then(|d| usize::try_from(d).ok())
        .unwrap_or(10);
    match (word("history").as_deref(), num("history")) {
        (Some("keep_all"), _) | (_, Some(2)) => q = q.history(History::KeepAll),
        _ => {
            q = q.history(History::KeepLast {
                depth: depth.max(1),
            })
        }
    }
    q
}

/// `q` with a deep keep-last history, for a recorder's reader: samples wait in the reader's
/// cache until the recorder takes them, and a shallow cache would drop some when the recorder
/// is descheduled.
pub fn deep_reader(q: &QosProfile, depth: usize) -> QosProfile {
    q.clone().history(History::KeepLast { depth })
}

/// Is `q` reliable?
pub fn is_reliable(q: &QosProfile) -> bool {
    matches!(q.reliability, Reliability::Reliable { .. })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(ros_topic_name("rt/joint_states").unwrap(), "/joint_states");
        assert_eq!(
            ros_topic_name("rt/rodr_controller/reference").unwrap(),
            "/rodr_controller/reference"
        );
        assert_eq!(ros_topic_name("rq/x/get_parametersRequest"), None);
        assert_eq!(ros_topic_name("ros_discovery_info"), None);
        assert_eq!(
            ros_type_name("sensor_msgs::msg::dds_::JointState_").unwrap(),
            "sensor_msgs/msg/JointState"
        );
        assert_eq!(
            ros_type_name("rcl_interfaces::srv::dds_::GetParameters_Request_"),
            None
        );
    }

    #[test]
    fn qos_from_bags() {
        let q = qos_from_offered(Some(&crate::qos::offered_qos_yaml(&[qos::clock_qos()])));
        assert!(is_reliable(&q));
        assert_eq!(q.history, History::KeepLast { depth: 1 });
        assert_eq!(q.durability, Durability::Volatile);
        let q = qos_from_offered(Some(&crate::qos::offered_qos_yaml(&[rosout_qos()])));
        assert_eq!(q.durability, Durability::TransientLocal);
        // rosbag2 v8 and older: integers.
        let old = "- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n";
        let q = qos_from_offered(Some(old));
        assert!(!is_reliable(&q));
        assert_eq!(q.durability, Durability::TransientLocal);
        assert_eq!(q.history, History::KeepLast { depth: 5 });
        let q = qos_from_offered(Some("not: [yaml"));
        assert!(is_reliable(&q));
        assert_eq!(q.history, History::KeepLast { depth: 10 });
        assert_eq!(
            qos_from_offered(None).history,
            History::KeepLast { depth: 10 }
        );
    }
}
