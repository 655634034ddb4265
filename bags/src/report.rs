//! `rodr-bag report`: the run summary of DESIGN.md ("The run summary") from a recorded run,
//! the figures of [`closed_loop::run_summary::SummaryBuilder`] (the offline runner's code)
//! computed in one pass ([`StreamingSummary`]) as the bag streams in: memory holds running
//! figures, the last period's window and the answers not yet paired, not the run
//! (`test_support::in_memory::report` is the former in-memory report, the streaming one's reference).
//!
//! One sample per recorded joint state that got a command, in order: t_k, q from
//! `/joint_states`, q_d from the reference with the same stamp, V = the command that answered
//! the state.
//! - **Lockstep** (the controller's or the plant's recorded `use_sim_time` is true; without
//!   recorded parameters: as many commands as joint states): answers are paired with states by
//!   order (see [`crate::recorded`]); t_k = k·σ with k = round(stamp/σ), exactly the offline
//!   runner's time; a state sent again (same stamp) counts once. For a lockstep recording the
//!   summary equals the offline runner's for the same scenario, seed and duration, except
//!   `wall_time_s`, which here is the span of the joint states' receive times.
//! - **Real time**: the ground truth ([`crate::ground_truth`]): every joint state the plant
//!   published against q_d at its stamp, interpolated from the references, which the controller
//!   stamps with the instant q_d is evaluated for; t = stamp − the first reference's stamp.
//!
//! [`RunInfo`] comes from the recorded parameters: σ, voltage limit and trajectory period
//! (`TrajectorySpec::period_s`, capped at the run's duration as the offline runner does) from
//! the controller's; seed, disturbance (amplitude > 0) and link lengths from the plant's; the
//! scenario name from the `recording` metadata (else any record's `scenario`), else `recorded`. Missing parameters fall back to
//! the nodes' defaults with a warning.
//!
//! **Lost data** ([`Report::data_loss`]; `rodr-bag report` exits 1 on it): samples the recorder
//! counted missing or errors it met (its `recording_end` record, [`params::RECORDING_END`]),
//! and, in lockstep, fewer commands than references recorded (every answer publishes one of
//! each; a lost command would shift every later pairing by order).

use closed_loop::run_summary::{RunInfo, RunSummary};
use nalgebra::Vector2;
use rodr_controller::ControllerParams;

use crate::error::{BagError, Result};
use crate::feed::Feed;
use crate::ground_truth::{RealtimePairer, UnansweredTail};
use crate::params::{self, ParamMap, PlantRun};
use crate::reader::{Bag, ProgressFn};
use crate::recorded::{self, Answer, RecordedLockstep};
use crate::run::RunTopics;
use crate::stream::{RunMsg, RunStream};
use crate::summary::StreamingSummary;

/// What to report on.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// Topic names.
    pub topics: RunTopics,
    /// The controller node's name (whose parameters were recorded).
    pub controller_node: String,
    /// The plant node's name.
    pub plant_node: String,
    /// Overrides the scenario name.
    pub scenario: Option<String>,
    /// Real time: how long the plant may run on after the controller's last reference before
    /// the report counts the rest as lost data, s. A launch that stops the controller first (as
    /// `hardware.sh` does) leaves up to about a second; a controller that died mid-run leaves
    /// the rest of the run.
    pub unanswered_tail_s: f64,
}

/// Default of [`ReportOptions::unanswered_tail_s`], s.
pub const UNANSWERED_TAIL_S: f64 = 2.0;

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            topics: RunTopics::default(),
            controller_node: params::CONTROLLER_NODE.to_owned(),
            plant_node: params::PLANT_NODE.to_owned(),
            scenario: None,
            unanswered_tail_s: UNANSWERED_TAIL_S,
        }
    }
}

/// How answers were paired with states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pairing {
    /// By order, one answer per joint state (lockstep).
    Lockstep,
    /// Ground truth (real time): every plant state against q_d at its stamp.
    RealTime,
}

impl Pairing {
    /// How the tracking figures were measured, in words.
    pub fn describe(self) -> &'static str {
        match self {
            Pairing::Lockstep => {
                "lockstep: each joint state with the command that answered it (by order)"
            }
            Pairing::RealTime => {
                "real time, ground truth: every plant joint state against q_d at its stamp \
                 (interpolated from the controller's references)"
            }
        }
    }
}

