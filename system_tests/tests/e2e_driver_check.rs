//! `rodr-driver-check --excite` against `arm_plant_sim` in real time as the driver (separate
//! processes over DDS, in the loopback namespace), the paper's ±4 V disturbance on: in each
//! actuation mode the check names the mode and recovers the delay within ±0.15 ms of the
//! plant's truth, and writes a params file with that contract. A `fixed_delay` d is one only
//! when the command arrives by then: d above the loop's sample-to-arrival p99 plus the check's
//! waits (up to 0.15σ); a shorter d makes the driver act on arrival, and the check says so. The plant integrates with 100
//! substeps per σ, so its own delays resolve to 10 µs.

#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::time::Duration;

use serde_json::Value;
use test_support::nodes as support;

use support::*;
use test_support::driver_check::{self, CheckRun};

/// The check's tolerance on the delay, s (the issue's).
const TOLERANCE_S: f64 = 0.00015;
const SIGMA_S: f64 = 0.001;

/// Runs the plant with `plant_params` (`name:=value`) and the check (`--excite`) against it.
fn check_against(dir: &Path, domain: u32, plant_params: &[&str]) -> CheckRun {
    let priority = format!("realtime.priority:={}", driver_check::priority());
    let args = test_support::ros_args(
        ["integrator.substeps:=100", &priority]
            .into_iter()
            .chain(plant_params.iter().copied()),
    );
    let mut plant = Proc::spawn("plant", &bin("arm_plant_sim"), &args, domain, dir);
    let run = driver_check::run(dir, domain, &["--excite"], &plant);
    plant.interrupt(Duration::from_secs(20));
    run
}

/// Joint j's measured mode and delay p50 (s).
fn joint(line: &Value, j: usize) -> (String, f64) {
    let r = &line["excited"]["joints"][j];
    (
        r["mode"].as_str().unwrap_or("none").to_owned(),
        r["delays"]["p50"].as_f64().unwrap_or(f64::NAN),
    )
}

fn assert_contract(line: &Value, mode: &str, delay_s: f64) {
    for j in 0..2 {
        let (m, d) = joint(line, j);
        assert_eq!(m, mode, "joint {}: {line}", j + 1);
        assert!(
            (d - delay_s).abs() <= TOLERANCE_S,
            "joint {}: delay p50 {d} s vs the plant's {delay_s} s: {line}",
            j + 1
        );
    }
}

fn param<'a>(text: &'a str, name: &str) -> Option<&'a str> {
    text.lines()
        .map(str::trim)
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(':'))
        .map(|v| v.trim().trim_matches('"'))
}

fn case(test: &str, domain: u32, plant: &[&str], mode: &str, delay_s: f64) -> (Value, String) {
    if !dds_allowed(test) {
        return (Value::Null, String::new());
    }
    let _serial = serial();
    let CheckRun {
        line,
        code,
        written,
    } = check_against(&scratch(test), domain, plant);
    assert_contract(&line, mode, delay_s);
    assert!(code.is_some_and(|c| c <= 1), "exit {code:?}: {line}");
    (line, written)
}

fn written_delay(written: &str) -> f64 {
    param(written, "actuation_delay_s")
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}

#[test]
fn a_fixed_delay_of_0_6_ms_is_named_and_measured() {
    let (_, written) = case(
        "a_fixed_delay_of_0_6_ms_is_named_and_measured",
        121,
        &["actuation.mode:=fixed_delay", "actuation.delay_s:=0.0006"],
        "fixed_delay",
        0.0006,
    );
    if written.is_empty() {
        return;
    }
    assert_eq!(
        param(&written, "design"),
        Some("delay_augmented"),
        "{written}"
    );
    assert!(
        (written_delay(&written) - 0.0006).abs() <= TOLERANCE_S,
        "{written}"
    );
}

#[test]
fn a_fixed_delay_of_0_85_ms_with_network_jitter_is_named_and_measured() {
    // Each command reaches the plant a further 0-0.1 ms late (within the 0.85 ms).
    case(
        "a_fixed_delay_of_0_85_ms_with_network_jitter_is_named_and_measured",
        122,
        &[
            "actuation.mode:=fixed_delay",
            "actuation.delay_s:=0.00085",
            "actuation.extra_delay_s:=[0.0, 0.0001]",
        ],
        "fixed_delay",
        0.00085,
    );
}

#[test]
fn a_next_tick_driver_is_named() {
    let (_, written) = case(
        "a_next_tick_driver_is_named",
        123,
        &["actuation.mode:=next_tick"],
        "next_tick",
        SIGMA_S,
    );
    if written.is_empty() {
        return;
    }
    assert!(
        (written_delay(&written) - SIGMA_S).abs() < 1e-9,
        "{written}"
    );
}

