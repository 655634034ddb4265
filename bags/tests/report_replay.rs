//! `report` and `replay` on lockstep bags written without DDS (see `lockstep/mod.rs`): the report
//! is the offline runner's summary, the replay reproduces every command bit for bit, finds where
//! a recorded parameter change took effect, and reports the first tampered or unexplained answer.
#![allow(clippy::unwrap_used)]

use test_support::bag_tools as support;
use test_support::lockstep_bag as lockstep;

use support::run_rodr_bag as rodr_bag;

use std::process::Command;

use bags::replay::{replay, ReplayOptions};
use bags::report::{report, Pairing, ReportOptions};
use bags::Bag;
use closed_loop::offline;
use lockstep::{Change, Synth};

fn quiet(_: u64, _: u64) {}

fn sim1(duration: f64) -> offline::Scenario {
    offline::scenario("paper-sim1")
        .unwrap()
        .with_duration(duration)
}

/// `report` of `bag` is the offline run of `sc` but for the wall time; returns the report's.
fn assert_reports_like_offline(
    bag: &Bag,
    sc: &offline::Scenario,
) -> closed_loop::run_summary::RunSummary {
    let mut want = offline::run(sc, |_| {}).unwrap();
    let mut got = report(bag, &ReportOptions::default(), &mut quiet)
        .unwrap()
        .summary;
    want.wall_time_s = 0.0;
    got.wall_time_s = 0.0;
    assert_eq!(got, want, "{}", sc.controller.controller.name());
    got
}

#[test]
fn report_of_a_lockstep_bag_is_the_offline_summary() {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("run.mcap");
    let sc = sim1(3.0);
    lockstep::write(&path, &sc, &Synth::default());
    let bag = Bag::open(&path).unwrap();
    let r = report(&bag, &ReportOptions::default(), &mut quiet).unwrap();
    assert_eq!(r.pairing, Pairing::Lockstep);
    // 3 s of a 20 s path: the one warning says the last period includes the start.
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert!(
        r.warnings[0].contains("shorter than two trajectory periods (20 s each)")
            && r.warnings[0].contains("includes the start"),
        "{:?}",
        r.warnings
    );
    let mut want = offline::run(&sc, |_| {}).unwrap();
    let mut got = r.summary;
    assert!(got.wall_time_s > 0.0);
    want.wall_time_s = 0.0;
    got.wall_time_s = 0.0;
    assert_eq!(got, want);
    assert_eq!(got.samples, 3000);
    assert_eq!(got.scenario, "paper-sim1");
}

#[test]
fn a_resent_state_counts_once_and_replays_exactly() {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("run.mcap");
    let sc = sim1(1.5);
    let synth = Synth {
        resend: vec![0, 700, 701, 1499],
        ..Synth::default()
    };
    lockstep::write(&path, &sc, &synth);
    let bag = Bag::open(&path).unwrap();
    assert_reports_like_offline(&bag, &sc);
    let out = replay(&bag, &ReplayOptions::default(), &mut quiet).unwrap();
    assert!(out.exact(), "{out}");
    assert_eq!((out.samples, out.answers, out.resent), (1500, 1504, 4));
    assert_eq!(
        out.to_string()
            .lines()
            .next()
            .unwrap()
            .split(" (")
            .next()
            .unwrap(),
        "exact match over 1500 samples"
    );
}

#[test]
fn replay_places_recorded_parameter_changes() {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("run.mcap");
    let sc = sim1(2.0);
    let synth = Synth {
        changes: vec![
            // Logged 30 samples before the node applied it (its 20 ms poll came later)...
            Change {
                before_sample: 600,
                event_lead_samples: 30,
                amplitude: [0.5, 0.7],
                record_event: true,
            },
            // ... and one the node applied 3 samples before the recorder logged the event.
            Change {
                before_sample: 1400,
                event_lead_samples: -3,
                amplitude: [0.9, 0.2],
                record_event: true,
            },
        ],
        resend: vec![1000],
    };
    lockstep::write(&path, &sc, &synth);
    let bag = Bag::open(&path).unwrap();
    let out = replay(&bag, &ReplayOptions::default(), &mut quiet).unwrap();
    assert!(out.exact(), "{out}");
    assert_eq!(out.samples, 2000);
    let applied: Vec<i64> = out.changes.iter().map(|c| c.before_sample).collect();
    assert_eq!(applied, vec![600, 1400]);
    assert_eq!(out.changes[0].names, vec!["trajectory.amplitude_rad"]);
    assert_eq!(out.unused_events, 0);

    // Without the second event in the bag, nothing explains the answers from sample 1400 on.
    let path2 = d.path().join("no-event.mcap");
    let mut synth2 = synth.clone();
    synth2.changes[1].record_event = false;
    lockstep::write(&path2, &sc, &synth2);
    let out = replay(
        &Bag::open(&path2).unwrap(),
        &ReplayOptions::default(),
        &mut quiet,
    )
    .unwrap();
    let dv = out.divergence.clone().expect("a divergence");
    assert_eq!(dv.sample, 1400, "{out}");
    assert!(dv.what.contains("reference"), "{out}");
}

