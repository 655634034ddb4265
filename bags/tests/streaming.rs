//! The streaming `report` and `replay` against the former in-memory ones (`bags::in_memory`,
//! which read the whole run first): on the same bags they must give identical reports (every
//! figure bit for bit, the pairing, the warnings, the lost data) and identical replay outcomes,
//! or the same error. The bags: lockstep runs with resends, parameter changes, a tampered and a
//! lost command, a lost reference, a bag cut in the middle (recovered), real-time bags (ground
//! truth, with ties, duplicates, unusable messages and a controller that stops before the
//! plant), and the committed recording of a real run.
#![allow(clippy::unwrap_used)]

use test_support::lockstep_bag as lockstep;

use std::path::{Path, PathBuf};

use bags::{replay, report, Bag};
use closed_loop::offline;
use lockstep::{Change, Synth};
use msgs::Float64MultiArray;
use test_support::in_memory;

fn quiet(_: u64, _: u64) {}

fn sim1(duration: f64) -> offline::Scenario {
    offline::scenario("paper-sim1")
        .unwrap()
        .with_duration(duration)
}

/// Everything a report says, as text that shows every bit (`{:?}` of floats round-trips).
fn report_text(r: bags::Result<report::Report>) -> String {
    match r {
        Ok(r) => format!(
            "{:?}\n{:?}\nwarnings {:?}\nlost {:?}",
            r.summary, r.pairing, r.warnings, r.data_loss
        ),
        Err(e) => format!("error: {e}"),
    }
}

fn replay_text(r: bags::Result<replay::ReplayOutcome>) -> String {
    match r {
        Ok(o) => format!("{o:?}"),
        Err(e) => format!("error: {e}"),
    }
}

/// Streaming and in-memory agree on `bag`; returns the streaming report and replay texts.
fn agree(path: &Path, recover: bool) -> (String, String) {
    let bag = if recover {
        Bag::open_recover(path).unwrap()
    } else {
        Bag::open(path).unwrap()
    };
    let ropts = report::ReportOptions::default();
    let streamed = report_text(report::report(&bag, &ropts, &mut quiet));
    let in_mem = report_text(in_memory::report(&bag, &ropts, &mut quiet));
    assert_eq!(streamed, in_mem, "report of {}", path.display());
    let popts = replay::ReplayOptions::default();
    let streamed_r = replay_text(replay::replay(&bag, &popts, &mut quiet));
    let in_mem_r = replay_text(in_memory::replay(&bag, &popts, &mut quiet));
    assert_eq!(streamed_r, in_mem_r, "replay of {}", path.display());
    (streamed, streamed_r)
}

fn lockstep_bag(dir: &Path, name: &str, duration: f64, synth: &Synth) -> PathBuf {
    let p = dir.join(name);
    lockstep::write(&p, &sim1(duration), synth);
    p
}

#[test]
fn lockstep_bags_report_and_replay_as_in_memory() {
    let d = tempfile::tempdir().unwrap();
    let plain = lockstep_bag(d.path(), "plain.mcap", 25.0, &Synth::default());
    let (rep, rp) = agree(&plain, false);
    assert!(rep.contains("samples: 25000"), "{rep}");
    assert!(rp.contains("divergence: None"), "{rp}");
    let resend = Synth {
        resend: vec![0, 700, 701, 1499],
        ..Synth::default()
    };
    agree(&lockstep_bag(d.path(), "resend.mcap", 1.5, &resend), false);
    let changes = Synth {
        changes: vec![
            Change {
                before_sample: 600,
                event_lead_samples: 30,
                amplitude: [0.5, 0.7],
                record_event: true,
            },
            Change {
                before_sample: 1400,
                event_lead_samples: -3,
                amplitude: [0.9, 0.2],
                record_event: true,
            },
        ],
        resend: vec![1000],
    };
    let (_, rp) = agree(
        &lockstep_bag(d.path(), "changes.mcap", 2.0, &changes),
        false,
    );
    assert!(rp.contains("before_sample: 1400"), "{rp}");
    let mut unexplained = changes.clone();
    unexplained.changes[1].record_event = false;
    let (_, rp) = agree(
        &lockstep_bag(d.path(), "no-ev.mcap", 2.0, &unexplained),
        false,
    );
    assert!(rp.contains("sample: 1400"), "{rp}");
}

