//! Real time (`use_sim_time:=false`, for hardware): the control thread itself waits on the
//! `/joint_states` reader (mio readiness, no async hop) and steps the law once per new sample,
//! as soon as it arrives, at the time of its stamp ([`SampleStream`]): t = stamp − the first
//! stamp, so q_d is the path at the instant the arm was sampled. A repeated or early sample is
//! not stepped (no windup on a frozen state); after a gap the law holds its last uncertainty
//! estimate instead of reading the gap as uncertainty ([`rodr_controller::ControlLaw::bridge_gap`]). A
//! timer runs only as the watchdog: while the newest state is older than `state_timeout_s`
//! (by its stamp against ROS time, or by its receipt) the thread commands 0 V every σ, and the
//! law's memory restarts when data returns. References are stamped with the instant their q_d is
//! for. The thread never waits on the network (non-blocking publishes, failures counted) and the
//! control math does not allocate.

use super::{apply_change, changes_from_updates, reference_message, voltage_message, Change, Io};
use super::{measured, JointMap, MeasuredState};
use msgs::{JointState, JointState2, MotorVoltages2, Time};
use rodr_controller::sample_stream::{Arrival, SampleStream};
use rodr_controller::{Controller, Sample};
use rodr_ros::readiness::{take_logged, ReaderWait};
use rodr_ros::realtime::ApplyRealtime;
use rodr_ros::{qos, LogLevel, MicrosHistogram, RateLimitedLog, RealtimeSettings};
use rodr_ros::{RenewablePublisher, RosLogger, RosNode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn ros_now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// Joint states more than this far ahead of the controller's clock are refused (a driver whose
/// clock runs ahead would otherwise never look stale, and later true stamps would look backwards).
const MAX_FUTURE_NS: i64 = 50_000_000;

type Voltages = RenewablePublisher<MotorVoltages2>;
type References = RenewablePublisher<JointState2>;

pub fn run(
    node: &mut RosNode,
    io: Io,
    ctl: Controller,
    stop: Arc<AtomicBool>,
    sched: RealtimeSettings,
) -> Result<(), String> {
    let Io {
        states,
        voltages,
        reference,
    } = io;
    // A peer that dies stays matched for RustDDS's lease; renew a writer whose window stays full.
    let stuck_after = ((0.2 / ctl.params().sigma_s) as u32).max(10);
    let voltages = Arc::new(RenewablePublisher::new(voltages, stuck_after));
    let reference = Arc::new(RenewablePublisher::new(reference, stuck_after));
    let (tx, rx) = mpsc::channel::<Change>();
    let logger = node.logger().clone();
    let control = {
        let (stop, logger) = (stop.clone(), logger.clone());
        let (voltages, reference) = (voltages.clone(), reference.clone());
        std::thread::Builder::new()
            .name("rodr-control".into())
            .spawn(move || {
                for r in sched.apply_to_loop_thread() {
                    match r {
                        Ok(done) => logger.info(&format!("control thread: {done}")),
                        Err(warning) => logger.warn(&warning),
                    }
                }
                let mut l = ControlLoop::new(ctl, &voltages, &reference, &logger, sched.spin());
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    l.run(states, &rx, &stop)
                }));
                l.stop_motors();
                r.unwrap_or_else(|_| Err("it panicked".to_string()))
            })
            .map_err(|e| format!("cannot start the control thread: {e}"))?
    };
    while !stop.load(Ordering::Relaxed) && !control.is_finished() {
        std::thread::sleep(Duration::from_millis(20));
        let updates = node.poll_param_updates();
        for change in changes_from_updates(node.params(), &updates) {
            let _ = tx.send(change);
        }
        rodr_ros::renewable::renew_if_stuck(
            node,
            &voltages,
            "/motor_voltages",
            &qos::motor_voltages_qos(),
        );
        rodr_ros::renewable::renew_if_stuck(
            node,
            &reference,
            "/rodr_controller/reference",
            &qos::reference_qos(),
        );
    }
    let asked_to_stop = stop.load(Ordering::Relaxed);
    stop.store(true, Ordering::Relaxed);
    match control.join() {
        Err(_) => Err("the control thread panicked".to_string()),
        Ok(Err(e)) => Err(format!("the control thread failed: {e}")),
        Ok(Ok(())) if !asked_to_stop => Err("the control thread ended unexpectedly".to_string()),
        Ok(Ok(())) => Ok(()),
    }
}

