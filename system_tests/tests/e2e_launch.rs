//! The main job's script, as a user runs it: launch_scripts/paper_sim.sh for a short run, its
//! outputs checked with independent readers, and the failure path (a node that cannot start).

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use test_support::nodes as support;

use std::process::Command;
use support::*;

fn script(args: &[&str], domain: u32) -> (i32, String, String) {
    let out = Command::new(root().join("launch_scripts/paper_sim.sh"))
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_main_job_runs_records_reports_and_plots() {
    if !dds_allowed("the_main_job_runs_records_reports_and_plots") {
        return;
    }
    let _serial = serial();
    let out_dir = scratch("launch");
    let domain = 131;
    let (code, stdout, stderr) = script(
        &["--duration", "3", "--out", out_dir.to_str().unwrap()],
        domain,
    );
    assert_eq!(code, 0, "paper_sim.sh failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("end-point error at the end"), "{stdout}");
    let runs: Vec<_> = std::fs::read_dir(&out_dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert_eq!(runs.len(), 1, "one run folder: {runs:?}");
    let run = &runs[0];
    assert!(run
        .file_name()
        .unwrap()
        .to_string_lossy()
        .ends_with("-paper-sim1"));
    let check = Command::new(python())
        .arg(root().join("launch_scripts/tests/check_run.py"))
        .arg(run)
        .arg("3000")
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "check_run.py: {}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    // The run's figures equal the offline runner's for the same scenario, seed and duration.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    let offline = closed_loop::offline::run(
        &closed_loop::offline::scenario("paper-sim1")
            .unwrap()
            .with_duration(3.0),
        |_| {},
    )
    .unwrap();
    assert_eq!(summary["samples"], 3000);
    assert_eq!(summary["saturated_samples"], offline.saturated_samples);
    let rel = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
    assert!(rel(
        summary["final_error_norm_m"].as_f64().unwrap(),
        offline.final_error_norm_m
    ));
    assert!(
        processes_in_domain(domain).is_empty(),
        "left running: {:?}",
        processes_in_domain(domain)
    );
}

#[test]
fn a_node_that_fails_stops_the_run_and_is_named() {
    if !dds_allowed("a_node_that_fails_stops_the_run_and_is_named") {
        return;
    }
    let _serial = serial();
    let dir = scratch("launch-fail");
    let bad = dir.join("bad.yaml");
    std::fs::write(
        &bad,
        "rodr_controller:\n  ros__parameters:\n    voltage_limit_v: -3.0\n",
    )
    .unwrap();
    let domain = 132;
    let out = dir.join("runs");
    let (code, stdout, stderr) = script(
        &[
            "--duration",
            "3",
            "--params-file",
            bad.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        domain,
    );
    assert_ne!(code, 0, "the run should fail:\n{stdout}\n{stderr}");
    assert!(
        stderr.contains("controller exited with status 2"),
        "{stderr}"
    );
    assert!(
        stderr.contains("voltage_limit_v"),
        "the reason is shown: {stderr}"
    );
    assert!(
        processes_in_domain(domain).is_empty(),
        "left running: {:?}",
        processes_in_domain(domain)
    );
}
