//! A recorded run as `report` and `replay` need it: the joint states, the answers (voltages and
//! references) and the parameter events, each topic in its recorded order, and the controller
//! node's rules for which joint states it answers.
//!
//! Pairing answers with states (DESIGN.md "Time: two modes", lockstep): the controller answers
//! every joint state it can use with exactly one `/motor_voltages` and one
//! `/rodr_controller/reference` message, in the order of the states. A command carries no stamp,
//! so the n-th answer belongs to the n-th answered state; the references (stamped like the
//! state they answer) check that pairing. Log times are not used for pairing: the recorder's
//! receive times of two topics may swap when it is descheduled.

use msgs::{Float64MultiArray, JointState, ParameterEvent};

use crate::error::Result;
use crate::reader::{Bag, ProgressFn};
use crate::run::RunTopics;
pub use crate::stream::{Logged, PARAMETER_EVENTS};
use crate::stream::{RunMsg, RunStream};

/// The topics of a run, each in recorded order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recorded {
    /// `/joint_states`.
    pub states: Vec<Logged<JointState>>,
    /// `/motor_voltages`.
    pub voltages: Vec<Logged<Float64MultiArray>>,
    /// `/rodr_controller/reference`.
    pub references: Vec<Logged<JointState>>,
    /// `/parameter_events` (all nodes).
    pub events: Vec<Logged<ParameterEvent>>,
}

/// Commands recorded after the first `answers` ones that no state explains: all of them but
/// one 0 V command, which the lockstep node sends when it stops.
pub fn unexplained_commands(answers: usize, rec: &Recorded) -> usize {
    let extra = rec.voltages.len().saturating_sub(answers);
    let stop = extra == 1 && rec.voltages[answers].msg.data.iter().all(|v| *v == 0.0);
    if stop {
        0
    } else {
        extra
    }
}

/// Reads the run's topics into memory (missing topics give empty lists; no joint states is an
/// error): the whole [`RunStream`] collected. `progress(done, total)` counts messages.
pub fn read(bag: &Bag, topics: &RunTopics, progress: ProgressFn<'_>) -> Result<Recorded> {
    let mut out = Recorded::default();
    for m in RunStream::open(bag, topics, progress)? {
        match m? {
            RunMsg::State(s) => out.states.push(s),
            RunMsg::Voltage(v) => out.voltages.push(v),
            RunMsg::Reference(r) => out.references.push(r),
            RunMsg::Event(e) => out.events.push(e),
        }
    }
    Ok(out)
}

pub use rodr_controller::lockstep_rules::MeasuredState as Measured;
use rodr_controller::lockstep_rules::{extract_joints, LockstepRules, LockstepStep};
pub use rodr_controller::sampling::{sample_index, sigma_ns};

/// Picks `names` out of `msg` by name, with the controller node's refusals
/// ([`rodr_controller::lockstep_rules::extract_joints`]).
pub fn extract(names: &[String], msg: &JointState) -> std::result::Result<Measured, String> {
    extract_joints(
        names,
        &msg.name,
        &msg.position,
        &msg.velocity,
        msg.header.stamp.as_nanos(),
    )
}

/// How the lockstep controller treats a recorded joint state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Answer {
    /// A new sample k: computed. After `restart` (sample 0 after a later one: the plant started
    /// a new run) the node computes it with a fresh law.
    New {
        /// The sample index.
        k: i64,
        /// The state in the controller's joint order.
        state: Measured,
        /// A new run starts with this sample.
        restart: bool,
    },
    /// The sample of the last computed one again: the same command is sent again.
    Resend {
        /// The sample index.
        k: i64,
    },
    /// Not answered (unusable, or older than the last sample).
    Refused,
}

/// The controller node's lockstep rules ([`rodr_controller::lockstep_rules`]) applied to
/// recorded joint states.
#[derive(Debug, Clone)]
pub struct RecordedLockstep {
    names: Vec<String>,
    rules: LockstepRules,
}

