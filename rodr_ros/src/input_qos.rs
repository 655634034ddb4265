//! The QoS of a node's input reader as parameters (the controller's `/joint_states`, the plant's
//! `/motor_voltages`), and a watch that warns about publishers the reader cannot match.
//!
//! Many drivers publish `/joint_states` best effort (`SensorDataQoS`: best effort, keep last 5).
//! A reliable reader never matches a best-effort writer (the DDS request/offer rule), and DDS
//! says so only to the reader's status, which ros2-client does not expose. So the node chooses
//! its reader's reliability and depth by parameter (`qos.reliability` = `reliable` (default) |
//! `best_effort`, `qos.depth` = 1-10000, default 10: today's profile), and a [`QosWatch`]
//! thread reads the participant's discovered writers of the topic every half second and warns
//! once per writer whose offered QoS the reader's requested QoS refuses, naming the policy and
//! the parameter that fixes it.

use std::collections::{BTreeMap, HashSet};
use std::sync::atomic::Ordering;
use std::time::Duration;

use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;
use rustdds::qos::QosPolicyId;
use rustdds::{policy, DomainParticipant, QosPolicies};

use crate::background::{sleep_unless, Background};
use crate::{ParamValue, RosError, RosLogger};

pub use rodr_params::input_qos::{check, declared, DEPTH, MAX_DEPTH, RELIABILITY};

/// The reader's QoS from the parameters (defaults where absent): [`rodr_params::input_qos`].
/// Volatile in both cases; a reliable reader has the non-blocking writer setting of
/// [`crate::qos`] (unused by a reader).
pub fn reader_qos(m: &BTreeMap<String, ParamValue>) -> Result<QosProfile, String> {
    let wanted = rodr_params::input_qos::from_params(m)?;
    let base = QosProfile::subscription_default()
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: wanted.depth,
        });
    Ok(if wanted.reliable {
        base.reliability_reliable(WhenFull::Fail)
    } else {
        base.reliability(Reliability::BestEffort)
    })
}

fn reliability_name(r: Option<policy::Reliability>) -> &'static str {
    match r {
        Some(policy::Reliability::Reliable { .. }) => "reliable",
        // DDS: a writer that announces no reliability is reliable, a reader best effort; the
        // offers checked here are writers'.
        None => "reliable",
        Some(policy::Reliability::BestEffort) => "best effort",
    }
}

/// Why a writer offering `offered` cannot match a reader requesting `requested`, or `None`.
pub fn incompatibility(offered: &QosPolicies, requested: &QosPolicies) -> Option<String> {
    let id = offered.compliance_failure_wrt(requested)?;
    Some(match id {
        QosPolicyId::Reliability => format!(
            "offers {} where this reader requests {} (set `-p {RELIABILITY}:=best_effort` to \
             read it)",
            reliability_name(offered.reliability()),
            reliability_name(requested.reliability())
        ),
        QosPolicyId::Durability => format!(
            "offers durability {:?} where this reader requests {:?}",
            offered.durability(),
            requested.durability()
        ),
        other => format!("offers an incompatible {other:?} policy"),
    })
}

/// Warns about incompatible publishers of one topic while it lives (see the module doc).
#[derive(Debug)]
pub struct QosWatch {
    _thread: Background,
}

/// How often the discovered writers are read.
const WATCH_EVERY: Duration = Duration::from_millis(500);

impl QosWatch {
    /// Starts the watch of `dds_topic` (e.g. `rt/joint_states`; `ros_topic` names it in the
    /// warning) for a reader requesting `requested`.
    pub fn start(
        participant: DomainParticipant,
        dds_topic: String,
        ros_topic: String,
        requested: &QosProfile,
        logger: RosLogger,
    ) -> Result<QosWatch, RosError> {
        let requested = QosPolicies::from(requested);
        let thread = Background::spawn("qos-watch", move |stop| {
            let mut warned = HashSet::new();
            while !stop.load(Ordering::Relaxed) {
                for w in participant.discovered_writers() {
                    let p = &w.publication_topic_data;
                    if p.topic_name != dds_topic || warned.contains(&p.key) {
                        continue;
                    }
                    if let Some(why) = incompatibility(&p.qos(), &requested) {
                        warned.insert(p.key);
                        logger.warn(&format!(
                            "a publisher of {ros_topic} ({:?}) will never be matched: it {why}",
                            p.key
                        ));
                    }
                }
                sleep_unless(stop, WATCH_EVERY);
            }
        })?;
        Ok(QosWatch { _thread: thread })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn map(pairs: &[(&str, ParamValue)]) -> BTreeMap<String, ParamValue> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect()
    }

    #[test]
    fn defaults_are_todays_reliable_keep_last_10() {
        let q = reader_qos(&BTreeMap::new()).unwrap();
        assert_eq!(
            QosPolicies::from(&q),
            QosPolicies::from(&crate::qos::joint_states_qos())
        );
    }

    #[test]
    fn bad_values_are_refused_by_name() {
        for (name, v) in [
            (RELIABILITY, ParamValue::String("sometimes".into())),
            (RELIABILITY, ParamValue::Integer(1)),
            (DEPTH, ParamValue::Integer(0)),
            (DEPTH, ParamValue::Integer(MAX_DEPTH + 1)),
            (DEPTH, ParamValue::Double(5.0)),
        ] {
            let e = reader_qos(&map(&[(name, v.clone())])).unwrap_err();
            assert!(e.contains(name), "{e}");
            assert!(check(name, &v).unwrap().is_err());
        }
        assert!(check("qos.other", &ParamValue::Integer(1)).is_none());
    }

    #[test]
    fn a_reliable_reader_refuses_a_best_effort_writer_and_says_how_to_fix_it() {
        let sensor_data = QosPolicies::from(
            &QosProfile::subscription_default()
                .reliability(Reliability::BestEffort)
                .history(History::KeepLast { depth: 5 }),
        );
        let reliable = QosPolicies::from(&reader_qos(&BTreeMap::new()).unwrap());
        let why = incompatibility(&sensor_data, &reliable).unwrap();
        assert!(why.contains("offers best effort"), "{why}");
        assert!(why.contains("qos.reliability:=best_effort"), "{why}");
        let best_effort = QosPolicies::from(
            &reader_qos(&map(&[(
                RELIABILITY,
                ParamValue::String("best_effort".into()),
            )]))
            .unwrap(),
        );
        assert_eq!(incompatibility(&sensor_data, &best_effort), None);
        // A best-effort reader also takes what a reliable writer offers.
        let writer = QosPolicies::from(&crate::qos::joint_states_qos());
        assert_eq!(incompatibility(&writer, &best_effort), None);
        assert_eq!(incompatibility(&writer, &reliable), None);
    }
}
