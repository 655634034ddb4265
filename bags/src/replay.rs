//! `rodr-bag replay`: feeds a lockstep recording's joint states to a fresh [`RodrController`]
//! built from the recorded controller parameters, and compares every answer with the recorded
//! one, bit for bit (voltages, and q_d, q̇_d of the reference when recorded).
//!
//! It does what the lockstep node does (`rodr_controller/src/node/lockstep.rs`): a usable state
//! with a new stamp is computed at t_k = k·σ, k = round(stamp/σ); the same stamp again is
//! answered with the same command; unusable or older states get no answer. Answers pair with
//! states by order (see [`crate::recorded`]). One 0 V command after the last answer is the
//! node's stop command, not an answer.
//!
//! Parameter changes: the recorded `/parameter_events` of the controller node (those sent after
//! the recorded parameters were read) are applied as the node applies them: the trajectory from
//! the updated `trajectory.*` set (`set_trajectory` at the last computed sample's time),
//! `trajectory.blend_s`, `voltage_limit_v`, in one batch per update poll. The node applies a
//! change at its next parameter poll (every 20 ms of wall time), between two samples the bag
//! does not mark, so the replay finds that point: an event received at most
//! [`EVENT_LEAD_NS`] after a state's receive time may be applied before that state, and it is
//! applied before the first state whose recorded answer needs it (applied earlier, a change
//! that has no visible effect yet changes nothing either). A divergence is reported only when
//! no placement of the pending changes reproduces the recorded answer.

use std::fmt;

use msgs::ParameterEvent;
use rodr_controller::{Command, RodrController, Sample};
use serde::Serialize;

use crate::error::{BagError, Result};
use crate::params::{self, ParamMap, ParamValue};
use crate::reader::{Bag, ProgressFn};
use crate::recorded::{self, bits_equal, Answer, LockstepRules, Logged, Recorded};
use crate::run::RunTopics;

/// How far after a state's receive time a parameter event may have been received and still be
/// applied before that state (the node may apply a change before the recorder logs its event).
pub const EVENT_LEAD_NS: u64 = 1_000_000_000;

/// What to replay.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// Topic names.
    pub topics: RunTopics,
    /// The controller node's name.
    pub controller_node: String,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            topics: RunTopics::default(),
            controller_node: params::CONTROLLER_NODE.to_owned(),
        }
    }
}

/// The first answer that differs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Divergence {
    /// Sample index k.
    pub sample: i64,
    /// Index of the answer (0 = the first command recorded).
    pub answer: u64,
    /// The state's stamp (ns).
    pub stamp_ns: i64,
    /// What differs.
    pub what: String,
    /// The recorded voltages (empty if there is no recorded answer).
    pub recorded_v: Vec<f64>,
    /// The replayed voltages (empty if the replay gives no answer).
    pub replayed_v: Vec<f64>,
}

/// A parameter change applied during the replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AppliedChange {
    /// Applied before this sample.
    pub before_sample: i64,
    /// The parameters set.
    pub names: Vec<String>,
}

/// The result of a replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayOutcome {
    /// Controller parameters the bag lacks (recorded by an older node), taken at their defaults.
    pub defaults_used: Vec<String>,
    /// Samples computed.
    pub samples: u64,
    /// Answers compared (computed plus sent again).
    pub answers: u64,
    /// States answered with the previous command again (same stamp).
    pub resent: u64,
    /// States the controller does not answer.
    pub refused: u64,
    /// Parameter changes applied, in order.
    pub changes: Vec<AppliedChange>,
    /// Recorded parameter events for the controller never needed to explain an answer.
    pub unused_events: u64,
    /// The first difference, if any.
    pub divergence: Option<Divergence>,
}

impl ReplayOutcome {
    /// No difference.
    pub fn exact(&self) -> bool {
        self.divergence.is_none()
    }
}

impl fmt::Display for ReplayOutcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.divergence {
            None => {
                write!(f, "exact match over {} samples", self.samples)?;
                write!(
                    f,
                    " ({} answers, {} sent again, {} states not answered, {} parameter changes applied",
                    self.answers,
                    self.resent,
                    self.refused,
                    self.changes.len()
                )?;
                if !self.defaults_used.is_empty() {
                    write!(f, ", defaults for {}", self.defaults_used.join(", "))?;
                }
                if self.unused_events > 0 {
                    write!(f, ", {} parameter events without effect", self.unused_events)?;
                }
                write!(f, ")")
            }
            Some(d) => write!(
                f,
                "divergence at sample {} (answer {}, stamp {} ns): {}; recorded {:?}, replayed {:?} \
                 ({} samples matched before)",
                d.sample, d.answer, d.stamp_ns, d.what, d.recorded_v, d.replayed_v, self.samples
            ),
        }
    }
}