#[test]
fn damaged_lockstep_bags_report_and_replay_as_in_memory() {
    let d = tempfile::tempdir().unwrap();
    let good = lockstep_bag(d.path(), "good.mcap", 3.0, &Synth::default());
    let tampered = d.path().join("tampered.mcap");
    lockstep::copy_bag(&good, &tampered, |topic, i, data| {
        if topic == "/motor_voltages" && i == 777 {
            lockstep::nudge_voltage(&data, 1)
        } else {
            data
        }
    });
    let (_, rp) = agree(&tampered, false);
    assert!(rp.contains("sample: 777"), "{rp}");
    let lost_command = d.path().join("lost-command.mcap");
    lockstep::copy_bag_keeping(&good, &lost_command, |topic, i, data| {
        (topic != "/motor_voltages" || i != 200).then_some(data)
    });
    let (rep, _) = agree(&lost_command, false);
    assert!(rep.contains("2999 commands but 3000 references"), "{rep}");
    let lost_reference = d.path().join("lost-reference.mcap");
    lockstep::copy_bag_keeping(&good, &lost_reference, |topic, i, data| {
        (topic != "/rodr_controller/reference" || i != 100).then_some(data)
    });
    let (rep, _) = agree(&lost_reference, false);
    assert!(rep.contains("cannot be paired"), "{rep}");
    // Cut in the middle, as a killed recorder leaves it: the complete chunks are read.
    let bytes = std::fs::read(&good).unwrap();
    let cut = d.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 5]).unwrap();
    let (rep, rp) = agree(&cut, true);
    assert!(!rep.contains("samples: 3000"), "{rep}");
    assert!(rp.contains("divergence: None"), "{rp}");
}

#[test]
fn the_committed_recording_reports_and_replays_as_in_memory() {
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample/paper-sim1-5s.mcap");
    let (rep, rp) = agree(&sample, false);
    assert!(rep.contains("samples: 5000"), "{rep}");
    assert!(rp.contains("divergence: None"), "{rp}");
}

#[test]
fn real_time_bags_report_as_in_memory() {
    let d = tempfile::tempdir().unwrap();
    // 30 s: the 20 s last period is a window inside the run.
    let plain = d.path().join("rt.mcap");
    test_support::synthetic_bag::real_time_bag(&plain, 30_000, |k| k > 0, false);
    let (rep, _) = agree(&plain, false);
    assert!(
        rep.contains("RealTime") && rep.contains("samples: 29999"),
        "{rep}"
    );
    // Unusable states and commands, duplicated references, ties in log time, unanswered states,
    // and a controller that stops 4 s before the plant.
    let quirky = d.path().join("rt-quirks.mcap");
    test_support::synthetic_bag::real_time_bag(
        &quirky,
        30_000,
        |k| k > 2 && k % 101 != 50 && k < 26_000,
        true,
    );
    let (rep, rp) = agree(&quirky, false);
    assert!(rep.contains("joint states outside"), "{rep}");
    assert!(rp.contains("lockstep"), "replay refuses real time: {rp}");
}

#[test]
fn a_difference_is_caught() {
    // The texts compared show what differs: a bag with one command at the limit gives another
    // report, and one with a command off by one bit another replay.
    let d = tempfile::tempdir().unwrap();
    let good = lockstep_bag(d.path(), "good.mcap", 2.0, &Synth::default());
    let (report_good, replay_good) = agree(&good, false);
    let altered = |name: &str, change: fn(Vec<u8>) -> Vec<u8>| {
        let p = d.path().join(name);
        lockstep::copy_bag(&good, &p, |topic, i, data| {
            if topic == "/motor_voltages" && i == 1500 {
                change(data)
            } else {
                data
            }
        });
        agree(&p, false)
    };
    let (report_sat, _) = altered("saturated.mcap", |data| {
        let mut v: Float64MultiArray = msgs::from_cdr(&data).unwrap();
        v.data[0] = 40.0;
        msgs::to_cdr(&v).unwrap()
    });
    assert_ne!(report_good, report_sat);
    assert!(report_sat.contains("saturated_samples: 1,"), "{report_sat}");
    let (_, replay_bit) = altered("bit.mcap", |data| lockstep::nudge_voltage(&data, 0));
    assert_ne!(replay_good, replay_bit);
    assert!(replay_bit.contains("sample: 1500"), "{replay_bit}");
}

/// The streamed, thinned figure data against `load_run` (the former in-memory plot data):
/// the same number of paired samples, the same extremes (the figures' axes), the same start.
fn figures_agree(path: &Path) {
    use bags::figures::RunFigures;
    use bags::run::{end_point, RunTopics};
    use test_support::run_data::load_run;
    let bag = Bag::open_recover(path).unwrap();
    let f = RunFigures::read(&bag, &RunTopics::default(), None).unwrap();
    let run = load_run(&bag, &RunTopics::default(), None).unwrap();
    assert_eq!(f.error.len(), run.tracking.len() as u64);
    let norms = run.tracking.iter().map(|s| s.error_norm);
    let max = norms.clone().fold(f64::MIN, f64::max);
    let min_pos = norms.filter(|e| *e > 0.0).fold(f64::MAX, f64::min);
    assert_eq!(f.error.y_range().map(|r| r.1), Some(max));
    assert_eq!(f.error_min_positive, Some(min_pos));
    let ts = run.tracking.iter().map(|s| s.t);
    let t_range = (
        ts.clone().fold(f64::MAX, f64::min),
        ts.fold(f64::MIN, f64::max),
    );
    assert_eq!(f.error.t_range(), Some(t_range));
    assert!(f.error.points().len() <= 4 * bags::figures::COLUMNS);
    for (k, d) in f.voltages.iter().enumerate() {
        let vs = run.voltages.iter().filter_map(|v| v.v.get(k).copied());
        let range = (
            vs.clone().fold(f64::MAX, f64::min),
            vs.fold(f64::MIN, f64::max),
        );
        assert_eq!(d.y_range(), Some(range), "motor {k}");
    }
    let p0 = end_point(run.states[0].q, run.link_lengths);
    assert_eq!(f.start, Some((p0[0], p0[1])));
    let xs = run
        .states
        .iter()
        .map(|s| end_point(s.q, run.link_lengths)[0]);
    let x_range = (
        xs.clone().fold(f64::MAX, f64::min),
        xs.fold(f64::MIN, f64::max),
    );
    let bbox = f.actual.bbox().unwrap();
    assert_eq!((bbox.0, bbox.1), x_range);
}

