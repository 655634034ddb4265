//! Joining the driver's domain as the controller would: its `/joint_states` publishers and
//! their offered QoS, the samples of `--listen-s` seconds, and with `--excite` the excitation
//! loop (one command per new sample, published after the exciter's wait; 0 V on every exit).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use driver_check::exciter::{Exciter, Phase};
use driver_check::{Finding, Received, Verdict};
use msgs::{JointState, MotorVoltages2};
use rodr_controller::lockstep_rules::JointMap;
use rodr_ros::readiness::ReaderWait;
use rodr_ros::{qos, NodeSpec, RosNode};
use ros2_client::qos::{Durability, History, Reliability};
use ros2_client::{Publisher, QosProfile, Subscription};
use rustdds::policy;

/// A driver that sends nothing for this long during the excitation has stopped.
const DRIVER_SILENT: Duration = Duration::from_millis(500);

/// This host's clock (ROS time), ns.
pub fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// The node and its reader (best effort, so it reads any driver).
pub struct Live {
    node: RosNode,
    states: Subscription<JointState>,
    wait: ReaderWait,
    pub stop: Arc<AtomicBool>,
}

fn any_reader_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 100 })
}

/// One publisher of `/joint_states` as discovered.
pub struct FoundPublisher {
    pub best_effort: bool,
    pub incompatible: Option<String>,
}

