//! The former in-memory paths of `rodr-bag report` and `replay`: each reads every message of the
//! run into memory ([`recorded::read`]) before it pairs, summarises or replays. `rodr-bag` now
//! streams ([`report::report`], [`replay::replay`]); these stay, unchanged in what they compute,
//! as the reference the streaming tools are tested against (`tests/streaming.rs`): both must give
//! identical reports and replay outcomes on the same bags.

use msgs::ParameterEvent;
use nalgebra::Vector2;
use rodr_controller::{Command, Controller, ControllerParams, Sample};

use closed_loop::run_summary::SummaryBuilder;

use bags::error::{BagError, Result};
use bags::params::{self, ParamMap, ParamValue};
use bags::reader::{Bag, ProgressFn};
use bags::recorded::{self, bits_equal, Answer, Logged, Recorded, RecordedLockstep};
use bags::replay::{
    self, apply_updates, AppliedChange, Divergence, Event, ReplayOptions, ReplayOutcome,
    EVENT_LEAD_NS,
};
use bags::report::{self, Pairing, Report, ReportOptions, Row};

fn lockstep_rows(
    rec: &Recorded,
    ctl: &ControllerParams,
    warnings: &mut Vec<String>,
) -> Result<Vec<Row>> {
    let mut rules = RecordedLockstep::new(&ctl.joint_names, ctl.sigma_s);
    let mut rows = Vec::with_capacity(rec.states.len());
    let mut answer = 0usize;
    let mut refused = 0u64;
    for s in &rec.states {
        let (k, state) = match rules.classify(&s.msg) {
            Answer::Refused => {
                refused += 1;
                continue;
            }
            Answer::Resend { .. } => {
                answer += 1;
                continue;
            }
            Answer::New { k, state, .. } => (k, state),
        };
        let n = answer;
        answer += 1;
        let (Some(v), Some(r)) = (rec.voltages.get(n), rec.references.get(n)) else {
            warnings.push(format!(
                "the recording ends after {} commands and {} references: the joint states from \
                 sample {k} on have no answer and are left out",
                rec.voltages.len(),
                rec.references.len()
            ));
            break;
        };
        let reference = recorded::extract(&ctl.joint_names, &r.msg)
            .map_err(|e| BagError::MissingData(format!("reference #{n} cannot be used: {e}")))?;
        if reference.stamp_ns != state.stamp_ns {
            return Err(BagError::MissingData(format!(
                "answer #{n} does not match its joint state: the reference is stamped {} ns, the \
                 state {} ns; messages were lost (or another node answered), so commands cannot \
                 be paired with states",
                reference.stamp_ns, state.stamp_ns
            )));
        }
        rules.computed(k, state.stamp_ns);
        rows.push((
            k as f64 * ctl.sigma_s,
            Vector2::from(state.q_rad),
            Vector2::from(reference.q_rad),
            report::vector(&v.msg.data, "command", n)?,
        ));
    }
    if refused > 0 {
        warnings.push(format!(
            "{refused} joint states the controller does not answer (unusable or out of order) \
             are left out"
        ));
    }
    let extra = recorded::unexplained_commands(answer, rec);
    if extra > 0 {
        warnings.push(format!("{extra} commands more than joint states to answer"));
    }
    Ok(rows)
}

fn realtime_rows(
    rec: &Recorded,
    ctl: &ControllerParams,
    warnings: &mut Vec<String>,
) -> Result<Vec<Row>> {
    let mut left_out = 0u64;
    let rows = bags::ground_truth::realtime_rows(rec, &ctl.joint_names, &mut left_out);
    if left_out > 0 {
        warnings.push(format!(
            "{left_out} joint states outside the references' span (or unusable, or before the \
             first command) are left out"
        ));
    }
    Ok(rows)
}

