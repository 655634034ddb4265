//! QoS profiles of DESIGN.md's topic table.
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

use ros2_client::{
    qos::{Durability, History, WhenFull},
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

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::qos::Reliability;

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
}
