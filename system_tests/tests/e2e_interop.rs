//! The node pair seen from another DDS implementation (Eclipse Cyclone DDS, the Python peer in
//! `interop/`): topics echoed, a Cyclone "hardware driver" driven by the Rust controller in real
//! time, parameters over the ROS 2 services, and a lockstep run echoed by a third party.
//! Every test has a ROS domain of its own and waits on discovery, never on blind sleeps; timing
//! figures are bounded loosely (the machine is shared and loaded) and printed for the record.

#![allow(clippy::unwrap_used)]

use test_support::nodes as support;

use serde_json::Value;
use std::f64::consts::PI;
use std::time::{Duration, Instant};
use support::*;

const LIMIT_V: f64 = 40.0;

/// DESIGN.md, "Controller parameters".
const DESIGN_PARAMS: &[&str] = &[
    "sigma_s",
    "lq.q_diag",
    "lq.r_diag",
    "voltage_limit_v",
    "joint_names",
    "nominal.resistance_ohm",
    "nominal.torque_constant",
    "nominal.back_emf",
    "nominal.rotor_inertia",
    "nominal.rotor_damping",
    "nominal.gear_ratio",
    "trajectory.kind",
    "trajectory.offset_rad",
    "trajectory.amplitude_rad",
    "trajectory.frequency_hz",
    "trajectory.phase_rad",
    "trajectory.waypoints_rad",
    "trajectory.period_s",
    "trajectory.blend_s",
    "state_timeout_s",
    "use_sim_time",
];

/// Checks one echoed /motor_voltages message: layout as DESIGN.md, two finite values within the
/// limit. Returns the values.
fn check_voltages(m: &Value) -> [f64; 2] {
    let dim = m["layout"]["dim"].as_array().unwrap();
    assert_eq!(dim.len(), 1, "layout {m}");
    assert_eq!(dim[0]["label"], "motor", "{m}");
    assert_eq!(dim[0]["size"], 2, "{m}");
    assert_eq!(dim[0]["stride"], 2, "{m}");
    let v = f64s(&m["data"]);
    assert_eq!(v.len(), 2, "{m}");
    for x in &v {
        assert!(x.is_finite() && x.abs() <= LIMIT_V, "voltage {x} in {m}");
    }
    [v[0], v[1]]
}

#[test]
fn voltages_and_joint_states_of_the_realtime_pair_are_seen_by_cyclone_dds() {
    if !dds_allowed("voltages_and_joint_states_of_the_realtime_pair_are_seen_by_cyclone_dds") {
        return;
    }
    let _serial = serial();
    let dir = scratch("interop-echo");
    let domain = 101;
    let (mut plant, mut ctl) = realtime_pair(domain, &dir);

    let msgs = echo_voltages("echo", 2000, domain, &dir, &[&plant, &ctl]);
    let nonzero = msgs
        .iter()
        .map(check_voltages)
        .filter(|v| v != &[0.0, 0.0])
        .count();
    assert!(nonzero >= 1000, "only {nonzero} of 2000 commands non-zero");
    let (rate, src_rate) = (recv_rate_hz(&msgs), source_rate_hz(&msgs));
    eprintln!("/motor_voltages: {rate:.0} Hz received by echo.py, {src_rate:.0} Hz at the writer");
    assert!(rate >= 300.0, "voltages at {rate:.0} Hz");

    let (s, echo) = echo_count(
        "echo-states",
        "/joint_states",
        "sensor_msgs/msg/JointState",
        500,
        domain,
        &dir,
        &[&plant, &ctl],
    );
    assert!(s.success(), "echo: {s:?}\n{}", echo.stderr());
    let states = json_lines(&echo.stdout());
    assert_eq!(states.len(), 500);
    let mut prev = i64::MIN;
    for m in &states {
        assert_eq!(m["name"], serde_json::json!(["joint1", "joint2"]), "{m}");
        let (q, dq, e) = (
            f64s(&m["position"]),
            f64s(&m["velocity"]),
            f64s(&m["effort"]),
        );
        assert!(q.len() == 2 && dq.len() == 2 && e.len() == 2, "{m}");
        assert!(q.iter().chain(&dq).chain(&e).all(|x| x.is_finite()), "{m}");
        // Real time: stamped with ROS time (the system clock), increasing.
        let stamp = stamp_ns(m);
        assert!(stamp > prev, "stamps not increasing: {m}");
        prev = stamp;
        let lag_ns = m["_source_time_ns"].as_i64().unwrap() - stamp;
        assert!(
            lag_ns.abs() < 1_000_000_000,
            "stamp {lag_ns} ns from the source time"
        );
    }
    let rate = recv_rate_hz(&states);
    eprintln!("/joint_states: {rate:.0} Hz received by echo.py");
    assert!(rate >= 300.0, "joint states at {rate:.0} Hz");

    stop(&mut ctl);
    stop(&mut plant);
    let (c, p) = (ctl.last_json(), plant.last_json());
    eprintln!("controller: {c}\nplant: {p}");
    assert_eq!(c["refused_states"], 0);
    assert!(c["commanded"].as_u64().unwrap() >= 2000);
    assert_eq!(p["refused_commands"], 0);
    assert!(p["commands_received"].as_u64().unwrap() >= 2000);
}