/// The states stamped after the last reference, from the whole recording at once.
fn unanswered_tail(
    rec: &Recorded,
    ctl: &ControllerParams,
) -> Option<bags::ground_truth::UnansweredTail> {
    let stamp = |m: &msgs::JointState| {
        recorded::extract(&ctl.joint_names, m)
            .ok()
            .map(|x| x.stamp_ns)
    };
    let refs: Vec<i64> = rec
        .references
        .iter()
        .filter_map(|r| stamp(&r.msg))
        .collect();
    let (origin, last_ref) = (*refs.iter().min()?, *refs.iter().max()?);
    let after: Vec<i64> = rec
        .states
        .iter()
        .filter_map(|s| stamp(&s.msg))
        .filter(|t| *t > last_ref)
        .collect();
    Some(bags::ground_truth::UnansweredTail {
        origin_ns: origin,
        last_reference_ns: last_ref,
        last_state_ns: *after.iter().max()?,
        states: after.len() as u64,
    })
}

/// The report of `bag` as `rodr-bag report` made it before it streamed: every message of the
/// run read into memory first ([`recorded::read`]), then paired, then summarised by
/// [`SummaryBuilder`]. Kept as the reference the streaming [`report::report`] is tested against.
pub fn report(bag: &Bag, opts: &ReportOptions, progress: ProgressFn<'_>) -> Result<Report> {
    let mut warnings = Vec::new();
    let rp = report::run_params(bag, &opts.controller_node, &opts.plant_node, &mut warnings)?;
    let rec = recorded::read(bag, &opts.topics, progress)?;
    let lockstep = rp
        .lockstep()
        .unwrap_or(rec.voltages.len() == rec.states.len());
    let ctl = &rp.controller;
    let mut data_loss = report::recorded_losses(bag);
    if lockstep {
        data_loss.extend(report::lockstep_losses(
            rec.voltages.len() as u64,
            rec.references.len() as u64,
        ));
    }
    let (rows, pairing) = if lockstep {
        (lockstep_rows(&rec, ctl, &mut warnings)?, Pairing::Lockstep)
    } else {
        let rows = realtime_rows(&rec, ctl, &mut warnings)?;
        if let Some(tail) = unanswered_tail(&rec, ctl) {
            match report::tail_finding(&tail, opts.unanswered_tail_s) {
                (true, text) => data_loss.push(text),
                (false, text) => warnings.push(text),
            }
        }
        (rows, Pairing::RealTime)
    };
    let period_s = report::last_period_s(&rp, rows.len() as u64);
    let info = report::run_info(bag, opts, &rp, period_s);
    let mut b = SummaryBuilder::with_capacity(info, rows.len());
    for (t, q, q_d, v) in &rows {
        b.push(*t, q, q_d, v);
    }
    let wall = match (rec.states.first(), rec.states.last()) {
        (Some(a), Some(z)) => z.log_time_ns.saturating_sub(a.log_time_ns) as f64 * 1e-9,
        _ => 0.0,
    };
    let summary = b.finish(wall);
    warnings.extend(report::short_run_warning(&summary, &rp));
    Ok(Report {
        summary,
        pairing,
        warnings,
        data_loss,
    })
}

fn controller_events(
    events: &[Logged<ParameterEvent>],
    node: &str,
    after_ns: Option<u64>,
) -> Vec<Event> {
    events
        .iter()
        .filter_map(|e| replay::controller_event(e, node, after_ns))
        .collect()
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

/// The replay as `rodr-bag replay` made it before it streamed: every message of the run read
/// into memory first. Kept as the reference the streaming [`replay::replay`] is tested against.
/// `progress(done, total)` counts messages read, then states replayed.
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
    let mut rules = RecordedLockstep::new(&cparams.joint_names, sigma_s);
    let mut ctl = rodr_controller::build(cparams).map_err(|e| BagError::Params {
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
            Answer::New { k, state, .. } => (k, state),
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
                    rules.computed(k, state.stamp_ns);
                    out.samples += 1;
                    out.answers += 1;
                    last_cmd = Some(cmd);
                }
            }
            continue;
        }
        // Without the pending changes first (see the module doc), then with the oldest 1, 2, ...
        let mut chosen: Option<(Controller, Command, usize, ParamMap)> = None;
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
                rules.computed(k, state.stamp_ns);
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
