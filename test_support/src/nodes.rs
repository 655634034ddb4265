//! Helpers for the end-to-end tests: the node binaries as separate processes, a ROS domain of each
//! test's own, the loopback-only network namespace, and the Python interop peer. The process,
//! namespace and interop helpers are the workspace's `test_support`; here are the ones that know
//! the nodes and echo.py's output.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::ExitStatus;
use std::time::Duration;

pub use crate::*;

/// A scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    scratch_dir("rodr-e2e", test)
}

/// One `param_client.py` call (one at a time per node: see interop/README.md); panics unless it
/// completed (exit 0), and returns its JSON answer.
pub fn param_call(
    name: &str,
    node: &str,
    args: &[&str],
    domain: u32,
    dir: &std::path::Path,
    watch: &[&Proc],
) -> serde_json::Value {
    let mut all = vec!["--node", node, "--timeout", "30"];
    all.extend_from_slice(args);
    let (s, p) = run_py_watching(
        name,
        "param_client.py",
        &all,
        domain,
        dir,
        Duration::from_secs(90),
        watch,
    );
    assert!(s.success(), "param_client {args:?}: {s:?}\n{}", p.stderr());
    p.last_json()
}

/// The system clock (ROS time) in Unix nanoseconds: the clock of message stamps and of the
/// writers' source timestamps.
pub fn unix_now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as i64
}

/// A JSON array of strings (e.g. the `names` of a parameter list).
pub fn strs(v: &serde_json::Value) -> Vec<&str> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_str().unwrap_or_else(|| panic!("not a string: {x}")))
        .collect()
}

/// A `[f64]` of a JSON array; panics on a non-number (echo.py spells NaN and ±inf as strings).
pub fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| {
            x.as_f64()
                .unwrap_or_else(|| panic!("not a finite number: {x}"))
        })
        .collect()
}

/// `header.stamp` of an echoed JointState, Unix ns.
pub fn stamp_ns(msg: &serde_json::Value) -> i64 {
    let s = &msg["header"]["stamp"];
    s["sec"].as_i64().unwrap() * 1_000_000_000 + s["nanosec"].as_i64().unwrap()
}

/// Messages per second between the first and the last of `msgs`, by echo.py's `_recv_time`.
pub fn recv_rate_hz(msgs: &[serde_json::Value]) -> f64 {
    let t = |m: &serde_json::Value| m["_recv_time"].as_f64().unwrap();
    let (Some(a), Some(b)) = (msgs.first(), msgs.last()) else {
        return 0.0;
    };
    (msgs.len() as f64 - 1.0) / (t(b) - t(a)).max(1e-9)
}

/// Messages per second between the first and the last of `msgs`, by the writer's source time.
pub fn source_rate_hz(msgs: &[serde_json::Value]) -> f64 {
    let t = |m: &serde_json::Value| m["_source_time_ns"].as_i64().unwrap();
    let (Some(a), Some(b)) = (msgs.first(), msgs.last()) else {
        return 0.0;
    };
    (msgs.len() as f64 - 1.0) / ((t(b) - t(a)) as f64 * 1e-9).max(1e-9)
}

/// The Unix time (ns) in the first stderr line of a node's log (`[LEVEL] [sec.nsec] [node]: msg`)
/// that contains `needle`, searching from byte `from`.
pub fn log_time_ns(log: &str, from: usize, needle: &str) -> Option<i64> {
    let line = log.get(from..)?.lines().find(|l| l.contains(needle))?;
    let ts = line.split('[').nth(2)?.split(']').next()?;
    let (s, ns) = ts.split_once('.')?;
    Some(s.parse::<i64>().ok()? * 1_000_000_000 + ns.parse::<i64>().ok()?)
}

/// The real-time node pair (`use_sim_time` false, the default): plant and controller.
pub fn realtime_pair(domain: u32, dir: &std::path::Path) -> (Proc, Proc) {
    let plant = Proc::spawn("plant", &bin("arm_plant_sim"), &[], domain, dir);
    let ctl = Proc::spawn("controller", &bin("rodr_controller"), &[], domain, dir);
    (plant, ctl)
}

/// The controller in lockstep mode (`use_sim_time:=true`): it answers each joint state.
pub fn sim_time_controller(domain: u32, dir: &std::path::Path) -> Proc {
    Proc::spawn(
        "controller",
        &bin("rodr_controller"),
        &["--ros-args", "-p", "use_sim_time:=true"],
        domain,
        dir,
    )
}

/// Starts `echo.py` on `topic` of type `ty` (waiting up to 60 s for a publisher), with `extra`
/// arguments; it echoes until interrupted.
pub fn spawn_echo(
    name: &str,
    topic: &str,
    ty: &str,
    extra: &[&str],
    domain: u32,
    dir: &std::path::Path,
) -> Proc {
    let mut args = vec!["--topic", topic, "--type", ty, "--wait-publisher", "60"];
    args.extend_from_slice(extra);
    spawn_py(name, "echo.py", &args, domain, dir)
}

/// Runs `echo.py` until it has `count` messages of `topic` (60 s for a publisher, 60 s for the
/// messages, 150 s in all), failing at once when one of `watch` ends first; returns it, exited.
pub fn echo_count(
    name: &str,
    topic: &str,
    ty: &str,
    count: usize,
    domain: u32,
    dir: &std::path::Path,
    watch: &[&Proc],
) -> (ExitStatus, Proc) {
    let count = count.to_string();
    run_py_watching(
        name,
        "echo.py",
        &[
            "--topic",
            topic,
            "--type",
            ty,
            "--count",
            &count,
            "--wait-publisher",
            "60",
            "--timeout",
            "60",
        ],
        domain,
        dir,
        Duration::from_secs(150),
        watch,
    )
}

/// Echoes `count` messages of /motor_voltages with echo.py and returns them; `what` names the
/// failure (echo.py and the watched nodes' stderr are shown).
pub fn echo_voltages(
    what: &str,
    count: usize,
    domain: u32,
    dir: &std::path::Path,
    watch: &[&Proc],
) -> Vec<serde_json::Value> {
    let (s, echo) = echo_count(
        "echo-voltages",
        "/motor_voltages",
        "std_msgs/msg/Float64MultiArray",
        count,
        domain,
        dir,
        watch,
    );
    let nodes: Vec<String> = watch
        .iter()
        .map(|p| format!("{}: {}", p.name, p.stderr()))
        .collect();
    assert!(
        s.success(),
        "{what}: echo {s:?}: {}\n{}",
        echo.stderr(),
        nodes.join("\n")
    );
    let msgs = json_lines(&echo.stdout());
    assert_eq!(msgs.len(), count, "{what}");
    msgs
}

/// SIGINT (a clean stop); panics with its stderr unless it exits with success within 30 s.
pub fn stop(p: &mut Proc) {
    let s = p.interrupt(Duration::from_secs(30));
    assert!(s.success(), "{} exited with {s:?}:\n{}", p.name, p.stderr());
}
