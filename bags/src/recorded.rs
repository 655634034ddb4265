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
use crate::stream::{RunMsg, RunStream};

/// `/parameter_events`.
pub const PARAMETER_EVENTS: &str = "/parameter_events";

/// A message with its log time.
#[derive(Debug, Clone, PartialEq)]
pub struct Logged<T> {
    /// Receive time (ns).
    pub log_time_ns: u64,
    /// Send time (ns).
    pub publish_time_ns: u64,
    /// The message.
    pub msg: T,
}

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

/// A joint state the controller can use, in its joint order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Positions (rad).
    pub q_rad: [f64; 2],
    /// Velocities (rad/s).
    pub qdot_radps: [f64; 2],
    /// Header stamp (ns).
    pub stamp_ns: i64,
}

/// Picks `names` out of `msg` by name, with the controller node's refusals (its `JointMap`:
/// array lengths must match the names, each joint exactly once, finite values).
pub fn extract(names: &[String], msg: &JointState) -> std::result::Result<Measured, String> {
    let n = msg.name.len();
    if msg.position.len() != n || msg.velocity.len() != n {
        return Err(format!(
            "{} names but {} positions and {} velocities",
            n,
            msg.position.len(),
            msg.velocity.len()
        ));
    }
    if names.len() != 2 {
        return Err(format!("{} joint names, the arm has 2", names.len()));
    }
    let mut q = [0.0; 2];
    let mut qd = [0.0; 2];
    for (j, want) in names.iter().enumerate() {
        let mut found = msg.name.iter().enumerate().filter(|(_, m)| *m == want);
        let i = match (found.next(), found.next()) {
            (Some((i, _)), None) => i,
            (Some(_), Some(_)) => return Err(format!("joint `{want}` appears twice")),
            (None, _) => return Err(format!("joint `{want}` missing")),
        };
        q[j] = msg.position[i];
        qd[j] = msg.velocity[i];
        if !(q[j].is_finite() && qd[j].is_finite()) {
            return Err(format!("non-finite position or velocity of `{want}`"));
        }
    }
    Ok(Measured {
        q_rad: q,
        qdot_radps: qd,
        stamp_ns: msg.header.stamp.as_nanos(),
    })
}

pub use rodr_controller::sampling::{sample_index, sigma_ns};

/// How the lockstep controller treats a joint state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Answer {
    /// A new sample k: computed.
    New {
        /// The sample index.
        k: i64,
        /// The state in the controller's joint order.
        state: Measured,
    },
    /// The stamp of the last computed sample again: the same command is sent again.
    Resend {
        /// The sample index.
        k: i64,
    },
    /// Not answered (unusable, or older than the last sample).
    Refused,
}

/// Classifies joint states as the lockstep node does, given the last computed sample.
#[derive(Debug, Clone)]
pub struct LockstepRules {
    names: Vec<String>,
    sigma_ns: i64,
    last_k: Option<i64>,
}

impl LockstepRules {
    /// For a controller with these joint names and σ.
    pub fn new(joint_names: &[String], sigma_s: f64) -> Self {
        LockstepRules {
            names: joint_names.to_vec(),
            sigma_ns: sigma_ns(sigma_s),
            last_k: None,
        }
    }

    /// What the node does with `msg`. A `New` answer counts as computed only after
    /// [`Self::computed`] (the controller may still refuse the sample).
    pub fn classify(&self, msg: &JointState) -> Answer {
        let Ok(state) = extract(&self.names, msg) else {
            return Answer::Refused;
        };
        let k = sample_index(state.stamp_ns, self.sigma_ns);
        match self.last_k {
            Some(last) if last == k => Answer::Resend { k },
            Some(last) if k < last => Answer::Refused,
            _ => Answer::New { k, state },
        }
    }

    /// Marks sample `k` as computed.
    pub fn computed(&mut self, k: i64) {
        self.last_k = Some(k);
    }

    /// The last computed sample.
    pub fn last_k(&self) -> Option<i64> {
        self.last_k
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
        let mut r = LockstepRules::new(&names, 0.001);
        let s = |ns| js(ns, &["joint1", "joint2"], &[0.0, 1.0]);
        assert!(matches!(r.classify(&s(0)), Answer::New { k: 0, .. }));
        r.computed(0);
        assert_eq!(r.classify(&s(0)), Answer::Resend { k: 0 });
        assert!(matches!(
            r.classify(&s(1_000_000)),
            Answer::New { k: 1, .. }
        ));
        r.computed(1);
        assert_eq!(r.classify(&s(1_499_999)), Answer::Resend { k: 1 });
        assert_eq!(r.classify(&s(0)), Answer::Refused);
        assert_eq!(sample_index(39_999_000_001, 1_000_000), 39_999);
        assert_eq!(sigma_ns(0.001), 1_000_000);
    }
}
