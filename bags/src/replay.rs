//! `rodr-bag replay`: feeds a lockstep recording's joint states to a fresh control law ([`rodr_controller::build`] of the recorded `controller`)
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
//!
//! The bag is read as a stream ([`Feed`]): memory holds the controller, the states and answers
//! of about [`EVENT_LEAD_NS`] of receive time (while parameter events are left to place) and the
//! pending events, not the run. `test_support::in_memory::replay` is the former in-memory replay.

use std::collections::VecDeque;
use std::fmt;

use msgs::{JointState, ParameterEvent};
use rodr_controller::{Command, Controller, Sample};
use serde::Serialize;

use crate::error::{BagError, Result};
use crate::feed::Feed;
use crate::params::{self, ParamMap, ParamValue};
use crate::reader::{Bag, ProgressFn};
use crate::recorded::{bits_equal, Answer, Logged, RecordedLockstep};
use crate::run::RunTopics;
use crate::stream::RunStream;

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
pub struct Event {
    /// When the recorder received it, ns.
    pub log_time_ns: u64,
    /// The parameters set, in the node's order.
    pub updates: Vec<(String, ParamValue)>,
}

/// The controller's change in a recorded event (`None`: another node's, from before the
/// parameters were fetched, or without a value the node takes).
pub fn controller_event(
    e: &Logged<ParameterEvent>,
    node: &str,
    after_ns: Option<u64>,
) -> Option<Event> {
    if e.msg.node != node || after_ns.is_some_and(|t| e.publish_time_ns < t) {
        return None;
    }
    let updates: Vec<(String, ParamValue)> = e
        .msg
        .changed_parameters
        .iter()
        .chain(&e.msg.new_parameters)
        .filter_map(|p| params::from_msg(&p.value).map(|v| (p.name.clone(), v)))
        .collect();
    (!updates.is_empty()).then_some(Event {
        log_time_ns: e.log_time_ns,
        updates,
    })
}

/// Applies one poll's updates with the node's own code (`changes_from_updates` and
/// `apply_change` of `rodr_controller::ros_params`): the parameters are updated first, then
/// each change is applied at `t_now_s`. A change the controller refuses is skipped, as the node
/// logs and skips it.
pub fn apply_updates(
    ctl: &mut Controller,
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
        params::apply_change(ctl.as_mut(), &change, t_now_s, &mut state_timeout_s);
    }
}

/// A recorded answer: the command, and q_d, q̇_d of the reference when recorded.
#[derive(Debug, Clone)]
struct RecordedAnswer {
    v: Vec<f64>,
    reference: Option<(Vec<f64>, Vec<f64>)>,
}

/// Recorded answer `n`, `None` if the bag has no command `n`.
fn recorded_answer(feed: &mut Feed<'_>, n: usize) -> Result<Option<RecordedAnswer>> {
    let reference = feed
        .reference(n)?
        .map(|r| (r.msg.position.clone(), r.msg.velocity.clone()));
    Ok(feed.voltage(n)?.map(|v| RecordedAnswer {
        v: v.msg.data.clone(),
        reference,
    }))
}

/// Does `cmd` reproduce the recorded answer? `None` if yes, else what differs.
fn compare(cmd: &Command, recorded: Option<&RecordedAnswer>) -> Option<String> {
    let v = [cmd.voltage_v[0], cmd.voltage_v[1]];
    let Some(recorded) = recorded else {
        return Some("no recorded command".into());
    };
    let volts_differ = !bits_equal(&recorded.v, &v);
    let reference_differs = recorded.reference.as_ref().is_some_and(|(q, qd)| {
        let want_q = [cmd.desired.q_rad[0], cmd.desired.q_rad[1]];
        let want_qd = [cmd.desired.qdot_radps[0], cmd.desired.qdot_radps[1]];
        !(bits_equal(q, &want_q) && bits_equal(qd, &want_qd))
    });
    match (volts_differ, reference_differs) {
        (false, false) => None,
        (true, false) => Some("the voltages differ".into()),
        (false, true) => Some("the reference (q_d, q̇_d) differs".into()),
        (true, true) => Some("the voltages and the reference (q_d, q̇_d) differ".into()),
    }
}

/// What to do after a state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flow {
    Next,
    Stop,
}

/// The replay's state: the controller as the node runs it, and what is still to be placed.
struct Replayer<'f, 'a> {
    feed: &'f mut Feed<'a>,
    node: String,
    after_ns: Option<u64>,
    pending: VecDeque<Event>,
    ctl: Controller,
    params_now: ParamMap,
    rules: RecordedLockstep,
    sigma_s: f64,
    last_cmd: Option<Command>,
    out: ReplayOutcome,
}