/// The summary and how it was made.
#[derive(Debug, Clone)]
pub struct Report {
    /// The summary of DESIGN.md.
    pub summary: RunSummary,
    /// How commands were paired with states.
    pub pairing: Pairing,
    /// What fell back to defaults or was left out.
    pub warnings: Vec<String>,
    /// Data the recording lost (see the module doc): the figures may not be the run's.
    pub data_loss: Vec<String>,
}

/// What the recorder's `recording_end` record says was lost (samples missing per topic, errors).
pub fn recorded_losses(bag: &Bag) -> Vec<String> {
    let Some(end) = bag.metadata_named(params::RECORDING_END) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (k, v) in end {
        let n: u64 = v.parse().unwrap_or(0);
        if n == 0 {
            continue;
        }
        if let Some(topic) = k.strip_prefix("lost.") {
            out.push(format!(
                "the recorder missed {n} samples of {topic} (sequence gaps)"
            ));
        } else if k == "errors" {
            out.push(format!("the recorder met {n} read or write errors"));
        }
    }
    out
}

/// Lockstep: every answer publishes one command and one reference (the controller may add a
/// 0 V command when it stops), so fewer commands than references means commands were lost.
pub fn lockstep_losses(v: u64, r: u64) -> Vec<String> {
    if v >= r {
        return Vec::new();
    }
    vec![format!(
        "{v} commands but {r} references recorded: every answer publishes one of each, so \
         commands were lost (or the recording was cut in the middle of an answer) and commands \
         paired with states by order may be shifted"
    )]
}

/// The run's parameters as recorded (or the defaults, with warnings).
#[derive(Debug, Clone)]
pub struct RunParams {
    /// The controller's node parameters.
    pub controller_map: Option<ParamMap>,
    /// The controller's library parameters.
    pub controller: ControllerParams,
    /// The plant's.
    pub plant: PlantRun,
    /// Whether the plant's parameters were recorded.
    pub plant_recorded: bool,
}

/// Reads the recorded parameters of both nodes; what is missing takes the defaults and adds a
/// warning.
pub fn run_params(
    bag: &Bag,
    controller_node: &str,
    plant_node: &str,
    warnings: &mut Vec<String>,
) -> Result<RunParams> {
    let controller_map = params::recorded_params(bag, controller_node)?.map(|m| {
        let (m, filled) = params::complete(&m, &params::controller_defaults());
        if !filled.is_empty() {
            warnings.push(format!(
                "`{}` lacks {} (recorded by an older node): using the defaults",
                params::record_name(controller_node),
                filled.join(", ")
            ));
        }
        m
    });
    let controller = match &controller_map {
        Some(m) => params::controller_params(m)?,
        None => {
            warnings.push(format!(
                "no `{}` record: using the controller's default parameters",
                params::record_name(controller_node)
            ));
            ControllerParams::default()
        }
    };
    let plant_map = params::recorded_params(bag, plant_node)?.map(|m| {
        let (m, filled) = params::complete(&m, &params::plant_defaults());
        if !filled.is_empty() {
            warnings.push(format!(
                "`{}` lacks {} (recorded by an older node): using the defaults",
                params::record_name(plant_node),
                filled.join(", ")
            ));
        }
        m
    });
    let plant_recorded = plant_map.is_some();
    let plant = match &plant_map {
        Some(m) => params::plant_params(m)?,
        None => {
            warnings.push(format!(
                "no `{}` record: using the plant's default parameters (seed, link lengths)",
                params::record_name(plant_node)
            ));
            params::plant_params(&params::plant_defaults())?
        }
    };
    Ok(RunParams {
        controller_map,
        controller,
        plant,
        plant_recorded,
    })
}

impl RunParams {
    /// Lockstep: a recorded `use_sim_time` of either node.
    pub fn lockstep(&self) -> Option<bool> {
        let ctl = self
            .controller_map
            .as_ref()
            .and_then(|m| m.get("use_sim_time"))
            .and_then(|v| v.as_bool());
        match (ctl, self.plant_recorded) {
            (Some(c), true) => Some(c || self.plant.use_sim_time),
            (Some(c), false) => Some(c),
            (None, true) => Some(self.plant.use_sim_time),
            (None, false) => None,
        }
    }
}

/// The two entries of a recorded `what` #`i`, or why there are not two.
pub fn vector(v: &[f64], what: &str, i: usize) -> Result<Vector2<f64>> {
    match v {
        [a, b] => Ok(Vector2::new(*a, *b)),
        _ => Err(BagError::MissingData(format!(
            "{what} #{i} has {} values, the arm has 2 motors",
            v.len()
        ))),
    }
}

