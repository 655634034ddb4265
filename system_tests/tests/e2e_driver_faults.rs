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