fn zero_voltage() -> MotorVoltages2 {
    MotorVoltages2([0.0, 0.0])
}

/// The loop's exit summary (one JSON line).
#[derive(serde::Serialize)]
struct RealtimeSummary {
    node: &'static str,
    mode: &'static str,
    received: u64,
    commanded: u64,
    refused_states: u64,
    repeated_states: u64,
    gaps: u64,
    missed_samples: u64,
    stale_commands: u64,
    publish_failures: u64,
    writer_renewals: u64,
    state_age: rodr_ros::HistogramSummary,
    response: rodr_ros::HistogramSummary,
}

/// The loop's counters and histograms, printed as one JSON line at exit.
#[derive(Debug)]
struct Stats {
    received: u64,
    commanded: u64,
    refused: u64,
    repeated: u64,
    gaps: u64,
    missed_samples: u64,
    stale_commands: u64,
    publish_failures: u64,
    /// Sample stamp → the law is stepped (DDS hop + wake-up), µs.
    state_age: MicrosHistogram,
    /// Sample stamp → the command is handed to DDS, µs.
    response: MicrosHistogram,
}

impl Stats {
    fn new() -> Self {
        Stats {
            received: 0,
            commanded: 0,
            refused: 0,
            repeated: 0,
            gaps: 0,
            missed_samples: 0,
            stale_commands: 0,
            publish_failures: 0,
            state_age: MicrosHistogram::new(100_000),
            response: MicrosHistogram::new(100_000),
        }
    }

    fn json(&self, renewals: u64) -> String {
        rodr_ros::summary::json_line(&RealtimeSummary {
            node: "rodr_controller",
            mode: "realtime",
            received: self.received,
            commanded: self.commanded,
            refused_states: self.refused,
            repeated_states: self.repeated,
            gaps: self.gaps,
            missed_samples: self.missed_samples,
            stale_commands: self.stale_commands,
            publish_failures: self.publish_failures,
            writer_renewals: renewals,
            state_age: self.state_age.summary(),
            response: self.response.summary(),
        })
    }
}

struct ControlLoop<'a> {
    ctl: Controller,
    map: JointMap,
    stream: SampleStream,
    sigma: Duration,
    state_timeout_s: f64,
    voltages: &'a Voltages,
    reference: &'a References,
    names: Arc<[String]>,
    logger: &'a RosLogger,
    limiter: RateLimitedLog,
    stats: Stats,
    /// When the newest stepped sample was received.
    last_fresh: Option<Instant>,
    stale: bool,
    last_zero: Option<Instant>,
    last_t_s: f64,
    /// When the next sample is due (σ after the last one came), for the busy-wait.
    expected: Option<Instant>,
    spin: Duration,
}

impl<'a> ControlLoop<'a> {
    fn new(
        ctl: Controller,
        voltages: &'a Voltages,
        reference: &'a References,
        logger: &'a RosLogger,
        spin: Duration,
    ) -> Self {
        let p = ctl.params();
        let sigma_ns = rodr_controller::sampling::sigma_ns(p.sigma_s);
        ControlLoop {
            map: JointMap::new(&p.joint_names),
            stream: SampleStream::new(sigma_ns, MAX_FUTURE_NS),
            sigma: Duration::from_secs_f64(p.sigma_s),
            state_timeout_s: p.state_timeout_s,
            names: p.joint_names.clone().into(),
            voltages,
            reference,
            logger,
            limiter: RateLimitedLog::new(Duration::from_secs(2)),
            stats: Stats::new(),
            last_fresh: None,
            stale: false,
            last_zero: None,
            last_t_s: 0.0,
            expected: None,
            spin,
            ctl,
        }
    }

