//! The node pair as separate processes in lockstep: the voltages the plant received are
//! bit-identical to the offline runner's for the same scenario and seed.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use test_support::nodes as support;

use closed_loop::offline;
use rodr_controller::ControllerKind;
use std::time::Duration;
use support::*;

/// Runs the lockstep pair for `duration_s` of paper-sim1 (plant given `plant_params` too) and
/// checks that the voltages the plant received equal the offline runner's bit for bit, in order,
/// one per sample. Returns the plant's and the controller's statistics.
fn run_pair_against_offline(
    test: &str,
    domain: u32,
    duration_s: f64,
    plant_params: &[&str],
) -> (serde_json::Value, serde_json::Value) {
    let scenario = offline::scenario("paper-sim1")
        .unwrap()
        .with_duration(duration_s);
    run_contract_against_offline(test, domain, &scenario, plant_params, &[])
}

/// As [`run_pair_against_offline`] for any scenario of paper-sim1's plant, with parameters for
/// both nodes (the plant's actuation contract, the controller's delay model).
fn run_contract_against_offline(
    test: &str,
    domain: u32,
    scenario: &offline::Scenario,
    plant_params: &[&str],
    controller_params: &[&str],
) -> (serde_json::Value, serde_json::Value) {
    let duration_s = scenario.duration_s;
    let dir = scratch(test);
    let log = dir.join("commands.csv");
    let ctl_args = test_support::ros_args(
        std::iter::once("use_sim_time:=true").chain(controller_params.iter().copied()),
    );
    let mut ctl = Proc::spawn(
        "controller",
        &bin("rodr_controller"),
        &ctl_args,
        domain,
        &dir,
    );
    let log_arg = format!("command_log_path:={}", log.display());
    let duration_arg = format!("duration_s:={duration_s:?}");
    let mut args = vec![
        "--ros-args",
        "-p",
        "use_sim_time:=true",
        "-p",
        &duration_arg,
        "-p",
        &log_arg,
    ];
    for p in plant_params {
        args.extend(["-p", p]);
    }
    let mut plant = Proc::spawn("plant", &bin("arm_plant_sim"), &args, domain, &dir);
    let status = plant.wait(Duration::from_secs(300));
    assert!(status.success(), "plant failed: {}", plant.stderr());
    let stats = plant.last_json();
    stop(&mut ctl);
    let ctl_stats = ctl.last_json();
    let received = parse_command_log(&std::fs::read_to_string(&log).unwrap());
    let mut expected = Vec::new();
    offline::run(scenario, |r| {
        expected.push((r.k, r.voltage_v[0], r.voltage_v[1]))
    })
    .unwrap();
    assert_eq!(received.len(), expected.len(), "one command per sample");
    for (got, want) in received.iter().zip(&expected) {
        assert_eq!(got.0, want.0, "sample order");
        assert!(
            got.1.to_bits() == want.1.to_bits() && got.2.to_bits() == want.2.to_bits(),
            "sample {}: node pair {:?} vs offline {:?}",
            got.0,
            (got.1, got.2),
            (want.1, want.2)
        );
    }
    (stats, ctl_stats)
}

#[test]
fn lockstep_pair_matches_the_offline_run_bit_for_bit() {
    if !dds_allowed("lockstep_pair_matches_the_offline_run_bit_for_bit") {
        return;
    }
    let (stats, ctl_stats) = run_pair_against_offline("lockstep", 61, 12.0, &[]);
    assert_eq!(stats["samples"], 12_000);
    assert_eq!(ctl_stats["refused"], 0);
    // No sample skipped or applied twice, whatever the resends.
    assert_eq!(ctl_stats["answered"].as_u64().unwrap(), 12_000);
}

#[test]
fn a_plant_run_stops_cleanly_when_interrupted_while_waiting_for_a_controller() {
    if !dds_allowed("a_plant_run_stops_cleanly_when_interrupted_while_waiting_for_a_controller") {
        return;
    }
    let dir = scratch("lonely-plant");
    let mut plant = Proc::spawn(
        "plant",
        &bin("arm_plant_sim"),
        &["--ros-args", "-p", "use_sim_time:=true"],
        62,
        &dir,
    );
    std::thread::sleep(Duration::from_millis(1500));
    let s = plant.interrupt(Duration::from_secs(20));
    assert!(s.success(), "exit {s:?}: {}", plant.stderr());
}

