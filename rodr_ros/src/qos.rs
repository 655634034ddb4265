//! QoS profiles of DESIGN.md's topic table, and rosbag2's `offered_qos_profiles` text.
//!
//! Every writer here is reliable with [`WhenFull::Fail`]: RustDDS's reliable `publish()` waits
//! up to `max_blocking_time` (ros2-client's default: 100 ms) when its send window (8192
//! unacknowledged samples, RustDDS's `DEFAULT_WRITER_MAX_SAMPLES`; independent of the history
//! depth) is full. `Fail` makes it return `WriteError::WouldBlock` at once instead, so the
//! control loop never blocks (DESIGN.md: "the publisher must never block the control loop");
//! the caller counts such failures. The reliability kind is what matching looks at, so these
//! profiles also suit the subscriptions of the same topics. `tests/dds_probe.rs` reproduces
//! the trap with a reader whose process is stopped: after 8192 unacknowledged samples each
//! `Fail` publish returns `WouldBlock` in microseconds, while the default waits 100 ms. Before
//! any reliable reader matches, a volatile writer keeps only its history depth and never
//! refuses.

use std::time::Duration;

use ros2_client::{
    qos::{Durability, History, Liveliness, Reliability, WhenFull},
    QosProfile,
};

const fn reliable_volatile(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// `/joint_states`: reliable, volatile, keep last 10, non-blocking writer.
pub const fn joint_states_qos() -> QosProfile {
    reliable_volatile(10)
}

/// `/motor_voltages`: reliable, volatile, keep last 10, non-blocking writer.
pub const fn motor_voltages_qos() -> QosProfile {
    reliable_volatile(10)
}

/// `/clock`: reliable (matches reliable and best-effort readers), volatile, keep last 1.
pub const fn clock_qos() -> QosProfile {
    reliable_volatile(1)
}

/// `/rodr_controller/reference`: reliable, volatile, keep last 10, non-blocking writer.
pub const fn reference_qos() -> QosProfile {
    reliable_volatile(10)
}

/// rosbag2 writes an infinite duration as this many seconds and nanoseconds.
const INFINITE: (u64, u32) = (9_223_372_036, 854_775_807);

fn duration_yaml(key: &str, d: Option<Duration>) -> String {
    let (sec, nsec) = d.map_or(INFINITE, |d| (d.as_secs(), d.subsec_nanos()));
    format!("  {key}:\n    sec: {sec}\n    nsec: {nsec}\n")
}

/// The `offered_qos_profiles` metadata of a topic with one publisher using `qos`, in rosbag2's
/// v9 (Jazzy) form: a YAML list with one map, enum values as strings (`keep_last`, `reliable`,
/// `volatile`, `automatic`), infinite durations as `sec: 9223372036, nsec: 854775807`.
pub fn offered_qos_yaml(qos: &QosProfile) -> String {
    offered_qos_yaml_list(std::slice::from_ref(qos))
}

/// Like [`offered_qos_yaml`], for a topic with several publishers (one list entry each).
pub fn offered_qos_yaml_list(profiles: &[QosProfile]) -> String {
    if profiles.is_empty() {
        return "[]\n".to_string();
    }
    let mut out = String::new();
    for qos in profiles {
        let (history, depth) = match qos.history {
            History::KeepLast { depth } => ("keep_last", depth),
            History::KeepAll => ("keep_all", 0),
        };
        let reliability = match qos.reliability {
            Reliability::Reliable { .. } => "reliable",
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

#[cfg(test)]
mod tests {
    use serde_yaml::Value;

    use super::*;

    #[test]
    fn profiles_follow_the_design_table() {
        for (q, depth) in [
            (joint_states_qos(), 10),
            (motor_voltages_qos(), 10),
            (reference_qos(), 10),
            (clock_qos(), 1),
        ] {
            assert_eq!(
                q.reliability,
                Reliability::Reliable {
                    when_full: WhenFull::Fail
                }
            );
            assert_eq!(q.durability, Durability::Volatile);
            assert_eq!(q.history, History::KeepLast { depth });
        }
    }

    #[test]
    fn fail_maps_to_zero_max_blocking_time() {
        let dds: rustdds::QosPolicies = (&joint_states_qos()).into();
        assert_eq!(
            dds.reliable_max_blocking_time(),
            Some(rustdds::Duration::ZERO)
        );
    }

    #[test]
    fn offered_qos_is_rosbag2_v9_yaml() {
        let text = offered_qos_yaml(&joint_states_qos());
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
        assert!(
            text.starts_with("- history: keep_last\n  depth: 10\n"),
            "{text}"
        );
    }

    #[test]
    fn offered_qos_other_values() {
        let q = QosProfile::subscription_default()
            .durability(Durability::TransientLocal)
            .history(History::KeepAll)
            .deadline(Some(Duration::new(1, 500)));
        let text = offered_qos_yaml_list(&[q, clock_qos()]);
        let v: Value = serde_yaml::from_str(&text).unwrap();
        let list = v.as_sequence().unwrap();
        assert_eq!(list.len(), 2);
        assert_eq!(list[0]["history"], Value::from("keep_all"));
        assert_eq!(list[0]["reliability"], Value::from("best_effort"));
        assert_eq!(list[0]["durability"], Value::from("transient_local"));
        assert_eq!(list[0]["deadline"]["sec"], Value::from(1));
        assert_eq!(list[0]["deadline"]["nsec"], Value::from(500));
        assert_eq!(list[1]["depth"], Value::from(1));
        assert_eq!(offered_qos_yaml_list(&[]), "[]\n");
    }
}
