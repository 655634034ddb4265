//! Lockstep (DESIGN.md "Time: two modes"): the plant owns time.
//!
//! Start: wait until the joint-state writer and the command reader are both matched, plus
//! `lockstep_grace_s` (a match seen here is not yet a match there), then discard any command
//! received before sample 0. Sample k: publish `/clock` = t_k and `/joint_states` stamped
//! t_k = k·σ (exact integer nanoseconds), wait for the command answering k (the first command
//! after the state: the command carries no stamp), hold it over [t_k, t_k + σ), integrate. If none
//! comes within `lockstep_timeout_s` (every 20 ms for 2 s after a writer of ours was renewed: a
//! dead reader filled its send window), publish state k again and warn; the controller's second
//! answer may come too: a later command byte-identical to the one applied for k is a repeat or
//! the answer to k + 1, told apart by the controller's `/rodr_controller/reference` stamps
//! ([`super::answers`]). No sample is skipped or applied twice. The actuation contract (`actuation.mode`) is simulated
//! as the offline runner does: V_{k-1} over [t_k, t_k + d), V_k after it (d = 0, σ or the delay). A command that cannot be used (wrong size, NaN) is still
//! the answer to k: the limiter makes it 0 V, and the refusal is logged.

use super::answers::{AnswerTracker, Verdict};
use super::params::NodeSettings;
use super::{command_voltages, joint_state, Io};
use arm_plant_sim::ArmPlant;
use msgs::{Clock, Float64MultiArray, Time};
use nalgebra::Vector2;
use rodr_ros::raw::{timestamp_ns, unix_now_ns};
use rodr_ros::readiness::{take_logged, take_logged_info, ReaderWait, SpinWait};
use rodr_ros::renewable::publish_renewing;
use rodr_ros::MicrosHistogram;
use rodr_ros::{LogLevel, RateLimitedLog, RenewablePublisher, RosLogger, RosNode};
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Lockstep publishes are few and each waits for its answer: a writer is renewed at its first
/// refused publish (a reader that died without leaving, a SIGKILLed recorder, fills the send
/// window after 8192 samples and RustDDS keeps it matched for 50 s) and the sample published
/// again on the fresh writer at once.
const STUCK_AFTER: u32 = 1;
/// For this long after a writer of the plant was renewed, a state without an answer goes again
/// every [`FRESH_RETRY`], not after `lockstep_timeout_s`: the controller drops what a writer it
/// has not matched yet sends, and the controller's own writers, which the same dead reader
/// fills about then, are renewed too, so its answers on them may be lost as well (where the
/// controller's fill first, `lockstep_timeout_s` bounds the stall: 1 s by default).
/// Repeats are safe: the controller answers a repeated stamp with its cached command, and the
/// references tell those answers apart ([`super::answers`]).
const FRESH_WINDOW: Duration = Duration::from_secs(2);
const FRESH_RETRY: Duration = Duration::from_millis(20);
/// The controller's reference topic, whose stamps tell a repeated answer from a new one.
const REFERENCE_TOPIC: &str = "/rodr_controller/reference";
/// The stop flag is looked at this often while waiting for an answer.
const STOP_POLL: Duration = Duration::from_millis(50);

/// The run's exit summary (one JSON line).
#[derive(serde::Serialize)]
struct LockstepSummary {
    node: &'static str,
    mode: &'static str,
    samples: u64,
    simulated_s: f64,
    wall_time_s: f64,
    samples_per_s: u64,
    round_trip: rodr_ros::HistogramSummary,
    command_hop: rodr_ros::HistogramSummary,
    resends: u64,
    dropped_duplicates: u64,
    refused_commands: u64,
    publish_failures: u64,
    writer_renewals: u64,
}

/// The plant's counters for the summary.
#[derive(Debug, Default)]
struct Counts {
    resends: u64,
    dropped_duplicates: u64,
    refused: u64,
    publish_failures: u64,
}

/// The two readers the plant waits on: the commands and the controller's references.
struct Inputs {
    commands: ros2_client::Subscription<Float64MultiArray>,
    references: ros2_client::Subscription<msgs::JointState>,
    wait: SpinWait,
}