#[test]
fn a_tampered_voltage_is_reported_at_its_sample() {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("run.mcap");
    let sc = sim1(1.0);
    let answers = lockstep::write(&path, &sc, &Synth::default());
    let bad = d.path().join("tampered.mcap");
    lockstep::copy_bag(&path, &bad, |topic, i, data| {
        if topic == "/motor_voltages" && i == 777 {
            lockstep::nudge_voltage(&data, 1)
        } else {
            data
        }
    });
    let out = replay(
        &Bag::open(&bad).unwrap(),
        &ReplayOptions::default(),
        &mut quiet,
    )
    .unwrap();
    let dv = out.divergence.clone().expect("a divergence");
    assert_eq!((dv.sample, dv.answer), (777, 777));
    assert_eq!(dv.replayed_v, answers[777].to_vec());
    assert_eq!(dv.recorded_v[0].to_bits(), answers[777][0].to_bits());
    assert_eq!(dv.recorded_v[1].to_bits(), answers[777][1].to_bits() + 1);
    assert_eq!(out.samples, 777);

    // The command line: exit 1 and the sample on stdout; exit 0 for the original.
    let exe = test_support::bin("rodr-bag");
    let o = Command::new(&exe)
        .args(["--quiet", "replay"])
        .arg(&bad)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(
        text.starts_with("divergence at sample 777 (answer 777"),
        "{text}"
    );
    let o = Command::new(&exe)
        .args(["--quiet", "replay"])
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    assert!(text.starts_with("exact match over 1000 samples"), "{text}");
}

#[test]
fn report_and_replay_refuse_what_they_cannot_use() {
    let d = tempfile::tempdir().unwrap();
    // A bag without recorded parameters: report uses defaults and says so; replay refuses.
    let path = d.path().join("plain.mcap");
    let mut w = bags::BagWriter::create(&path).unwrap();
    let c = w
        .add_channel_for::<msgs::JointState>("/joint_states", "[]")
        .unwrap();
    w.write(c, 1, 1, &msgs::JointState::default()).unwrap();
    w.finish().unwrap();
    let bag = Bag::open(&path).unwrap();
    let r = report(&bag, &ReportOptions::default(), &mut quiet).unwrap();
    assert_eq!(r.summary.scenario, "recorded");
    assert!(
        r.warnings.iter().any(|w| w.contains("default parameters")),
        "{:?}",
        r.warnings
    );
    let e = replay(&bag, &ReplayOptions::default(), &mut quiet).unwrap_err();
    assert!(e.to_string().contains("rodr_controller.parameters"), "{e}");
    // Answers that do not pair with their states (a lost reference) are an error, not a guess.
    let good = d.path().join("run.mcap");
    lockstep::write(&good, &sim1(0.5), &Synth::default());
    let lost = d.path().join("lost.mcap");
    lockstep::copy_bag(&good, &lost, |topic, i, data| {
        if topic == "/rodr_controller/reference" && i == 100 {
            // Stamp it like the next sample: as if #100 were lost and #101 arrived instead.
            let mut r: msgs::JointState = msgs::from_cdr(&data).unwrap();
            r.header.stamp = msgs::Time::from_nanos(101_000_000);
            msgs::to_cdr(&r).unwrap()
        } else {
            data
        }
    });
    let e = report(
        &Bag::open(&lost).unwrap(),
        &ReportOptions::default(),
        &mut quiet,
    )
    .unwrap_err();
    assert!(e.to_string().contains("cannot be paired"), "{e}");
}

