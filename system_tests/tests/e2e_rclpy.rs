//! The controller seen from real ROS 2: Jazzy's rclpy on its default RMW, `rmw_fastrtps_cpp`
//! (Fast DDS 2.14), from pip (`interop/rclpy_peer.py`). What `ros2 topic echo` and `ros2 param`
//! do, an rclpy simulator in lockstep with `/clock` whose answers are the offline runner's bit for
//! bit, and an rclpy driver in real time. Every test has a ROS domain of its own and waits on
//! discovery (the script does), never on blind sleeps.

#![allow(clippy::unwrap_used)]

use test_support::nodes as support;

use serde_json::Value;
use std::time::Duration;
use support::*;

const LIMIT_V: f64 = 40.0;
const SCRIPT: &str = "rclpy_peer.py";

/// Runs `rclpy_peer.py args` to its successful end (within `timeout_s`, failing at once if
/// `node` ends first).
fn rclpy(
    name: &str,
    args: &[&str],
    domain: u32,
    dir: &std::path::Path,
    timeout_s: u64,
    node: &Proc,
) -> Proc {
    let (s, p) = run_py_watching(
        name,
        SCRIPT,
        args,
        domain,
        dir,
        Duration::from_secs(timeout_s),
        &[node],
    );
    assert!(s.success(), "{name}: {}", p.stderr());
    p
}

#[test]
fn rclpy_echoes_voltages_and_references_with_default_qos() {
    if !dds_allowed("rclpy_echoes_voltages_and_references_with_default_qos") {
        return;
    }
    let _serial = serial();
    let dir = scratch("rclpy-echo");
    let domain = 160;
    let (mut plant, mut ctl) = realtime_pair(domain, &dir);
    let echo = |topic: &str, ty: &str| {
        spawn_py(
            &format!("echo{}", topic.replace('/', "-")),
            SCRIPT,
            &["echo", topic, ty, "--count", "300"],
            domain,
            &dir,
        )
    };
    let mut voltages = echo("/motor_voltages", "std_msgs/msg/Float64MultiArray");
    let mut references = echo("/rodr_controller/reference", "sensor_msgs/msg/JointState");
    for p in [&mut voltages, &mut references] {
        let s = p.wait_watching(Duration::from_secs(120), &[&plant, &ctl]);
        assert!(s.success(), "{}: {}", p.name, p.stderr());
    }
    stop(&mut ctl);
    stop(&mut plant);
    let v = json_lines(&voltages.stdout());
    assert_eq!(v.len(), 300);
    for m in &v {
        let dim = &m["layout"]["dim"][0];
        assert_eq!(dim["label"], "motor", "{m}");
        assert_eq!(dim["size"], 2, "{m}");
        let data = f64s(&m["data"]);
        assert_eq!(data.len(), 2, "{m}");
        assert!(
            data.iter().all(|x| x.is_finite() && x.abs() <= LIMIT_V),
            "{m}"
        );
    }
    let r = json_lines(&references.stdout());
    assert_eq!(r.len(), 300);
    let mut last = i64::MIN;
    for m in &r {
        assert_eq!(m["name"], serde_json::json!(["joint1", "joint2"]), "{m}");
        assert_eq!(f64s(&m["position"]).len(), 2, "{m}");
        // Stamped like the states the controller answered: ROS time, increasing.
        let ns = m["stamp_ns"].as_i64().unwrap();
        assert!(ns > last && ns > 1_000_000_000_000_000_000, "{m}");
        last = ns;
    }
}