/// The scenario name: the option, the `recording` record's, any record's `scenario`, else
/// `recorded`.
fn scenario_name(bag: &Bag, opts: &ReportOptions) -> String {
    opts.scenario
        .clone()
        .or_else(|| {
            let named = bag.metadata_named(params::RECORDING).into_iter();
            named
                .chain(bag.metadata().iter().map(|m| &m.entries))
                .find_map(|m| m.get("scenario").filter(|s| !s.is_empty()).cloned())
        })
        .unwrap_or_else(|| "recorded".to_owned())
}

/// The fixed fields of the summary, with this last period.
pub fn run_info(bag: &Bag, opts: &ReportOptions, rp: &RunParams, period_s: f64) -> RunInfo {
    let plant = &rp.plant.params;
    RunInfo {
        scenario: scenario_name(bag, opts),
        controller: rp.controller.controller.name().into(),
        sigma_s: rp.controller.sigma_s,
        seed: plant.disturbance.seed,
        disturbance: plant.disturbance.amplitude_v > 0.0,
        link_length_m: plant.link.length_m,
        voltage_limit_v: rp.controller.voltage_limit_v,
        period_s,
    }
}

/// The trajectory period for the last-period figure, capped at the run's duration: the
/// plant's recorded duration, else `samples`·σ.
pub fn last_period_s(rp: &RunParams, samples: u64) -> f64 {
    let duration_s = if rp.plant.duration_s > 0.0 {
        rp.plant.duration_s
    } else {
        samples as f64 * rp.controller.sigma_s
    };
    rp.controller.trajectory.period_s().min(duration_s)
}

/// Seconds between two receive times.
fn span_s(span: Option<(u64, u64)>) -> f64 {
    span.map_or(0.0, |(a, z)| z.saturating_sub(a) as f64 * 1e-9)
}

/// A sample of the summary: t, q, q_d, V.
pub type Row = (f64, Vector2<f64>, Vector2<f64>, Vector2<f64>);

