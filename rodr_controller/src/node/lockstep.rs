//! Lockstep (`use_sim_time:=true`): the plant owns time, and every joint state is answered by the
//! rules of [`rodr_controller::lockstep_rules`] (the same copy `rodr-bag replay` reads): a new
//! sample is stepped at t_k = k·σ (the offline runner's k·σ, so both are bit-identical); a stamp
//! already answered gets the byte-identical command again without recomputing. Unusable messages
//! are refused with a logged reason and get no answer (the plant never sends them; a third
//! party's message must not be answered with a command the plant would take for its own).

use super::{apply_change, changes_from_updates, measured, reference_message, voltage_message, Io};
use msgs::{JointState, JointState2, MotorVoltages2};
use rodr_controller::lockstep_rules::{JointMap, LockstepRules, LockstepStep, MeasuredState};
use rodr_controller::sampling::sample_time_s;
use rodr_controller::{Controller, Sample};
use rodr_ros::raw::{timestamp_ns, unix_now_ns};
use rodr_ros::readiness::{take_logged_info, ReaderWait, SpinWait};
use rodr_ros::renewable::publish_renewing;
use rodr_ros::{LogLevel, MicrosHistogram, RateLimitedLog, RenewablePublisher, RosLogger, RosNode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Debug, Default)]
struct Counters {
    answered: u64,
    resent: u64,
    /// Joint states with a new stamp that round to the sample last answered (the plant's σ is
    /// smaller than the controller's): answered with that sample's command, and warned about.
    merged: u64,
    refused: u64,
    publish_failures: u64,
}

/// Lockstep publishes are few and each waits for its answer: a writer is renewed at its first
/// refused publish (a peer that died without leaving fills its window; RustDDS keeps it matched
/// for 50 s) and the answer published again on the fresh one; the plant's repeats of the state
/// bring it again until the plant has matched that writer.
const STUCK_AFTER: u32 = 1;

/// The loop's exit summary (one JSON line).
#[derive(serde::Serialize)]
struct LockstepSummary {
    node: &'static str,
    mode: &'static str,
    answered: u64,
    resent: u64,
    merged: u64,
    refused: u64,
    publish_failures: u64,
    writer_renewals: u64,
    /// [`Hops`].
    state_hop: rodr_ros::HistogramSummary,
    answer: rodr_ros::HistogramSummary,
}

/// The messages of the sample answered last.
type Answer = (MotorVoltages2, JointState2);

/// The lockstep loop's state: the law, the rules, the answer last sent.
struct LockstepLoop {
    ctl: Controller,
    map: JointMap,
    rules: LockstepRules,
    last: Option<Answer>,
    counters: Counters,
    limiter: RateLimitedLog,
    logger: RosLogger,
    state_timeout_s: f64,
    voltages: RenewablePublisher<MotorVoltages2>,
    references: RenewablePublisher<JointState2>,
    hops: Hops,
}

/// This node's part of each round trip (the plant has the rest), µs: from the joint state's
/// publication (its DDS source timestamp; both nodes read the same system clock) to its take
/// here, and from the take to the answer's publication (the rules, the law, two writes).
struct Hops {
    state: MicrosHistogram,
    answer: MicrosHistogram,
}

impl Default for Hops {
    fn default() -> Self {
        Hops {
            state: MicrosHistogram::new(100_000),
            answer: MicrosHistogram::new(100_000),
        }
    }
}

/// Parameter changes are looked at this often.
const TICK: Duration = Duration::from_millis(20);