impl Replayer<'_, '_> {
    fn take_events(&mut self) {
        for e in self.feed.take_events() {
            if let Some(ev) = controller_event(&e, &self.node, self.after_ns) {
                self.pending.push_back(ev);
            }
        }
    }

    fn diverged(&mut self, k: i64, n: usize, s: &Logged<JointState>, what: String, cmd: &Command) {
        let recorded_v = self
            .feed
            .voltage(n)
            .ok()
            .flatten()
            .map(|v| v.msg.data.clone())
            .unwrap_or_default();
        self.out.divergence = Some(Divergence {
            sample: k,
            answer: n as u64,
            stamp_ns: s.msg.header.stamp.as_nanos(),
            what,
            recorded_v,
            replayed_v: vec![cmd.voltage_v[0], cmd.voltage_v[1]],
        });
    }

    fn answered(&mut self, k: i64, s: &Logged<JointState>, cmd: Command) {
        self.rules.computed(k, s.msg.header.stamp.as_nanos());
        self.out.samples += 1;
        self.out.answers += 1;
        self.last_cmd = Some(cmd);
        self.feed.forget_answers_before(self.out.answers as usize);
    }

    /// One recorded joint state, as the node treats it.
    fn state(&mut self, s: &Logged<JointState>) -> Result<Flow> {
        let n = self.out.answers as usize;
        match self.rules.classify(&s.msg) {
            Answer::Refused => {
                self.out.refused += 1;
                Ok(Flow::Next)
            }
            Answer::Resend { k } => self.resend(k, n, s),
            Answer::New { k, state, restart } => {
                if restart {
                    // A plant that starts again from sample 0: the node restarts its law.
                    self.ctl = rodr_controller::build(self.ctl.params().clone()).map_err(|e| {
                        BagError::Params {
                            record: format!("{}.parameters", self.node),
                            reason: format!("cannot restart the controller: {e}"),
                        }
                    })?;
                    self.last_cmd = None;
                }
                let sample = Sample {
                    t_s: rodr_controller::sampling::sample_time_s(k, self.sigma_s),
                    q_rad: state.q_rad.into(),
                    qdot_radps: state.qdot_radps.into(),
                };
                self.new_sample(k, n, s, &sample)
            }
        }
    }

    fn resend(&mut self, k: i64, n: usize, s: &Logged<JointState>) -> Result<Flow> {
        if n as u64 >= self.feed.counts().voltages {
            return Ok(Flow::Stop); // the recording ended before this answer
        }
        self.out.answers += 1;
        self.out.resent += 1;
        if let Some(cmd) = self.last_cmd {
            let recorded = recorded_answer(self.feed, n)?;
            if let Some(what) = compare(&cmd, recorded.as_ref()) {
                self.diverged(k, n, s, what, &cmd);
                return Ok(Flow::Stop);
            }
        }
        self.feed.forget_answers_before(self.out.answers as usize);
        Ok(Flow::Next)
    }

    fn new_sample(
        &mut self,
        k: i64,
        n: usize,
        s: &Logged<JointState>,
        sample: &Sample,
    ) -> Result<Flow> {
        let lead_end = s.log_time_ns.saturating_add(EVENT_LEAD_NS);
        self.feed.read_events_until(lead_end)?;
        self.take_events();
        let eligible = self
            .pending
            .iter()
            .take_while(|e| e.log_time_ns <= lead_end)
            .count();
        if n as u64 >= self.feed.counts().voltages {
            // The recording ended before this answer: nothing left to compare.
            return Ok(Flow::Stop);
        }
        let recorded = recorded_answer(self.feed, n)?;
        if eligible == 0 {
            // The common case: step in place, as the node does.
            return Ok(match self.ctl.step(sample) {
                Err(_) => {
                    self.out.refused += 1; // the node sends no answer either
                    Flow::Next
                }
                Ok(cmd) => match compare(&cmd, recorded.as_ref()) {
                    Some(what) => {
                        self.diverged(k, n, s, what, &cmd);
                        Flow::Stop
                    }
                    None => {
                        self.answered(k, s, cmd);
                        Flow::Next
                    }
                },
            });
        }
        self.place_changes(k, n, s, sample, eligible, recorded.as_ref())
    }

