//! Lockstep (DESIGN.md "Time: two modes"): the plant owns time.
//!
//! Start: wait until the joint-state writer and the command reader are both matched, plus
//! `lockstep_grace_s` (a match seen here is not yet a match there), then discard any command
//! received before sample 0. Sample k: publish `/clock` = t_k and `/joint_states` stamped
//! t_k = k·σ (exact integer nanoseconds), wait for the command answering k (the first command
//! after the state: the command carries no stamp), hold it over [t_k, t_k + σ), integrate. If none
//! comes within `lockstep_timeout_s`, publish state k again and warn; the controller's second
//! answer may come too: a later command byte-identical to the one applied for k is a repeat or
//! the answer to k + 1, told apart by the controller's `/rodr_controller/reference` stamps
//! ([`super::answers`]). No sample is skipped or applied twice. The actuation contract (`actuation.mode`) is simulated
//! as the offline runner does: V_{k-1} over [t_k, t_k + d), V_k after it (d = 0, σ or the delay). A command that cannot be used (wrong size, NaN) is still
//! the answer to k: the limiter makes it 0 V, and the refusal is logged.

use super::answers::{AnswerTracker, Verdict};
use super::params::NodeSettings;
use super::{command_voltages, joint_state, Io};
use arm_plant_sim::ArmPlant;
use futures::{FutureExt, StreamExt};
use msgs::{Clock, Time};
use nalgebra::Vector2;
use rodr_ros::MicrosHistogram;
use rodr_ros::{LogLevel, RateLimitedLog, RosNode};
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Lockstep publishes are few and each waits for its answer: a writer is renewed after this many
/// refused publishes in a row (a reader that died without leaving, a SIGKILLed recorder, fills the
/// send window after 8192 samples and RustDDS keeps it matched for 50 s).
const STUCK_AFTER: u32 = 2;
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
    resends: u64,
    dropped_duplicates: u64,
    refused_commands: u64,
    publish_failures: u64,
    writer_renewals: u64,
}

