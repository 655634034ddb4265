//! Real-time tracking that fails when the actuation contract breaks, whatever the machine's
//! speed as long as each response arrives within σ: the plant in real time as a `next_tick`
//! driver (every command acts exactly one sample after its state, however early it arrives, as
//! ros2_control's `write()` at the next cycle does; a response later than σ acts a sample later), holding the arm until the first command so the run starts as in lockstep. The
//! controller told that contract (`actuation_delay_s` = σ, `lq.design: delay_augmented`)
//! tracks; the same controller told nothing (the paper's law, d = 0) chatters at the voltage
//! limit, as the offline runner predicts for a whole-sample delay. The verdict is the recorded
//! voltages' RMS step (`rodr-bag report`): well under 1 V against tens of volts, not a timing.

#![allow(clippy::unwrap_used)]

use std::time::Duration;

use serde_json::Value;
use test_support::nodes as support;

use support::*;

/// One run: the plant (`next_tick`, held until the first command, `duration_s` 12) and the
/// controller with `ctl_params`, recorded; the report of the recording.
fn run(test: &str, domain: u32, ctl_params: &[&str]) -> Value {
    let dir = scratch(test);
    let bag = dir.join("run.mcap");
    let mut rec = test_support::bag_tools::start_recorder(&bag, &[], domain, &dir);
    let ctl_args = test_support::ros_args(ctl_params.iter().copied());
    let mut ctl = Proc::spawn(
        "controller",
        &bin("rodr_controller"),
        &ctl_args,
        domain,
        &dir,
    );
    let plant_args = test_support::ros_args([
        "actuation.mode:=next_tick",
        "hold_until_first_command:=true",
        "duration_s:=12.0",
    ]);
    let mut plant = Proc::spawn("plant", &bin("arm_plant_sim"), &plant_args, domain, &dir);
    let s = plant.wait_watching(Duration::from_secs(180), &[&ctl, &rec]);
    assert!(s.success(), "plant: {s:?}\n{}", plant.stderr());
    let summary = plant.last_json();
    eprintln!("plant: {summary}");
    assert!(
        summary["held_before_first_command"].as_u64().unwrap_or(0) > 0,
        "the arm was held until the controller's first command: {summary}"
    );
    stop(&mut ctl);
    stop(&mut rec);
    let (code, out, err) =
        test_support::bag_tools::run_rodr_bag(&["report", "--json", bag.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let r: Value = serde_json::from_str(out.lines().last().unwrap_or("{}")).unwrap();
    eprintln!("{test}: {r}");
    r
}

fn worst_rms_step(r: &Value) -> f64 {
    r["rms_voltage_step_v"].as_array().map_or(f64::NAN, |a| {
        a.iter().filter_map(Value::as_f64).fold(0.0, f64::max)
    })
}

#[test]
fn a_next_tick_driver_is_tracked_when_the_controller_is_told_and_chatters_when_not() {
    let test = "a_next_tick_driver_is_tracked_when_the_controller_is_told_and_chatters_when_not";
    if !dds_allowed(test) {
        return;
    }
    let _serial = serial();
    let told = run(
        &format!("{test}-told"),
        185,
        &["actuation_delay_s:=0.001", "lq.design:=delay_augmented"],
    );
    let untold = run(&format!("{test}-untold"), 186, &[]);
    assert!(told["samples"].as_u64().unwrap_or(0) > 10_000, "{told}");
    assert!(worst_rms_step(&told) < 1.0, "{told}");
    assert!(worst_rms_step(&untold) > 5.0, "{untold}");
}