/// Answer `n` paired with the state of sample k; `None` if the recording lacks it.
fn answer_row(
    feed: &mut Feed<'_>,
    n: usize,
    k: i64,
    state: &recorded::Measured,
    ctl: &ControllerParams,
) -> Result<Option<Row>> {
    let has_voltage = feed.voltage(n)?.is_some();
    let Some(r) = feed.reference(n)?.filter(|_| has_voltage) else {
        return Ok(None);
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
    let v = match feed.voltage(n)? {
        Some(v) => vector(&v.msg.data, "command", n)?,
        None => return Ok(None),
    };
    Ok(Some((
        k as f64 * ctl.sigma_s,
        Vector2::from(state.q_rad),
        Vector2::from(reference.q_rad),
        v,
    )))
}

/// Lockstep: each state the controller answers, with its answer by order (see the module doc).
fn lockstep_summary(
    feed: &mut Feed<'_>,
    ctl: &ControllerParams,
    summary: &mut StreamingSummary,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let mut rules = RecordedLockstep::new(&ctl.joint_names, ctl.sigma_s);
    let (mut answer, mut refused) = (0usize, 0u64);
    while let Some(s) = feed.next_state()? {
        let (k, state) = match rules.classify(&s.msg) {
            Answer::Refused => {
                refused += 1;
                continue;
            }
            Answer::Resend { .. } => {
                answer += 1;
                feed.forget_answers_before(answer);
                continue;
            }
            Answer::New { k, state, .. } => (k, state),
        };
        let Some((t, q, q_d, v)) = answer_row(feed, answer, k, &state, ctl)? else {
            let c = feed.counts();
            warnings.push(format!(
                "the recording ends after {} commands and {} references: the joint states from \
                 sample {k} on have no answer and are left out",
                c.voltages, c.references
            ));
            break;
        };
        rules.computed(k, state.stamp_ns);
        summary.push(t, &q, &q_d, &v);
        answer += 1;
        feed.forget_answers_before(answer);
    }
    if refused > 0 {
        warnings.push(format!(
            "{refused} joint states the controller does not answer (unusable or out of order) \
             are left out"
        ));
    }
    feed.read_to_end()?;
    let extra = feed.unexplained_commands(answer)?;
    if extra > 0 {
        warnings.push(format!("{extra} commands more than joint states to answer"));
    }
    Ok(())
}

/// First and last log time of the joint states, ns.
type LogSpan = (u64, u64);

/// Real time: the ground truth, streamed ([`RealtimePairer`]); returns the joint states' span of
/// receive times and the states after the controller's last reference.
fn realtime_summary(
    stream: RunStream<'_>,
    ctl: &ControllerParams,
    summary: &mut StreamingSummary,
    warnings: &mut Vec<String>,
) -> Result<(Option<LogSpan>, Option<UnansweredTail>)> {
    let mut pairer = RealtimePairer::new(&ctl.joint_names, stream.counts().references);
    let mut span: Option<LogSpan> = None;
    let mut push = |(t, q, q_d, v): Row| summary.push(t, &q, &q_d, &v);
    for m in stream {
        let m = m?;
        if let RunMsg::State(s) = &m {
            let t = s.log_time_ns;
            span = Some((span.map_or(t, |(a, _)| a), t));
        }
        pairer.push(&m, &mut push);
    }
    pairer.finish(&mut push);
    if pairer.left_out() > 0 {
        warnings.push(format!(
            "{} joint states outside the references' span (or unusable, or before the \
             first command) are left out",
            pairer.left_out()
        ));
    }
    if pairer.out_of_order() > 0 {
        warnings.push(format!(
            "{} references arrived stamped before an earlier one: q_d was interpolated from \
             the references received by then",
            pairer.out_of_order()
        ));
    }
    Ok((span, pairer.unanswered_tail()))
}

/// The states after the controller's last reference, as a sentence: lost data when the plant ran
/// on longer than `allowed_s`, else a warning (a launch that stops the controller first).
pub fn tail_finding(tail: &UnansweredTail, allowed_s: f64) -> (bool, String) {
    let t = |ns: i64| tail.t_s(ns);
    let lost = tail.span_s() > allowed_s;
    let text = format!(
        "{} joint states from t = {:.3} s to {:.3} s ({:.3} s) came after the controller's last \
         reference and are not in the figures{}",
        tail.states,
        t(tail.last_reference_ns),
        t(tail.last_state_ns),
        tail.span_s(),
        if lost {
            format!(
                ": the controller stopped answering while the plant ran (more than the {allowed_s} s \
                 a stop leaves; --unanswered-tail sets it)"
            )
        } else {
            String::new()
        }
    );
    (lost, text)
}

/// The report of `bag` (see the module doc), read as a stream: memory holds the summary's
/// running figures, its last-period window and the skew between topics, not the run.
/// `progress(done, total)` counts messages read.
pub fn report(bag: &Bag, opts: &ReportOptions, progress: ProgressFn<'_>) -> Result<Report> {
    let mut warnings = Vec::new();
    let rp = run_params(bag, &opts.controller_node, &opts.plant_node, &mut warnings)?;
    let stream = RunStream::open(bag, &opts.topics, progress)?;
    let counts = stream.counts();
    let lockstep = rp.lockstep().unwrap_or(counts.voltages == counts.states);
    let mut data_loss = recorded_losses(bag);
    if lockstep {
        data_loss.extend(lockstep_losses(counts.voltages, counts.references));
    }
    let info = run_info(bag, opts, &rp, last_period_s(&rp, u64::MAX));
    let mut summary = StreamingSummary::new(info);
    let (span, pairing) = if lockstep {
        let mut feed = Feed::new(stream);
        lockstep_summary(&mut feed, &rp.controller, &mut summary, &mut warnings)?;
        (feed.state_log_span(), Pairing::Lockstep)
    } else {
        let (span, tail) = realtime_summary(stream, &rp.controller, &mut summary, &mut warnings)?;
        if let Some(tail) = tail {
            match tail_finding(&tail, opts.unanswered_tail_s) {
                (true, text) => data_loss.push(text),
                (false, text) => warnings.push(text),
            }
        }
        (span, Pairing::RealTime)
    };
    if summary.times_went_back() > 0 {
        warnings.push(format!(
            "{} samples are timed before the sample preceding them: the last-period figure \
             assumes samples in time order",
            summary.times_went_back()
        ));
    }
    let summary = summary.finish(span_s(span), last_period_s(&rp, summary.len()));
    warnings.extend(short_run_warning(&summary, &rp));
    Ok(Report {
        summary,
        pairing,
        warnings,
        data_loss,
    })
}

/// A run shorter than two trajectory periods has no full period after its first one: its
/// "last period" then includes the start's transient, which the report must say.
pub fn short_run_warning(summary: &RunSummary, rp: &RunParams) -> Option<String> {
    let period_s = rp.controller.trajectory.period_s();
    (period_s.is_finite() && summary.duration_s < 2.0 * period_s).then(|| {
        format!(
            "the run ({:.3} s) is shorter than two trajectory periods ({period_s} s each): the \
             last-period figure covers its last {} s and includes the start",
            summary.duration_s, summary.period_s
        )
    })
}