#[test]
fn rclpy_parameter_client_lists_gets_describes_and_sets() {
    if !dds_allowed("rclpy_parameter_client_lists_gets_describes_and_sets") {
        return;
    }
    let _serial = serial();
    let dir = scratch("rclpy-params");
    let domain = 161;
    let mut ctl = sim_time_controller(domain, &dir);
    let p = rclpy(
        "params",
        &["params", "rodr_controller"],
        domain,
        &dir,
        180,
        &ctl,
    );
    stop(&mut ctl);
    let out: Value = p.last_json();
    let names = strs(&out["names"]);
    for n in [
        "sigma_s",
        "trajectory.amplitude_rad",
        "controller",
        "use_sim_time",
    ] {
        assert!(names.contains(&n), "{n} not listed: {names:?}");
    }
    assert_eq!(out["get"], serde_json::json!([0.001, [1.0, 1.0]]));
    let d = &out["describe"][0];
    assert_eq!(d["name"], "trajectory.amplitude_rad");
    assert_eq!(d["type"], 8, "PARAMETER_DOUBLE_ARRAY: {d}");
    assert_eq!(out["set"][0]["successful"], true, "{out}");
    assert_eq!(out["set"][1]["successful"], false, "{out}");
    let reason = out["set"][1]["reason"].as_str().unwrap();
    assert!(
        reason.contains("trajectory.amplitude_rad") && reason.contains('2'),
        "{reason}"
    );
    assert_eq!(out["after"], serde_json::json!([[0.6, 0.5]]));
    let changed: Vec<&Value> = out["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| {
            e["changed"]
                .as_array()
                .unwrap()
                .iter()
                .any(|n| n == "trajectory.amplitude_rad")
        })
        .collect();
    assert_eq!(changed.len(), 1, "one event for the accepted set: {out}");
}

/// `rodr-offline --csv` of paper-sim1: the states an rclpy simulator sends and the
/// voltages the controller must answer.
fn offline_states(dir: &std::path::Path, seconds: &str) -> Vec<[f64; 2]> {
    let csv = dir.join("states.csv");
    let o = std::process::Command::new(bin("rodr-offline"))
        .args(["--scenario", "paper-sim1", "--duration", seconds])
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [f[7], f[8]]
        })
        .collect()
}

#[test]
fn an_rclpy_simulator_in_lockstep_gets_the_offline_runners_voltages_bit_for_bit() {
    if !dds_allowed("an_rclpy_simulator_in_lockstep_gets_the_offline_runners_voltages_bit_for_bit")
    {
        return;
    }
    let _serial = serial();
    let dir = scratch("rclpy-lockstep");
    let domain = 162;
    let want = offline_states(&dir, "3");
    assert_eq!(want.len(), 3000);
    let mut ctl = sim_time_controller(domain, &dir);
    let csv = dir.join("states.csv");
    let p = rclpy(
        "rclpy-plant",
        &[
            "plant",
            "--states",
            csv.to_str().unwrap(),
            "--samples",
            "3000",
        ],
        domain,
        &dir,
        300,
        &ctl,
    );
    stop(&mut ctl);
    let got: Vec<(usize, [f64; 2])> = p
        .stdout()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                [f[1].parse().unwrap(), f[2].parse().unwrap()],
            )
        })
        .collect();
    assert_eq!(got.len(), want.len());
    for (i, (k, v)) in got.iter().enumerate() {
        assert_eq!(*k, i);
        let w = want[i];
        assert!(
            v[0].to_bits() == w[0].to_bits() && v[1].to_bits() == w[1].to_bits(),
            "sample {i}: rclpy got {v:?}, offline {w:?}"
        );
    }
    let summary: Value = serde_json::from_str(p.stderr().lines().last().unwrap()).unwrap();
    assert_eq!(summary["references_of_sent_stamps"], 3000, "{summary}");
    eprintln!("rclpy lockstep: {summary}");
}

