//! Faults of the real-time node pair, observed from outside (Cyclone DDS peer in `interop/`):
//! a plant killed mid-run (the controller commands 0 V, then resumes with a new plant), a
//! controller killed mid-run (the plant's watchdog applies 0 V), and bad joint states on the wire
//! (refused with a logged reason; the driver only ever sees finite voltages within the limit).
//! Latencies are bounded loosely (the machine is shared and loaded) and printed for the record.

#![allow(clippy::unwrap_used)]

use test_support::nodes as support;

use serde_json::Value;
use std::time::Duration;
use support::*;

const LIMIT_V: f64 = 40.0;

fn voltages(m: &Value) -> [f64; 2] {
    let v = f64s(&m["data"]);
    assert_eq!(v.len(), 2, "{m}");
    assert!(
        v.iter().all(|x| x.is_finite() && x.abs() <= LIMIT_V),
        "voltage out of range: {m}"
    );
    [v[0], v[1]]
}

fn source_ns(m: &Value) -> i64 {
    m["_source_time_ns"].as_i64().unwrap()
}

fn is_zero(v: [f64; 2]) -> bool {
    v == [0.0, 0.0]
}

#[test]
fn a_killed_plant_makes_the_controller_command_zero_and_a_new_plant_resumes_control() {
    if !dds_allowed(
        "a_killed_plant_makes_the_controller_command_zero_and_a_new_plant_resumes_control",
    ) {
        return;
    }
    let _serial = serial();
    let dir = scratch("faults-kill-plant");
    let domain = 111;
    let (mut plant, mut ctl) = realtime_pair(domain, &dir);
    let mut echo = spawn_echo(
        "echo-voltages",
        "/motor_voltages",
        "std_msgs/msg/Float64MultiArray",
        &[],
        domain,
        &dir,
    );
    let nonzero_after = |t_ns: i64, echo: &Proc| {
        json_lines(&echo.stdout())
            .iter()
            .filter(|m| source_ns(m) > t_ns && !is_zero(voltages(m)))
            .count()
    };
    wait_for(
        Duration::from_secs(90),
        &[&plant, &ctl, &echo],
        "control",
        || nonzero_after(0, &echo) >= 1000,
    );
    let ctl_log_before = ctl.stderr().len();
    let t_kill = unix_now_ns();
    plant.kill();
    let first_zero = |echo: &Proc| {
        json_lines(&echo.stdout())
            .iter()
            .find(|m| source_ns(m) > t_kill && is_zero(voltages(m)))
            .map(source_ns)
    };
    wait_for(
        Duration::from_secs(20),
        &[&ctl, &echo],
        "a 0 V command after the plant died",
        || first_zero(&echo).is_some(),
    );
    let zero_at = first_zero(&echo).unwrap();
    let to_zero_s = (zero_at - t_kill) as f64 * 1e-9;
    wait_for(
        Duration::from_secs(10),
        &[&ctl],
        "the controller's error",
        || log_time_ns(&ctl.stderr(), ctl_log_before, "commanding 0 V").is_some(),
    );
    let log = ctl.stderr();
    let line = log[ctl_log_before..]
        .lines()
        .find(|l| l.contains("commanding 0 V"))
        .unwrap();
    assert!(line.starts_with("[ERROR]"), "{line}");

    // A new plant (a restarted driver): control resumes.
    let t_new = unix_now_ns();
    let mut plant2 = Proc::spawn("plant2", &bin("arm_plant_sim"), &[], domain, &dir);
    wait_for(
        Duration::from_secs(60),
        &[&ctl, &plant2, &echo],
        "control with the new plant",
        || nonzero_after(t_new, &echo) >= 500,
    );
    stop(&mut ctl);
    stop(&mut plant2);
    stop(&mut echo);
    let msgs = json_lines(&echo.stdout());
    let resumed_at = msgs
        .iter()
        .find(|m| source_ns(m) > t_new && !is_zero(voltages(m)))
        .map(source_ns)
        .unwrap();
    // Between the first 0 V and the new plant's first state, nothing but 0 V.
    let stale_cmds: Vec<[f64; 2]> = msgs
        .iter()
        .filter(|m| (zero_at..t_new).contains(&source_ns(m)))
        .map(voltages)
        .collect();
    assert!(
        stale_cmds.iter().all(|v| is_zero(*v)),
        "non-zero command while the plant was gone"
    );
    let c = ctl.last_json();
    let p = plant2.last_json();
    eprintln!(
        "killed plant -> first 0 V after {:.1} ms (state_timeout_s 0.05); {} zero commands while it was gone; new plant started {:.2} s after the kill, control resumed {:.2} s after its start\ncontroller: {c}\nplant2: {p}",
        to_zero_s * 1e3,
        stale_cmds.len(),
        (t_new - t_kill) as f64 * 1e-9,
        (resumed_at - t_new) as f64 * 1e-9
    );
    assert!(
        to_zero_s < 1.0,
        "0 V only {to_zero_s:.3} s after the plant died"
    );
    assert!(!stale_cmds.is_empty());
    assert!(c["stale_commands"].as_u64().unwrap() > 0);
    assert!(ctl.stderr().contains("control resumes"), "{}", ctl.stderr());
    assert!(p["commands_received"].as_u64().unwrap() >= 500);
    assert_eq!(p["refused_commands"], 0);
}

