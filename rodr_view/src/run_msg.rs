//! A message of the run's topics as the pairing takes it.

use bags::stream::{Logged, RunMsg};
use bags::topics;
use msgs::RosMessage;

fn logged<T: RosMessage>(topic: &str, bytes: &[u8], t_ns: u64) -> Result<Logged<T>, String> {
    let msg = msgs::from_cdr::<T>(bytes).map_err(|e| format!("{topic}: {e}"))?;
    Ok(Logged {
        log_time_ns: t_ns,
        publish_time_ns: t_ns,
        msg,
    })
}

/// The message on `topic` (CDR `bytes`, received at `t_ns`) if the pairing uses it: a joint
/// state, a command or a reference; an undecodable one is `Some(Err)`.
pub fn run_msg(topic: &str, bytes: &[u8], t_ns: u64) -> Option<Result<RunMsg, String>> {
    Some(match topic {
        topics::JOINT_STATES => logged(topic, bytes, t_ns).map(RunMsg::State),
        topics::MOTOR_VOLTAGES => logged(topic, bytes, t_ns).map(RunMsg::Voltage),
        topics::REFERENCE => logged(topic, bytes, t_ns).map(RunMsg::Reference),
        _ => return None,
    })
}