#[test]
fn a_cyclone_dds_driver_is_driven_by_the_controller_in_real_time() {
    if !dds_allowed("a_cyclone_dds_driver_is_driven_by_the_controller_in_real_time") {
        return;
    }
    let _serial = serial();
    let dir = scratch("interop-driver");
    let domain = 102;
    let cmd_log = dir.join("commands.csv");
    // A state timeout well above this loaded machine's scheduling stalls (Python's too): the test
    // is about driving the driver, not about the timeout (e2e_faults covers that).
    let mut ctl = Proc::spawn(
        "controller",
        &bin("rodr_controller"),
        &["--ros-args", "-p", "state_timeout_s:=0.5"],
        domain,
        &dir,
    );
    let mut reference = spawn_echo(
        "echo-reference",
        "/rodr_controller/reference",
        "sensor_msgs/msg/JointState",
        &[],
        domain,
        &dir,
    );
    let mut driver = spawn_py(
        "driver",
        "fake_driver.py",
        &[
            "--duration",
            "120",
            "--json",
            "--wait-subscriber",
            "60",
            "--log-commands",
            cmd_log.to_str().unwrap(),
        ],
        domain,
        &dir,
    );
    wait_for(
        Duration::from_secs(90),
        &[&ctl, &driver, &reference],
        "commands at the driver",
        || std::fs::read_to_string(&cmd_log).is_ok_and(|t| t.lines().count() > 10),
    );
    // The run: about 6 s of control (a measuring window, not a wait for discovery).
    let run_start = Instant::now();
    std::thread::sleep(Duration::from_secs(6));
    assert_running(&[&ctl, &driver, &reference], "the end of the run");
    // Stop the controller first, while the driver still sends fresh states.
    stop(&mut ctl);
    let run_s = run_start.elapsed().as_secs_f64();
    stop(&mut driver);
    stop(&mut reference);
    let d = driver.last_json();
    let c = ctl.last_json();
    eprintln!("driver: {d}\ncontroller: {c}");

    let received = d["commands_received"].as_u64().unwrap();
    let rate = d["command_rate_hz"].as_f64().unwrap();
    assert!(
        received as f64 >= 300.0 * run_s,
        "{received} commands in {run_s:.1} s"
    );
    assert!(rate >= 300.0, "commands at {rate:.0} Hz");
    assert_eq!(d["any_non_finite"], false);
    assert_eq!(d["over_limit"], 0);
    assert_eq!(d["bad_commands"], 0);
    assert_eq!(c["refused_states"], 0);
    assert!(c["commanded"].as_u64().unwrap() as f64 >= 300.0 * run_s);
    let ctl_log = ctl.stderr();
    let errors: Vec<&str> = ctl_log.lines().filter(|l| l.contains("[ERROR]")).collect();
    assert!(errors.is_empty(), "controller errors: {errors:#?}");

    // The joints went to the trajectory: q(0) = [0, π/2], q_d(0) = [1, 1].
    let q0 = [0.0, PI / 2.0];
    let q = f64s(&d["final_q"]);
    let refs = json_lines(&reference.stdout());
    let last = refs.last().expect("no reference echoed");
    let qd = f64s(&last["position"]);
    for i in 0..2 {
        let (moved, start_err, end_err) = (
            (q[i] - q0[i]).abs(),
            (q0[i] - 1.0).abs(),
            (q[i] - qd[i]).abs(),
        );
        eprintln!("joint {}: moved {moved:.3} rad; error to q_d {start_err:.3} rad at the start, {end_err:.4} rad at the end", i + 1);
        assert!(moved > 0.1, "joint {} moved only {moved} rad", i + 1);
        assert!(
            end_err < 0.5 * start_err,
            "joint {}: final q {} vs q_d {}",
            i + 1,
            q[i],
            qd[i]
        );
    }
}