#[test]
fn a_killed_controller_trips_the_plant_watchdog() {
    if !dds_allowed("a_killed_controller_trips_the_plant_watchdog") {
        return;
    }
    let _serial = serial();
    let dir = scratch("faults-kill-controller");
    let domain = 112;
    // A command timeout of 0.5 s (default 0.1 s): a loaded 2-core machine can stall the pair
    // for 100 ms (seen beside a soak run), which would trip the watchdog while still controlled.
    let mut plant = Proc::spawn(
        "plant",
        &bin("arm_plant_sim"),
        &["--ros-args", "-p", "command_timeout_s:=0.5"],
        domain,
        &dir,
    );
    let mut ctl = Proc::spawn("controller", &bin("rodr_controller"), &[], domain, &dir);
    echo_voltages("no control", 1000, domain, &dir, &[&plant, &ctl]);
    let plant_log_before = plant.stderr().len();
    assert!(
        !plant.stderr().contains("(watchdog)"),
        "watchdog while controlled: {}",
        plant.stderr()
    );
    let t_kill = unix_now_ns();
    ctl.kill();
    wait_for(
        Duration::from_secs(20),
        &[&plant],
        "the plant's watchdog",
        || log_time_ns(&plant.stderr(), plant_log_before, "(watchdog)").is_some(),
    );
    let t_watchdog = log_time_ns(&plant.stderr(), plant_log_before, "(watchdog)").unwrap();
    // Let the plant run on 0 V for a while (a measuring window), then stop it.
    std::thread::sleep(Duration::from_secs(1));
    let t_stop = unix_now_ns();
    stop(&mut plant);
    let p = plant.last_json();
    // substeps of σ/10 = 0.1 ms (integrator.substeps 10, σ 1 ms)
    let watchdog_s = p["watchdog_substeps"].as_f64().unwrap() * 1e-4;
    let since_watchdog_s = (t_stop - t_watchdog) as f64 * 1e-9;
    let to_watchdog_s = (t_watchdog - t_kill) as f64 * 1e-9;
    eprintln!(
        "killed controller -> plant watchdog after {:.1} ms (command_timeout_s 0.5); 0 V for {watchdog_s:.2} s in all (start-up included), {since_watchdog_s:.2} s since the trip\nplant: {p}",
        to_watchdog_s * 1e3
    );
    assert!(
        (0.45..2.0).contains(&to_watchdog_s),
        "watchdog {to_watchdog_s:.3} s after the kill (command_timeout_s 0.5)"
    );
    assert!(p["watchdog_substeps"].as_u64().unwrap() > 0);
    assert!(
        watchdog_s >= 0.5 * since_watchdog_s,
        "only {watchdog_s} s at 0 V, {since_watchdog_s} s since the trip"
    );
}

/// The real-time controller against 4 s of `fake_driver.py --inject <inject>`: the driver's and
/// the controller's closing JSON, and the controller (stopped) for its logs.
fn against_fake_driver(
    test: &str,
    inject: &str,
    domain: u32,
) -> (serde_json::Value, serde_json::Value, Proc) {
    let dir = scratch(test);
    let mut ctl = Proc::spawn("controller", &bin("rodr_controller"), &[], domain, &dir);
    let (s, driver) = run_py_watching(
        "driver",
        "fake_driver.py",
        &[
            "--duration",
            "4",
            "--json",
            "--inject",
            inject,
            "--wait-subscriber",
            "60",
        ],
        domain,
        &dir,
        Duration::from_secs(150),
        &[&ctl],
    );
    assert!(s.success(), "driver: {s:?}\n{}", driver.stderr());
    stop(&mut ctl);
    let (d, c) = (driver.last_json(), ctl.last_json());
    eprintln!("--inject {inject}\ndriver: {d}\ncontroller: {c}");
    (d, c, ctl)
}