#[test]
fn resends_and_duplicate_drops_keep_the_run_bit_identical() {
    // A lockstep timeout shorter than the round trip forces the resend path of DESIGN.md: the
    // plant publishes state k again, the controller answers it again byte-identically, the plant
    // drops that later duplicate. No sample may be skipped or applied twice.
    if !dds_allowed("resends_and_duplicate_drops_keep_the_run_bit_identical") {
        return;
    }
    let (stats, ctl_stats) =
        run_pair_against_offline("lockstep-resend", 63, 2.0, &["lockstep_timeout_s:=0.0002"]);
    let resends = stats["resends"].as_u64().unwrap();
    let dropped = stats["dropped_duplicates"].as_u64().unwrap();
    assert!(
        resends > 0,
        "the short timeout should force resends: {stats}"
    );
    let repeated = ctl_stats["resent"].as_u64().unwrap();
    eprintln!("plant: {stats}\ncontroller: {ctl_stats}");
    assert!(repeated > 0, "{ctl_stats}");
    // Every repeated answer the controller sent is dropped, but for the few still in flight at
    // the end; nothing else is. (A resend the controller never saw — its reader keeps the newest
    // state — gets one answer only, so the repeats are fewer than the resends.)
    assert!(
        dropped <= repeated && repeated - dropped <= 5,
        "{stats}\n{ctl_stats}"
    );
}

#[test]
fn each_actuation_contract_in_lockstep_matches_the_offline_run_with_it() {
    // The plant's `actuation.mode` in lockstep is the offline runner's actuation delay (V_{k-1}
    // over the first d of each period), and the controller's delay model (actuation_delay_s,
    // lq.design) is the library's: the pair gives the offline voltages bit for bit.
    if !dds_allowed("each_actuation_contract_in_lockstep_matches_the_offline_run_with_it") {
        return;
    }
    let cases: [(&str, f64, &[&str], &[&str]); 2] = [
        (
            "next-tick",
            0.001,
            &["actuation.mode:=next_tick"],
            &["actuation_delay_s:=0.001", "lq.design:=delay_augmented"],
        ),
        (
            "fixed-delay",
            0.0006,
            &["actuation.mode:=fixed_delay", "actuation.delay_s:=0.0006"],
            &["actuation_delay_s:=0.0006"],
        ),
    ];
    for (i, (name, delay_s, plant, controller)) in cases.into_iter().enumerate() {
        let mut scenario = offline::scenario("paper-sim1")
            .unwrap()
            .with_duration(3.0)
            .with_actuation_delay(delay_s);
        scenario.controller.actuation_delay_s = delay_s;
        if controller.contains(&"lq.design:=delay_augmented") {
            scenario.controller.lq_design = rodr_controller::LqDesign::DelayAugmented;
        }
        let (stats, ctl_stats) = run_contract_against_offline(
            &format!("lockstep-{name}"),
            64 + i as u32,
            &scenario,
            plant,
            controller,
        );
        assert_eq!(stats["samples"], 3_000, "{name}");
        assert_eq!(ctl_stats["answered"].as_u64().unwrap(), 3_000, "{name}");
        // And the contract matters: the same run without the delay differs.
        let mut plain = Vec::new();
        offline::run(&scenario.clone().with_actuation_delay(0.0), |r| {
            plain.push(r.voltage_v[0])
        })
        .unwrap();
        let mut delayed = Vec::new();
        offline::run(&scenario, |r| delayed.push(r.voltage_v[0])).unwrap();
        assert_ne!(plain, delayed, "{name}: the delay changes nothing?");
    }
}

/// A lockstep plant with `params` (`-p` values) on top of `use_sim_time:=true`, and the wait
/// until it starts sample 0 (its controller matched).
fn started_lockstep_plant(
    domain: u32,
    dir: &std::path::Path,
    params: &[&str],
    watch: &[&Proc],
) -> Proc {
    let mut args = vec!["--ros-args", "-p", "use_sim_time:=true"];
    for p in params {
        args.extend(["-p", p]);
    }
    let plant = Proc::spawn("plant", &bin("arm_plant_sim"), &args, domain, dir);
    let mut all: Vec<&Proc> = watch.to_vec();
    all.push(&plant);
    wait_for(Duration::from_secs(60), &all, "the plant to start", || {
        plant.stderr().contains("starting at sample 0")
    });
    plant
}

