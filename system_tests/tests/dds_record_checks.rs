//! `rodr-bag record` and `play` against the mistakes a user makes or meets: relative topic names,
//! a topic nobody publishes, an existing output, writers with other QoS than rodr's (volatile
//! `/parameter_events`, best-effort `/joint_states`), bags with topics nobody reads, an offset
//! past the end. The player is the publisher (pure Rust, no Python). Inside the loopback-only
//! network namespace only:
//! ```text
//! cargo test --release -p bags --no-run
//! launch_scripts/netns.sh cargo test --release --offline -p bags --test dds_record_checks
//! ```
#![allow(clippy::unwrap_used)]

use test_support::bag_tools as support;

use std::path::Path;
use std::time::Duration;

use bags::writer::BagWriter;
use bags::Bag;
use msgs::{Header, JointState, Log, ParameterEvent, Time};
use rodr_bag::qos::offered_qos_yaml;
use ros2_client::QosProfile;
use support::*;

const WALL0: u64 = 1_700_000_000_000_000_000;
const STEP_NS: u64 = 10_000_000;

fn js(k: u64) -> JointState {
    JointState {
        header: Header::new(Time::from_nanos((k * STEP_NS) as i64), ""),
        name: vec!["joint1".into(), "joint2".into()],
        position: vec![k as f64, 0.0],
        velocity: vec![0.0, 0.0],
        effort: vec![],
    }
}

/// A bag of `n` samples 10 ms apart: /joint_states offered with `js_qos`, and per sample one
/// message on each of `extra` (`/rosout` or `/parameter_events`, offered with `extra_qos`).
fn write_bag(path: &Path, n: u64, js_qos: &QosProfile, extra: &[&str], extra_qos: &QosProfile) {
    let mut w = BagWriter::create(path).unwrap();
    let c_js = w
        .add_channel_for::<JointState>(
            "/joint_states",
            &offered_qos_yaml(std::slice::from_ref(js_qos)),
        )
        .unwrap();
    let yaml = offered_qos_yaml(std::slice::from_ref(extra_qos));
    let mut others = Vec::new();
    for t in extra {
        let c = match *t {
            "/rosout" => w.add_channel_for::<Log>(t, &yaml),
            _ => w.add_channel_for::<ParameterEvent>(t, &yaml),
        };
        others.push((*t, c.unwrap()));
    }
    for k in 0..n {
        let at = WALL0 + k * STEP_NS;
        w.write(c_js, at, at, &js(k)).unwrap();
        for (t, c) in &others {
            if *t == "/rosout" {
                let log = Log {
                    msg: format!("line {k}"),
                    ..Log::default()
                };
                w.write(*c, at + 1, at + 1, &log).unwrap();
            } else {
                let ev = ParameterEvent {
                    node: "/some_rclcpp_node".into(),
                    ..ParameterEvent::default()
                };
                w.write(*c, at + 1, at + 1, &ev).unwrap();
            }
        }
    }
    w.finish().unwrap();
}

fn reliable_volatile() -> QosProfile {
    rodr_ros::qos::joint_states_qos()
}

fn play(bag: &Path, extra: &[&str], domain: u32, dir: &Path) -> Proc {
    let mut args = vec!["--quiet", "play", bag.to_str().unwrap()];
    args.extend_from_slice(extra);
    Proc::spawn("play", &rodr_bag(), &args, domain, dir)
}

/// A scratch directory for a DDS test, `None` (skip) outside the namespace.
fn dds_scratch(test: &str, prefix: &str) -> Option<std::path::PathBuf> {
    dds_allowed(test).then(|| scratch(prefix))
}

fn stop_recorder(rec: &mut Proc) -> serde_json::Value {
    let status = rec.interrupt(Duration::from_secs(60));
    assert!(status.success(), "recorder: {status:?}\n{}", rec.stderr());
    rec.last_json()
}