/// Answers joint states until `stop`: readiness of the reader, then everything it holds, in
/// order; with `spin` (`realtime.spin_us`) the next state, due a round trip after each answer,
/// is taken by a yielding spin before the loop sleeps on readiness again.
pub fn run(
    node: &mut RosNode,
    io: Io,
    ctl: Controller,
    stop: &AtomicBool,
    spin: Duration,
) -> Result<(), String> {
    let mut lp = LockstepLoop {
        map: JointMap::new(&ctl.params().joint_names),
        rules: LockstepRules::new(ctl.params().sigma_s),
        state_timeout_s: ctl.params().state_timeout_s,
        ctl,
        last: None,
        counters: Counters::default(),
        limiter: RateLimitedLog::new(Duration::from_secs(2)),
        logger: node.logger().clone(),
        voltages: RenewablePublisher::new(io.voltages, STUCK_AFTER),
        references: RenewablePublisher::new(io.reference, STUCK_AFTER),
        hops: Hops::default(),
    };
    let mut states = io.states;
    let mut wait = SpinWait::new(ReaderWait::new(&mut states, "/joint_states")?, spin);
    let mut next_tick = Instant::now() + TICK;
    let result = loop {
        if stop.load(Ordering::Relaxed) {
            break Ok(());
        }
        while let Some((msg, info)) =
            take_logged_info(&states, &mut lp.limiter, &lp.logger, "/joint_states")
        {
            let taken = Instant::now();
            if let Some(sent_ns) = timestamp_ns(info.source_timestamp()) {
                lp.hops
                    .state
                    .record(unix_now_ns().saturating_sub(sent_ns) / 1000);
            }
            if lp.on_joint_state(node, &msg) {
                lp.hops.answer.record(taken.elapsed().as_micros() as u64);
            }
            wait.expect_soon();
        }
        let now = Instant::now();
        if now >= next_tick {
            lp.on_tick(node);
            next_tick = now + TICK;
        }
        if let Err(e) = wait.wait(next_tick.saturating_duration_since(now)) {
            break Err(e);
        }
    };
    lp.finish();
    result
}

impl LockstepLoop {
    /// Answers one joint state by the lockstep rules, or refuses it with a logged reason; true
    /// when it published an answer.
    fn on_joint_state(&mut self, node: &mut RosNode, msg: &JointState) -> bool {
        let s = match measured(&self.map, msg) {
            Ok(s) => s,
            Err(reason) => {
                self.refuse("refused", format!("refused a joint state: {reason}"));
                return false;
            }
        };
        let answer = match self.rules.classify(s.stamp_ns) {
            LockstepStep::Resend { .. } => {
                self.counters.resent += 1;
                self.last.clone()
            }
            LockstepStep::Merge {
                k,
                answered_stamp_ns,
            } => {
                self.counters.merged += 1;
                let sigma_s = self.ctl.params().sigma_s;
                self.limiter.log_with(&self.logger, LogLevel::Warn, "merged", || format!(
                    "joint states stamped {answered_stamp_ns} ns and {} ns both round to sample {k}: the plant's σ is smaller than sigma_s = {sigma_s} s; answering with sample {k}'s command", s.stamp_ns));
                self.last.clone()
            }
            LockstepStep::Restart { after } => self.restart(after, msg, &s),
            LockstepStep::Backwards { k, last_k } => {
                self.refuse(
                    "backwards",
                    format!(
                        "refused a joint state: stamp {} ns (sample {k}) is before sample {last_k}",
                        s.stamp_ns
                    ),
                );
                return false;
            }
            LockstepStep::New { k, after } => {
                if let Some(last_k) = after {
                    let sigma_s = self.ctl.params().sigma_s;
                    self.limiter.log(&self.logger, LogLevel::Warn, "gap", &format!(
                        "sample {k} follows sample {last_k}: the plant's σ differs from sigma_s = {sigma_s} s or samples were lost; the nominal model assumes one σ per sample"));
                }
                self.answer_new(k, msg, &s)
            }
        };
        let Some((volts, reference)) = answer else {
            return false;
        };
        self.publish(node, volts, reference);
        true
    }