impl Live {
    pub fn join(stop: Arc<AtomicBool>) -> Result<Live, String> {
        let ctx =
            rodr_ros::ros_context_for("rodr_driver_check", None).map_err(|e| e.to_string())?;
        let args =
            rodr_ros::ros_args::parse(&[], "rodr_driver_check").map_err(|e| e.to_string())?;
        let mut node = RosNode::new(&ctx, NodeSpec::new("rodr_driver_check"), &args)
            .map_err(|e| e.to_string())?;
        let mut states = node
            .subscription::<JointState>("/joint_states", &any_reader_qos())
            .map_err(|e| e.to_string())?;
        let wait = ReaderWait::new(&mut states, "/joint_states")?;
        Ok(Live {
            node,
            states,
            wait,
            stop,
        })
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// The discovered `/joint_states` publishers, waiting up to `timeout` for the first;
    /// `controller_qos` is what the controller's reader would request.
    pub fn publishers(
        &self,
        timeout: Duration,
        controller_qos: &QosProfile,
    ) -> Vec<FoundPublisher> {
        let requested = rustdds::QosPolicies::from(controller_qos);
        let end = Instant::now() + timeout;
        loop {
            let found: Vec<FoundPublisher> = self
                .node
                .context()
                .domain_participant()
                .discovered_writers()
                .iter()
                .filter(|w| w.publication_topic_data.topic_name == "rt/joint_states")
                .map(|w| {
                    let q = w.publication_topic_data.qos();
                    FoundPublisher {
                        best_effort: matches!(
                            q.reliability(),
                            Some(policy::Reliability::BestEffort)
                        ),
                        incompatible: rodr_ros::input_qos::incompatibility(&q, &requested),
                    }
                })
                .collect();
            if !found.is_empty() || Instant::now() >= end || self.stopped() {
                return found;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Every sample that arrives within `duration`, with its arrival time; progress on stderr.
    pub fn listen(&mut self, duration: Duration, quiet: bool) -> Result<Vec<Received>, String> {
        let start = Instant::now();
        let mut out = Vec::new();
        let mut said = 0;
        while start.elapsed() < duration && !self.stopped() {
            self.wait.wait(Duration::from_millis(50))?;
            while let Some(m) = self.take() {
                out.push(m.0);
            }
            let secs = start.elapsed().as_secs();
            if !quiet && secs > said {
                said = secs;
                eprintln!(
                    "rodr-driver-check: listening {secs} s: {} joint states",
                    out.len()
                );
            }
        }
        Ok(out)
    }

    fn take(&self) -> Option<(Received, Instant)> {
        loop {
            match self.states.take() {
                Ok(Some((js, _))) => {
                    let at = Instant::now();
                    return Some((
                        Received {
                            stamp_ns: js.header.stamp.as_nanos(),
                            arrival_ns: now_ns(),
                            name: js.name,
                            position: js.position,
                            velocity: js.velocity,
                        },
                        at,
                    ));
                }
                Ok(None) => return None,
                Err(_) => continue,
            }
        }
    }

    /// The `/motor_voltages` publisher, once the driver's reader matched it (up to `timeout`).
    pub fn commands(&mut self, timeout: Duration) -> Result<Publisher<MotorVoltages2>, String> {
        let p = self
            .node
            .publisher::<MotorVoltages2>("/motor_voltages", &qos::motor_voltages_qos())
            .map_err(|e| e.to_string())?;
        let end = Instant::now() + timeout;
        while p.get_subscription_count(self.node.node()) == 0 {
            if Instant::now() >= end || self.stopped() {
                return Err(format!(
                    "no reader of /motor_voltages matched within {} s: the driver does not listen for commands",
                    timeout.as_secs_f64()
                ));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        Ok(p)
    }

    /// Runs the excitation to its end: one step per new sample. Returns why it ended early, if
    /// it did (a stop signal, a driver gone silent, a sample without the joints).
    pub fn excite(
        &mut self,
        ex: &mut Exciter,
        map: &JointMap,
        out: &Publisher<MotorVoltages2>,
        quiet: bool,
    ) -> Result<(), Ended> {
        let zero = |n: usize| {
            for _ in 0..n {
                let _ = out.publish(MotorVoltages2([0.0, 0.0]));
                std::thread::sleep(Duration::from_millis(1));
            }
        };
        let mut last_stamp = i64::MIN;
        let mut first_stamp = None;
        let mut last_sample = Instant::now();
        let mut phase = ex.phase();
        let result = loop {
            if self.stopped() {
                break Err(Ended::Signal);
            }
            if matches!(ex.phase(), Phase::Done | Phase::Aborted) {
                break Ok(());
            }
            if last_sample.elapsed() > DRIVER_SILENT {
                break Err(Ended::DriverSilent);
            }
            if let Err(e) = self.wait.wait(Duration::from_millis(20)) {
                break Err(Ended::Failed(e));
            }
            let mut newest = None;
            while let Some(m) = self.take() {
                newest = Some(m);
            }
            let Some((r, at)) = newest else { continue };
            // Only newer stamps: the fit places each sample at its stamp.
            if r.stamp_ns <= last_stamp {
                continue;
            }
            last_stamp = r.stamp_ns;
            let first = *first_stamp.get_or_insert(r.stamp_ns);
            last_sample = at;
            let s = match map.extract(&r.name, &r.position, &r.velocity, r.stamp_ns) {
                Ok(s) => s,
                Err(why) => {
                    break Err(Ended::Failed(format!(
                        "a joint state without the joints: {why}"
                    )))
                }
            };
            let t_s = (r.stamp_ns - first) as f64 * 1e-9;
            let step = ex.step(t_s, s.q_rad, s.qdot_radps);
            if let Some(v) = step.command_v {
                let due = at + Duration::from_secs_f64(step.offset_s);
                while Instant::now() < due {
                    std::hint::spin_loop();
                }
                let _ = out.publish(MotorVoltages2(v));
            }
            if !quiet && ex.phase() != phase {
                phase = ex.phase();
                eprintln!("rodr-driver-check: {phase:?}");
            }
        };
        zero(20);
        result
    }
}

/// Why an excitation ended before its end.
#[derive(Debug, Clone, PartialEq)]
pub enum Ended {
    Signal,
    DriverSilent,
    Failed(String),
}

/// The publishers' finding: found, offered QoS, and whether the controller's reader matches.
pub fn publishers_finding(found: &[FoundPublisher], reliability_param: &str) -> Finding {
    if found.is_empty() {
        return Finding {
            check: "publishers",
            verdict: Verdict::Fail,
            detail: "no /joint_states publisher on this domain".to_owned(),
        };
    }
    let best_effort = found.iter().filter(|p| p.best_effort).count();
    let refused: Vec<&str> = found
        .iter()
        .filter_map(|p| p.incompatible.as_deref())
        .collect();
    let figure = format!(
        "{} publisher(s) of /joint_states, {best_effort} best effort; the controller's reader ({reliability_param})",
        found.len()
    );
    match refused.first() {
        Some(why) => Finding {
            check: "publishers",
            verdict: Verdict::Fail,
            detail: format!(
                "{figure} would not match {} of them: one {why}",
                refused.len()
            ),
        },
        None => Finding {
            check: "publishers",
            verdict: Verdict::Pass,
            detail: format!("{figure} matches them all"),
        },
    }
}
