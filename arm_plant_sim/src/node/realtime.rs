//! Real time (`use_sim_time:=false`): the plant plays a motor driver. It integrates paced by the
//! wall clock (absolute deadlines every σ on the monotonic clock), publishes `/joint_states`
//! stamped with ROS time every σ, applies each command from its arrival (to the RK4 substep:
//! the period just elapsed is integrated with the commands at the times they came), and applies
//! 0 V when no command has come for `command_timeout_s` (the driver's watchdog).

use super::params::NodeSettings;
use super::{command_voltages, joint_state, Io};
use arm_plant_sim::ArmPlant;
use futures::StreamExt;
use msgs::Time;
use nalgebra::Vector2;
use rodr_ros::{LogLevel, RateLimitedLog, RosNode};
use std::collections::VecDeque;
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

struct Shared {
    arrivals: Mutex<VecDeque<(Instant, [f64; 2])>>,
    refused: AtomicU64,
    received: AtomicU64,
    command_timeout_ns: AtomicU64,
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
        arrivals: Mutex::new(VecDeque::with_capacity(1024)),
        refused: AtomicU64::new(0),
        received: AtomicU64::new(0),
        command_timeout_ns: AtomicU64::new((settings.command_timeout_s * 1e9) as u64),
    });
    let logger = node.logger().clone();
    // A controller that dies stays matched for RustDDS's lease; renew a writer whose window stays full.
    let stuck_after = ((0.2 / plant.params().sigma_s) as u32).max(10);
    let states = Arc::new(rodr_ros::RenewablePublisher::new(states, stuck_after));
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
            .spawn(move || sim_loop(plant, &states, &shared, &settings, &stop, &logger))
            .map_err(|e| format!("cannot start the simulation thread: {e}"))?
    };
    let mut limiter = RateLimitedLog::new(Duration::from_secs(2));
    let mut stream = std::pin::pin!(commands.async_stream());
    smol::block_on(async {
        let mut tick = StreamExt::fuse(smol::Timer::interval(Duration::from_millis(20)));
        loop {
            if stop.load(Ordering::Relaxed) || sim.is_finished() {
                break;
            }
            futures::select! {
                r = stream.select_next_some() => match r {
                    Ok((msg, _)) => {
                        let now = Instant::now();
                        shared.received.fetch_add(1, Ordering::Relaxed);
                        match command_voltages(&msg) {
                            Ok(v) => {
                                if let Ok(mut q) = shared.arrivals.lock() {
                                    if q.len() >= 1024 { q.pop_front(); }
                                    q.push_back((now, v));
                                }
                            }
                            Err(reason) => {
                                shared.refused.fetch_add(1, Ordering::Relaxed);
                                limiter.log(&logger, LogLevel::Warn, "bad-command", &format!("refused a command: {reason}"));
                            }
                        }
                    }
                    Err(e) => limiter.log(&logger, LogLevel::Error, "read", &format!("reading /motor_voltages failed: {e}")),
                },
                _ = tick.next() => {
                    rodr_ros::renewable::renew_if_stuck(node, &states, "/joint_states", &rodr_ros::qos::joint_states_qos());
                    for (name, value) in node.poll_param_updates() {
                        if name == "command_timeout_s" {
                            if let Some(s) = value.as_f64() {
                                shared.command_timeout_ns.store((s * 1e9) as u64, Ordering::Relaxed);
                            }
                        }
                        logger.info(&format!("{name} = {value:?}"));
                    }
                }
            }
        }
    });
    stop.store(true, Ordering::Relaxed);
    sim.join()
        .map_err(|_| "the simulation thread panicked".to_string())?
}