impl RecordedLockstep {
    /// For a controller with these joint names and σ.
    pub fn new(joint_names: &[String], sigma_s: f64) -> Self {
        RecordedLockstep {
            names: joint_names.to_vec(),
            rules: LockstepRules::new(sigma_s),
        }
    }

    /// What the node does with `msg`. A `New` answer counts as computed only after
    /// [`Self::computed`] (the controller may still refuse the sample); a `New` with `restart`
    /// has forgotten the samples before it.
    pub fn classify(&mut self, msg: &JointState) -> Answer {
        let Ok(state) = extract(&self.names, msg) else {
            return Answer::Refused;
        };
        match self.rules.classify(state.stamp_ns) {
            LockstepStep::New { k, .. } => Answer::New {
                k,
                state,
                restart: false,
            },
            LockstepStep::Restart { .. } => {
                self.rules.restart();
                Answer::New {
                    k: 0,
                    state,
                    restart: true,
                }
            }
            LockstepStep::Resend { k } | LockstepStep::Merge { k, .. } => Answer::Resend { k },
            LockstepStep::Backwards { .. } => Answer::Refused,
        }
    }

    /// Marks the sample `k`, stamped `stamp_ns`, as computed.
    pub fn computed(&mut self, k: i64, stamp_ns: i64) {
        self.rules.answered(k, stamp_ns);
    }

    /// The last computed sample.
    pub fn last_k(&self) -> Option<i64> {
        self.rules.last_k()
    }
}

/// Bit-for-bit equality of two float lists.
pub fn bits_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use msgs::{Header, Time};

    fn js(stamp_ns: i64, names: &[&str], q: &[f64]) -> JointState {
        JointState {
            header: Header::new(Time::from_nanos(stamp_ns), ""),
            name: names.iter().map(|s| s.to_string()).collect(),
            position: q.to_vec(),
            velocity: vec![0.0; q.len()],
            effort: vec![],
        }
    }

    #[test]
    fn joints_by_name_and_refusals() {
        let names = vec!["joint1".to_string(), "joint2".to_string()];
        let m = extract(&names, &js(5, &["joint2", "x", "joint1"], &[2.0, 9.0, 1.0])).unwrap();
        assert_eq!(m.q_rad, [1.0, 2.0]);
        assert!(extract(&names, &js(5, &["joint1"], &[1.0])).is_err());
        assert!(extract(&names, &js(5, &["joint1", "joint1"], &[1.0, 1.0])).is_err());
        assert!(extract(&names, &js(5, &["joint1", "joint2"], &[1.0, f64::NAN])).is_err());
    }

    #[test]
    fn lockstep_rules_follow_the_node() {
        let names = vec!["joint1".to_string(), "joint2".to_string()];
        let mut r = RecordedLockstep::new(&names, 0.001);
        let s = |ns| js(ns, &["joint1", "joint2"], &[0.0, 1.0]);
        let new = |a: Answer| match a {
            Answer::New { k, state, restart } => (k, state, restart),
            other => panic!("not new: {other:?}"),
        };
        let (k, state, restart) = new(r.classify(&s(0)));
        assert_eq!((k, restart), (0, false));
        r.computed(k, state.stamp_ns);
        assert_eq!(r.classify(&s(0)), Answer::Resend { k: 0 });
        let (k, state, _) = new(r.classify(&s(1_000_000)));
        assert_eq!(k, 1);
        r.computed(k, state.stamp_ns);
        assert_eq!(r.classify(&s(1_499_999)), Answer::Resend { k: 1 });
        let (k, state, _) = new(r.classify(&s(3_000_000)));
        r.computed(k, state.stamp_ns);
        assert_eq!(r.classify(&s(2_000_000)), Answer::Refused);
        assert!(matches!(
            r.classify(&s(0)),
            Answer::New {
                k: 0,
                restart: true,
                ..
            }
        ));
        assert_eq!(r.last_k(), None);
        assert_eq!(sample_index(39_999_000_001, 1_000_000), 39_999);
        assert_eq!(sigma_ns(0.001), 1_000_000);
    }
}