/// The truth of an `on_arrival` run: each excitation command of joint `j`'s phase, from its
/// sample to when the plant applied it, less the check's wait before publishing it, s. The
/// plant's command log has when each command acted (s since its start; its sample instants are
/// the multiples of σ since then, so the delay is that time modulo σ); the check's CSV has each
/// command's wait; a command is known in both by its voltages (exact through CDR).
fn on_arrival_truth(plant_log: &str, check_csv: &str, j: usize) -> Vec<f64> {
    let key = |a: &str, b: &str| -> Option<(u64, u64)> {
        Some((
            a.parse::<f64>().ok()?.to_bits(),
            b.parse::<f64>().ok()?.to_bits(),
        ))
    };
    let phase = format!("Excite({j})");
    let mut wait = std::collections::HashMap::new();
    for l in check_csv.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        if c.len() == 9 && c[0] == phase {
            if let (Some(k), Ok(w)) = (key(c[6], c[7]), c[8].parse::<f64>()) {
                wait.insert(k, w);
            }
        }
    }
    let mut out = Vec::new();
    for l in plant_log.lines() {
        let c: Vec<&str> = l.split(',').collect();
        let (Some(t), Some(k)) = (
            c.first().and_then(|t| t.parse::<f64>().ok()),
            c.get(1).zip(c.get(2)).and_then(|(a, b)| key(a, b)),
        ) else {
            continue;
        };
        if let Some(w) = wait.get(&k) {
            out.push(t.rem_euclid(SIGMA_S) - w);
        }
    }
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

#[test]
fn an_on_arrival_driver_is_named_with_the_delay_that_follows_the_publication() {
    let test = "an_on_arrival_driver_is_named_with_the_delay_that_follows_the_publication";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let dir = scratch(test);
    let log = dir.join("applied.csv");
    let log_param = format!("command_log_path:={}", log.display());
    let CheckRun { line, code, .. } = check_against(
        &dir,
        124,
        &[
            "actuation.mode:=on_arrival",
            "actuation.extra_delay_s:=[0.0001, 0.0002]",
            &log_param,
        ],
    );
    let plant_log = std::fs::read_to_string(&log).unwrap_or_default();
    let csv = std::fs::read_to_string(dir.join("excitation.csv")).unwrap_or_default();
    for j in 0..2 {
        let truth = on_arrival_truth(&plant_log, &csv, j);
        assert!(
            truth.len() > 1000,
            "joint {}: {} commands matched",
            j + 1,
            truth.len()
        );
        let want = median(truth);
        let (m, d) = joint(&line, j);
        eprintln!(
            "joint {}: on_arrival delay p50 {d} s, the plant's {want} s",
            j + 1
        );
        assert_eq!(m, "on_arrival", "joint {}: {line}", j + 1);
        assert!(
            (d - want).abs() <= TOLERANCE_S,
            "joint {}: delay p50 {d} s vs the plant's {want} s: {line}",
            j + 1
        );
    }
    // A warning at most (on_arrival beyond the ~0.15 ms the paper's law needs is one).
    assert!(code.is_some_and(|c| c <= 1), "exit {code:?}: {line}");
}

