//! Real time (`use_sim_time:=false`, for hardware): a control thread on absolute deadlines every σ
//! (monotonic clock) uses the newest joint state. A state older than `state_timeout_s` (its stamp
//! against ROS time, the system clock) commands 0 V with a rate-limited error until fresh data
//! returns; the controller then restarts its time-delay memory (the gap is not uncertainty).
//! The trajectory's time starts at 0 with the first fresh state. The deadline grid is phase-locked
//! to the arrivals of the joint states (moved at most 20 µs a tick toward waking 100 µs after each
//! arrival): without it the state used is anywhere up to σ old, which the law cannot afford. The thread never waits on the
//! network (non-blocking publishes, failures counted) and the control math does not allocate.

use super::{
    apply_change, changes_from_updates, reference_message, voltage_message, Change, Io, JointMap,
    MeasuredState,
};
use futures::StreamExt;
use msgs::{Float64MultiArray, JointState, Time};
use rodr_controller::{RodrController, Sample};
use rodr_ros::MicrosHistogram;
use rodr_ros::{qos, LogLevel, RateLimitedLog, RenewablePublisher, RosLogger, RosNode};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn ros_now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// Joint states more than this far ahead of the controller's clock are refused (a driver whose
/// clock runs ahead would otherwise never look stale, and later true stamps would look backwards).
const MAX_FUTURE_NS: i64 = 50_000_000;

/// Phase lock target: wake this long after a new joint state arrives, ns.
const PHASE_LEAD_NS: i64 = 100_000;
/// Largest phase correction per tick, ns.
const PHASE_STEP_NS: i64 = 20_000;

struct Shared {
    /// The newest accepted state and when it was received (monotonic).
    latest: Mutex<Option<(MeasuredState, Instant)>>,
    refused: AtomicU64,
}

pub fn run(
    node: &mut RosNode,
    io: Io,
    ctl: RodrController,
    stop: Arc<AtomicBool>,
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
    let shared = Arc::new(Shared {
        latest: Mutex::new(None),
        refused: AtomicU64::new(0),
    });
    let (tx, rx) = mpsc::channel::<Change>();
    let map = JointMap::new(&ctl.params().joint_names);
    let logger = node.logger().clone();
    let control = {
        let (shared, stop, logger) = (shared.clone(), stop.clone(), logger.clone());
        let (voltages, reference) = (voltages.clone(), reference.clone());
        std::thread::Builder::new()
            .name("rodr-control".into())
            .spawn(move || control_loop(ctl, &voltages, &reference, &shared, &rx, &stop, &logger))
            .map_err(|e| format!("cannot start the control thread: {e}"))?
    };
    let mut limiter = RateLimitedLog::new(Duration::from_secs(2));
    let mut stream = std::pin::pin!(states.async_stream());
    smol::block_on(async {
        let mut tick = StreamExt::fuse(smol::Timer::interval(Duration::from_millis(20)));
        loop {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            futures::select! {
                r = stream.select_next_some() => {
                    let Some(msg) = limiter.read_ok(&logger, "/joint_states", r) else { continue };
                    match map.extract(&msg) {
                        Ok(s) if s.stamp_ns > ros_now_ns().saturating_add(MAX_FUTURE_NS) => {
                            shared.refused.fetch_add(1, Ordering::Relaxed);
                            limiter.log(&logger, LogLevel::Warn, "future", &format!(
                                "refused a joint state: stamp {} ns is {:.1} ms ahead of this clock (synchronise the driver's clock)",
                                s.stamp_ns, (s.stamp_ns - ros_now_ns()) as f64 * 1e-6));
                        }
                        Ok(s) => {
                            if let Ok(mut latest) = shared.latest.lock() {
                                match *latest {
                                    Some((prev, _)) if s.stamp_ns < prev.stamp_ns => {
                                        shared.refused.fetch_add(1, Ordering::Relaxed);
                                        limiter.log(&logger, LogLevel::Warn, "backwards", &format!(
                                            "refused a joint state: stamp {} ns is before the previous {} ns", s.stamp_ns, prev.stamp_ns));
                                    }
                                    _ => *latest = Some((s, Instant::now())),
                                }
                            }
                        }
                        Err(reason) => {
                            shared.refused.fetch_add(1, Ordering::Relaxed);
                            limiter.log(&logger, LogLevel::Warn, "refused", &format!("refused a joint state: {reason}"));
                        }
                    }
                }
                _ = tick.next() => {
                    let updates = node.poll_param_updates();
                    for change in changes_from_updates(node.params(), &updates) {
                        let _ = tx.send(change);
                    }
                    rodr_ros::renewable::renew_if_stuck(node, &voltages, "/motor_voltages", &qos::motor_voltages_qos());
                    rodr_ros::renewable::renew_if_stuck(node, &reference, "/rodr_controller/reference", &qos::reference_qos());
                }
            }
        }
    });
    drop(tx);
    control
        .join()
        .map_err(|_| "the control thread panicked".to_string())
}