    /// Without the pending changes first (see the module doc), then with the oldest 1, 2, ...
    fn place_changes(
        &mut self,
        k: i64,
        n: usize,
        s: &Logged<JointState>,
        sample: &Sample,
        eligible: usize,
        recorded: Option<&RecordedAnswer>,
    ) -> Result<Flow> {
        let t_now = self.rules.last_k().map_or(0.0, |k| k as f64 * self.sigma_s);
        let mut first: Option<Command> = None;
        for p in 0..=eligible {
            let mut c = self.ctl.clone();
            let mut pm = self.params_now.clone();
            if p > 0 {
                let updates: Vec<(String, ParamValue)> = self
                    .pending
                    .iter()
                    .take(p)
                    .flat_map(|e| e.updates.iter().cloned())
                    .collect();
                apply_updates(&mut c, &mut pm, &updates, t_now);
            }
            let Ok(cmd) = c.step(sample) else {
                continue;
            };
            if compare(&cmd, recorded).is_none() {
                self.apply_placed(k, p, c, pm);
                self.answered(k, s, cmd);
                return Ok(Flow::Next);
            }
            first.get_or_insert(cmd);
        }
        match first {
            Some(cmd) => {
                let what = compare(&cmd, recorded).unwrap_or_default();
                self.diverged(k, n, s, what, &cmd);
                Ok(Flow::Stop)
            }
            // The controller refuses the sample: the node sends no answer.
            None => {
                self.out.refused += 1;
                Ok(Flow::Next)
            }
        }
    }

    /// The oldest `p` pending changes were applied before sample k, giving `ctl` and `pm`.
    fn apply_placed(&mut self, k: i64, p: usize, ctl: Controller, pm: ParamMap) {
        if p > 0 {
            let names = self
                .pending
                .drain(..p)
                .flat_map(|e| e.updates.into_iter().map(|(n, _)| n))
                .collect();
            self.out.changes.push(AppliedChange {
                before_sample: k,
                names,
            });
        }
        self.ctl = ctl;
        self.params_now = pm;
    }

    /// After the last state: unexplained commands, events never placed.
    fn finish(mut self) -> Result<ReplayOutcome> {
        self.feed.read_to_end()?;
        self.take_events();
        let n = self.out.answers as usize;
        if self.out.divergence.is_none() && self.feed.unexplained_commands(n)? > 0 {
            let recorded_v = self
                .feed
                .voltage(n)?
                .map(|v| v.msg.data.clone())
                .unwrap_or_default();
            self.out.divergence = Some(Divergence {
                sample: self.rules.last_k().map_or(0, |k| k + 1),
                answer: n as u64,
                stamp_ns: 0,
                what: format!(
                    "{} commands recorded, but the controller answers only {} of the recorded \
                     states",
                    self.feed.counts().voltages,
                    n
                ),
                recorded_v,
                replayed_v: vec![],
            });
        }
        self.out.unused_events = self.pending.len() as u64;
        Ok(self.out)
    }
}

/// The controller as recorded: its parameters (completed with the defaults, which are listed)
/// and a fresh controller; refused for a bag that is not a lockstep recording.
fn recorded_controller(bag: &Bag, node: &str) -> Result<(ParamMap, Vec<String>, Controller)> {
    let record = params::record_name(node);
    let recorded = params::recorded_params(bag, node)?.ok_or_else(|| BagError::Params {
        record: record.clone(),
        reason: "not in the bag: replay needs the controller's parameters as recorded by \
                 `rodr-bag record`"
            .into(),
    })?;
    let (params_now, filled) = params::complete(&recorded, &params::controller_defaults());
    if params_now.get("use_sim_time").and_then(ParamValue::as_bool) != Some(true) {
        return Err(BagError::Params {
            record,
            reason: "use_sim_time is not true: replay needs a lockstep recording (in real time \
                     the controller samples the newest state on its own clock)"
                .into(),
        });
    }
    let cparams = params::controller_params(&params_now)?;
    let ctl = rodr_controller::build(cparams).map_err(|e| BagError::Params {
        record,
        reason: e.to_string(),
    })?;
    Ok((params_now, filled, ctl))
}

/// Replays `bag` (see the module doc), reading it as a stream. `progress(done, total)` counts
/// messages read.
pub fn replay(bag: &Bag, opts: &ReplayOptions, progress: ProgressFn<'_>) -> Result<ReplayOutcome> {
    let node = opts.controller_node.as_str();
    let (params_now, filled, ctl) = recorded_controller(bag, node)?;
    let sigma_s = ctl.params().sigma_s;
    let rules = RecordedLockstep::new(&ctl.params().joint_names, sigma_s);
    let mut feed = Feed::new(RunStream::open(bag, &opts.topics, progress)?);
    let mut r = Replayer {
        feed: &mut feed,
        node: node.to_owned(),
        after_ns: params::fetch_requested_at_ns(bag, node),
        pending: VecDeque::new(),
        ctl,
        params_now,
        rules,
        sigma_s,
        last_cmd: None,
        out: ReplayOutcome {
            defaults_used: filled,
            samples: 0,
            answers: 0,
            resent: 0,
            refused: 0,
            changes: Vec::new(),
            unused_events: 0,
            divergence: None,
        },
    };
    while let Some(s) = r.feed.next_state()? {
        if r.state(&s)? == Flow::Stop {
            break;
        }
    }
    r.finish()
}
