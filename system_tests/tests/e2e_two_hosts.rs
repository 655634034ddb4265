//! The real-time pair on two "hosts": the plant and the controller in two network namespaces
//! joined by a veth pair with 0.5 % random packet loss each way, DDS over that link only, the
//! actuation contract `next_tick` with the delay-augmented law. Checks that the controller
//! drives the plant across the link (behaviour, not timing: tracking figures are benchmarked in
//! `bench/realtime_tracking.sh --two-hosts`).

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use test_support::nodes as support;

use std::time::Duration;
use support::*;
use test_support::two_hosts::TwoHosts;

#[test]
fn the_pair_drives_the_plant_across_a_lossy_link() {
    if !dds_allowed("the_pair_drives_the_plant_across_a_lossy_link") {
        return;
    }
    let hosts = TwoHosts::new("e2e", 5).expect("two network namespaces and a veth pair (root)");
    let dir = scratch("two-hosts");
    let domain = 71;
    let applied = dir.join("applied.csv");
    let log_param = format!("command_log_path:={}", applied.display());
    let mut ctl = TwoHosts::spawn(
        &hosts.controller,
        "controller",
        &bin("rodr_controller"),
        &[
            "--ros-args",
            "-p",
            "actuation_delay_s:=0.001",
            "-p",
            "lq.design:=delay_augmented",
        ],
        domain,
        &dir,
    );
    let mut plant = TwoHosts::spawn(
        &hosts.plant,
        "plant",
        &bin("arm_plant_sim"),
        &[
            "--ros-args",
            "-p",
            "duration_s:=8.0",
            "-p",
            "actuation.mode:=next_tick",
            "-p",
            &log_param,
        ],
        domain,
        &dir,
    );
    let status = plant.wait_watching(Duration::from_secs(120), &[&ctl]);
    assert!(status.success(), "plant: {}", plant.stderr());
    let p = plant.last_json();
    stop(&mut ctl);
    let c = ctl.last_json();
    let samples = p["samples"].as_u64().unwrap();
    let received = p["commands_received"].as_u64().unwrap();
    let commanded = c["commanded"].as_u64().unwrap();
    // Discovery over the link takes a moment; after it, a command for nearly every sample.
    assert_eq!(samples, 8000, "{p}");
    assert!(
        received > samples / 2,
        "the plant got {received} commands in {samples} samples: {p}"
    );
    assert!(commanded > samples / 2, "{c}");
    assert_eq!(p["actuation"], "next_tick");
    assert!(
        TwoHosts::dropped(&hosts.plant) + TwoHosts::dropped(&hosts.controller) > 0,
        "the loss rule dropped nothing"
    );
    assert_eq!(c["refused_states"], 0, "{c}");
    // Every voltage that reached the plant across the link was finite and within the
    // controller's limit (the plant's log of each command it applied: t_s,v1,v2), and the plant
    // refused none.
    assert_eq!(p["refused_commands"], 0, "{p}");
    let log = std::fs::read_to_string(&applied).unwrap();
    let volts: Vec<[f64; 2]> = log
        .lines()
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(c.len(), 3, "{l}");
            [c[1], c[2]]
        })
        .collect();
    assert!(volts.len() as u64 > samples / 2, "{} applied", volts.len());
    for v in &volts {
        assert!(v.iter().all(|x| x.is_finite() && x.abs() <= 40.0), "{v:?}");
    }
    assert!(volts.iter().any(|v| *v != [0.0, 0.0]), "only 0 V applied");
}

/// The 0 V a stopping controller sends must reach the plant even when the
/// link is dark at that moment. The controller's side of the link drops everything from just
/// before its SIGINT until 150 ms after; the controller holds 0 V (every σ, writer alive) for
/// `stop_zero_hold_s`, so once the link is back the plant gets it. Before the hold, three 0 V
/// within 15 ms then a dropped writer were all lost and the plant kept the last tracking command.
#[test]
fn a_controller_stopped_while_the_link_is_dark_still_leaves_0_v() {
    if !dds_allowed("a_controller_stopped_while_the_link_is_dark_still_leaves_0_v") {
        return;
    }
    let hosts = TwoHosts::new("stop", 0).expect("two network namespaces and a veth pair (root)");
    let dir = scratch("two-hosts-stop");
    let domain = 72;
    let mut ctl = TwoHosts::spawn(
        &hosts.controller,
        "controller",
        &bin("rodr_controller"),
        &["--ros-args", "-p", "stop_zero_hold_s:=2.0"],
        domain,
        &dir,
    );
    let mut plant = TwoHosts::spawn(
        &hosts.plant,
        "plant",
        &bin("arm_plant_sim"),
        &["--ros-args", "-p", "duration_s:=600.0"],
        domain,
        &dir,
    );
    wait_for(
        Duration::from_secs(120),
        &[&ctl, &plant],
        "the controller's first command",
        || ctl.stderr().contains("first joint state stepped"),
    );
    // A moment of tracking, so that without the hold the plant's newest command would be a
    // tracking one (what the test passes on does not depend on this time).
    std::thread::sleep(Duration::from_millis(500));
    TwoHosts::blackout(&hosts.controller).unwrap();
    let ns = hosts.controller.clone();
    let lift = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(150));
        TwoHosts::lift_blackout(&ns)
    });
    stop(&mut ctl);
    let dropped = lift.join().unwrap().unwrap();
    assert!(dropped > 0, "the blackout dropped nothing");
    stop(&mut plant);
    let p = plant.last_json();
    assert!(p["commands_received"].as_u64().unwrap() > 10, "{p}");
    assert_eq!(
        p["last_command_v"],
        serde_json::json!([0.0, 0.0]),
        "the plant was left at its last tracking command: {p}"
    );
}