    fn run(
        &mut self,
        mut states: ros2_client::Subscription<JointState>,
        changes: &Receiver<Change>,
        stop: &AtomicBool,
    ) -> Result<(), String> {
        let mut wait = ReaderWait::new(&mut states, "/joint_states")?;
        while !stop.load(Ordering::Relaxed) {
            // With realtime.spin_us, sleep only until shortly before the next sample is due.
            let spin_from = self
                .expected
                .filter(|_| !self.spin.is_zero())
                .and_then(|e| e.checked_sub(self.spin));
            let timeout = spin_from.map_or(self.sigma, |t| {
                t.saturating_duration_since(Instant::now()).min(self.sigma)
            });
            wait.wait(timeout)?;
            let mut newest = self.newest_sample(&states);
            if let (None, Some(from)) = (newest, spin_from) {
                let until = from + 2 * self.spin;
                while newest.is_none() && Instant::now() >= from && Instant::now() < until {
                    std::hint::spin_loop();
                    newest = self.newest_sample(&states);
                }
                if newest.is_none() && Instant::now() >= until {
                    self.expected = None;
                }
            }
            match newest {
                Some(s) => self.on_sample(&s),
                None => self.watchdog(),
            }
            while let Ok(change) = changes.try_recv() {
                let said = apply_change(
                    self.ctl.as_mut(),
                    &change,
                    self.last_t_s,
                    &mut self.state_timeout_s,
                );
                self.logger.info(&said);
            }
        }
        Ok(())
    }

    /// Takes everything the reader holds; the newest usable sample, if any (older ones are
    /// superseded: the law steps on the newest and bridges the gap).
    fn newest_sample(
        &mut self,
        states: &ros2_client::Subscription<JointState>,
    ) -> Option<MeasuredState> {
        let mut newest = None;
        while let Some(msg) = take_logged(states, &mut self.limiter, self.logger, "/joint_states") {
            self.stats.received += 1;
            match measured(&self.map, &msg) {
                Ok(s) => newest = Some(s),
                Err(reason) => {
                    self.stats.refused += 1;
                    self.limiter
                        .log_with(self.logger, LogLevel::Warn, "refused", || {
                            format!("refused a joint state: {reason}")
                        });
                }
            }
        }
        newest
    }

    fn on_sample(&mut self, s: &MeasuredState) {
        let now_ns = ros_now_ns();
        let t_s = match self.stream.accept(s.stamp_ns, now_ns) {
            Arrival::Step { t_s, periods } => {
                if periods > 1 {
                    self.stats.gaps += 1;
                    self.stats.missed_samples += (periods - 1) as u64;
                    self.ctl.bridge_gap();
                }
                t_s
            }
            Arrival::TooSoon { dt_ns } => return self.on_too_soon(dt_ns),
            Arrival::Backwards { previous_ns } => {
                self.stats.refused += 1;
                return self.limiter.log_with(self.logger, LogLevel::Warn, "backwards", || {
                    format!(
                        "refused a joint state: stamp {} ns is before the previous {previous_ns} ns",
                        s.stamp_ns
                    )
                });
            }
            Arrival::Future { ahead_ns } => {
                self.stats.refused += 1;
                return self.limiter.log_with(self.logger, LogLevel::Warn, "future", || {
                    format!(
                        "refused a joint state: stamp {} ns is {:.1} ms ahead of this clock (synchronise the driver's clock)",
                        s.stamp_ns,
                        ahead_ns as f64 * 1e-6
                    )
                });
            }
        };
        let age_ns = now_ns.saturating_sub(s.stamp_ns);
        if age_ns as f64 * 1e-9 > self.state_timeout_s {
            // Too old to act on: the watchdog's business.
            return self.command_zero(age_ns);
        }
        let received = Instant::now();
        self.last_fresh = Some(received);
        self.expected = Some(received + self.sigma);
        if self.stale {
            self.stale = false;
            self.logger
                .info("fresh joint states again: control resumes");
        }
        self.stats.state_age.record((age_ns.max(0) / 1000) as u64);
        self.step(t_s, s);
    }

