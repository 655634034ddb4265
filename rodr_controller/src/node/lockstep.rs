//! Lockstep (`use_sim_time:=true`): the plant owns time. Every joint state is answered with exactly
//! one command: a new stamp is computed at t_k = k·σ with k = round(stamp/σ) (the offline
//! runner's k·σ, so both are bit-identical); a stamp already answered gets the byte-identical
//! command again without recomputing. Unusable messages are refused with a logged reason and get
//! no answer (the plant never sends them; a third party's message must not be answered with a
//! command the plant would take for its own).

use super::{apply_change, changes_from_updates, reference_message, voltage_message, Io, JointMap};
use futures::StreamExt;
use msgs::{JointState, JointState2, MotorVoltages2};
use rodr_controller::{ControlLaw, Controller, Sample};
use rodr_ros::{LogLevel, RateLimitedLog, RenewablePublisher, RosNode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use rodr_controller::sampling::{sample_index, sample_time_s, sigma_ns as sigma_in_ns};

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

/// Lockstep publishes are few and each waits for its answer: a writer is renewed after this many
/// refused publishes in a row (a peer that died without leaving fills its window; RustDDS keeps
/// it matched for 50 s).
const STUCK_AFTER: u32 = 2;

pub fn run(
    node: &mut RosNode,
    io: Io,
    mut ctl: Controller,
    stop: &AtomicBool,
) -> Result<(), String> {
    let voltages = RenewablePublisher::new(io.voltages, STUCK_AFTER);
    let references = RenewablePublisher::new(io.reference, STUCK_AFTER);
    let states = io.states;
    let sigma_s = ctl.params().sigma_s;
    let sigma_ns = sigma_in_ns(sigma_s);
    let map = JointMap::new(&ctl.params().joint_names);
    // The sample last answered: (k, its stamp, the answer).
    let mut last: Option<(i64, i64, MotorVoltages2, JointState2)> = None;
    let mut counters = Counters::default();
    let mut limiter = RateLimitedLog::new(Duration::from_secs(2));
    let mut state_timeout_s = ctl.params().state_timeout_s;
    let logger = node.logger().clone();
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
                    let s = match map.extract(&msg) {
                        Ok(s) => s,
                        Err(reason) => {
                            counters.refused += 1;
                            limiter.log(&logger, LogLevel::Warn, "refused", &format!("refused a joint state: {reason}"));
                            continue;
                        }
                    };
                    let k = sample_index(s.stamp_ns, sigma_ns);
                    let (volts, reference) = match &last {
                        Some((last_k, stamp, v, r)) if *last_k == k => {
                            if *stamp == s.stamp_ns {
                                counters.resent += 1;
                            } else {
                                counters.merged += 1;
                                limiter.log_with(&logger, LogLevel::Warn, "merged", || format!(
                                    "joint states stamped {stamp} ns and {} ns both round to sample {k}: the plant's σ is smaller than sigma_s = {sigma_s} s; answering with sample {k}'s command", s.stamp_ns));
                            }
                            (*v, r.clone())
                        }
                        Some((last_k, _, _, _)) if k == 0 && *last_k > 0 => {
                            // A plant that starts again from sample 0: a new run, a fresh controller.
                            logger.warn(&format!("joint state of sample 0 after sample {last_k}: a new run starts, the controller restarts"));
                            match rodr_controller::build(ctl.params().clone()) {
                                Ok(fresh) => ctl = fresh,
                                Err(e) => {
                                    logger.error(&format!("cannot restart the controller: {e}"));
                                    continue;
                                }
                            }
                            last = None;
                            match answer(ctl.as_mut(), &map, &msg, &s, k, sigma_s) {
                                Ok((v, r)) => {
                                    counters.answered += 1;
                                    last = Some((k, s.stamp_ns, v, r.clone()));
                                    (v, r)
                                }
                                Err(e) => {
                                    counters.refused += 1;
                                    limiter.log(&logger, LogLevel::Warn, "step", &format!("refused a joint state: {e}"));
                                    continue;
                                }
                            }
                        }
                        Some((last_k, _, _, _)) if k < *last_k => {
                            counters.refused += 1;
                            limiter.log(&logger, LogLevel::Warn, "backwards",
                                &format!("refused a joint state: stamp {} ns (sample {k}) is before sample {last_k}", s.stamp_ns));
                            continue;
                        }
                        _ => {
                            if let Some((last_k, _, _, _)) = &last {
                                if k != *last_k + 1 {
                                    limiter.log(&logger, LogLevel::Warn, "gap", &format!(
                                        "sample {k} follows sample {last_k}: the plant's σ differs from sigma_s = {sigma_s} s or samples were lost; the nominal model assumes one σ per sample"));
                                }
                            }
                            match answer(ctl.as_mut(), &map, &msg, &s, k, sigma_s) {
                                Ok((v, r)) => {
                                    counters.answered += 1;
                                    last = Some((k, s.stamp_ns, v, r.clone()));
                                    (v, r)
                                }
                                Err(e) => {
                                    counters.refused += 1;
                                    limiter.log(&logger, LogLevel::Warn, "step", &format!("refused a joint state: {e}"));
                                    continue;
                                }
                            }
                        }
                    };
                    if voltages.publish(volts).is_err() {
                        counters.publish_failures += 1;
                        limiter.log(&logger, LogLevel::Warn, "publish", "publishing /motor_voltages failed (send window full)");
                    }
                    if references.publish(reference).is_err() {
                        counters.publish_failures += 1;
                    }
                }
                _ = tick.next() => {
                    rodr_ros::renewable::renew_if_stuck(node, &voltages, "/motor_voltages", &rodr_ros::qos::motor_voltages_qos());
                    rodr_ros::renewable::renew_if_stuck(node, &references, "/rodr_controller/reference", &rodr_ros::qos::reference_qos());
                    let updates = node.poll_param_updates();
                    if !updates.is_empty() {
                        let t_now = last.as_ref().map_or(0.0, |(k, _, _, _)| *k as f64 * sigma_s);
                        for change in changes_from_updates(node.params(), &updates) {
                            let line = apply_change(ctl.as_mut(), &change, t_now, &mut state_timeout_s);
                            logger.info(&line);
                        }
                    }
                }
            }
        }
    });
    // Leave a plant still running at 0 V rather than at the last answer: one 0 V (a lockstep
    // plant takes each command as the answer to a state), then the writer stays for
    // stop_zero_hold_s so the reliable protocol can repair it if it was lost.
    if voltages.publish(MotorVoltages2([0.0, 0.0])).is_err() {
        counters.publish_failures += 1;
    }
    std::thread::sleep(Duration::from_secs_f64(ctl.params().stop_zero_hold_s));
    let summary = format!(
        "{{\"node\": \"rodr_controller\", \"mode\": \"lockstep\", \"answered\": {}, \"resent\": {}, \"merged\": {}, \"refused\": {}, \"publish_failures\": {}, \"writer_renewals\": {}}}",
        counters.answered,
        counters.resent,
        counters.merged,
        counters.refused,
        counters.publish_failures,
        voltages.renewals() + references.renewals()
    );
    logger.info(&format!("loop statistics: {summary}"));
    println!("{summary}");
    Ok(())
}

/// Computes the answer to sample k.
fn answer(
    ctl: &mut dyn ControlLaw,
    map: &JointMap,
    msg: &JointState,
    s: &super::MeasuredState,
    k: i64,
    sigma_s: f64,
) -> Result<(MotorVoltages2, JointState2), rodr_controller::ControllerError> {
    let cmd = ctl.step(&Sample {
        t_s: sample_time_s(k, sigma_s),
        q_rad: s.q_rad.into(),
        qdot_radps: s.qdot_radps.into(),
    })?;
    Ok((
        voltage_message(&cmd),
        reference_message(&cmd, msg.header.stamp, map.names()),
    ))
}