#[test]
fn record_resolves_relative_topic_names_and_an_empty_recording_fails() {
    let Some(dir) = dds_scratch(
        "record_resolves_relative_topic_names_and_an_empty_recording_fails",
        "record-relative",
    ) else {
        return;
    };
    let domain = 95;
    let source = dir.join("source.mcap");
    write_bag(
        &source,
        201,
        &reliable_volatile(),
        &[],
        &reliable_volatile(),
    );
    // `ros2 bag record` takes `joint_states` for /joint_states.
    let bag = dir.join("relative.mcap");
    let mut rec = start_recorder(&bag, &["--topics", "joint_states"], domain, &dir);
    let mut p = play(
        &source,
        &["--wait-for-readers", "1", "--wait-timeout", "60"],
        domain,
        &dir,
    );
    assert!(p.wait(Duration::from_secs(120)).success(), "{}", p.stderr());
    let summary = stop_recorder(&mut rec);
    assert_eq!(summary["topics"]["/joint_states"], 201, "{summary}");
    assert_eq!(
        Bag::open(&bag)
            .unwrap()
            .read_topic::<JointState>("/joint_states")
            .unwrap()
            .len(),
        201
    );

    // A typo: nothing is recorded, and the recorder says so and fails.
    let empty = dir.join("typo.mcap");
    let mut typo = Proc::spawn(
        "typo",
        &rodr_bag(),
        &[
            "--quiet",
            "record",
            "-o",
            empty.to_str().unwrap(),
            "--topics",
            "jointstates",
            "--max-duration",
            "8",
        ],
        domain,
        &dir,
    );
    let status = typo.wait(Duration::from_secs(60));
    let err = typo.stderr();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("warning: no publisher of /jointstates seen"),
        "{err}"
    );
    assert!(err.contains("nothing was recorded"), "{err}");
    assert_eq!(typo.last_json()["messages"], 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn record_refuses_to_replace_an_existing_bag_unless_asked() {
    let Some(dir) = dds_scratch(
        "record_refuses_to_replace_an_existing_bag_unless_asked",
        "record-exists",
    ) else {
        return;
    };
    let bag = dir.join("earlier.mcap");
    write_bag(&bag, 10, &reliable_volatile(), &[], &reliable_volatile());
    let before = std::fs::read(&bag).unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "--quiet",
            "record",
            "-o",
            bag.to_str().unwrap(),
            "--max-duration",
            "1",
        ];
        args.extend_from_slice(extra);
        let mut p = Proc::spawn("record", &rodr_bag(), &args, 96, &dir);
        let status = p.wait(Duration::from_secs(60));
        (status.code(), p.stderr())
    };
    let (code, err) = run(&[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("exists") && err.contains("--overwrite"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&bag).unwrap(),
        before,
        "the earlier bag is intact"
    );
    // Asked to: replaced (by an empty recording, which is itself an error).
    let (code, err) = run(&["--overwrite"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("nothing was recorded"), "{err}");
    assert_ne!(std::fs::read(&bag).unwrap(), before);
    assert_eq!(Bag::open(&bag).unwrap().message_count(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn record_matches_volatile_parameter_events_and_best_effort_joint_states() {
    let Some(dir) = dds_scratch(
        "record_matches_volatile_parameter_events_and_best_effort_joint_states",
        "record-qos",
    ) else {
        return;
    };
    let domain = 97;
    // As rclcpp offers /parameter_events (volatile) and a driver /joint_states (SensorDataQoS).
    let source = dir.join("foreign-qos.mcap");
    let best_effort = reliable_volatile().reliability_best_effort();
    write_bag(
        &source,
        200,
        &best_effort,
        &["/parameter_events"],
        &reliable_volatile(),
    );
    let bag = dir.join("run.mcap");
    let mut rec = start_recorder(&bag, &[], domain, &dir);
    let mut p = play(
        &source,
        &[
            "--topics",
            "/joint_states",
            "/parameter_events",
            "--wait-for-readers",
            "1",
            "--wait-timeout",
            "60",
        ],
        domain,
        &dir,
    );
    assert!(p.wait(Duration::from_secs(120)).success(), "{}", p.stderr());
    let summary = stop_recorder(&mut rec);
    eprintln!("recorded: {summary}");
    assert_eq!(summary["topics"]["/parameter_events"], 200, "{summary}");
    // Best effort over loopback: what arrived (at least one) is recorded.
    assert!(
        summary["topics"]["/joint_states"].as_u64().unwrap() > 0,
        "{summary}"
    );
    assert!(
        rec.stderr()
            .contains("/joint_states: its writers offer best effort"),
        "{}",
        rec.stderr()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn play_waits_only_on_topics_with_readers_and_refuses_an_offset_past_the_end() {
    let Some(dir) = dds_scratch(
        "play_waits_only_on_topics_with_readers_and_refuses_an_offset_past_the_end",
        "play-wait",
    ) else {
        return;
    };
    let domain = 98;
    let source = dir.join("with-rosout.mcap");
    write_bag(
        &source,
        150,
        &reliable_volatile(),
        &["/rosout"],
        &dds_rosout(),
    );
    // The past-the-end offset is refused before anything is published.
    let mut p = play(&source, &["--start-offset", "1000"], domain, &dir);
    let status = p.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(2), "{}", p.stderr());
    assert!(p.stderr().contains("past the end"), "{}", p.stderr());
    // Nobody reads /rosout: the player waits for the /joint_states reader only.
    let bag = dir.join("js.mcap");
    let mut rec = start_recorder(&bag, &["--topics", "/joint_states"], domain, &dir);
    let mut p = play(
        &source,
        &["--wait-for-readers", "1", "--wait-timeout", "60"],
        domain,
        &dir,
    );
    assert!(p.wait(Duration::from_secs(120)).success(), "{}", p.stderr());
    let s = p.last_json();
    assert_eq!(s["published"]["/rosout"], 150, "{s}");
    let summary = stop_recorder(&mut rec);
    assert_eq!(summary["topics"]["/joint_states"], 150, "{summary}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn dds_rosout() -> QosProfile {
    rodr_bag::dds::rosout_qos()
}

#[test]
fn record_warns_about_a_writer_it_cannot_match() {
    let Some(dir) = dds_scratch(
        "record_warns_about_a_writer_it_cannot_match",
        "record-mixed",
    ) else {
        return;
    };
    let domain = 86;
    let reliable = dir.join("reliable.mcap");
    let best_effort = dir.join("best-effort.mcap");
    let qos = reliable_volatile();
    write_bag(&reliable, 100, &qos, &[], &qos);
    write_bag(
        &best_effort,
        100,
        &qos.clone().reliability_best_effort(),
        &[],
        &qos,
    );
    let bag = dir.join("mixed.mcap");
    let mut rec = start_recorder(&bag, &["--topics", "/joint_states"], domain, &dir);
    // A reliable writer the recorder reads, then a best-effort one it cannot.
    let _p1 = play(
        &reliable,
        &["--loop", "--wait-for-readers", "1"],
        domain,
        &dir,
    );
    wait_for(
        Duration::from_secs(60),
        &[&rec],
        "the recorder's first pass",
        || Bag::open_recover(&bag).is_ok_and(|b| b.message_count() > 0),
    );
    let _p2 = play(&best_effort, &["--loop"], domain, &dir);
    wait_for(Duration::from_secs(60), &[&rec], "the warning", || {
        rec.stderr()
            .contains("warning: /joint_states: a writer offers best effort to this reliable reader")
    });
    let summary = stop_recorder(&mut rec);
    assert!(
        summary["topics"]["/joint_states"].as_u64().unwrap() > 0,
        "{summary}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn record_refuses_a_reader_depth_out_of_range_before_any_file() {
    let dir = scratch("record-depth");
    let bag = dir.join("never.mcap");
    for depth in ["0", "1000001", "-5", "many"] {
        let arg = format!("--reader-depth={depth}");
        let (code, _, err) =
            run_rodr_bag(&["--quiet", "record", "-o", bag.to_str().unwrap(), &arg]);
        assert_eq!(code, Some(2), "--reader-depth {depth}: {err}");
        assert!(err.contains("--reader-depth"), "{err}");
        assert!(!bag.exists(), "--reader-depth {depth} left a file");
    }
}