    fn on_too_soon(&mut self, dt_ns: i64) {
        self.stats.repeated += 1;
        let sigma_s = self.sigma.as_secs_f64();
        self.limiter.log_with(self.logger, LogLevel::Warn, "too-soon", || {
            if dt_ns == 0 {
                "a joint state with the same stamp again: not stepped (the driver holds the last command)".to_string()
            } else {
                format!(
                    "a joint state {:.3} ms after the previous, under half of σ = {sigma_s} s: not stepped (is the driver faster than 1/σ?)",
                    dt_ns as f64 * 1e-6
                )
            }
        });
    }

    fn step(&mut self, t_s: f64, s: &MeasuredState) {
        self.last_t_s = t_s;
        let sample = Sample {
            t_s,
            q_rad: s.q_rad.into(),
            qdot_radps: s.qdot_radps.into(),
        };
        match self.ctl.step(&sample) {
            Ok(cmd) => {
                self.stats.commanded += 1;
                self.publish(voltage_message(&cmd));
                if self.stats.commanded == 1 {
                    self.logger
                        .info("first joint state stepped: commanding /motor_voltages");
                }
                let stamp = Time::from_nanos(self.stream.stamp_of(t_s));
                let response_ns = ros_now_ns().saturating_sub(s.stamp_ns);
                self.stats
                    .response
                    .record((response_ns.max(0) / 1000) as u64);
                if self
                    .reference
                    .publish(reference_message(&cmd, stamp, &self.names))
                    .is_err()
                {
                    self.stats.publish_failures += 1;
                }
            }
            Err(e) => {
                self.publish(zero_voltage());
                self.limiter
                    .log_with(self.logger, LogLevel::Error, "step", || {
                        format!("controller refused the sample: {e}; commanding 0 V")
                    });
            }
        }
    }

    fn publish(&mut self, msg: MotorVoltages2) {
        if self.voltages.publish(msg).is_err() {
            self.stats.publish_failures += 1;
        }
    }

    /// No new sample this wake-up: 0 V every σ once the newest is older than the timeout.
    fn watchdog(&mut self) {
        let Some(fresh) = self.last_fresh else {
            self.limiter.log(
                self.logger,
                LogLevel::Info,
                "waiting",
                "waiting for /joint_states",
            );
            return;
        };
        let age = fresh.elapsed();
        if age.as_secs_f64() > self.state_timeout_s {
            self.command_zero(i64::try_from(age.as_nanos()).unwrap_or(i64::MAX));
        }
    }

    fn command_zero(&mut self, age_ns: i64) {
        if self.last_zero.is_some_and(|at| at.elapsed() < self.sigma) {
            return;
        }
        self.last_zero = Some(Instant::now());
        self.stats.stale_commands += 1;
        let timeout_s = self.state_timeout_s;
        if !self.stale {
            self.stale = true;
            self.ctl.reset_memory();
            self.logger.error(&format!(
                "newest joint state is {:.1} ms old (> state_timeout_s = {timeout_s} s): commanding 0 V",
                age_ns as f64 * 1e-6
            ));
        } else {
            self.limiter
                .log_with(self.logger, LogLevel::Error, "stale", || {
                    format!(
                        "still no fresh joint state ({:.1} ms old): commanding 0 V",
                        age_ns as f64 * 1e-6
                    )
                });
        }
        self.publish(zero_voltage());
    }

    /// Leaves the motors at 0 V rather than at the last command until the driver's watchdog,
    /// and prints the statistics.
    fn stop_motors(&mut self) {
        let voltages = self.voltages;
        self.stats.publish_failures += super::hold_zero_voltage(
            |msg| voltages.publish(msg).is_ok(),
            self.sigma,
            self.ctl.params().stop_zero_hold_s,
        );
        let summary = self
            .stats
            .json(self.voltages.renewals() + self.reference.renewals());
        self.logger.info(&format!("loop statistics: {summary}"));
        println!("{summary}");
    }
}