#[test]
fn an_rclpy_driver_is_driven_by_the_controller_in_real_time() {
    if !dds_allowed("an_rclpy_driver_is_driven_by_the_controller_in_real_time") {
        return;
    }
    let _serial = serial();
    let dir = scratch("rclpy-driver");
    let domain = 163;
    let mut ctl = Proc::spawn("controller", &bin("rodr_controller"), &[], domain, &dir);
    let p = rclpy(
        "rclpy-driver",
        &["driver", "--duration", "4"],
        domain,
        &dir,
        180,
        &ctl,
    );
    stop(&mut ctl);
    let out = p.last_json();
    eprintln!("rclpy driver: {out}");
    let sent = out["samples_sent"].as_u64().unwrap();
    assert!(sent > 1000, "{out}");
    assert_eq!(out["non_finite_commands"], 0, "{out}");
    assert_eq!(out["over_limit_commands"], 0, "{out}");
    // The controller answered the driver's own samples (its references carry their stamps):
    // loosely bounded, the machine is shared; the figure is printed above.
    let answered = out["references_of_sent_stamps"].as_u64().unwrap();
    assert!(
        answered * 2 > sent,
        "{answered} of {sent} samples answered: {out}"
    );
    assert_eq!(out["references"], out["references_of_sent_stamps"], "{out}");
    // It moved the arm away from q(0) = [0, π/2] towards the path.
    let q = f64s(&out["final_q"]);
    assert!(
        (q[0] - 0.0).abs() + (q[1] - std::f64::consts::FRAC_PI_2).abs() > 0.1,
        "{out}"
    );
}

/// An rclpy driver publishing `/joint_states` with `SensorDataQoS` (best effort) beside the
/// controller with `extra` parameters: the driver's summary and the controller's stderr.
fn sensor_data_driver(domain: u32, extra: &[&str], unmatched: bool) -> (Value, String) {
    let dir = scratch(&format!("rclpy-sensor-data-{domain}"));
    let mut args = vec!["--ros-args"];
    args.extend_from_slice(extra);
    let mut ctl = Proc::spawn("controller", &bin("rodr_controller"), &args, domain, &dir);
    // Unmatched, the driver runs until the warning is in (discovery on a loaded machine may
    // take seconds; the warning needs the writer discovered while it exists).
    let seconds = if unmatched { "10" } else { "3" };
    let mut driver = vec!["driver", "--duration", seconds, "--qos", "sensor_data"];
    if unmatched {
        driver.push("--expect-unmatched");
    }
    let p = if unmatched {
        let mut p = spawn_py("rclpy-driver", SCRIPT, &driver, domain, &dir);
        wait_until(Duration::from_secs(60), || {
            ctl.stderr().contains("will never be matched") || p.exited()
        });
        let s = p.wait_watching(Duration::from_secs(120), &[&ctl]);
        assert!(s.success(), "rclpy-driver: {}", p.stderr());
        p
    } else {
        rclpy("rclpy-driver", &driver, domain, &dir, 180, &ctl)
    };
    stop(&mut ctl);
    (p.last_json(), ctl.stderr())
}

#[test]
fn a_best_effort_driver_is_warned_about_by_default_and_read_with_qos_best_effort() {
    if !dds_allowed("a_best_effort_driver_is_warned_about_by_default_and_read_with_qos_best_effort")
    {
        return;
    }
    let _serial = serial();
    // The default reliable reader never matches the SensorDataQoS writer, and says why.
    let (out, log) = sensor_data_driver(165, &[], true);
    eprintln!("default reader: {out}");
    assert_eq!(out["references_of_sent_stamps"], 0, "{out}");
    let warning = log
        .lines()
        .find(|l| l.contains("will never be matched"))
        .unwrap_or_else(|| panic!("no QoS warning in the controller's log:\n{log}"));
    assert!(warning.contains("/joint_states"), "{warning}");
    assert!(warning.contains("offers best effort"), "{warning}");
    assert!(
        warning.contains("qos.reliability:=best_effort"),
        "{warning}"
    );
    assert_eq!(
        log.matches("will never be matched").count(),
        1,
        "warned once:\n{log}"
    );

    // With `qos.reliability:=best_effort` the same driver is read and answered.
    let (out, log) = sensor_data_driver(166, &["-p", "qos.reliability:=best_effort"], false);
    eprintln!("best-effort reader: {out}");
    let sent = out["samples_sent"].as_u64().unwrap();
    let answered = out["references_of_sent_stamps"].as_u64().unwrap();
    assert!(answered * 2 > sent, "{answered} of {sent} answered: {out}");
    assert!(!log.contains("will never be matched"), "{log}");
}
