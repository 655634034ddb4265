//! Real time (`use_sim_time:=false`): the plant plays a motor driver. It integrates paced by the
//! wall clock (absolute deadlines every σ on the monotonic clock) and publishes `/joint_states`
//! at the end of each period, stamped with that instant's ROS time (the sample instant).
//!
//! A receiver thread waits on the `/motor_voltages` reader (mio readiness) and time-stamps each
//! command on arrival, plus an emulated extra delay drawn from `actuation.extra_delay_s`. The
//! command then acts when the actuation contract says ([`arm_plant_sim::actuation`]): on arrival, at the
//! next sample instant, or a fixed delay after the newest sample (late ones on arrival), to the
//! RK4 substep (σ/substeps): each period is integrated at its end with the commands at the times
//! they act. A period without a new command holds the previous one; 0 V once the command in force
//! is older than `command_timeout_s` (the driver's watchdog). With `hold_until_first_command`
//! the arm is held at its initial state, published every σ, until the first command arrives:
//! its time (and the disturbance's) starts with the controller's first answer.

use super::params::NodeSettings;
use super::{command_voltages, joint_state, Io};
use arm_plant_sim::actuation::CommandSchedule;
use arm_plant_sim::ArmPlant;
use msgs::{Float64MultiArray, Time};
use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rodr_ros::readiness::{take_logged, ReaderWait};
use rodr_ros::realtime::ApplyRealtime;
use rodr_ros::{LogLevel, MicrosHistogram, RateLimitedLog, RosLogger, RosNode};
use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn ros_now() -> Time {
    let ns = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
    Time::from_nanos(ns)
}

/// Commands received and not yet taken by the simulation: (when it counts as arrived, V).
type Arrivals = Mutex<Vec<(Instant, [f64; 2])>>;

struct Shared {
    arrivals: Arrivals,
    refused: AtomicU64,
    received: AtomicU64,
    command_timeout_ns: AtomicU64,
    /// The newest valid command received, V (reported at exit: a controller's stop must leave 0 V).
    last_command_v: Mutex<Option<[f64; 2]>>,
}

pub fn run(
    node: &mut RosNode,
    io: Io,
    plant: ArmPlant,
    settings: &NodeSettings,
    stop: Arc<AtomicBool>,
) -> Result<(), String> {
    let Io {
        states,
        clock: _clock,
        commands,
    } = io;
    let shared = Arc::new(Shared {
        arrivals: Mutex::new(Vec::with_capacity(1024)),
        refused: AtomicU64::new(0),
        received: AtomicU64::new(0),
        command_timeout_ns: AtomicU64::new((settings.command_timeout_s * 1e9) as u64),
        last_command_v: Mutex::new(None),
    });
    let logger = node.logger().clone();
    // A controller that dies stays matched for RustDDS's lease; renew a writer whose window stays full.
    let stuck_after = ((0.2 / plant.params().sigma_s) as u32).max(10);
    let states = Arc::new(rodr_ros::RenewablePublisher::new(states, stuck_after));
    let seed = plant.params().disturbance.seed ^ 0x5eed_de1a;
    let receiver = {
        let (shared, stop, logger, extra) = (
            shared.clone(),
            stop.clone(),
            logger.clone(),
            settings.extra_delay_s,
        );
        std::thread::Builder::new()
            .name("plant-commands".into())
            .spawn(move || receive_loop(commands, &shared, extra, seed, &stop, &logger))
            .map_err(|e| format!("cannot start the command thread: {e}"))?
    };
    let sim = {
        let (shared, stop, logger, settings, states) = (
            shared.clone(),
            stop.clone(),
            logger.clone(),
            settings.clone(),
            states.clone(),
        );
        std::thread::Builder::new()
            .name("plant-sim".into())
            .spawn(move || {
                for r in settings.realtime.apply_to_loop_thread() {
                    match r {
                        Ok(done) => logger.info(&format!("simulation thread: {done}")),
                        Err(warning) => logger.warn(&warning),
                    }
                }
                sim_loop(plant, &states, &shared, &settings, &stop, &logger)
            })
            .map_err(|e| format!("cannot start the simulation thread: {e}"))?
    };
    while !stop.load(Ordering::Relaxed) && !sim.is_finished() && !receiver.is_finished() {
        std::thread::sleep(Duration::from_millis(20));
        rodr_ros::renewable::renew_if_stuck(
            node,
            &states,
            "/joint_states",
            &rodr_ros::qos::joint_states_qos(),
        );
        for (name, value) in node.poll_param_updates() {
            if name == "command_timeout_s" {
                if let Some(s) = value.as_f64() {
                    shared
                        .command_timeout_ns
                        .store((s * 1e9) as u64, Ordering::Relaxed);
                }
            }
            logger.info(&format!("{name} = {value:?}"));
        }
    }
    stop.store(true, Ordering::Relaxed);
    let received = receiver
        .join()
        .map_err(|_| "the command thread panicked".to_string())?;
    sim.join()
        .map_err(|_| "the simulation thread panicked".to_string())??;
    received
}