pub fn run(
    node: &mut RosNode,
    io: Io,
    plant: ArmPlant,
    settings: &NodeSettings,
    stop: &AtomicBool,
) -> Result<(), String> {
    // The controller's references tell its repeated answers from new ones (module doc).
    let mut references = node
        .subscription::<msgs::JointState>(REFERENCE_TOPIC, &rodr_ros::qos::reference_qos())
        .map_err(|e| format!("cannot subscribe to {REFERENCE_TOPIC}: {e}"))?;
    let log = match settings.command_log_path.as_str() {
        "" => None,
        path => Some(std::io::BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| format!("cannot create command_log_path {path}: {e}"))?,
        )),
    };
    let mut commands = io.commands;
    let sigma_s = plant.params().sigma_s;
    let delay_substeps = arm_plant_sim::actuation::delay_substeps(
        settings.actuation.lockstep_delay_s(sigma_s),
        sigma_s,
        plant.params().integrator.substeps,
    )
    .map_err(|e| e.to_string())?;
    let mut wait = ReaderWait::new(&mut commands, "/motor_voltages")?;
    wait.also(&mut references, REFERENCE_TOPIC)?;
    let mut lp = PlantLockstep::new(node, io.states, io.clock, plant, settings, stop, log);
    lp.delay_substeps = delay_substeps;
    if !lp.wait_for_controller(&commands) {
        return Ok(());
    }
    let mut inputs = Inputs {
        commands,
        references,
        wait: SpinWait::new(wait, settings.realtime.spin()),
    };
    let started = Instant::now();
    let result = lp.run_samples(&mut inputs);
    if let Some(mut w) = lp.log.take() {
        w.flush()
            .map_err(|e| format!("writing the command log failed: {e}"))?;
    }
    let done = result?;
    lp.finish(done, started);
    Ok(())
}

/// The lockstep run's state: the plant, the answer tracker, the counters.
struct PlantLockstep<'a> {
    node: &'a mut RosNode,
    states: RenewablePublisher<msgs::JointState>,
    clock: RenewablePublisher<Clock>,
    plant: ArmPlant,
    settings: &'a NodeSettings,
    stop: &'a AtomicBool,
    log: Option<std::io::BufWriter<std::fs::File>>,
    logger: RosLogger,
    limiter: RateLimitedLog,
    tracker: AnswerTracker,
    counts: Counts,
    round_trip: MicrosHistogram,
    /// From each command's publication (its DDS source timestamp; both nodes read the same
    /// system clock) to its take here, µs: the controller reports the other hops.
    command_hop: MicrosHistogram,
    lockstep_timeout: Duration,
    last_params: Instant,
    /// V_{k-1}, which acts over the first d of period k.
    previous_v: Vector2<f64>,
    delay_substeps: u32,
    /// Until when a renewed writer counts as fresh ([`FRESH_WINDOW`]).
    fresh_until: Instant,
}