    /// A plant that starts again from sample 0: a new run, a fresh controller.
    fn restart(&mut self, after: i64, msg: &JointState, s: &MeasuredState) -> Option<Answer> {
        self.logger.warn(&format!(
            "joint state of sample 0 after sample {after}: a new run starts, the controller restarts"
        ));
        match rodr_controller::build(self.ctl.params().clone()) {
            Ok(fresh) => self.ctl = fresh,
            Err(e) => {
                self.logger
                    .error(&format!("cannot restart the controller: {e}"));
                return None;
            }
        }
        self.rules.restart();
        self.last = None;
        self.answer_new(0, msg, s)
    }

    /// Steps the law on sample k; the answer becomes the one last sent.
    fn answer_new(&mut self, k: i64, msg: &JointState, s: &MeasuredState) -> Option<Answer> {
        let sample = Sample {
            t_s: sample_time_s(k, self.ctl.params().sigma_s),
            q_rad: s.q_rad.into(),
            qdot_radps: s.qdot_radps.into(),
        };
        match self.ctl.step(&sample) {
            Ok(cmd) => {
                let answer = (
                    voltage_message(&cmd),
                    reference_message(&cmd, msg.header.stamp, self.map.names()),
                );
                self.counters.answered += 1;
                self.rules.answered(k, s.stamp_ns);
                self.last = Some(answer.clone());
                Some(answer)
            }
            Err(e) => {
                self.refuse("step", format!("refused a joint state: {e}"));
                None
            }
        }
    }

    fn refuse(&mut self, key: &'static str, line: String) {
        self.counters.refused += 1;
        self.limiter.log(&self.logger, LogLevel::Warn, key, &line);
    }

    /// The command, then its reference; a writer whose send window is full is renewed at once
    /// and the message published on the fresh one.
    fn publish(&mut self, node: &mut RosNode, volts: MotorVoltages2, reference: JointState2) {
        let qos = rodr_ros::qos::motor_voltages_qos();
        let v = publish_renewing(node, &self.voltages, "/motor_voltages", &qos, &volts);
        if v.failures > 0 {
            self.limiter.log(
                &self.logger,
                LogLevel::Warn,
                "publish",
                "publishing /motor_voltages failed (send window full)",
            );
        }
        let qos = rodr_ros::qos::reference_qos();
        let topic = "/rodr_controller/reference";
        let r = publish_renewing(node, &self.references, topic, &qos, &reference);
        self.counters.publish_failures += v.failures + r.failures;
    }

    /// Every [`TICK`]: parameter changes applied.
    fn on_tick(&mut self, node: &mut RosNode) {
        let updates = node.poll_param_updates();
        if updates.is_empty() {
            return;
        }
        let sigma_s = self.ctl.params().sigma_s;
        let t_now = self.rules.last_k().map_or(0.0, |k| k as f64 * sigma_s);
        for change in changes_from_updates(node.params(), &updates) {
            let line = apply_change(self.ctl.as_mut(), &change, t_now, &mut self.state_timeout_s);
            self.logger.info(&line);
        }
    }

    /// Leaves a plant still running at 0 V rather than at the last answer: one 0 V (a lockstep
    /// plant takes each command as the answer to a state), then the writer stays for
    /// stop_zero_hold_s so the reliable protocol can repair it if it was lost. Prints the summary.
    fn finish(mut self) {
        if self.voltages.publish(MotorVoltages2([0.0, 0.0])).is_err() {
            self.counters.publish_failures += 1;
        }
        std::thread::sleep(Duration::from_secs_f64(self.ctl.params().stop_zero_hold_s));
        let c = &self.counters;
        let summary = rodr_ros::summary::json_line(&LockstepSummary {
            node: "rodr_controller",
            mode: "lockstep",
            answered: c.answered,
            resent: c.resent,
            merged: c.merged,
            refused: c.refused,
            publish_failures: c.publish_failures,
            writer_renewals: self.voltages.renewals() + self.references.renewals(),
            state_hop: self.hops.state.summary(),
            answer: self.hops.answer.summary(),
        });
        self.logger.info(&format!("loop statistics: {summary}"));
        println!("{summary}");
    }
}