/// The controller against `fake_driver.py --inject <inject>`: the bad samples are refused with a
/// logged reason containing `reason`, and the driver gets only finite voltages within the limit.
fn bad_states_are_refused(test: &str, inject: &str, reason: &str, domain: u32) {
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let (d, c, ctl) = against_fake_driver(test, inject, domain);
    let injected = d["injected_sent"].as_u64().unwrap();
    let refused = c["refused_states"].as_u64().unwrap();
    assert!(injected >= 5, "{injected} bad samples sent");
    assert!(
        refused > 0 && refused <= injected,
        "{refused} refused of {injected} bad samples"
    );
    assert_eq!(d["any_non_finite"], false);
    assert_eq!(d["over_limit"], 0);
    assert_eq!(d["bad_commands"], 0);
    assert!(d["commands_received"].as_u64().unwrap() >= 600);
    assert!(d["command_rate_hz"].as_f64().unwrap() >= 300.0);
    let log = ctl.stderr();
    let line = log
        .lines()
        .find(|l| l.contains("refused a joint state"))
        .unwrap_or_else(|| panic!("no refusal logged: {log}"));
    assert!(
        line.contains(reason),
        "reason `{line}` does not say `{reason}`"
    );
}

#[test]
fn joint_states_with_nan_are_refused() {
    bad_states_are_refused(
        "joint_states_with_nan_are_refused",
        "nan",
        "non-finite",
        113,
    );
}

#[test]
fn joint_states_with_wrong_names_are_refused() {
    bad_states_are_refused(
        "joint_states_with_wrong_names_are_refused",
        "wrong-names",
        "joint `joint1` missing",
        114,
    );
}

#[test]
fn joint_states_with_wrong_counts_are_refused() {
    bad_states_are_refused(
        "joint_states_with_wrong_counts_are_refused",
        "wrong-count",
        "2 names but 1 positions",
        115,
    );
}

#[test]
fn joint_states_going_backwards_are_refused() {
    bad_states_are_refused(
        "joint_states_going_backwards_are_refused",
        "backwards",
        "before the previous",
        116,
    );
}

/// A reliable reader that dies without leaving (kill -9) stays matched until its participant's
/// lease expires (RustDDS announces 5 × its 10 s SPDP period = 50 s). Meanwhile the controller's
/// reliable /motor_voltages writer fills its send window with samples the dead reader never
/// acknowledges (8192, RustDDS's DEFAULT_WRITER_MAX_SAMPLES: 8.2 s at 1 kHz); from then on every
/// non-blocking publish fails and the new plant, matched and alive, gets nothing until the lease
/// runs out (measured before the fix: commands stopped 8.2 s after the kill and returned about
/// 48 s after it). The nodes now renew a writer whose window stays full (rodr_ros::renewable),
/// so the successor is driven with short gaps. The same holds for the plant's /joint_states.
#[test]
fn a_killed_plant_does_not_silence_the_controller_for_its_successor() {
    if !dds_allowed("a_killed_plant_does_not_silence_the_controller_for_its_successor") {
        return;
    }
    let _serial = serial();
    let dir = scratch("faults-successor");
    let domain = 117;
    let (mut plant, mut ctl) = realtime_pair(domain, &dir);
    echo_voltages("no control", 500, domain, &dir, &[&plant, &ctl]);
    plant.kill();
    let mut plant2 = Proc::spawn("plant2", &bin("arm_plant_sim"), &[], domain, &dir);
    let run_s = 15.0;
    std::thread::sleep(Duration::from_secs_f64(run_s));
    stop(&mut plant2);
    stop(&mut ctl);
    let p = plant2.last_json();
    let c = ctl.last_json();
    eprintln!("plant2: {p}\ncontroller: {c}");
    // The controller renews its writers when the dead plant's reader fills their window (every
    // ~8 s until the lease ends): the new plant is driven nearly all the time, with short gaps.
    assert!(c["writer_renewals"].as_u64().unwrap() >= 1, "{c}");
    let substeps = p["samples"].as_u64().unwrap() * 10;
    let zero = p["watchdog_substeps"].as_u64().unwrap();
    assert!(
        (zero as f64) < 0.2 * substeps as f64,
        "the new plant was at 0 V for {zero} of {substeps} substeps: {}",
        plant2.stderr()
    );
}

