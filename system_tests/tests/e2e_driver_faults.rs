//! `rodr-driver-check` against drivers we did not write in Rust, each with one fault:
//! `interop/fake_driver.py` (Cyclone DDS, its own motor model, applies commands on arrival) with
//! `--fault`, `--reliability`, swapped `--joint-names` or no watchdog, and `arm_plant_sim` with a
//! nominal rotor inertia 2× too large in the controller's file. Each fault is reported as a
//! failure or warning naming it; the correct driver passes the same checks.

#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::time::Duration;

use serde_json::Value;
use test_support::nodes as support;

use support::*;
use test_support::driver_check::{self, verdicts, CheckRun};

/// The check (with `check_args`) against `fake_driver.py driver_args`.
fn check_fake_driver(
    dir: &Path,
    domain: u32,
    driver_args: &[&str],
    check_args: &[&str],
) -> CheckRun {
    let mut args = vec!["--duration", "90", "--wait-subscriber", "60"];
    args.extend_from_slice(driver_args);
    let mut driver = spawn_py("driver", "fake_driver.py", &args, domain, dir);
    let run = driver_check::run(dir, domain, check_args, &driver);
    driver.interrupt(Duration::from_secs(20));
    run
}

/// Asserts a finding of `check` with `verdict` whose detail contains `naming`.
fn assert_named(line: &Value, check: &str, verdict: &str, naming: &str) {
    let v = verdicts(line, check);
    assert!(
        v.iter()
            .any(|(ver, d)| *ver == verdict && d.contains(naming)),
        "no {verdict} {check} naming {naming:?}: {v:?}\n{line}"
    );
}

fn listen_case(test: &str, domain: u32, driver_args: &[&str]) -> Option<CheckRun> {
    if !dds_allowed(test) {
        return None;
    }
    let _serial = serial();
    Some(check_fake_driver(&scratch(test), domain, driver_args, &[]))
}

#[test]
fn a_correct_driver_passes() {
    // Listening, then the excitation: the driver's arm rests (no gravity), so its velocity is
    // checked by the probes; the fake driver applies commands as it takes them (on arrival).
    let test = "a_correct_driver_passes";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let CheckRun { line, code, .. } = check_fake_driver(&scratch(test), 131, &[], &["--excite"]);
    for f in line["findings"].as_array().unwrap() {
        assert_ne!(f["verdict"], "fail", "{f}");
    }
    for check in [
        "publishers",
        "joint_names",
        "period",
        "stamp_offset",
        "values",
        "velocity",
        "wiring",
        "watchdog",
    ] {
        let v = verdicts(&line, check);
        assert!(
            !v.is_empty() && v.iter().all(|(ver, _)| *ver == "pass"),
            "{check}: {v:?}"
        );
    }
    assert!(code.is_some_and(|c| c <= 1), "{line}");
}

#[test]
fn stamps_from_another_clock_fail() {
    let Some(CheckRun { line, code, .. }) = listen_case(
        "stamps_from_another_clock_fail",
        132,
        &["--fault", "other-clock"],
    ) else {
        return;
    };
    assert_named(&line, "stamp_offset", "fail", "clock");
    assert_eq!(code, Some(2), "{line}");
}

/// A fault the excitation's probes find: exit 2 and a failure naming it, before any feedback.
fn probe_case(test: &str, domain: u32, driver_args: &[&str], naming: &str) {
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let CheckRun { line, code, .. } =
        check_fake_driver(&scratch(test), domain, driver_args, &["--excite"]);
    let failures: Vec<&str> = line["findings"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|f| f["verdict"] == "fail")
        .filter_map(|f| f["detail"].as_str())
        .collect();
    assert!(
        failures.iter().any(|d| d.contains(naming)),
        "no failure naming {naming:?}: {failures:?}\n{line}"
    );
    assert!(
        !failures.iter().any(|d| d.contains("could not be fitted")),
        "stopped before the hold, not after: {line}"
    );
    assert_eq!(code, Some(2), "{line}");
}