/// Takes commands as they arrive and queues them with their (emulated) arrival time.
fn receive_loop(
    mut commands: ros2_client::Subscription<Float64MultiArray>,
    shared: &Shared,
    extra_delay_s: [f64; 2],
    seed: u64,
    stop: &AtomicBool,
    logger: &RosLogger,
) -> Result<(), String> {
    let mut wait = ReaderWait::new(&mut commands, "/motor_voltages")?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut limiter = RateLimitedLog::new(Duration::from_secs(2));
    while !stop.load(Ordering::Relaxed) {
        wait.wait(Duration::from_millis(20))?;
        while let Some(msg) = take_logged(&commands, &mut limiter, logger, "/motor_voltages") {
            let now = Instant::now();
            shared.received.fetch_add(1, Ordering::Relaxed);
            match command_voltages(&msg) {
                Ok(v) => {
                    if let Ok(mut last) = shared.last_command_v.lock() {
                        *last = Some(v);
                    }
                    let extra = if extra_delay_s[1] > 0.0 {
                        rng.gen_range(extra_delay_s[0]..=extra_delay_s[1])
                    } else {
                        0.0
                    };
                    if let Ok(mut q) = shared.arrivals.lock() {
                        if q.len() >= 1024 {
                            q.remove(0);
                        }
                        q.push((now + Duration::from_secs_f64(extra), v));
                    }
                }
                Err(reason) => {
                    shared.refused.fetch_add(1, Ordering::Relaxed);
                    limiter.log_with(logger, LogLevel::Warn, "bad-command", || {
                        format!("refused a command: {reason}")
                    });
                }
            }
        }
    }
    Ok(())
}

/// The run's commands as the actuation contract schedules them ([`CommandSchedule`], in ns
/// from `start`), what it made of them, and the log of every applied command.
struct Actuator {
    schedule: CommandSchedule,
    start: Instant,
    late: u64,
    /// Sample instant → the command acts, µs.
    delay: MicrosHistogram,
    log: Option<std::io::BufWriter<std::fs::File>>,
}

impl Actuator {
    fn ns_since_start(&self, t: Instant) -> i64 {
        i64::try_from(t.saturating_duration_since(self.start).as_nanos()).unwrap_or(i64::MAX)
    }

    /// Queues the commands that arrived.
    fn arrived(&mut self, arrivals: &mut Vec<(Instant, [f64; 2])>) {
        for (at, v) in arrivals.drain(..) {
            let scheduled = self.schedule.arrive(self.ns_since_start(at), v);
            self.late += u64::from(scheduled.late);
            self.delay.record((scheduled.delay_ns.max(0) / 1000) as u64);
        }
    }