/// Amplitude of a harmonic reference sample (offset 0): sqrt(q² + (q̇/ω)²).
fn amplitude(q: f64, dq: f64, f_hz: f64) -> f64 {
    let w = 2.0 * PI * f_hz;
    (q * q + (dq / w) * (dq / w)).sqrt()
}

#[test]
fn parameters_are_listed_read_and_set_from_cyclone_dds_while_the_loop_runs() {
    if !dds_allowed("parameters_are_listed_read_and_set_from_cyclone_dds_while_the_loop_runs") {
        return;
    }
    let _serial = serial();
    let dir = scratch("interop-params");
    let domain = 103;
    let node = "/rodr_controller";
    let (mut plant, mut ctl) = realtime_pair(domain, &dir);
    let mut reference = spawn_echo(
        "echo-reference",
        "/rodr_controller/reference",
        "sensor_msgs/msg/JointState",
        &[],
        domain,
        &dir,
    );
    wait_for(
        Duration::from_secs(90),
        &[&plant, &ctl, &reference],
        "references",
        || json_lines(&reference.stdout()).len() >= 200,
    );

    // A new amplitude early in the run, where cos(2π f t) is near 1: a switch without blend
    // would jump q_d by about 0.5 rad.
    let t_before = unix_now_ns();
    let r = param_call(
        "set-amplitude",
        node,
        &["set", "trajectory.amplitude_rad", "[0.5, 0.5]"],
        domain,
        &dir,
        &[&plant, &ctl],
    );
    let t_after = unix_now_ns();
    assert_eq!(r["successful"], true, "{r}");
    eprintln!(
        "set trajectory.amplitude_rad took {:.2} s",
        (t_after - t_before) as f64 * 1e-9
    );

    let names = param_call("list", node, &["list"], domain, &dir, &[&plant, &ctl]);
    let names = strs(&names["names"]);
    for want in DESIGN_PARAMS {
        assert!(names.contains(want), "`{want}` not listed: {names:?}");
    }
    let got = param_call(
        "get-sigma",
        node,
        &["get", "sigma_s"],
        domain,
        &dir,
        &[&plant, &ctl],
    );
    assert_eq!(got["values"]["sigma_s"], 0.001);

    for (name, value, words) in [
        ("voltage_limit_v", "-1.0", &["voltage_limit_v"][..]),
        ("sigma_s", "0.002", &["sigma_s", "fixed after start"][..]),
        (
            "trajectory.amplitude_rad",
            "[1.0]",
            &["trajectory.amplitude_rad", "2 values"][..],
        ),
    ] {
        let r = param_call(
            "set-invalid",
            node,
            &["set", name, value],
            domain,
            &dir,
            &[&plant, &ctl],
        );
        assert_eq!(r["successful"], false, "{name} := {value} accepted: {r}");
        let reason = r["reason"].as_str().unwrap();
        for w in words {
            assert!(
                reason.contains(w),
                "{name} := {value}: reason `{reason}` does not say `{w}`"
            );
        }
        eprintln!("{name} := {value} refused: {reason}");
    }
    let got = param_call(
        "get-after",
        node,
        &[
            "get",
            "voltage_limit_v",
            "sigma_s",
            "trajectory.amplitude_rad",
        ],
        domain,
        &dir,
        &[&plant, &ctl],
    );
    assert_eq!(
        got["values"],
        serde_json::json!({"voltage_limit_v": 40.0, "sigma_s": 0.001, "trajectory.amplitude_rad": [0.5, 0.5]})
    );

    // The loop goes on: references past the blend, and more voltages.
    let blend_ns = 2_000_000_000;
    let settled_ns = t_after + blend_ns + 1_000_000_000;
    wait_for(
        Duration::from_secs(60),
        &[&plant, &ctl, &reference],
        "references past the blend",
        || {
            json_lines(&reference.stdout())
                .last()
                .is_some_and(|m| stamp_ns(m) > settled_ns)
        },
    );
    echo_voltages(
        "no voltages after the refusals",
        100,
        domain,
        &dir,
        &[&plant, &ctl],
    );
    stop(&mut ctl);
    stop(&mut plant);
    stop(&mut reference);
    let c = ctl.last_json();
    eprintln!("controller: {c}");
    assert_eq!(c["refused_states"], 0);
    assert!(
        ctl.stderr().contains("new trajectory from t = "),
        "{}",
        ctl.stderr()
    );

    // q_d went from amplitude 1 to 0.5 without a jump.
    let refs = json_lines(&reference.stdout());
    let f_hz = 0.05;
    let (mut before, mut after, mut max_step, mut max_rate) = (0, 0, 0.0f64, 0.0f64);
    // q_d is evaluated at the controller's tick (its trajectory time), stamped with the state it
    // used, which may be up to state_timeout_s old; so time the steps by the writer's source
    // timestamps (the tick that published them), not by the stamps.
    for pair in refs.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let dt_s = (b["_source_time_ns"].as_i64().unwrap() - a["_source_time_ns"].as_i64().unwrap())
            as f64
            * 1e-9;
        let (qa, qb) = (f64s(&a["position"]), f64s(&b["position"]));
        for i in 0..2 {
            let dq = (qb[i] - qa[i]).abs();
            if dt_s <= 0.002 {
                max_step = max_step.max(dq);
                assert!(
                    dq <= 0.01,
                    "q_d{} jumped by {dq} rad in {dt_s} s: {a}\n{b}",
                    i + 1
                );
            } else {
                // |q̇_d| stays below 0.8 rad/s here, blend included
                max_rate = max_rate.max(dq / dt_s);
                assert!(
                    dq <= 0.01 + 1.0 * dt_s,
                    "q_d{} moved {dq} rad in {dt_s} s",
                    i + 1
                );
            }
        }
    }
    for m in &refs {
        let (q, dq) = (f64s(&m["position"]), f64s(&m["velocity"]));
        let stamp = stamp_ns(m);
        for i in 0..2 {
            let a = amplitude(q[i], dq[i], f_hz);
            if stamp < t_before {
                before += 1;
                assert!(
                    (a - 1.0).abs() < 0.01,
                    "amplitude {a} before the change: {m}"
                );
            } else if stamp > t_after + blend_ns + 500_000_000 {
                after += 1;
                assert!((a - 0.5).abs() < 0.01, "amplitude {a} after the blend: {m}");
            }
        }
    }
    // What a switch without blend would have done at the change: q_d from A cos to A/2 cos.
    let q_at_change = refs
        .iter()
        .rev()
        .find(|m| stamp_ns(m) < t_before)
        .map(|m| f64s(&m["position"])[0])
        .unwrap();
    eprintln!(
        "{} references; {before} joint samples before the change, {after} after the blend; max |Δq_d| {max_step:.2e} rad between references ≤ 2 ms apart, max |Δq_d|/Δt over longer gaps {max_rate:.3} rad/s; an unblended switch would have jumped {:.3} rad",
        refs.len(),
        q_at_change / 2.0
    );
    assert!(
        before >= 100 && after >= 100,
        "before {before}, after {after}"
    );
}