/// A recorded parameter change of the controller: the updates, in the node's order.
#[derive(Debug, Clone)]
struct Event {
    log_time_ns: u64,
    updates: Vec<(String, ParamValue)>,
}

fn controller_events(
    events: &[Logged<ParameterEvent>],
    node: &str,
    after_ns: Option<u64>,
) -> Vec<Event> {
    events
        .iter()
        .filter(|e| e.msg.node == node)
        .filter(|e| after_ns.is_none_or(|t| e.publish_time_ns >= t))
        .map(|e| Event {
            log_time_ns: e.log_time_ns,
            updates: e
                .msg
                .changed_parameters
                .iter()
                .chain(&e.msg.new_parameters)
                .filter_map(|p| params::from_msg(&p.value).map(|v| (p.name.clone(), v)))
                .collect(),
        })
        .filter(|e| !e.updates.is_empty())
        .collect()
}

/// Applies one poll's updates with the node's own code (`changes_from_updates` and
/// `apply_change` of `rodr_controller/src/node/params.rs`): the parameters are updated first, then
/// each change is applied at `t_now_s`. A change the controller refuses is skipped, as the node
/// logs and skips it.
fn apply_updates(
    ctl: &mut RodrController,
    params: &mut ParamMap,
    updates: &[(String, ParamValue)],
    t_now_s: f64,
) {
    for (n, v) in updates {
        params.insert(n.clone(), v.clone());
    }
    // The real-time staleness limit is not part of a replay; the node's code wants a slot for it.
    let mut state_timeout_s = ctl.params().state_timeout_s;
    for change in params::changes_from_updates(params, updates) {
        params::apply_change(ctl, &change, t_now_s, &mut state_timeout_s);
    }
}

/// Does `cmd` reproduce the recorded answer `n`? `None` if yes, else what differs.
fn compare(cmd: &Command, rec: &Recorded, n: usize) -> Option<String> {
    let v = [cmd.voltage_v[0], cmd.voltage_v[1]];
    let Some(recorded) = rec.voltages.get(n) else {
        return Some("no recorded command".into());
    };
    let volts_differ = !bits_equal(&recorded.msg.data, &v);
    let reference_differs = rec.references.get(n).is_some_and(|r| {
        let want_q = [cmd.desired.q_rad[0], cmd.desired.q_rad[1]];
        let want_qd = [cmd.desired.qdot_radps[0], cmd.desired.qdot_radps[1]];
        !(bits_equal(&r.msg.position, &want_q) && bits_equal(&r.msg.velocity, &want_qd))
    });
    match (volts_differ, reference_differs) {
        (false, false) => None,
        (true, false) => Some("the voltages differ".into()),
        (false, true) => Some("the reference (q_d, q̇_d) differs".into()),
        (true, true) => Some("the voltages and the reference (q_d, q̇_d) differ".into()),
    }
}