    /// The command in force at `t` and since when.
    fn at(&mut self, t: Instant) -> Option<(Instant, [f64; 2])> {
        let t_ns = self.ns_since_start(t);
        let log = &mut self.log;
        let in_force = self.schedule.in_force(t_ns, |acts_ns, v| {
            if let Some(w) = log.as_mut() {
                let _ = writeln!(w, "{},{},{}", acts_ns as f64 * 1e-9, v[0], v[1]);
            }
        });
        in_force.map(|(acts_ns, v)| (self.start + Duration::from_nanos(acts_ns.unsigned_abs()), v))
    }
}

#[derive(Debug)]
struct SimStats {
    /// Period end (the sample instant) → the joint state is handed to DDS, µs.
    publish_lateness: MicrosHistogram,
    watchdog_substeps: u64,
    held_periods: u64,
    late_periods: u64,
    publish_failures: u64,
}

/// The run's exit summary (one JSON line).
#[derive(serde::Serialize)]
struct RealtimeSummary {
    node: &'static str,
    mode: &'static str,
    actuation: &'static str,
    samples: u64,
    wall_time_s: f64,
    commands_received: u64,
    refused_commands: u64,
    watchdog_substeps: u64,
    held_periods: u64,
    /// Periods the arm was held before the first command (`hold_until_first_command`).
    held_before_first_command: u64,
    late_commands: u64,
    actuation_delay: rodr_ros::HistogramSummary,
    late_periods: u64,
    publish_lateness: rodr_ros::HistogramSummary,
    publish_failures: u64,
    writer_renewals: u64,
    /// The last command applied, V (`null` before the first).
    last_command_v: Option<[f64; 2]>,
}

fn sim_loop(
    mut plant: ArmPlant,
    states: &rodr_ros::RenewablePublisher<msgs::JointState>,
    shared: &Shared,
    settings: &NodeSettings,
    stop: &AtomicBool,
    logger: &RosLogger,
) -> Result<(), String> {
    let sigma_s = plant.params().sigma_s;
    let sigma = Duration::from_secs_f64(sigma_s);
    let h = sigma / plant.params().integrator.substeps;
    let spin = settings.realtime.spin();
    let samples: u64 = if settings.duration_s > 0.0 {
        (settings.duration_s / sigma_s).round() as u64
    } else {
        u64::MAX
    };
    let log = match settings.command_log_path.as_str() {
        "" => None,
        path => Some(std::io::BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| format!("cannot create command_log_path {path}: {e}"))?,
        )),
    };
    let start = Instant::now();
    let sigma_ns = i64::try_from(sigma.as_nanos()).unwrap_or(i64::MAX).max(1);
    let mut act = Actuator {
        schedule: CommandSchedule::new(settings.actuation, sigma_ns, 1024),
        start,
        late: 0,
        delay: MicrosHistogram::new(100_000),
        log,
    };
    let mut limiter = RateLimitedLog::new(Duration::from_secs(2));
    let mut stats = SimStats {
        publish_lateness: MicrosHistogram::new(100_000),
        watchdog_substeps: 0,
        held_periods: 0,
        late_periods: 0,
        publish_failures: 0,
    };
    let mut in_watchdog = false;
    let mut k: u64 = 0;
    // Periods held before the first command (`hold_until_first_command`): published, not run.
    let mut holding = settings.hold_until_first_command;
    let mut held: u64 = 0;
    let mut arrivals: Vec<(Instant, [f64; 2])> = Vec::with_capacity(1024);
    while k - held < samples && !stop.load(Ordering::Relaxed) {
        let period_start = start + sigma.mul_f64(k as f64);
        let deadline = period_start + sigma;
        if Instant::now().saturating_duration_since(deadline) > sigma {
            stats.late_periods += 1;
        }
        rodr_ros::realtime::wait_until(deadline, spin);
        take_arrivals(shared, deadline, &mut arrivals);
        if arrivals.is_empty() {
            stats.held_periods += 1;
        }
        holding = holding && arrivals.is_empty();
        act.arrived(&mut arrivals);
        let timeout = Duration::from_nanos(shared.command_timeout_ns.load(Ordering::Relaxed));
        let watchdog_now = if holding {
            held += 1;
            false
        } else {
            integrate_period(&mut plant, &mut act, &mut stats, period_start, h, timeout)?
        };
        if watchdog_now && !in_watchdog {
            logger.warn(&format!(
                "no command for {} s: applying 0 V (watchdog)",
                timeout.as_secs_f64()
            ));
        }
        in_watchdog = watchdog_now;
        // The state is the one at the end of the period: stamp it with that instant's ROS time.
        let stamp = Time::from_nanos(
            ros_now()
                .as_nanos()
                .saturating_sub(i64::try_from(deadline.elapsed().as_nanos()).unwrap_or(0)),
        );
        if states
            .publish(joint_state(&plant, stamp, &settings.joint_names))
            .is_err()
        {
            stats.publish_failures += 1;
            limiter.log(
                logger,
                LogLevel::Warn,
                "publish",
                "publishing /joint_states failed (send window full)",
            );
        }
        stats
            .publish_lateness
            .record(deadline.elapsed().as_micros() as u64);
        k += 1;
    }
    if let Some(w) = act.log.as_mut() {
        let _ = w.flush();
    }
    let summary = summary_line(&act, &stats, shared, states, (k, held), start);
    logger.info(&format!("run finished: {summary}"));
    println!("{summary}");
    Ok(())
}