#[test]
fn a_lockstep_pair_is_echoed_sample_for_sample_by_cyclone_dds() {
    if !dds_allowed("a_lockstep_pair_is_echoed_sample_for_sample_by_cyclone_dds") {
        return;
    }
    let _serial = serial();
    let dir = scratch("interop-lockstep");
    let domain = 104;
    let log = dir.join("commands.csv");
    let mut ctl = sim_time_controller(domain, &dir);
    let mut echo = spawn_echo(
        "echo-voltages",
        "/motor_voltages",
        "std_msgs/msg/Float64MultiArray",
        &[
            // Python takes in batches and lags the lockstep pace; a deep reader history keeps
            // what it has not taken yet (with the default depth 10 it loses some).
            "--qos-depth",
            "10000",
        ],
        domain,
        &dir,
    );
    // A longer grace before sample 0, so the controller's writer has matched the echo too.
    let log_arg = format!("command_log_path:={}", log.display());
    let mut plant = Proc::spawn(
        "plant",
        &bin("arm_plant_sim"),
        &[
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            "duration_s:=5.0",
            "-p",
            "lockstep_grace_s:=2.0",
            "-p",
            &log_arg,
        ],
        domain,
        &dir,
    );
    let s = plant.wait_watching(Duration::from_secs(300), &[&ctl, &echo]);
    assert!(s.success(), "plant: {}", plant.stderr());
    let p = plant.last_json();
    assert_eq!(p["samples"], 5000);
    stop(&mut ctl);
    let c = ctl.last_json();
    // Every answer and the re-sent ones; then the 0 V the controller publishes when it stops,
    // if it reached echo.py before the controller left.
    let answers_sent = c["answered"].as_u64().unwrap()
        + c["resent"].as_u64().unwrap()
        + c["merged"].as_u64().unwrap();
    let sent = answers_sent + 1;
    assert_eq!(c["answered"], 5000);
    // Let echo.py drain what it has, then stop it.
    let drained = wait_until(Duration::from_secs(30), || {
        json_lines(&echo.stdout()).len() as u64 >= answers_sent
    }) && wait_until(Duration::from_secs(1), || {
        json_lines(&echo.stdout()).len() as u64 >= sent
    });
    stop(&mut echo);
    let msgs = json_lines(&echo.stdout());
    eprintln!(
        "plant: {p}\ncontroller: {c}\necho.py: {} of {sent} commands ({:.0} Hz received; drained: {drained})",
        msgs.len(),
        recv_rate_hz(&msgs)
    );
    msgs.iter().for_each(|m| {
        check_voltages(m);
    });
    // Bit-exact values: serde_json's default float parser may miss the last bit, Rust's
    // `str::parse` does not (and Python writes the shortest round-trip form).
    let echoed: Vec<[f64; 2]> = echo
        .stdout()
        .lines()
        .filter_map(|l| {
            let rest = l.split_once("\"data\": [")?.1;
            let v: Vec<f64> = rest
                .split(']')
                .next()?
                .split(", ")
                .map(|x| x.parse().unwrap())
                .collect();
            Some([v[0], v[1]])
        })
        .collect();
    assert_eq!(echoed.len(), msgs.len());
    let applied: Vec<[f64; 2]> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| {
            let f: Vec<f64> = l.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
            [f[0], f[1]]
        })
        .collect();
    assert_eq!(applied.len(), 5000);
    // In order and bit for bit (JSON round-trips f64 exactly), each echoed command is the one
    // the plant applied to its sample; a controller's re-sent answer repeats the previous one.
    let same = |a: &[f64; 2], b: &[f64; 2]| {
        a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits()
    };
    let closing_echoed = echoed.len() as u64 == sent;
    let answers = if closing_echoed {
        let (closing, answers) = echoed.split_last().unwrap();
        assert_eq!(closing, &[0.0, 0.0], "the controller's last command is 0 V");
        answers
    } else {
        &echoed[..]
    };
    let mut next = 0usize;
    let mut repeats = 0u64;
    for (i, e) in answers.iter().enumerate() {
        if next > 0 && same(e, &applied[next - 1]) && repeats < c["resent"].as_u64().unwrap() {
            repeats += 1;
            continue;
        }
        let Some(k) = applied[next..].iter().position(|a| same(a, e)) else {
            panic!("echoed command {i} {e:?} is not a later applied command (after sample {next})");
        };
        next += k + 1;
    }
    assert_eq!(
        answers.len() as u64,
        answers_sent,
        "echo.py got {} of {answers_sent} answers",
        answers.len()
    );
    assert!(same(&echoed[0], &applied[0]), "sample 0 not echoed");
}