fn sim_loop(
    mut plant: ArmPlant,
    states: &rodr_ros::RenewablePublisher<msgs::JointState>,
    shared: &Shared,
    settings: &NodeSettings,
    stop: &AtomicBool,
    logger: &rodr_ros::RosLogger,
) -> Result<(), String> {
    let sigma_s = plant.params().sigma_s;
    let sigma = Duration::from_secs_f64(sigma_s);
    let substeps = plant.params().integrator.substeps;
    let h = sigma / substeps;
    let samples: u64 = if settings.duration_s > 0.0 {
        (settings.duration_s / sigma_s).round() as u64
    } else {
        u64::MAX
    };
    let mut log = match settings.command_log_path.as_str() {
        "" => None,
        path => Some(std::io::BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| format!("cannot create command_log_path {path}: {e}"))?,
        )),
    };
    let mut limiter = RateLimitedLog::new(Duration::from_secs(2));
    let start = Instant::now();
    let mut current: Option<(Instant, [f64; 2])> = None;
    let (mut watchdog_substeps, mut late_periods, mut publish_failures) = (0u64, 0u64, 0u64);
    let mut in_watchdog = false;
    let mut k: u64 = 0;
    let mut arrivals: Vec<(Instant, [f64; 2])> = Vec::with_capacity(1024);
    while k < samples && !stop.load(Ordering::Relaxed) {
        let period_start = start + sigma.mul_f64(k as f64);
        let deadline = period_start + sigma;
        let now = Instant::now();
        if now < deadline {
            std::thread::sleep(deadline - now);
        } else if now - deadline > sigma {
            late_periods += 1;
        }
        // The commands that arrived by the end of this period (later ones wait for the next).
        arrivals.clear();
        if let Ok(mut q) = shared.arrivals.lock() {
            while q.front().is_some_and(|(at, _)| *at <= deadline) {
                if let Some(a) = q.pop_front() {
                    arrivals.push(a);
                }
            }
        }
        let timeout = Duration::from_nanos(shared.command_timeout_ns.load(Ordering::Relaxed));
        let mut next = 0usize;
        let mut watchdog_now = false;
        plant
            .advance_substeps(|j| {
                let t_j = period_start + h * j;
                while next < arrivals.len() && arrivals[next].0 <= t_j {
                    current = Some(arrivals[next]);
                    next += 1;
                }
                match current {
                    Some((at, v)) if t_j.saturating_duration_since(at) <= timeout => {
                        Vector2::new(v[0], v[1])
                    }
                    Some(_) => {
                        watchdog_substeps += 1;
                        watchdog_now = true;
                        Vector2::zeros()
                    }
                    None => Vector2::zeros(),
                }
            })
            .map_err(|e| e.to_string())?;
        // Commands that came after the last substep began act from the next period on.
        if let Some(last) = arrivals.get(next..).and_then(|rest| rest.last()) {
            current = Some(*last);
        }
        if let (Some(w), Some(&(at, v))) = (log.as_mut(), arrivals.last()) {
            let _ = writeln!(
                w,
                "{},{},{}",
                at.duration_since(start).as_secs_f64(),
                v[0],
                v[1]
            );
        }
        if watchdog_now && !in_watchdog && current.is_some() {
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
            publish_failures += 1;
            limiter.log(
                logger,
                LogLevel::Warn,
                "publish",
                "publishing /joint_states failed (send window full)",
            );
        }
        k += 1;
    }
    if let Some(mut w) = log {
        let _ = w.flush();
    }
    let summary = format!(
        "{{\"node\": \"arm_plant_sim\", \"mode\": \"realtime\", \"samples\": {k}, \"wall_time_s\": {:.3}, \"commands_received\": {}, \"refused_commands\": {}, \"watchdog_substeps\": {watchdog_substeps}, \"late_periods\": {late_periods}, \"publish_failures\": {publish_failures}, \"writer_renewals\": {}}}",
        start.elapsed().as_secs_f64(),
        shared.received.load(Ordering::Relaxed),
        shared.refused.load(Ordering::Relaxed),
        states.renewals()
    );
    logger.info(&format!("run finished: {summary}"));
    println!("{summary}");
    Ok(())
}