#[test]
fn a_velocity_in_degrees_per_second_fails() {
    // The driver's arm rests at 0 V (no gravity): listening cannot see the velocity; the probes do.
    probe_case(
        "a_velocity_in_degrees_per_second_fails",
        133,
        &["--fault", "deg-per-s"],
        "deg/s",
    );
}

#[test]
fn a_velocity_with_its_sign_flipped_fails() {
    probe_case(
        "a_velocity_with_its_sign_flipped_fails",
        134,
        &["--fault", "sign-flip"],
        "sign is flipped",
    );
}

#[test]
fn a_best_effort_driver_fails_and_the_written_file_reads_best_effort() {
    let Some(CheckRun {
        line,
        code,
        written,
    }) = listen_case(
        "a_best_effort_driver_fails_and_the_written_file_reads_best_effort",
        135,
        &["--reliability", "best_effort"],
    )
    else {
        return;
    };
    assert_named(&line, "publishers", "fail", "best effort");
    assert_eq!(code, Some(2), "{line}");
    assert!(
        written.contains("reliability: \"best_effort\""),
        "{written}"
    );
}

#[test]
fn joint_names_swapped_fail_the_wiring_probe_before_any_feedback() {
    probe_case(
        "joint_names_swapped_fail_the_wiring_probe_before_any_feedback",
        136,
        &["--joint-names", "joint2,joint1"],
        "swapped",
    );
}

#[test]
fn a_driver_without_a_watchdog_fails() {
    let test = "a_driver_without_a_watchdog_fails";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let CheckRun { line, code, .. } = check_fake_driver(
        &scratch(test),
        137,
        &["--command-timeout", "1000"],
        &["--excite"],
    );
    assert_named(&line, "watchdog", "fail", "kept the last command");
    assert_eq!(code, Some(2), "{line}");
}

#[test]
fn a_nominal_rotor_inertia_twice_too_large_is_a_warning() {
    let test = "a_nominal_rotor_inertia_twice_too_large_is_a_warning";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let dir = scratch(test);
    let params = dir.join("twice.yaml");
    std::fs::write(
        &params,
        "rodr_controller:\n  ros__parameters:\n    nominal:\n      rotor_inertia: [0.00038, 0.00038]\n",
    )
    .unwrap();
    let mut plant = Proc::spawn(
        "plant",
        &bin("arm_plant_sim"),
        &["--ros-args", "-p", "integrator.substeps:=100"],
        138,
        &dir,
    );
    let p = params.display().to_string();
    let CheckRun {
        line,
        code,
        written,
    } = driver_check::run(&dir, 138, &["--excite", "--params-file", &p], &plant);
    plant.interrupt(Duration::from_secs(20));
    assert_named(&line, "motor_inertia", "warn", "rotor_inertia");
    assert!(code.is_some_and(|c| c >= 1), "{line}");
    // Kept, not replaced: the file says which field looks wrong.
    assert!(
        written.contains("rotor_inertia: [0.00038, 0.00038]"),
        "{written}"
    );
}

#[test]
fn no_driver_on_the_domain_exits_2_naming_it_and_sends_nothing() {
    let test = "no_driver_on_the_domain_exits_2_naming_it_and_sends_nothing";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let dir = scratch(test);
    let domain = 139;
    // A reader of the commands, to see that none comes.
    let mut echo = spawn_py(
        "echo",
        "echo.py",
        &[
            "--topic",
            "/motor_voltages",
            "--type",
            "std_msgs/msg/Float64MultiArray",
            "--wait-publisher",
            "60",
        ],
        domain,
        &dir,
    );
    let args = ["--excite", "--discovery-timeout-s", "3"];
    let mut check = Proc::spawn("check", &bin("rodr-driver-check"), &args, domain, &dir);
    let status = check.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(2), "{}", check.stderr());
    assert!(
        check
            .stderr()
            .contains("no /joint_states publisher on this domain within 3 s"),
        "{}",
        check.stderr()
    );
    echo.kill();
    assert!(echo.stdout().trim().is_empty(), "{}", echo.stdout());
}