#[test]
fn a_recorder_killed_mid_run_does_not_stall_the_lockstep_pair() {
    // A reader that dies without leaving (SIGKILL) stays matched for RustDDS's 50 s lease; its
    // unacknowledged samples fill the plain writers' 8192-sample window, after which every
    // publish of the plant's /joint_states and the controller's /motor_voltages failed and the
    // run stalled one lockstep_timeout after another until the lease ran out (measured on an
    // older main: one round trip of 47 s, 47 resends). Renewing a writer after two refused
    // publishes, found at the plant's 1 s resend, still held one round trip for 5.0 s: what a
    // fresh writer sends is dropped until the peer has matched it. The writers are now renewed
    // at their first refused publish, and the plant repeats the state every 20 ms while its
    // renewal is fresh.
    if !dds_allowed("a_recorder_killed_mid_run_does_not_stall_the_lockstep_pair") {
        return;
    }
    let dir = scratch("lockstep-dead-recorder");
    let domain = 66;
    let mut ctl = sim_time_controller(domain, &dir);
    let bag = dir.join("run.mcap");
    let mut rec = Proc::spawn(
        "recorder",
        &bin("rodr-bag"),
        &["--quiet", "record", "-o", bag.to_str().unwrap()],
        domain,
        &dir,
    );
    let mut plant = started_lockstep_plant(
        domain,
        &dir,
        &["duration_s:=12.0", "wait_for_readers:=2"],
        &[&ctl, &rec],
    );
    rec.kill();
    let status = plant.wait_watching(Duration::from_secs(300), &[&ctl]);
    assert!(status.success(), "plant failed: {}", plant.stderr());
    let p = plant.last_json();
    stop(&mut ctl);
    let c = ctl.last_json();
    eprintln!("plant: {p}\ncontroller: {c}");
    assert_eq!(p["samples"], 12_000);
    // Generous against the ~0.2 s a fresh writer takes to be matched, and half the 5 s before.
    let longest_us = p["round_trip"]["max_us"].as_u64().unwrap();
    assert!(
        longest_us <= 2_500_000,
        "longest round trip {longest_us} µs: the run stalled on the dead reader: {p}"
    );
    let renewals = p["writer_renewals"].as_u64().unwrap() + c["writer_renewals"].as_u64().unwrap();
    assert!(renewals >= 1, "no writer was renewed: {p} {c}");
}

#[test]
fn a_lockstep_plant_waiting_for_an_answer_stops_at_once_when_interrupted() {
    // The stop flag used to be looked at only when lockstep_timeout_s ran out (up to 3600 s).
    if !dds_allowed("a_lockstep_plant_waiting_for_an_answer_stops_at_once_when_interrupted") {
        return;
    }
    let dir = scratch("lockstep-stop-while-waiting");
    let domain = 67;
    let mut ctl = sim_time_controller(domain, &dir);
    let mut plant = started_lockstep_plant(domain, &dir, &["lockstep_timeout_s:=3600.0"], &[&ctl]);
    // Freeze the controller: the plant now waits for an answer that does not come.
    let signal = |sig: &str| {
        std::process::Command::new("kill")
            .args([sig, &ctl.pid.to_string()])
            .status()
            .unwrap()
    };
    assert!(signal("-STOP").success());
    std::thread::sleep(Duration::from_millis(500));
    let s = plant.interrupt(Duration::from_secs(20));
    assert!(signal("-CONT").success());
    assert!(s.success(), "exit {s:?}: {}", plant.stderr());
    stop(&mut ctl);
}

#[test]
fn samples_of_a_plant_with_a_smaller_sigma_are_counted_and_warned() {
    // A plant at σ = 0.5 ms against a controller at 1 ms: two samples round to one k. The
    // second used to get the cached command silently, counted as a resend.
    if !dds_allowed("samples_of_a_plant_with_a_smaller_sigma_are_counted_and_warned") {
        return;
    }
    let dir = scratch("lockstep-small-sigma");
    let domain = 68;
    let mut ctl = sim_time_controller(domain, &dir);
    let mut plant = started_lockstep_plant(
        domain,
        &dir,
        &["sigma_s:=0.0005", "duration_s:=0.5"],
        &[&ctl],
    );
    let status = plant.wait_watching(Duration::from_secs(120), &[&ctl]);
    assert!(status.success(), "plant failed: {}", plant.stderr());
    stop(&mut ctl);
    let c = ctl.last_json();
    eprintln!("controller: {c}");
    let merged = c["merged"].as_u64().unwrap();
    assert!(merged >= 400, "{merged} merged samples of 1000: {c}");
    assert_eq!(c["resent"], 0, "{c}");
    assert!(
        ctl.stderr().contains("plant's σ is smaller"),
        "{}",
        ctl.stderr()
    );
}

/// The answer the fake lockstep controller gives sample `k`: both motors at the limit (the same
/// bytes every sample) on [40, 130], a sample-dependent value elsewhere, so a command applied to
/// the wrong sample shows in the plant's command log.
fn fake_answer(k: i64) -> [f64; 2] {
    if (40..=130).contains(&k) {
        [40.0, -40.0]
    } else {
        [k as f64 * 0.01, -(k as f64) * 0.01]
    }
}