#[test]
fn a_real_time_bag_is_measured_against_the_ground_truth() {
    // Real time: every plant state against q_d at its stamp, interpolated from the references
    // (bags/src/ground_truth.rs), with the command in force over the period after it.
    use msgs::{Float64MultiArray, Header, JointState, Time};
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("rt.mcap");
    let (mut w, js, v, r) = test_support::synthetic_bag::real_time_writer(&path);
    let t0: i64 = 1_750_000_000_000_000_000; // wall-clock stamps
    let msg = |stamp: i64, q: f64| JointState {
        header: Header::new(Time::from_nanos(stamp), ""),
        name: vec!["joint1".into(), "joint2".into()],
        position: vec![q, 1.0],
        velocity: vec![0.0, 0.0],
        effort: vec![],
    };
    // 100 states 1 ms apart; the controller answers all but #0 (before its first answer: left
    // out) and #50 (measured all the same, q_d between #49's and #51's references), and sends
    // a second command after #70 (in force for the rest of that period: the ground truth sees it).
    for k in 0..100i64 {
        let stamp = t0 + k * 1_000_000;
        let log = stamp as u64 + 50_000;
        w.write(js, log, stamp as u64, &msg(stamp, 0.001 * k as f64))
            .unwrap();
        if k == 0 || k == 50 {
            continue;
        }
        w.write(r, log + 300_000, log, &msg(stamp, 0.0)).unwrap();
        let cmd = Float64MultiArray::motor_voltages(&[k as f64, -1.0]);
        w.write(v, log + 310_000, log, &cmd).unwrap();
        if k == 70 {
            let again = Float64MultiArray::motor_voltages(&[1000.0, -1.0]);
            w.write(v, log + 500_000, log, &again).unwrap();
        }
    }
    w.finish().unwrap();
    let rep = report(
        &Bag::open(&path).unwrap(),
        &ReportOptions::default(),
        &mut quiet,
    )
    .unwrap();
    assert_eq!(rep.pairing, Pairing::RealTime);
    assert_eq!(rep.summary.samples, 99, "{:?}", rep.warnings);
    assert_eq!(rep.summary.max_abs_voltage_v, [1000.0, 1.0]);
    // q = [0.001 k, 1] against q_d = [0, 1]: the end-point error of the last state, k = 99.
    let p =
        |q1: f64| arm_plant_sim::kinematics::forward([1.0, 1.0], &nalgebra::Vector2::new(q1, 1.0));
    let e99 = (p(0.099) - p(0.0)).norm();
    assert!(
        (rep.summary.final_error_norm_m - e99).abs() < 1e-12,
        "{}",
        rep.summary.final_error_norm_m
    );
    assert!(
        rep.warnings.iter().any(|w| w.contains("1 joint states")),
        "{:?}",
        rep.warnings
    );
    assert!(replay(
        &Bag::open(&path).unwrap(),
        &ReplayOptions::default(),
        &mut quiet
    )
    .unwrap_err()
    .to_string()
    .contains("lockstep"));
}

