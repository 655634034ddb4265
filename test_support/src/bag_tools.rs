//! Process helpers for the DDS tests: the workspace binaries and the Python interop peer as
//! child processes with a ROS domain of each test's own, inside the loopback-only network
//! namespace. The shared part is the workspace's `test_support`.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::PathBuf;

pub use crate::security;

pub use crate::*;

/// `rodr-bag` of the workspace, from the running test's target directory ([`crate::bin`]).
pub fn rodr_bag() -> PathBuf {
    bin("rodr-bag")
}

/// Runs `rodr-bag ARGS` to its end: exit code, stdout, stderr.
pub fn run_rodr_bag(args: &[&str]) -> (Option<i32>, String, String) {
    let o = std::process::Command::new(rodr_bag())
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A fresh scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    scratch_dir("rodr-bags", test)
}

/// Starts `rodr-bag record -o BAG EXTRA...` in `domain` and waits until it subscribes (the start
/// order of record's doc: the recorder first, then the controller, then the plant).
pub fn start_recorder(
    bag: &std::path::Path,
    extra: &[&str],
    domain: u32,
    dir: &std::path::Path,
) -> Proc {
    start_recorder_at_priority(0, bag, extra, domain, dir)
}

/// [`start_recorder`] on SCHED_FIFO `priority` ([`Proc::spawn_at_priority`]; 0 = the normal
/// scheduler), beside nodes that run at it: on a busy machine a recorder on the normal scheduler
/// falls behind their writers' history.
pub fn start_recorder_at_priority(
    priority: u8,
    bag: &std::path::Path,
    extra: &[&str],
    domain: u32,
    dir: &std::path::Path,
) -> Proc {
    let mut args = vec!["--quiet", "record", "-o", bag.to_str().unwrap()];
    args.extend_from_slice(extra);
    let rec = Proc::spawn_at_priority("recorder", priority, &rodr_bag(), &args, domain, dir);
    assert!(
        wait_until(std::time::Duration::from_secs(30), || rec
            .stderr()
            .contains("recording /")),
        "recorder did not start: {}",
        rec.stderr()
    );
    rec
}

/// The publishers of `topic` a recorder's stderr last said its reader matched (its
/// `TOPIC: N publisher(s) matched` lines); 0 before the first.
pub fn matched_publishers(recorder_stderr: &str, topic: &str) -> usize {
    let prefix = format!("{topic}: ");
    recorder_stderr
        .lines()
        .rev()
        .filter_map(|l| l.strip_prefix(&prefix)?.strip_suffix(" matched"))
        .find_map(|rest| rest.split(' ').next()?.parse().ok())
        .unwrap_or(0)
}

/// The topics the controller publishes and a recorder must match before a lockstep run starts.
pub const CONTROLLER_TOPICS: [&str; 2] = ["/motor_voltages", "/rodr_controller/reference"];

/// The recorder's stderr says its readers matched a publisher of each of the controller's
/// topics.
pub fn recorder_matched(recorder_stderr: &str) -> bool {
    CONTROLLER_TOPICS
        .iter()
        .all(|t| matched_publishers(recorder_stderr, t) >= 1)
}

/// Waits until the recorder's readers matched the controller's publishers (see record's start
/// order): in a secured domain that is a handshake apart from the plant's.
pub fn wait_recorder_matched(rec: &Proc, timeout: std::time::Duration) {
    assert!(
        wait_until(timeout, || recorder_matched(&rec.stderr())),
        "the recorder did not match the controller's publishers: {}",
        rec.stderr()
    );
}

/// The offline runner's commands for `duration_s` of paper-sim1: (k, V1, V2) per sample.
pub fn offline_commands(duration_s: f64) -> Vec<(u64, f64, f64)> {
    let scenario = closed_loop::offline::scenario("paper-sim1")
        .unwrap()
        .with_duration(duration_s);
    let mut out = Vec::new();
    closed_loop::offline::run(&scenario, |s| {
        out.push((s.k, s.voltage_v[0], s.voltage_v[1]))
    })
    .unwrap();
    out
}