#[test]
fn parameters_are_answered_in_the_rmw_cyclonedds_mapping_too() {
    if !dds_allowed("parameters_are_answered_in_the_rmw_cyclonedds_mapping_too") {
        return;
    }
    let _serial = serial();
    let dir = scratch("interop-params-cyclone");
    let domain = 167;
    let mut ctl = sim_time_controller(domain, &dir);
    let node = "/rodr_controller";
    let cyc = |name: &str, args: &[&str]| {
        let mut all = args.to_vec();
        all.extend_from_slice(&["--mapping", "cyclone"]);
        param_call(name, node, &all, domain, &dir, &[&ctl])
    };
    // rmw_cyclonedds_cpp's form: the 16-byte header in the payload, echoed in the reply.
    let names = cyc("list", &["list"]);
    let names = strs(&names["names"]);
    for n in DESIGN_PARAMS {
        assert!(names.contains(n), "{n} not listed: {names:?}");
    }
    let got = cyc("get", &["get", "sigma_s", "trajectory.amplitude_rad"]);
    assert_eq!(got["values"]["sigma_s"], 0.001);
    assert_eq!(
        got["values"]["trajectory.amplitude_rad"],
        serde_json::json!([1.0, 1.0])
    );
    let set = cyc("set", &["set", "trajectory.amplitude_rad", "[0.7, 0.6]"]);
    assert_eq!(set["successful"], true, "{set}");
    let refused = cyc("refused", &["set", "trajectory.amplitude_rad", "[0.8]"]);
    assert_eq!(refused["successful"], false, "{refused}");
    assert!(
        refused["reason"].as_str().unwrap().contains("2 values"),
        "{refused}"
    );
    // The Fast DDS form sees the same store.
    let plain = param_call(
        "get-plain",
        node,
        &["get", "trajectory.amplitude_rad"],
        domain,
        &dir,
        &[&ctl],
    );
    assert_eq!(
        plain["values"]["trajectory.amplitude_rad"],
        serde_json::json!([0.7, 0.6])
    );
    // A request in neither form: no answer, a warning, and the node carries on.
    let (s, p) = run_py_watching(
        "truncated",
        "param_client.py",
        &[
            "--node",
            node,
            "--timeout",
            "3",
            "list",
            "--mapping",
            "truncated",
        ],
        domain,
        &dir,
        Duration::from_secs(60),
        &[&ctl],
    );
    assert_eq!(s.code(), Some(1), "{}", p.stderr());
    let again = cyc("get-after", &["get", "sigma_s"]);
    assert_eq!(again["values"]["sigma_s"], 0.001);
    stop(&mut ctl);
    let log = ctl.stderr();
    let warnings: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("in no mapping this node answers"))
        .collect();
    assert_eq!(warnings.len(), 1, "rate-limited to one:\n{log}");
    assert!(warnings[0].contains("too short"), "{}", warnings[0]);
}