/// Replays `bag` (see the module doc). `progress(done, total)` counts messages read, then
/// states replayed.
pub fn replay(bag: &Bag, opts: &ReplayOptions, progress: ProgressFn<'_>) -> Result<ReplayOutcome> {
    let node = opts.controller_node.as_str();
    let record = params::record_name(node);
    let recorded = params::recorded_params(bag, node)?.ok_or_else(|| BagError::Params {
        record: record.clone(),
        reason: "not in the bag: replay needs the controller's parameters as recorded by \
                 `rodr-bag record`"
            .into(),
    })?;
    let (mut params_now, filled) = params::complete(&recorded, &params::controller_defaults());
    if params_now.get("use_sim_time").and_then(ParamValue::as_bool) != Some(true) {
        return Err(BagError::Params {
            record,
            reason: "use_sim_time is not true: replay needs a lockstep recording (in real time \
                     the controller samples the newest state on its own clock)"
                .into(),
        });
    }
    let cparams = params::controller_params(&params_now)?;
    let sigma_s = cparams.sigma_s;
    let mut rules = LockstepRules::new(&cparams.joint_names, sigma_s);
    let mut ctl = RodrController::new(cparams).map_err(|e| BagError::Params {
        record: params::record_name(node),
        reason: e.to_string(),
    })?;
    let rec = recorded::read(bag, &opts.topics, progress)?;
    let mut pending =
        controller_events(&rec.events, node, params::fetch_requested_at_ns(bag, node));
    pending.reverse(); // pop() takes the oldest
    let mut out = ReplayOutcome {
        defaults_used: filled,
        samples: 0,
        answers: 0,
        resent: 0,
        refused: 0,
        changes: Vec::new(),
        unused_events: 0,
        divergence: None,
    };
    let mut last_cmd: Option<Command> = None;
    let total = rec.states.len() as u64;
    for (i, s) in rec.states.iter().enumerate() {
        if i.is_multiple_of(4096) {
            progress(i as u64, total);
        }
        let n = out.answers as usize;
        let (k, state) = match rules.classify(&s.msg) {
            Answer::Refused => {
                out.refused += 1;
                continue;
            }
            Answer::Resend { k } => {
                if n >= rec.voltages.len() {
                    break; // the recording ended before this answer
                }
                out.answers += 1;
                out.resent += 1;
                if let Some(cmd) = &last_cmd {
                    if let Some(what) = compare(cmd, &rec, n) {
                        out.divergence = Some(divergence(k, n, s, &what, &rec, cmd));
                        break;
                    }
                }
                continue;
            }
            Answer::New { k, state } => (k, state),
        };
        let sample = Sample {
            t_s: rodr_controller::sampling::sample_time_s(k, sigma_s),
            q_rad: state.q_rad.into(),
            qdot_radps: state.qdot_radps.into(),
        };
        let t_now = rules.last_k().map_or(0.0, |k| k as f64 * sigma_s);
        let eligible = pending
            .iter()
            .rev()
            .take_while(|e| e.log_time_ns <= s.log_time_ns.saturating_add(EVENT_LEAD_NS))
            .count();
        if n >= rec.voltages.len() {
            // The recording ended before this answer: nothing left to compare.
            break;
        }
        if eligible == 0 {
            // The common case: step in place, as the node does.
            match ctl.step(&sample) {
                Err(_) => out.refused += 1, // the node sends no answer either
                Ok(cmd) => {
                    if let Some(what) = compare(&cmd, &rec, n) {
                        out.divergence = Some(divergence(k, n, s, &what, &rec, &cmd));
                        break;
                    }
                    rules.computed(k);
                    out.samples += 1;
                    out.answers += 1;
                    last_cmd = Some(cmd);
                }
            }
            continue;
        }
        // Without the pending changes first (see the module doc), then with the oldest 1, 2, ...
        let mut chosen: Option<(RodrController, Command, usize, ParamMap)> = None;
        let mut first: Option<Command> = None;
        for p in 0..=eligible {
            let mut c = ctl.clone();
            let mut pm = params_now.clone();
            if p > 0 {
                let updates: Vec<(String, ParamValue)> = pending
                    .iter()
                    .rev()
                    .take(p)
                    .flat_map(|e| e.updates.iter().cloned())
                    .collect();
                apply_updates(&mut c, &mut pm, &updates, t_now);
            }
            let Ok(cmd) = c.step(&sample) else {
                continue;
            };
            if compare(&cmd, &rec, n).is_none() {
                chosen = Some((c, cmd, p, pm));
                break;
            }
            first.get_or_insert(cmd);
        }
        match (chosen, first) {
            (Some((c, cmd, p, pm)), _) => {
                if p > 0 {
                    let names = pending
                        .iter()
                        .rev()
                        .take(p)
                        .flat_map(|e| e.updates.iter().map(|(n, _)| n.clone()))
                        .collect();
                    out.changes.push(AppliedChange {
                        before_sample: k,
                        names,
                    });
                    pending.truncate(pending.len() - p);
                }
                ctl = c;
                params_now = pm;
                rules.computed(k);
                out.samples += 1;
                out.answers += 1;
                last_cmd = Some(cmd);
            }
            (None, Some(cmd)) => {
                let what = compare(&cmd, &rec, n).unwrap_or_default();
                out.divergence = Some(divergence(k, n, s, &what, &rec, &cmd));
                break;
            }
            // The controller refuses the sample: the node sends no answer.
            (None, None) => out.refused += 1,
        }
    }
    progress(total, total);
    if out.divergence.is_none() && recorded::unexplained_commands(out.answers as usize, &rec) > 0 {
        let n = out.answers as usize;
        out.divergence = Some(Divergence {
            sample: rules.last_k().map_or(0, |k| k + 1),
            answer: n as u64,
            stamp_ns: 0,
            what: format!(
                "{} commands recorded, but the controller answers only {} of the recorded states",
                rec.voltages.len(),
                n
            ),
            recorded_v: rec.voltages[n].msg.data.clone(),
            replayed_v: vec![],
        });
    }
    out.unused_events = pending.len() as u64;
    Ok(out)
}

fn divergence(
    k: i64,
    n: usize,
    s: &Logged<msgs::JointState>,
    what: &str,
    rec: &Recorded,
    cmd: &Command,
) -> Divergence {
    Divergence {
        sample: k,
        answer: n as u64,
        stamp_ns: s.msg.header.stamp.as_nanos(),
        what: what.to_owned(),
        recorded_v: rec
            .voltages
            .get(n)
            .map(|v| v.msg.data.clone())
            .unwrap_or_default(),
        replayed_v: vec![cmd.voltage_v[0], cmd.voltage_v[1]],
    }
}