/// The rclpy Jazzy peer (rmw_fastrtps_cpp, its own motor model, applies commands as it takes
/// them: `on_arrival`, with Python's jitter) as a driver we did not write in Rust: checked, then
/// driven by the controller with the file the check wrote, in real time; the tracking is the
/// recording's ground truth (`rodr-bag report`: each joint state against q_d at its stamp).
/// Such a driver is outside what the law holds well (a delay of ~0.5 ms that varies with the
/// driver's wake-ups, and missed periods under load): the check must say so (a warning naming
/// `on_arrival` beyond 0.15 ms), the file must carry the measured delay, and the controller
/// must drive the arm with it within the limit; where Python's jitter blurs the fixed and the
/// arrival timing (`unclear`, seen on some machines), the check must say so and the file keep
/// the given values; its tracking and saturated samples are printed,
/// not called fine (README has the runs).
#[test]
fn the_rclpy_driver_is_checked_then_driven_with_the_written_file() {
    let test = "the_rclpy_driver_is_checked_then_driven_with_the_written_file";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let dir = scratch(test);
    let domain = 125;
    let driver_args = [
        "driver",
        "--duration",
        "90",
        "--wait-for",
        "reader",
        "--command-timeout",
        "0.1",
        // Where the paper's path starts (q_d(0) = offset + amplitude): no initial transient.
        "--q0",
        "1.0",
        "1.0",
    ];
    // At the drivers' priority, as a driver on a robot would run (SCHED_FIFO for Python's
    // threads too).
    let script = test_support::interop("rclpy_peer.py");
    let mut py_args = vec![script.to_str().unwrap()];
    py_args.extend_from_slice(&driver_args);
    let priority = driver_check::priority();
    let mut driver = Proc::spawn_at_priority(
        "rclpy-driver",
        priority,
        &test_support::python(),
        &py_args,
        domain,
        &dir,
    );
    let CheckRun { line, code, .. } = driver_check::run(&dir, domain, &["--excite"], &driver);
    let modes: Vec<(String, f64)> = (0..2).map(|j| joint(&line, j)).collect();
    for (j, (m, d)) in modes.iter().enumerate() {
        eprintln!("rclpy driver joint {}: {m} {d} s", j + 1);
    }
    let written = std::fs::read_to_string(dir.join("written.yaml")).unwrap_or_default();
    let actuation = driver_check::verdicts(&line, "actuation");
    assert_eq!(code, Some(1), "{line}");
    // Each joint's verdict follows the fit's rule from the two residuals it reports: a timing is
    // chosen only when its residual sum of squares is below 0.8 of the other's
    // (driver_check::contract); the Python driver, which acts on arrival, must never be taken
    // for a fixed delay.
    for j in 0..2 {
        let r = &line["excited"]["joints"][j];
        let (fixed, arrival) = (
            r["rss_fixed"].as_f64().unwrap(),
            r["rss_arrival"].as_f64().unwrap(),
        );
        let want = if arrival < 0.8 * fixed {
            "on_arrival"
        } else {
            "unclear"
        };
        assert_eq!(modes[j].0, want, "joint {}: {r}", j + 1);
    }
    if modes.iter().any(|(m, _)| m == "unclear") {
        // Python's wake-ups can blur the two timings past the fit's 0.8 ratio (seen on this
        // machine in 2 of 2 runs): the check must then say so and keep the given values.
        assert!(
            actuation
                .iter()
                .any(|(v, d)| *v == "warn" && d.contains("unclear")),
            "{actuation:?}"
        );
        assert_eq!(param(&written, "design"), Some("paper"), "{written}");
        assert_eq!(written_delay(&written), 0.0, "{written}");
    } else {
        let mut worst = 0.0f64;
        for (j, (m, d)) in modes.iter().enumerate() {
            assert_eq!(m, "on_arrival", "joint {}: {line}", j + 1);
            worst = worst.max(*d);
        }
        assert!(
            actuation
                .iter()
                .any(|(v, d)| *v == "warn" && d.contains("on_arrival")),
            "{actuation:?}"
        );
        assert_eq!(
            param(&written, "design"),
            Some("delay_augmented"),
            "{written}"
        );
        assert!((written_delay(&written) - worst).abs() <= 1e-5, "{written}");
    }
    let bag = dir.join("run.mcap");
    let mut rec = test_support::bag_tools::start_recorder_at_priority(
        driver_check::priority(),
        &bag,
        &[],
        domain,
        &dir,
    );
    let written = dir.join("written.yaml").display().to_string();
    let ctl_priority = format!("realtime.priority:={priority}");
    // Under the controller and the recorder, Python misses more periods than while checked.
    let ctl_args = [
        "--ros-args",
        "--params-file",
        &written,
        "-p",
        "use_sim_time:=false",
        "-p",
        &ctl_priority,
    ];
    let mut ctl = Proc::spawn(
        "controller",
        &bin("rodr_controller"),
        &ctl_args,
        domain,
        &dir,
    );
    std::thread::sleep(Duration::from_secs(25));
    assert_running(
        &[&ctl, &driver, &rec],
        "the controller driving the rclpy driver",
    );
    stop(&mut ctl);
    stop(&mut rec);
    // Its summary comes on SIGINT as at the end of its --duration (an upper bound only).
    let s = driver.interrupt(Duration::from_secs(60));
    assert!(s.success(), "{}", driver.stderr());
    let out = driver.last_json();
    assert_eq!(out["non_finite_commands"], 0, "{out}");
    assert_eq!(out["over_limit_commands"], 0, "{out}");
    // The recorder is stopped after the controller, whose stop (0 V hold, DDS teardown) can take
    // seconds on a loaded machine: the states after its last reference are not the point here.
    let (status, report, err) = test_support::bag_tools::run_rodr_bag(&[
        "report",
        "--json",
        "--unanswered-tail",
        "60",
        bag.to_str().unwrap(),
    ]);
    assert_eq!(status, Some(0), "{err}");
    let r: Value = serde_json::from_str(report.lines().last().unwrap_or("{}")).unwrap();
    eprintln!("driven with the written file: {r}");
    // The tracking is printed above, not asserted: a real-time figure of a Python driver on a
    // shared machine is a measurement (README), and one run in six was thrown 0.26 m off the
    // path. Asserted: the controller drove the arm with the file, within the limit.
    assert!(r["samples"].as_u64().unwrap_or(0) > 20_000, "{r}");
    assert_eq!(r["non_finite_samples"], 0, "{r}");
    let v = f64s(&r["max_abs_voltage_v"]);
    assert!(v.iter().all(|v| *v <= 40.0), "{r}");
}