impl<'a> PlantLockstep<'a> {
    fn new(
        node: &'a mut RosNode,
        states: ros2_client::Publisher<msgs::JointState>,
        clock: ros2_client::Publisher<Clock>,
        plant: ArmPlant,
        settings: &'a NodeSettings,
        stop: &'a AtomicBool,
        log: Option<std::io::BufWriter<std::fs::File>>,
    ) -> Self {
        PlantLockstep {
            logger: node.logger().clone(),
            node,
            states: RenewablePublisher::new(states, STUCK_AFTER),
            clock: RenewablePublisher::new(clock, STUCK_AFTER),
            plant,
            settings,
            stop,
            log,
            limiter: RateLimitedLog::new(Duration::from_secs(2)),
            tracker: AnswerTracker::default(),
            counts: Counts::default(),
            round_trip: MicrosHistogram::new(100_000),
            command_hop: MicrosHistogram::new(100_000),
            lockstep_timeout: Duration::from_secs_f64(settings.lockstep_timeout_s),
            last_params: Instant::now(),
            previous_v: Vector2::zeros(),
            delay_substeps: 0,
            fresh_until: Instant::now(),
        }
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Waits until the joint-state writer and the command reader are both matched, plus
    /// `lockstep_grace_s`, then discards any command received before sample 0. False if asked
    /// to stop meanwhile.
    fn wait_for_controller(
        &mut self,
        commands: &ros2_client::Subscription<Float64MultiArray>,
    ) -> bool {
        let waiting_since = Instant::now();
        let mut last_note = Instant::now();
        loop {
            if self.stopped() {
                return false;
            }
            let readers = self
                .states
                .with(|p| p.get_subscription_count(self.node.node()));
            let writers = commands.get_publisher_count(self.node.node());
            if readers >= self.settings.wait_for_readers as usize && writers >= 1 {
                break;
            }
            if last_note.elapsed() > Duration::from_secs(5) {
                self.logger.info(&format!(
                    "waiting for the controller: /joint_states has {readers} of {} reader(s), /motor_voltages {writers} writer(s) ({:.0} s)",
                    self.settings.wait_for_readers,
                    waiting_since.elapsed().as_secs_f64()
                ));
                last_note = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        std::thread::sleep(Duration::from_secs_f64(self.settings.lockstep_grace_s));
        let mut discarded = 0u64;
        while let Ok(Some(_)) = commands.take() {
            discarded += 1;
        }
        self.logger.info(&format!(
            "controller matched after {:.2} s; starting at sample 0{}",
            waiting_since.elapsed().as_secs_f64(),
            if discarded > 0 {
                format!(" ({discarded} early commands discarded)")
            } else {
                String::new()
            }
        ));
        true
    }

    /// Samples 0, 1, ... until `duration_s`, a stop or an error; returns how many were done.
    fn run_samples(&mut self, inputs: &mut Inputs) -> Result<u64, String> {
        let sigma_s = self.plant.params().sigma_s;
        let sigma_ns = ((sigma_s * 1e9).round() as i64).max(1);
        let samples: u64 = if self.settings.duration_s > 0.0 {
            (self.settings.duration_s / sigma_s).round() as u64
        } else {
            u64::MAX
        };
        let mut done = 0u64;
        for k in 0..samples {
            if self.stopped() {
                break;
            }
            let stamp = Time::from_nanos(k as i64 * sigma_ns);
            let state = joint_state(&self.plant, stamp, &self.settings.joint_names);
            self.publish_state(&state, stamp);
            inputs.wait.expect_soon();
            let sent = Instant::now();
            let Some((msg, resends_k)) = self.await_answer(k, &state, stamp, inputs)? else {
                break;
            };
            self.round_trip.record(sent.elapsed().as_micros() as u64);
            self.apply(k, stamp, resends_k, &msg)?;
            done = k + 1;
            self.poll_params();
        }
        Ok(done)
    }

    /// Every reference the controller sent so far, to the tracker.
    fn take_references(&mut self, inputs: &Inputs) {
        while self.take_reference(inputs) {}
    }

    /// The next reference the controller sent, to the tracker; false when there is none.
    fn take_reference(&mut self, inputs: &Inputs) -> bool {
        let taken = take_logged(
            &inputs.references,
            &mut self.limiter,
            &self.logger,
            REFERENCE_TOPIC,
        );
        if let Some(m) = &taken {
            self.tracker.reference(m.header.stamp.as_nanos());
        }
        taken.is_some()
    }

    /// The joint state first (the controller waits for it), then /clock for the same t_k; a
    /// writer whose send window is full is renewed and the message published on the fresh one
    /// (and [`FRESH_WINDOW`] begins).
    fn publish_state(&mut self, state: &msgs::JointState, stamp: Time) {
        let qos = rodr_ros::qos::joint_states_qos();
        let s = publish_renewing(self.node, &self.states, "/joint_states", &qos, state);
        let qos = rodr_ros::qos::clock_qos();
        let c = publish_renewing(
            self.node,
            &self.clock,
            "/clock",
            &qos,
            &Clock { clock: stamp },
        );
        self.counts.publish_failures += s.failures + c.failures;
        if s.renewed || c.renewed {
            self.fresh_until = Instant::now() + FRESH_WINDOW;
        }
    }

    /// The command answering sample k, and how often its state was sent again; `None` when
    /// asked to stop. Repeats of the answer to k − 1 are dropped; the state goes again after
    /// `lockstep_timeout_s` without an answer, or [`FRESH_RETRY`] within [`FRESH_WINDOW`].
    fn await_answer(
        &mut self,
        k: u64,
        state: &msgs::JointState,
        stamp: Time,
        inputs: &mut Inputs,
    ) -> Result<Option<(Float64MultiArray, u64)>, String> {
        let mut resends_k = 0u64;
        let mut waiting_since = Instant::now();
        loop {
            self.take_references(inputs);
            while let Some((msg, info)) = take_logged_info(
                &inputs.commands,
                &mut self.limiter,
                &self.logger,
                "/motor_voltages",
            ) {
                if let Some(sent_ns) = timestamp_ns(info.source_timestamp()) {
                    self.command_hop
                        .record(unix_now_ns().saturating_sub(sent_ns) / 1000);
                }
                let has_references = self.tracker.pending() > 0
                    && inputs.references.get_publisher_count(self.node.node()) > 0;
                let verdict = match self
                    .tracker
                    .judge(&msg.data, stamp.as_nanos(), has_references)
                {
                    Verdict::Undecided => self.decide(&msg, stamp, inputs)?,
                    v => v,
                };
                if verdict == Verdict::Duplicate {
                    self.counts.dropped_duplicates += 1;
                    continue;
                }
                return Ok(Some((msg, resends_k)));
            }
            if self.stopped() {
                return Ok(None);
            }
            let resend_after = if Instant::now() < self.fresh_until {
                FRESH_RETRY.min(self.lockstep_timeout)
            } else {
                self.lockstep_timeout
            };
            let waited = waiting_since.elapsed();
            if waited >= resend_after {
                waiting_since = Instant::now();
                resends_k += 1;
                self.resend(k, state, stamp, waited >= self.lockstep_timeout);
                inputs.wait.expect_soon();
                continue;
            }
            inputs.wait.wait((resend_after - waited).min(STOP_POLL))?;
        }
    }

    /// A command the tracker cannot place yet: the controller's references decide whether it
    /// repeats the last answer (given up after `lockstep_timeout_s`).
    fn decide(
        &mut self,
        msg: &Float64MultiArray,
        stamp: Time,
        inputs: &mut Inputs,
    ) -> Result<Verdict, String> {
        let give_up = Instant::now() + self.lockstep_timeout;
        loop {
            while self.take_reference(inputs) {
                match self.tracker.judge(&msg.data, stamp.as_nanos(), true) {
                    Verdict::Undecided => {}
                    v => return Ok(v),
                }
            }
            let now = Instant::now();
            if now >= give_up {
                return Ok(self.tracker.give_up());
            }
            inputs.wait.wait((give_up - now).min(STOP_POLL))?;
        }
    }

    /// No command for sample k yet: the state again (warned when `timed_out`, after
    /// `lockstep_timeout_s`).
    fn resend(&mut self, k: u64, state: &msgs::JointState, stamp: Time, timed_out: bool) {
        self.counts.resends += 1;
        if timed_out {
            let timeout_s = self.lockstep_timeout.as_secs_f64();
            self.limiter.log(
                &self.logger,
                LogLevel::Warn,
                "resend",
                &format!("no command for sample {k} within {timeout_s} s: publishing it again"),
            );
        }
        self.publish_state(state, stamp);
    }

    /// Applies the answer to sample k over its period, as the actuation contract says: V_{k-1}
    /// over the first d of the period, V_k after it. An unusable command is 0 V.
    fn apply(
        &mut self,
        k: u64,
        stamp: Time,
        resends_k: u64,
        msg: &Float64MultiArray,
    ) -> Result<(), String> {
        let v = match command_voltages(msg) {
            Ok(v) => v,
            Err(reason) => {
                self.counts.refused += 1;
                self.limiter.log(
                    &self.logger,
                    LogLevel::Warn,
                    "bad-command",
                    &format!("unusable command for sample {k}: {reason}; applying 0 V"),
                );
                [0.0, 0.0]
            }
        };
        if let Some(w) = self.log.as_mut() {
            writeln!(w, "{k},{},{}", v[0], v[1])
                .map_err(|e| format!("writing the command log failed: {e}"))?;
        }
        self.tracker
            .answered(stamp.as_nanos(), resends_k, &msg.data);
        let v = Vector2::new(v[0], v[1]);
        self.plant
            .advance_delayed(&self.previous_v, &v, self.delay_substeps)
            .map_err(|e| e.to_string())?;
        self.previous_v = v;
        Ok(())
    }

    /// Every 50 ms: parameter changes (`lockstep_timeout_s` takes effect).
    fn poll_params(&mut self) {
        if self.last_params.elapsed() <= Duration::from_millis(50) {
            return;
        }
        self.last_params = Instant::now();
        for (name, value) in self.node.poll_param_updates() {
            if name == "lockstep_timeout_s" {
                if let Some(s) = value.as_f64() {
                    self.lockstep_timeout = Duration::from_secs_f64(s);
                }
            }
            self.logger.info(&format!("{name} = {value:?}"));
        }
    }

    /// Prints the summary, then keeps the participant up a moment so reliable retransmissions
    /// of the last samples reach every reader (a recorder included) before the writer goes.
    fn finish(self, done: u64, started: Instant) {
        let wall = started.elapsed().as_secs_f64();
        let sigma_s = self.plant.params().sigma_s;
        let c = &self.counts;
        let summary = rodr_ros::summary::json_line(&LockstepSummary {
            node: "arm_plant_sim",
            mode: "lockstep",
            samples: done,
            simulated_s: done as f64 * sigma_s,
            wall_time_s: rodr_ros::summary::rounded(wall, 3),
            samples_per_s: (done as f64 / wall.max(1e-9)).round() as u64,
            round_trip: self.round_trip.summary(),
            command_hop: self.command_hop.summary(),
            resends: c.resends,
            dropped_duplicates: c.dropped_duplicates,
            refused_commands: c.refused,
            publish_failures: c.publish_failures,
            writer_renewals: self.states.renewals() + self.clock.renewals(),
        });
        self.logger.info(&format!("run finished: {summary}"));
        println!("{summary}");
        let linger = Instant::now();
        while linger.elapsed() < Duration::from_millis(800) && !self.stopped() {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}