/// A driver stuck on its last message (the same stamp 40 times, the arm moving on): each repeat
/// used to step the law again, and the time-delay estimate read "the arm did not respond" and
/// wound U up by about K·E a tick. The controller now steps once per new sample and lets the
/// driver hold its command; the repeats are counted and logged.
#[test]
fn a_frozen_joint_state_is_not_stepped_again() {
    if !dds_allowed("a_frozen_joint_state_is_not_stepped_again") {
        return;
    }
    let _serial = serial();
    let (d, c, ctl) = against_fake_driver("faults-freeze", "freeze", 118);
    let frozen = d["injected_sent"].as_u64().unwrap();
    let sent = d["samples_sent"].as_u64().unwrap();
    let repeated = c["repeated_states"].as_u64().unwrap();
    let commanded = c["commanded"].as_u64().unwrap();
    assert!(frozen >= 400, "{frozen} frozen samples sent");
    // Repeats that reached the controller were not stepped (DDS may drop a few under load).
    assert!(
        repeated >= frozen / 2,
        "{repeated} of {frozen} repeats seen"
    );
    assert!(
        commanded + repeated <= sent,
        "{commanded} steps + {repeated} repeats > {sent} sent"
    );
    assert_eq!(d["any_non_finite"], false);
    assert_eq!(d["over_limit"], 0);
    assert!(
        ctl.stderr().contains("same stamp again"),
        "{}",
        ctl.stderr()
    );
}

/// SCHED_FIFO policy numbers of a process's threads (field 41 of /proc/PID/task/TID/stat).
/// (policy, real-time priority) of each thread of `pid`.
fn thread_policies(pid: u32) -> Vec<(u32, u32)> {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Vec::new();
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("stat")).ok())
        .filter_map(|stat| {
            // After the command name in parentheses: fields 3.. ; rt_priority is field 40,
            // policy 41.
            let rest: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
            let field = |n: usize| rest.get(n - 3)?.parse().ok();
            Some((field(41)?, field(40)?))
        })
        .collect()
}

#[test]
fn real_time_scheduling_is_applied_to_every_thread_or_warned() {
    if !dds_allowed("real_time_scheduling_is_applied_to_every_thread_or_warned") {
        return;
    }
    let _serial = serial();
    let dir = scratch("faults-scheduling");
    let domain = 119;
    let rt = [
        "--ros-args",
        "-p",
        "realtime.priority:=40",
        "-p",
        "realtime.lock_memory:=true",
        "-p",
        "realtime.cpu:=1000",
    ];
    let mut ctl = Proc::spawn("controller", &bin("rodr_controller"), &rt, domain, &dir);
    let mut plant = Proc::spawn("plant", &bin("arm_plant_sim"), &rt, domain, &dir);
    echo_voltages("scheduled control", 300, domain, &dir, &[&plant, &ctl]);
    let root = std::fs::read_to_string("/proc/self/status")
        .unwrap()
        .lines()
        .any(|l| l.starts_with("Uid:") && l.split_whitespace().nth(1) == Some("0"));
    for p in [&ctl, &plant] {
        let log = p.stderr();
        // A CPU that does not exist: a warning naming the parameter, and the node goes on.
        assert!(log.contains("realtime.cpu: cannot pin"), "{log}");
        // The default realtime.malloc_arenas, applied with the rest.
        assert!(
            log.contains("real time: at most 1 malloc arena(s)"),
            "{log}"
        );
        let policies = thread_policies(p.pid);
        assert!(policies.len() >= 4, "{policies:?}");
        if root {
            assert!(
                log.contains("SCHED_FIFO priority 40 for every thread"),
                "{log}"
            );
            assert!(log.contains("memory locked"), "{log}");
            // Every thread, DDS's included (1 = SCHED_FIFO), at the node's own priority (not
            // one it inherited: .ci/lanes.py runs this test under a lower one).
            assert!(policies.iter().all(|&p| p == (1, 40)), "{policies:?}");
        } else {
            assert!(log.contains("CAP_SYS_NICE"), "{log}");
        }
    }
    stop(&mut plant);
    stop(&mut ctl);
}