pub fn run(
    node: &mut RosNode,
    io: Io,
    mut plant: ArmPlant,
    settings: &NodeSettings,
    stop: &AtomicBool,
) -> Result<(), String> {
    let states = rodr_ros::RenewablePublisher::new(io.states, STUCK_AFTER);
    let clock = rodr_ros::RenewablePublisher::new(io.clock, STUCK_AFTER);
    let commands = io.commands;
    // The controller's references tell its repeated answers from new ones (module doc).
    let references = node
        .subscription::<msgs::JointState>(REFERENCE_TOPIC, &rodr_ros::qos::reference_qos())
        .map_err(|e| format!("cannot subscribe to {REFERENCE_TOPIC}: {e}"))?;
    let logger = node.logger().clone();
    let mut limiter = RateLimitedLog::new(Duration::from_secs(2));
    let mut log = match settings.command_log_path.as_str() {
        "" => None,
        path => Some(std::io::BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| format!("cannot create command_log_path {path}: {e}"))?,
        )),
    };
    // Wait for the controller.
    let waiting_since = Instant::now();
    let mut last_note = Instant::now();
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        let readers = states.with(|p| p.get_subscription_count(node.node()));
        let writers = commands.get_publisher_count(node.node());
        if readers >= settings.wait_for_readers as usize && writers >= 1 {
            break;
        }
        if last_note.elapsed() > Duration::from_secs(5) {
            logger.info(&format!(
                "waiting for the controller: /joint_states has {readers} of {} reader(s), /motor_voltages {writers} writer(s) ({:.0} s)",
                settings.wait_for_readers,
                waiting_since.elapsed().as_secs_f64()
            ));
            last_note = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_secs_f64(settings.lockstep_grace_s));
    let mut discarded = 0u64;
    while let Ok(Some(_)) = commands.take() {
        discarded += 1;
    }
    logger.info(&format!(
        "controller matched after {:.2} s; starting at sample 0{}",
        waiting_since.elapsed().as_secs_f64(),
        if discarded > 0 {
            format!(" ({discarded} early commands discarded)")
        } else {
            String::new()
        }
    ));

    let sigma_s = plant.params().sigma_s;
    let sigma_ns = ((sigma_s * 1e9).round() as i64).max(1);
    let samples: u64 = if settings.duration_s > 0.0 {
        (settings.duration_s / sigma_s).round() as u64
    } else {
        u64::MAX
    };
    let mut lockstep_timeout = Duration::from_secs_f64(settings.lockstep_timeout_s);
    let mut round_trip = MicrosHistogram::new(100_000);
    let (mut resends, mut dropped_duplicates, mut refused, mut publish_failures) =
        (0u64, 0u64, 0u64, 0u64);
    let mut tracker = AnswerTracker::default();
    let started = Instant::now();
    let mut last_params = Instant::now();
    let mut done = 0u64;
    let delay_substeps = arm_plant_sim::actuation::delay_substeps(
        settings.actuation.lockstep_delay_s(sigma_s),
        sigma_s,
        plant.params().integrator.substeps,
    );
    let mut previous_v = Vector2::zeros();
    let mut stream = std::pin::pin!(commands.async_stream());
    let mut reference_stream = std::pin::pin!(references.async_stream());
    let result: Result<(), String> = smol::block_on(async {
        let mut timer = smol::Timer::after(lockstep_timeout);
        for k in 0..samples {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let stamp = Time::from_nanos(k as i64 * sigma_ns);
            let state = joint_state(&plant, stamp, &settings.joint_names);
            // The joint state first (the controller waits for it), then /clock for the same t_k.
            let mut publish_state = |state: &msgs::JointState| {
                if states.publish(state.clone()).is_err() {
                    publish_failures += 1;
                }
                if clock.publish(Clock { clock: stamp }).is_err() {
                    publish_failures += 1;
                }
            };
            publish_state(&state);
            let sent = Instant::now();
            let mut resends_k = 0u64;
            let mut waiting_since = Instant::now();
            let data = loop {
                timer.set_after(STOP_POLL.min(lockstep_timeout));
                let mut timeout = FutureExt::fuse(&mut timer);
                futures::select! {
                    r = stream.select_next_some() => match r {
                        Ok((msg, _)) => {
                            let has_references = tracker.pending() > 0
                                && references.get_publisher_count(node.node()) > 0;
                            let verdict = match tracker.judge(&msg.data, stamp.as_nanos(), has_references) {
                                Verdict::Undecided => {
                                    let mut give_up = smol::Timer::after(lockstep_timeout);
                                    loop {
                                        futures::select! {
                                            r = reference_stream.select_next_some() => {
                                                if let Ok((m, _)) = r {
                                                    tracker.reference(m.header.stamp.as_nanos());
                                                }
                                                match tracker.judge(&msg.data, stamp.as_nanos(), true) {
                                                    Verdict::Undecided => continue,
                                                    v => break v,
                                                }
                                            }
                                            _ = FutureExt::fuse(&mut give_up) => break tracker.give_up(),
                                        }
                                    }
                                }
                                v => v,
                            };
                            if verdict == Verdict::Duplicate {
                                dropped_duplicates += 1;
                                continue;
                            }
                            break Some(msg);
                        }
                        Err(e) => limiter.log(&logger, LogLevel::Error, "read", &format!("reading /motor_voltages failed: {e}")),
                    },
                    r = reference_stream.select_next_some() => {
                        if let Ok((m, _)) = r {
                            tracker.reference(m.header.stamp.as_nanos());
                        }
                    },
                    _ = timeout => {
                        if stop.load(Ordering::Relaxed) {
                            break None;
                        }
                        if waiting_since.elapsed() < lockstep_timeout {
                            continue;
                        }
                        waiting_since = Instant::now();
                        rodr_ros::renewable::renew_if_stuck(node, &states, "/joint_states", &rodr_ros::qos::joint_states_qos());
                        rodr_ros::renewable::renew_if_stuck(node, &clock, "/clock", &rodr_ros::qos::clock_qos());
                        resends += 1;
                        resends_k += 1;
                        limiter.log(&logger, LogLevel::Warn, "resend", &format!("no command for sample {k} within {} s: publishing it again", lockstep_timeout.as_secs_f64()));
                        publish_state(&state);
                    }
                }
            };
            let Some(msg) = data else { break };
            round_trip.record(sent.elapsed().as_micros() as u64);
            let v = match command_voltages(&msg) {
                Ok(v) => v,
                Err(reason) => {
                    refused += 1;
                    limiter.log(
                        &logger,
                        LogLevel::Warn,
                        "bad-command",
                        &format!("unusable command for sample {k}: {reason}; applying 0 V"),
                    );
                    [0.0, 0.0]
                }
            };
            if let Some(w) = log.as_mut() {
                writeln!(w, "{k},{},{}", v[0], v[1])
                    .map_err(|e| format!("writing the command log failed: {e}"))?;
            }
            tracker.answered(stamp.as_nanos(), resends_k, &msg.data);
            // The actuation contract: V_{k-1} over the first d of the period, V_k after it.
            let v = Vector2::new(v[0], v[1]);
            plant
                .advance_delayed(&previous_v, &v, delay_substeps)
                .map_err(|e| e.to_string())?;
            previous_v = v;
            done = k + 1;
            if last_params.elapsed() > Duration::from_millis(50) {
                last_params = Instant::now();
                for (name, value) in node.poll_param_updates() {
                    if name == "lockstep_timeout_s" {
                        if let Some(s) = value.as_f64() {
                            lockstep_timeout = Duration::from_secs_f64(s);
                        }
                    }
                    logger.info(&format!("{name} = {value:?}"));
                }
            }
        }
        Ok(())
    });
    if let Some(mut w) = log {
        w.flush()
            .map_err(|e| format!("writing the command log failed: {e}"))?;
    }
    result?;
    let wall = started.elapsed().as_secs_f64();
    let summary = rodr_ros::summary::json_line(&LockstepSummary {
        node: "arm_plant_sim",
        mode: "lockstep",
        samples: done,
        simulated_s: done as f64 * sigma_s,
        wall_time_s: rodr_ros::summary::rounded(wall, 3),
        samples_per_s: (done as f64 / wall.max(1e-9)).round() as u64,
        round_trip: round_trip.summary(),
        resends,
        dropped_duplicates,
        refused_commands: refused,
        publish_failures,
        writer_renewals: states.renewals() + clock.renewals(),
    });
    logger.info(&format!("run finished: {summary}"));
    println!("{summary}");
    // Keep the participant up a moment so reliable retransmissions of the last samples reach
    // every reader (a recorder included) before the writer disappears.
    let linger = Instant::now();
    while linger.elapsed() < Duration::from_millis(800) && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}