/// After a resend of a state the controller never got, the plant used to wait
/// for a repeat of the answer that never came and drop the next byte-identical command — on a
/// saturated stretch every later sample then cost a timeout (this test with the old rule:
/// 81 resends, 80 dropped "repeats", 24.7 s for 200 samples; now 2, 1 and 0.9 s). An in-process fake controller in lockstep
/// ignores the first copy of sample 50 (→ one answer to 50, the next answer identical) and holds
/// its answer to sample 120 past the timeout (→ two identical answers to 120, one a real
/// repeat). The plant tells them apart by the references' stamps: two resends, one dropped
/// repeat, every sample got its own answer.
#[test]
fn a_resend_the_controller_never_saw_does_not_drop_the_next_identical_answer() {
    use msgs::{Float64MultiArray, JointState};
    use rodr_ros::{context_with, ros_args, DdsConfig, DiscoveryRange, NodeSpec, RosNode};
    if !dds_allowed("a_resend_the_controller_never_saw_does_not_drop_the_next_identical_answer") {
        return;
    }
    let dir = scratch("lockstep-phantom-duplicate");
    let domain: u16 = 68;
    let ctx = context_with(&DdsConfig {
        domain_id: domain,
        range: DiscoveryRange::Localhost,
        warnings: vec![],
    })
    .unwrap();
    let args = ros_args::parse(&[], "fake_lockstep_controller").unwrap();
    let mut node = RosNode::new(&ctx, NodeSpec::new("fake_lockstep_controller"), &args).unwrap();
    let states = node
        .subscription::<JointState>("/joint_states", &rodr_ros::qos::joint_states_qos())
        .unwrap();
    let voltages = node
        .publisher::<Float64MultiArray>("/motor_voltages", &rodr_ros::qos::motor_voltages_qos())
        .unwrap();
    let references = node
        .publisher::<JointState>(
            "/rodr_controller/reference",
            &rodr_ros::qos::reference_qos(),
        )
        .unwrap();
    let log = dir.join("commands.csv");
    let log_param = format!("command_log_path:={}", log.display());
    let mut plant = Proc::spawn(
        "plant",
        &bin("arm_plant_sim"),
        &[
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            "duration_s:=0.2",
            "-p",
            "lockstep_timeout_s:=0.3",
            "-p",
            &log_param,
        ],
        u32::from(domain),
        &dir,
    );
    let sigma_ns = 1_000_000i64;
    let mut seen_50 = false;
    let mut held_120 = false;
    let give_up = std::time::Instant::now() + Duration::from_secs(180);
    while !plant.exited() {
        assert!(
            std::time::Instant::now() < give_up,
            "the plant did not finish: {}",
            plant.stderr()
        );
        let Ok(Some((state, _))) = states.take() else {
            std::thread::sleep(Duration::from_micros(200));
            continue;
        };
        let k = state.header.stamp.as_nanos() / sigma_ns;
        if k == 50 && !seen_50 {
            seen_50 = true; // "lost": never answered
            continue;
        }
        if k == 120 && !held_120 {
            held_120 = true;
            std::thread::sleep(Duration::from_millis(500)); // past the plant's timeout
        }
        let v = fake_answer(k);
        voltages
            .publish(Float64MultiArray::motor_voltages(&v))
            .unwrap();
        let mut reference = state.clone();
        reference.position = v.to_vec();
        references.publish(reference).unwrap();
    }
    let status = plant.wait(Duration::from_secs(10));
    assert!(status.success(), "plant: {}", plant.stderr());
    let p = plant.last_json();
    eprintln!("plant: {p}");
    assert_eq!(p["samples"], 200, "{p}");
    assert_eq!(p["resends"], 2, "{p}");
    assert_eq!(p["dropped_duplicates"], 1, "{p}");
    let applied = parse_command_log(&std::fs::read_to_string(&log).unwrap());
    assert_eq!(applied.len(), 200);
    for (k, v0, v1) in applied {
        let want = fake_answer(k as i64);
        assert_eq!([v0, v1], want, "sample {k} got another sample's answer");
    }
    node.shutdown();
}

#[test]
fn every_law_in_lockstep_matches_its_offline_run_bit_for_bit() {
    // The law is chosen by the parameter `controller`; the node, like the offline runner, knows
    // it only through the ControlLaw interface.
    if !dds_allowed("every_law_in_lockstep_matches_its_offline_run_bit_for_bit") {
        return;
    }
    for (kind, domain) in [(ControllerKind::Rtomndr, 69u32), (ControllerKind::Pd, 70)] {
        let mut scenario = offline::scenario("paper-sim1").unwrap().with_duration(3.0);
        scenario.controller.controller = kind;
        let param = format!("controller:={}", kind.name());
        let (stats, ctl_stats) = run_contract_against_offline(
            &format!("lockstep-{}", kind.name()),
            domain,
            &scenario,
            &[],
            &[&param],
        );
        assert_eq!(stats["samples"], 3_000, "{kind:?}");
        assert_eq!(ctl_stats["answered"].as_u64().unwrap(), 3_000, "{kind:?}");
    }
}
