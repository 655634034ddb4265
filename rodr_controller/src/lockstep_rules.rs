//! The lockstep rules (`use_sim_time:=true`, DESIGN.md "Time: two modes"): which joint states a
//! lockstep controller answers, and how. One copy, read by the node's lockstep loop, by
//! `rodr-bag replay` and `report`, and by the tests that write bags as the node would.
//!
//! - A joint state is used only if it names each of the controller's joints exactly once, its
//!   arrays are as long as its names and the values are finite ([`JointMap::extract`]).
//! - Its stamp is sample k = round(stamp/σ) ([`crate::sampling`]), stepped at t_k = k·σ.
//! - The stamp answered last comes again: the same command again, not recomputed
//!   ([`LockstepStep::Resend`]); a new stamp of the same sample (a plant σ smaller than the
//!   controller's) likewise, and warned about ([`LockstepStep::Merge`]).
//! - Sample 0 after a later sample: a plant that starts again, a new run with a fresh law
//!   ([`LockstepStep::Restart`]); any other sample before the last is refused
//!   ([`LockstepStep::Backwards`]).
//!
//! Pure: no clock, no messages of the middleware; the caller passes names, arrays and stamps.

use crate::sampling::{sample_index, sigma_ns};
use std::sync::Arc;

/// A joint state the controller can use, in its joint order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredState {
    /// Positions, rad.
    pub q_rad: [f64; 2],
    /// Velocities, rad/s.
    pub qdot_radps: [f64; 2],
    /// Header stamp, ns.
    pub stamp_ns: i64,
}

/// Maps joint states onto the controller's joint order by name.
#[derive(Debug, Clone)]
pub struct JointMap {
    names: Arc<[String]>,
}

impl JointMap {
    /// For a controller with these joint names (parameter `joint_names`).
    pub fn new(names: &[String]) -> Self {
        Self {
            names: names.into(),
        }
    }

    /// The controller's joint names.
    pub fn names(&self) -> &Arc<[String]> {
        &self.names
    }

    /// Picks the controller's joints out of a joint state (`name`, `position`, `velocity` as
    /// sent, stamped `stamp_ns`), or says why it cannot be used: [`extract_joints`].
    pub fn extract(
        &self,
        name: &[String],
        position: &[f64],
        velocity: &[f64],
        stamp_ns: i64,
    ) -> Result<MeasuredState, String> {
        extract_joints(&self.names, name, position, velocity, stamp_ns)
    }
}

/// Picks the joints `names` (in that order) out of a joint state (`name`, `position`,
/// `velocity` as sent, stamped `stamp_ns`): the arrays as long as the names, each joint exactly
/// once, finite values; or says why the state cannot be used.
pub fn extract_joints(
    names: &[String],
    name: &[String],
    position: &[f64],
    velocity: &[f64],
    stamp_ns: i64,
) -> Result<MeasuredState, String> {
    let n = name.len();
    if position.len() != n || velocity.len() != n {
        return Err(format!(
            "{} names but {} positions and {} velocities",
            n,
            position.len(),
            velocity.len()
        ));
    }
    if names.len() != 2 {
        return Err(format!("{} joint names, the arm has 2", names.len()));
    }
    let mut q = [0.0; 2];
    let mut qd = [0.0; 2];
    for (j, want) in names.iter().enumerate() {
        let mut found = name.iter().enumerate().filter(|(_, m)| *m == want);
        let i = match (found.next(), found.next()) {
            (Some((i, _)), None) => i,
            (Some(_), Some(_)) => return Err(format!("joint `{want}` appears twice")),
            (None, _) => {
                return Err(format!(
                    "joint `{want}` missing (message has {name:?}; see parameter joint_names)"
                ))
            }
        };
        q[j] = position[i];
        qd[j] = velocity[i];
        if !(q[j].is_finite() && qd[j].is_finite()) {
            return Err(format!("non-finite position or velocity of `{want}`"));
        }
    }
    Ok(MeasuredState {
        q_rad: q,
        qdot_radps: qd,
        stamp_ns,
    })
}

/// What a lockstep controller does with a usable joint state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LockstepStep {
    /// A new sample `k`: step the law at t_k. `after` is the sample answered last when it is not
    /// k − 1 (samples lost, or the plant's σ differs from the controller's).
    New { k: i64, after: Option<i64> },
    /// Sample 0 after sample `after` > 0: a new run. Build a fresh law, [`LockstepRules::restart`],
    /// then answer sample 0 as new.
    Restart { after: i64 },
    /// The stamp answered last again: send its command again.
    Resend { k: i64 },
    /// A new stamp that rounds to the sample answered last (stamped `answered_stamp_ns`): send its
    /// command again.
    Merge { k: i64, answered_stamp_ns: i64 },
    /// Before the sample answered last: refused, no answer.
    Backwards { k: i64, last_k: i64 },
}