fn zero_voltage() -> Float64MultiArray {
    Float64MultiArray::motor_voltages(&[0.0, 0.0])
}

fn control_loop(
    mut ctl: RodrController,
    voltages: &RenewablePublisher<Float64MultiArray>,
    reference: &RenewablePublisher<JointState>,
    shared: &Shared,
    changes: &Receiver<Change>,
    stop: &AtomicBool,
    logger: &RosLogger,
) {
    let sigma_s = ctl.params().sigma_s;
    let sigma = Duration::from_secs_f64(sigma_s);
    let names = ctl.params().joint_names.clone();
    let mut state_timeout_s = ctl.params().state_timeout_s;
    let mut lateness = MicrosHistogram::new(100_000);
    let mut state_age = MicrosHistogram::new(100_000);
    let mut limiter = RateLimitedLog::new(Duration::from_secs(2));
    let (mut ticks, mut overruns, mut missed, mut publish_failures, mut stale_ticks, mut commanded) =
        (0u64, 0u64, 0u64, 0u64, 0u64, 0u64);
    let mut first_tick: Option<(u64, i64)> = None;
    let mut stale = false;
    let mut last_t_s = 0.0;
    let start = Instant::now();
    let mut tick: u64 = 0;
    let zero = zero_voltage();
    // Phase lock: the deadline grid start + k·σ + phase is moved, at most PHASE_STEP_NS a tick,
    // toward waking PHASE_LEAD_NS after each new joint state arrives, so the state used is fresh
    // (its age is the delay the time-delay estimate has to live with).
    let sigma_ns = i64::try_from(sigma.as_nanos()).unwrap_or(i64::MAX).max(1);
    let mut phase_ns: i64 = 0;
    let mut last_used_stamp: Option<i64> = None;
    while !stop.load(Ordering::Relaxed) {
        let base = start + sigma.mul_f64(tick as f64);
        let deadline = if phase_ns >= 0 {
            base + Duration::from_nanos(phase_ns.unsigned_abs())
        } else {
            base.checked_sub(Duration::from_nanos(phase_ns.unsigned_abs()))
                .unwrap_or(start)
        };
        let now = Instant::now();
        if now < deadline {
            std::thread::sleep(deadline - now);
        }
        let woke = Instant::now();
        let late = woke.saturating_duration_since(deadline);
        lateness.record(late.as_micros() as u64);
        ticks += 1;
        if late > sigma {
            overruns += 1;
            let skip = (late.as_secs_f64() / sigma_s).floor() as u64;
            missed += skip;
            limiter.log(
                logger,
                LogLevel::Warn,
                "overrun",
                &format!(
                    "control tick {tick} started {} µs late: skipping {skip} periods",
                    late.as_micros()
                ),
            );
            tick += skip;
        }
        let latest = shared.latest.lock().ok().and_then(|l| *l);
        if let Some((s, received)) = latest {
            if last_used_stamp != Some(s.stamp_ns) && received <= woke {
                let lag_ns = i64::try_from((woke - received).as_nanos()).unwrap_or(i64::MAX);
                let error =
                    (PHASE_LEAD_NS - lag_ns + sigma_ns / 2).rem_euclid(sigma_ns) - sigma_ns / 2;
                phase_ns += (error / 8).clamp(-PHASE_STEP_NS, PHASE_STEP_NS);
            }
            last_used_stamp = Some(s.stamp_ns);
        }
        let mut publish = |msg: Float64MultiArray| {
            if voltages.publish(msg).is_err() {
                publish_failures += 1;
            }
        };
        match latest {
            None => {
                limiter.log(
                    logger,
                    LogLevel::Info,
                    "waiting",
                    "waiting for /joint_states",
                );
            }
            Some((s, received)) => {
                // Stale if old by its stamp or by when it came (whichever is older).
                let age_ns = ros_now_ns()
                    .saturating_sub(s.stamp_ns)
                    .max(i64::try_from(received.elapsed().as_nanos()).unwrap_or(i64::MAX));
                if age_ns as f64 * 1e-9 > state_timeout_s {
                    stale_ticks += 1;
                    if !stale {
                        stale = true;
                        ctl.reset_memory();
                        logger.error(&format!(
                            "newest joint state is {:.1} ms old (> state_timeout_s = {} s): commanding 0 V", age_ns as f64 * 1e-6, state_timeout_s));
                    } else {
                        limiter.log(
                            logger,
                            LogLevel::Error,
                            "stale",
                            &format!(
                                "still no fresh joint state ({:.1} ms old): commanding 0 V",
                                age_ns as f64 * 1e-6
                            ),
                        );
                    }
                    publish(zero.clone());
                } else {
                    if stale {
                        stale = false;
                        logger.info("fresh joint states again: control resumes");
                    }
                    let (k0, origin_ns) = *first_tick.get_or_insert((tick, ros_now_ns()));
                    let t_s = (tick - k0) as f64 * sigma_s;
                    last_t_s = t_s;
                    state_age.record((age_ns.max(0) / 1000) as u64);
                    match ctl.step(&Sample {
                        t_s,
                        q_rad: s.q_rad.into(),
                        qdot_radps: s.qdot_radps.into(),
                    }) {
                        Ok(cmd) => {
                            commanded += 1;
                            publish(voltage_message(&cmd));
                            // Stamped with the instant q_d is evaluated for (ground truth).
                            let stamp = Time::from_nanos(origin_ns + (t_s * 1e9).round() as i64);
                            if reference
                                .publish(reference_message(&cmd, stamp, &names))
                                .is_err()
                            {
                                publish_failures += 1;
                            }
                        }
                        Err(e) => {
                            publish(zero.clone());
                            limiter.log(
                                logger,
                                LogLevel::Error,
                                "step",
                                &format!("controller refused the sample: {e}; commanding 0 V"),
                            );
                        }
                    }
                }
            }
        }
        while let Ok(change) = changes.try_recv() {
            logger.info(&apply_change(
                &mut ctl,
                &change,
                last_t_s,
                &mut state_timeout_s,
            ));
        }
        tick += 1;
    }
    // Leave the motors at 0 V rather than at the last command until the driver's watchdog.
    let _ = voltages.publish(zero);
    let summary = format!(
        "{{\"node\": \"rodr_controller\", \"mode\": \"realtime\", \"ticks\": {ticks}, \"commanded\": {commanded}, \"stale_ticks\": {stale_ticks}, \"overruns\": {overruns}, \"missed_periods\": {missed}, \"publish_failures\": {publish_failures}, \"refused_states\": {}, \"writer_renewals\": {}, \"lateness\": {}, \"state_age\": {}}}",
        shared.refused.load(Ordering::Relaxed),
        voltages.renewals() + reference.renewals(),
        lateness.json(),
        state_age.json()
    );
    logger.info(&format!("loop statistics: {summary}"));
    println!("{summary}");
}