/// One period of the plant: each substep under the command the actuation contract says acts
/// then, 0 V past the watchdog's timeout; true if the watchdog acted.
fn integrate_period(
    plant: &mut ArmPlant,
    act: &mut Actuator,
    stats: &mut SimStats,
    period_start: Instant,
    h: Duration,
    timeout: Duration,
) -> Result<bool, String> {
    let mut watchdog_now = false;
    plant
        .advance_substeps(|j| {
            let t_j = period_start + h * j;
            match act.at(t_j) {
                Some((since, v)) if t_j.saturating_duration_since(since) <= timeout => {
                    Vector2::new(v[0], v[1])
                }
                Some(_) => {
                    stats.watchdog_substeps += 1;
                    watchdog_now = true;
                    Vector2::zeros()
                }
                None => Vector2::zeros(),
            }
        })
        .map_err(|e| e.to_string())?;
    Ok(watchdog_now)
}

/// The run's exit summary line.
fn summary_line(
    act: &Actuator,
    stats: &SimStats,
    shared: &Shared,
    states: &rodr_ros::RenewablePublisher<msgs::JointState>,
    (k, held): (u64, u64),
    start: Instant,
) -> String {
    rodr_ros::summary::json_line(&RealtimeSummary {
        node: "arm_plant_sim",
        mode: "realtime",
        actuation: act.schedule.mode().name(),
        samples: k,
        wall_time_s: rodr_ros::summary::rounded(start.elapsed().as_secs_f64(), 3),
        commands_received: shared.received.load(Ordering::Relaxed),
        refused_commands: shared.refused.load(Ordering::Relaxed),
        watchdog_substeps: stats.watchdog_substeps,
        held_periods: stats.held_periods,
        held_before_first_command: held,
        late_commands: act.late,
        actuation_delay: act.delay.summary(),
        late_periods: stats.late_periods,
        publish_lateness: stats.publish_lateness.summary(),
        publish_failures: stats.publish_failures,
        writer_renewals: states.renewals(),
        last_command_v: shared.last_command_v.lock().ok().and_then(|last| *last),
    })
}

/// Moves the commands that count as arrived by `deadline` into `out` (later ones wait).
fn take_arrivals(shared: &Shared, deadline: Instant, out: &mut Vec<(Instant, [f64; 2])>) {
    if let Ok(mut q) = shared.arrivals.lock() {
        let mut i = 0;
        while i < q.len() {
            if q[i].0 <= deadline {
                out.push(q.swap_remove(i));
            } else {
                i += 1;
            }
        }
    }
}