#[test]
fn a_lost_command_is_reported_as_lost_data() {
    let d = tempfile::tempdir().unwrap();
    let good = d.path().join("run.mcap");
    lockstep::write(&good, &sim1(0.5), &Synth::default());
    let ok = report(
        &Bag::open(&good).unwrap(),
        &ReportOptions::default(),
        &mut quiet,
    )
    .unwrap();
    assert!(ok.data_loss.is_empty(), "{:?}", ok.data_loss);
    // One /motor_voltages sample lost: every later command would pair with the wrong state.
    let lost = d.path().join("lost-command.mcap");
    lockstep::copy_bag_keeping(&good, &lost, |topic, i, data| {
        (topic != "/motor_voltages" || i != 200).then_some(data)
    });
    let r = report(
        &Bag::open(&lost).unwrap(),
        &ReportOptions::default(),
        &mut quiet,
    )
    .unwrap();
    assert!(
        r.data_loss
            .iter()
            .any(|l| l.contains("499 commands but 500 references")),
        "{:?}",
        r.data_loss
    );
    let (code, out, err) = rodr_bag(&["--quiet", "report", lost.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}{err}");
    assert!(err.contains("data lost"), "{err}");
    assert!(
        out.contains("end-point error"),
        "the summary is still printed: {out}"
    );
    let (code, _, err) = rodr_bag(&["--quiet", "report", good.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn the_recorders_counted_losses_are_reported() {
    let d = tempfile::tempdir().unwrap();
    let good = d.path().join("run.mcap");
    lockstep::write(&good, &sim1(0.5), &Synth::default());
    // The recorder's end record, as `rodr-bag record` writes it, with a gap on /clock.
    let path = d.path().join("with-end.mcap");
    let end = bags::writer::metadata_map([
        ("lost./clock", "3"),
        ("lost./joint_states", "0"),
        ("errors", "0"),
    ]);
    lockstep::copy_bag_adding(&good, &path, bags::params::RECORDING_END, end);
    let r = report(
        &Bag::open(&path).unwrap(),
        &ReportOptions::default(),
        &mut quiet,
    )
    .unwrap();
    assert_eq!(
        r.data_loss,
        ["the recorder missed 3 samples of /clock (sequence gaps)"]
    );
}

#[test]
fn usage_errors_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let good = d.path().join("run.mcap");
    lockstep::write(&good, &sim1(0.1), &Synth::default());
    let (code, _, err) = rodr_bag(&["play", good.to_str().unwrap(), "--rate", "0"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--rate 0"), "{err}");
    let out = d.path().join("x.mcap");
    let (code, _, err) = rodr_bag(&[
        "record",
        "-o",
        out.to_str().unwrap(),
        "--max-duration",
        "-1",
    ]);
    assert_eq!(code, Some(2), "{err}");
    let (code, _, _) = rodr_bag(&["report"]);
    assert_eq!(code, Some(2), "clap's own usage errors");
}

#[test]
fn every_law_reports_like_offline_and_replays_exactly() {
    use rodr_controller::ControllerKind;
    let d = tempfile::tempdir().unwrap();
    let mut answers = Vec::new();
    for kind in ControllerKind::ALL {
        let path = d.path().join(format!("{}.mcap", kind.name()));
        let mut sc = sim1(2.0);
        sc.controller.controller = kind;
        answers.push(lockstep::write(&path, &sc, &Synth::default()));
        let bag = Bag::open(&path).unwrap();
        let got = assert_reports_like_offline(&bag, &sc);
        assert_eq!(got.controller, kind.name());
        let out = replay(&bag, &ReplayOptions::default(), &mut quiet).unwrap();
        assert!(out.exact(), "{kind:?}: {out}");
        assert_eq!(out.samples, 2000, "{kind:?}");
    }
    // The three bags are three different runs: an exact replay of each says something.
    for i in 0..answers.len() {
        for j in i + 1..answers.len() {
            assert_ne!(answers[i], answers[j], "laws {i} and {j} answered alike");
        }
    }
}

#[test]
fn states_long_after_the_last_reference_are_lost_data_and_a_normal_stop_is_not() {
    let d = tempfile::tempdir().unwrap();
    // A launch that stops the controller first: the plant runs on 0.5 s.
    let stop = d.path().join("stop.mcap");
    test_support::synthetic_bag::real_time_bag(&stop, 3000, |k| k < 2500, false);
    let rep = report(
        &Bag::open(&stop).unwrap(),
        &ReportOptions::default(),
        &mut quiet,
    )
    .unwrap();
    assert!(rep.data_loss.is_empty(), "{:?}", rep.data_loss);
    assert!(
        rep.warnings
            .iter()
            .any(|w| w.contains("500 joint states from t = 2.499 s to 2.999 s")),
        "{:?}",
        rep.warnings
    );
    // A controller that died at 1 s of a 6 s run: the rest is lost data, named.
    let died = d.path().join("died.mcap");
    test_support::synthetic_bag::real_time_bag(&died, 6000, |k| k < 1000, false);
    let rep = report(
        &Bag::open(&died).unwrap(),
        &ReportOptions::default(),
        &mut quiet,
    )
    .unwrap();
    assert_eq!(rep.data_loss.len(), 1, "{:?}", rep.data_loss);
    let loss = &rep.data_loss[0];
    assert!(
        loss.contains("5000 joint states from t = 0.999 s to 5.999 s (5.000 s)")
            && loss.contains("stopped answering"),
        "{loss}"
    );
    let (code, _, err) = rodr_bag(&["report", died.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("data lost") && err.contains("stopped answering"),
        "{err}"
    );
    // The allowance is the user's: with 6 s the same bag is a warning.
    let (code, _, err) = rodr_bag(&["report", died.to_str().unwrap(), "--unanswered-tail", "6"]);
    assert_eq!(code, Some(0), "{err}");
    let (code, _, err) = rodr_bag(&["report", died.to_str().unwrap(), "--unanswered-tail", "-1"]);
    assert_eq!(code, Some(2), "{err}");
}