/// The lockstep rules of one controller: σ and the sample answered last.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LockstepRules {
    sigma_ns: i64,
    /// The sample answered last and its stamp, ns.
    last: Option<(i64, i64)>,
}

impl LockstepRules {
    /// For a controller of period `sigma_s`.
    pub fn new(sigma_s: f64) -> Self {
        Self {
            sigma_ns: sigma_ns(sigma_s),
            last: None,
        }
    }

    /// What to do with a usable joint state stamped `stamp_ns`. A [`LockstepStep::New`] counts as
    /// answered only after [`Self::answered`] (the law may still refuse the sample).
    pub fn classify(&self, stamp_ns: i64) -> LockstepStep {
        let k = sample_index(stamp_ns, self.sigma_ns);
        match self.last {
            Some((last_k, stamp)) if last_k == k && stamp == stamp_ns => LockstepStep::Resend { k },
            Some((last_k, stamp)) if last_k == k => LockstepStep::Merge {
                k,
                answered_stamp_ns: stamp,
            },
            Some((last_k, _)) if k == 0 && last_k > 0 => LockstepStep::Restart { after: last_k },
            Some((last_k, _)) if k < last_k => LockstepStep::Backwards { k, last_k },
            Some((last_k, _)) if k != last_k + 1 => LockstepStep::New {
                k,
                after: Some(last_k),
            },
            _ => LockstepStep::New { k, after: None },
        }
    }

    /// Sample `k`, stamped `stamp_ns`, was answered.
    pub fn answered(&mut self, k: i64, stamp_ns: i64) {
        self.last = Some((k, stamp_ns));
    }

    /// A new run starts: nothing answered yet.
    pub fn restart(&mut self) {
        self.last = None;
    }

    /// The sample answered last.
    pub fn last_k(&self) -> Option<i64> {
        self.last.map(|(k, _)| k)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn joints_are_mapped_by_name_and_unusable_states_refused() {
        let m = JointMap::new(&names(&["joint1", "joint2"]));
        let s = m
            .extract(
                &names(&["joint2", "gripper", "joint1"]),
                &[2.0, 9.0, 1.0],
                &[20.0, 90.0, 10.0],
                1_000_000_005,
            )
            .unwrap();
        assert_eq!(s.q_rad, [1.0, 2.0]);
        assert_eq!(s.qdot_radps, [10.0, 20.0]);
        assert_eq!(s.stamp_ns, 1_000_000_005);
        let err = |n: &[&str], q: &[f64], v: &[f64]| m.extract(&names(n), q, v, 0).unwrap_err();
        assert!(err(&["joint1"], &[1.0], &[1.0]).contains("joint2"));
        assert!(err(&["joint1", "joint2"], &[1.0], &[1.0, 2.0]).contains("positions"));
        assert!(err(&["joint1", "joint2"], &[1.0, f64::NAN], &[1.0, 2.0]).contains("non-finite"));
        assert!(err(&["joint1", "joint1", "joint2"], &[1.0; 3], &[1.0; 3]).contains("twice"));
        let three = JointMap::new(&names(&["a", "b", "c"]));
        assert!(three
            .extract(&names(&["a", "b", "c"]), &[0.0; 3], &[0.0; 3], 0)
            .unwrap_err()
            .contains("the arm has 2"));
    }

    #[test]
    fn samples_are_new_resent_merged_restarted_or_refused() {
        let mut r = LockstepRules::new(0.001);
        assert_eq!(r.classify(0), LockstepStep::New { k: 0, after: None });
        r.answered(0, 0);
        assert_eq!(r.classify(0), LockstepStep::Resend { k: 0 });
        assert_eq!(
            r.classify(1_000_000),
            LockstepStep::New { k: 1, after: None }
        );
        r.answered(1, 1_000_000);
        assert_eq!(
            r.classify(1_499_999),
            LockstepStep::Merge {
                k: 1,
                answered_stamp_ns: 1_000_000
            }
        );
        assert_eq!(
            r.classify(3_000_000),
            LockstepStep::New {
                k: 3,
                after: Some(1)
            }
        );
        r.answered(3, 3_000_000);
        assert_eq!(
            r.classify(2_000_000),
            LockstepStep::Backwards { k: 2, last_k: 3 }
        );
        assert_eq!(r.classify(0), LockstepStep::Restart { after: 3 });
        r.restart();
        assert_eq!(r.last_k(), None);
        assert_eq!(r.classify(0), LockstepStep::New { k: 0, after: None });
    }
}