/// The fake driver's command log: (t, [v1, v2]) per command it received.
fn commands(log: &Path) -> Vec<(f64, [f64; 2])> {
    std::fs::read_to_string(log)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| {
            let c: Vec<f64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
            (c.len() == 3).then(|| (c[0], [c[1], c[2]]))
        })
        .collect()
}

/// Starts the check with `--excite` against a fake driver logging its commands, and waits until
/// the excitation's square wave has begun (commands beyond the probes' ±V): (driver, check, log).
fn excitation_under_way(test: &str, domain: u32) -> (Proc, Proc, std::path::PathBuf) {
    let dir = scratch(test);
    let log = dir.join("commands.csv");
    let l = log.display().to_string();
    let driver_args = [
        "--duration",
        "90",
        "--wait-subscriber",
        "60",
        "--log-commands",
        &l,
    ];
    let driver = spawn_py("driver", "fake_driver.py", &driver_args, domain, &dir);
    let check_args = ["--excite", "--listen-s", "2", "--discovery-timeout-s", "60"];
    let check = Proc::spawn(
        "check",
        &bin("rodr-driver-check"),
        &check_args,
        domain,
        &dir,
    );
    wait_for(
        Duration::from_secs(90),
        &[&driver, &check],
        "the excitation",
        || check.stderr().contains("Excite(0)"),
    );
    std::thread::sleep(Duration::from_millis(500));
    (driver, check, log)
}

#[test]
fn ctrl_c_during_the_excitation_leaves_the_driver_at_0_v() {
    let test = "ctrl_c_during_the_excitation_leaves_the_driver_at_0_v";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let (mut driver, mut check, log) = excitation_under_way(test, 140);
    let before = commands(&log).len();
    let status = check.interrupt(Duration::from_secs(30));
    assert_eq!(status.code(), Some(130), "{}", check.stderr());
    std::thread::sleep(Duration::from_millis(500));
    driver.interrupt(Duration::from_secs(20));
    let all = commands(&log);
    let last = all.last().map(|c| c.1);
    assert_eq!(last, Some([0.0, 0.0]), "{} commands", all.len());
    // Before the signal it was exciting (not 0 V).
    assert!(all[..before].iter().any(|c| c.1 != [0.0, 0.0]));
    assert!(
        check.stdout().contains("stopped by a signal: 0 V sent"),
        "{}",
        check.stdout()
    );
}

#[test]
fn a_driver_that_dies_during_the_excitation_ends_it_with_a_failure() {
    let test = "a_driver_that_dies_during_the_excitation_ends_it_with_a_failure";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let (mut driver, mut check, _) = excitation_under_way(test, 141);
    driver.kill();
    let status = check.wait(Duration::from_secs(30));
    assert_eq!(status.code(), Some(2), "{}", check.stderr());
    assert!(
        check
            .stdout()
            .contains("the driver stopped publishing joint states: 0 V sent"),
        "{}",
        check.stdout()
    );
}

#[test]
fn the_limits_test_passes_a_driver_with_a_limiter_and_fails_one_without() {
    let test = "the_limits_test_passes_a_driver_with_a_limiter_and_fails_one_without";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let args = ["--excite", "--test-limits"];
    let with = check_fake_driver(&scratch(test), 142, &[], &args);
    assert_named(&with.line, "limiter", "pass", "clipped");
    assert_named(&with.line, "nan_handling", "pass", "NaN is 0 V");
    // Its limiter at 1000 V: nothing clips the 60 V.
    let without = check_fake_driver(
        &scratch(&format!("{test}-without")),
        143,
        &["--voltage-limit", "1000"],
        &args,
    );
    assert_named(&without.line, "limiter", "fail", "no limiter");
    assert_eq!(without.code, Some(2), "{}", without.line);
}