#[test]
fn plot_data_streamed_match_the_in_memory_run() {
    let d = tempfile::tempdir().unwrap();
    figures_agree(&lockstep_bag(
        d.path(),
        "plain.mcap",
        25.0,
        &Synth::default(),
    ));
    let quirky = d.path().join("rt-quirks.mcap");
    test_support::synthetic_bag::real_time_bag(
        &quirky,
        30_000,
        |k| k > 2 && k % 101 != 50 && k < 26_000,
        true,
    );
    figures_agree(&quirky);
    figures_agree(&Path::new(env!("CARGO_MANIFEST_DIR")).join("sample/paper-sim1-5s.mcap"));
}

#[test]
fn a_feed_holds_the_skew_between_topics_not_the_run() {
    use bags::feed::Feed;
    use bags::run::RunTopics;
    use bags::stream::RunStream;
    let d = tempfile::tempdir().unwrap();
    let path = lockstep_bag(d.path(), "long.mcap", 25.0, &Synth::default());
    let bag = Bag::open(&path).unwrap();
    let mut progress = quiet;
    let stream = RunStream::open(&bag, &RunTopics::default(), &mut progress).unwrap();
    let mut feed = Feed::new(stream);
    let mut n = 0;
    while let Some(s) = feed.next_state().unwrap() {
        let r = feed.reference(n).unwrap().unwrap();
        assert_eq!(r.msg.header.stamp, s.msg.header.stamp);
        assert!(feed.voltage(n).unwrap().is_some());
        n += 1;
        feed.forget_answers_before(n);
    }
    assert_eq!(n, 25_000);
    assert!(feed.peak_held() <= 8, "{}", feed.peak_held());
    assert_eq!(feed.unexplained_commands(n).unwrap(), 0);
}

#[test]
fn the_ground_truth_holds_a_window_of_references_not_the_run() {
    use bags::ground_truth::RealtimePairer;
    use bags::run::RunTopics;
    use bags::stream::RunStream;
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("rt.mcap");
    test_support::synthetic_bag::real_time_bag(&path, 30_000, |k| k > 2 && k < 26_000, true);
    let bag = Bag::open(&path).unwrap();
    let mut progress = quiet;
    let stream = RunStream::open(&bag, &RunTopics::default(), &mut progress).unwrap();
    let names = vec!["joint1".to_string(), "joint2".to_string()];
    let mut pairer = RealtimePairer::new(&names, stream.counts().references);
    let mut rows = 0u64;
    for m in stream {
        pairer.push(&m.unwrap(), &mut |_| rows += 1);
    }
    pairer.finish(&mut |_| rows += 1);
    assert_eq!(rows + pairer.left_out(), 30_000);
    // 1 s of references (1,000) kept behind the newest state, a few states waiting.
    assert!(pairer.peak_held() < 1_200, "{}", pairer.peak_held());
}

#[test]
fn messages_from_a_time_are_the_tail_of_all_messages() {
    let dir = tempfile::tempdir().unwrap();
    let path = lockstep_bag(dir.path(), "seek", 3.0, &Synth::default());
    let bag = Bag::open(&path).unwrap();
    let all: Vec<_> = bag.messages().map(|m| m.unwrap()).collect();
    assert!(all.len() > 1_000, "{} messages", all.len());
    let (start, end) = (bag.start_time_ns().unwrap(), bag.end_time_ns().unwrap());
    for from in [0, start, start + (end - start) / 3, end, end + 1] {
        let tail: Vec<_> = bag.messages_from(from).map(|m| m.unwrap()).collect();
        let want: Vec<_> = all.iter().filter(|m| m.log_time_ns >= from).collect();
        assert_eq!(tail.len(), want.len(), "from {from}");
        for (a, b) in tail.iter().zip(want) {
            assert_eq!(
                (a.log_time_ns, &a.topic, &a.data),
                (b.log_time_ns, &b.topic, &b.data)
            );
        }
    }
}
