//! Write a synthetic run, read it back: topics, counts, times, QoS, metadata, values, order;
//! the run extraction, CSV export, figures and the `rodr-bag` binary on top of it.
#![allow(clippy::unwrap_used)]

use test_support::synthetic_bag as common;

use std::process::Command;

use bags::reader::Bag;
use bags::run::{end_point, RunTopics};
use bags::writer::{BagWriter, WriterOptions};
use bags::{AnyMessage, BagError, Compression};
use msgs::{Clock, Float64MultiArray, JointState, RosMessage};
use test_support::run_data::load_run;

const N: i64 = 4000; // 40 s at 10 ms

fn write_default(dir: &std::path::Path) -> (std::path::PathBuf, common::Run) {
    let p = dir.join("run.mcap");
    let run = common::write_run(&p, N, WriterOptions::default());
    (p, run)
}

#[test]
fn topics_counts_times_qos_and_metadata() {
    let d = tempfile::tempdir().unwrap();
    let (p, _run) = write_default(d.path());
    let bag = Bag::open(&p).unwrap();
    assert!(bag.is_complete());
    assert_eq!(bag.files().len(), 1);
    let f = &bag.files()[0];
    assert_eq!(f.profile.as_deref(), Some("ros2"));
    assert!(f.library.as_deref().unwrap().starts_with("rodr-bags/"));
    assert!(
        f.good_chunks > 1,
        "40 s at 4 topics spans several 1 s chunks"
    );
    assert_eq!(bag.message_count(), 4 * N as u64);

    let expect = [
        ("/clock", Clock::ROS_TYPE, 1_000u64),
        ("/joint_states", JointState::ROS_TYPE, 20_000),
        ("/rodr_controller/reference", JointState::ROS_TYPE, 150_000),
        ("/motor_voltages", Float64MultiArray::ROS_TYPE, 160_000),
    ];
    assert_eq!(bag.channels().len(), 4);
    for (topic, ty, off) in expect {
        let (_, c) = bag.channel(topic).unwrap();
        assert_eq!(c.ros_type, ty);
        assert_eq!(c.schema_encoding, "ros2msg");
        assert_eq!(c.message_encoding, "cdr");
        assert_eq!(c.definition, msgs::definition_for(ty).unwrap());
        assert_eq!(c.message_count, N as u64);
        assert_eq!(c.first_log_time_ns, Some(common::WALL0 + off));
        assert_eq!(
            c.last_log_time_ns,
            Some(common::WALL0 + ((N - 1) * common::SIGMA_NS) as u64 + off)
        );
        assert_eq!(c.type_hash(), msgs::type_hash_for(ty));
        assert!(c.type_hash().unwrap().starts_with("RIHS01_"));
        let qos: serde_yaml::Value =
            serde_yaml::from_str(c.offered_qos_profiles().unwrap()).unwrap();
        assert_eq!(qos[0]["reliability"].as_str(), Some("reliable"));
        assert_eq!(qos[0]["durability"].as_str(), Some("volatile"));
        let depth = if topic == "/clock" { 1 } else { 10 };
        assert_eq!(qos[0]["depth"].as_u64(), Some(depth));
        let rate = c.rate_hz().unwrap();
        assert!((rate - 100.0).abs() < 1e-9, "{topic}: {rate} Hz");
        assert!(c.is_known_type());
    }
    assert_eq!(bag.metadata().len(), 1);
    assert_eq!(
        bag.metadata_named("rodr_run"),
        Some(&common::run_metadata())
    );
    let dur = bag.duration_s();
    assert!(
        (dur - ((N - 1) as f64 * 0.01 + 159e-6)).abs() < 1e-9,
        "{dur}"
    );
}

#[test]
fn every_message_comes_back_in_log_time_order_with_its_values() {
    let d = tempfile::tempdir().unwrap();
    let (p, run) = write_default(d.path());
    let bag = Bag::open(&p).unwrap();
    let (mut js, mut rf, mut v, mut ck) = (0, 0, 0, 0);
    let mut last = 0;
    let mut seen = Vec::new();
    for m in bag.messages() {
        let m = m.unwrap();
        assert!(m.log_time_ns >= last, "log-time order");
        last = m.log_time_ns;
        seen.push((m.topic.to_string(), m.log_time_ns, m.publish_time_ns));
        match (&*m.topic, m.decode_any().unwrap()) {
            ("/joint_states", AnyMessage::JointState(s)) => {
                assert_eq!(s, run.states[js]);
                assert_eq!(
                    m.data,
                    msgs::to_cdr(&run.states[js]).unwrap(),
                    "raw bytes kept"
                );
                js += 1;
            }
            ("/rodr_controller/reference", AnyMessage::JointState(s)) => {
                assert_eq!(s, run.refs[rf]);
                rf += 1;
            }
            ("/motor_voltages", AnyMessage::Float64MultiArray(a)) => {
                assert_eq!(a, run.volts[v]);
                v += 1;
            }
            ("/clock", AnyMessage::Clock(c)) => {
                assert_eq!(c, run.clocks[ck]);
                ck += 1;
            }
            (t, other) => panic!("{t}: {other:?}"),
        }
    }
    assert_eq!(
        (js, rf, v, ck),
        (N as usize, N as usize, N as usize, N as usize)
    );
    assert_eq!(seen, run.log);

    // A topic filter and the typed helper.
    let refs = bag
        .read_topic::<JointState>("/rodr_controller/reference")
        .unwrap();
    assert_eq!(refs.len(), N as usize);
    assert_eq!(refs[17].1, run.refs[17]);
    assert!(matches!(
        bag.messages_on(&["/nope"]),
        Err(BagError::NoSuchTopic(_))
    ));
    // Asking for the wrong type is a clear error.
    let first_v = bag
        .messages_on(&["/motor_voltages"])
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    let e = first_v.decode::<JointState>().unwrap_err();
    assert!(matches!(e, BagError::TypeMismatch { .. }), "{e}");
}

/// Channels whose log times interleave across many chunks (one lags by 2.5 s) still come out in
/// log-time order, for every compression.
#[test]
fn interleaved_chunks_merge_in_order() {
    for comp in [Compression::Zstd, Compression::Lz4, Compression::None] {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.mcap");
        let mut w = BagWriter::create_with(&p, common::small_chunks(comp)).unwrap();
        let qos = bags::qos::default_offered_qos_yaml(10);
        let a = w.add_channel_for::<Clock>("/a", &qos).unwrap();
        let b = w.add_channel_for::<Clock>("/b", &qos).unwrap();
        let mut expected = Vec::new();
        for k in 0..3000u64 {
            let ta = k * 1_000_000;
            let tb = (k * 1_000_000).saturating_sub(2_500_000_000);
            let c = Clock {
                clock: msgs::Time::from_nanos(k as i64),
            };
            w.write(a, ta, ta, &c).unwrap();
            w.write(b, tb, tb, &c).unwrap();
            expected.push((ta, 0, k));
            expected.push((tb, 1, k));
        }
        w.finish().unwrap();
        expected.sort_by_key(|e| e.0);
        let bag = Bag::open(&p).unwrap();
        assert!(bag.files()[0].good_chunks > 10);
        let got: Vec<u64> = bag.messages().map(|m| m.unwrap().log_time_ns).collect();
        let want: Vec<u64> = expected.iter().map(|e| e.0).collect();
        assert_eq!(got, want, "{comp:?}");
    }
}

#[test]
fn run_extraction_pairs_by_stamp_with_metadata_link_lengths() {
    let d = tempfile::tempdir().unwrap();
    let (p, run) = write_default(d.path());
    let bag = Bag::open(&p).unwrap();
    let r = load_run(&bag, &RunTopics::default(), None).unwrap();
    assert_eq!(r.link_lengths, [0.8, 0.6], "from the metadata");
    assert_eq!(r.joint_names, common::names());
    assert_eq!(r.time_origin_ns, 0, "simulation time is used as it is");
    assert_eq!(r.states.len(), N as usize);
    assert_eq!(r.tracking.len(), N as usize);
    for (k, s) in r.tracking.iter().enumerate() {
        let st = &run.states[k];
        let q = [st.position[0], st.position[1]];
        let qd = [run.refs[k].position[0], run.refs[k].position[1]];
        let (p, pd) = (end_point(q, [0.8, 0.6]), end_point(qd, [0.8, 0.6]));
        assert_eq!(s.t, (k as i64 * common::SIGMA_NS) as f64 * 1e-9);
        assert_eq!(s.error_norm, (pd[0] - p[0]).hypot(pd[1] - p[1]));
    }
    // Voltage k answers sample k: its time is the latest stamp before it.
    assert_eq!(r.voltages.len(), N as usize);
    for (k, v) in r.voltages.iter().enumerate() {
        assert_eq!(v.t, (k as i64 * common::SIGMA_NS) as f64 * 1e-9);
        assert_eq!(v.v, run.volts[k].data);
    }
    let r2 = load_run(&bag, &RunTopics::default(), Some([1.0, 1.0])).unwrap();
    assert_eq!(r2.link_lengths, [1.0, 1.0], "the override wins");
    let no = RunTopics {
        joint_states: "/missing".into(),
        ..RunTopics::default()
    };
    assert!(matches!(
        load_run(&bag, &no, None),
        Err(BagError::MissingData(_))
    ));
}

#[test]
fn csv_export() {
    let d = tempfile::tempdir().unwrap();
    let (p, run) = write_default(d.path());
    let bag = Bag::open(&p).unwrap();
    let out = d.path().join("csv");
    let files = bags::export::export_csv(&bag, &out, &mut |_, _| {}).unwrap();
    assert_eq!(files.len(), 4);
    let js = std::fs::read_to_string(out.join("joint_states.csv")).unwrap();
    let lines: Vec<&str> = js.lines().collect();
    assert_eq!(
        lines[0],
        "t,name_1,name_2,position_1,position_2,velocity_1,velocity_2,effort_1,effort_2,log_time_ns"
    );
    assert_eq!(lines.len(), N as usize + 1);
    let row: Vec<&str> = lines[101].split(',').collect();
    assert_eq!(row[0], "1.000000000");
    assert_eq!(row[1], "joint1");
    assert_eq!(row[3].parse::<f64>().unwrap(), run.states[100].position[0]);
    assert_eq!(row[8].parse::<f64>().unwrap(), run.states[100].effort[1]);
    let v = std::fs::read_to_string(out.join("motor_voltages.csv")).unwrap();
    let vl: Vec<&str> = v.lines().collect();
    assert_eq!(vl[0], "t,v1,v2,log_time_ns");
    let row: Vec<&str> = vl[1 + 250].split(',').collect();
    assert_eq!(
        row[0], "2.500000000",
        "time of the sample the command answers"
    );
    assert_eq!(row[1].parse::<f64>().unwrap(), run.volts[250].data[0]);
    let r = std::fs::read_to_string(out.join("rodr_controller_reference.csv")).unwrap();
    assert!(
        r.starts_with("t,name_1,name_2,position_1,position_2,velocity_1,velocity_2,log_time_ns\n")
    );
    let c = std::fs::read_to_string(out.join("clock.csv")).unwrap();
    assert!(c.starts_with("t,sec,nanosec,log_time_ns\n0.000000000,0,0,"));
}

#[test]
fn figures_are_pngs() {
    let d = tempfile::tempdir().unwrap();
    let (p, _) = write_default(d.path());
    let bag = Bag::open(&p).unwrap();
    let out = d.path().join("fig");
    let o = bags::plot::plot_bag(&bag, &out, &RunTopics::default(), None).unwrap();
    assert!(o.skipped.is_empty(), "{:?}", o.skipped);
    assert_eq!(o.written.len(), 3);
    for f in &o.written {
        let b = std::fs::read(f).unwrap();
        assert!(b.starts_with(b"\x89PNG\r\n\x1a\n"), "{}", f.display());
        assert!(b.len() > 10_000, "{} is {} bytes", f.display(), b.len());
    }
    if let Some(keep) = std::env::var_os("RODR_KEEP_FIGURES") {
        let keep = std::path::PathBuf::from(keep);
        std::fs::create_dir_all(&keep).unwrap();
        for f in &o.written {
            std::fs::copy(f, keep.join(f.file_name().unwrap())).unwrap();
        }
    }
}

fn rodr_bag() -> Command {
    Command::new(test_support::bin("rodr-bag"))
}

#[test]
fn cli_info_export_plot_and_refusals() {
    let d = tempfile::tempdir().unwrap();
    let (p, _) = write_default(d.path());
    let o = rodr_bag().arg("info").arg(&p).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    for needle in [
        "/joint_states",
        "sensor_msgs/msg/JointState",
        "std_msgs/msg/Float64MultiArray",
        "100.00 Hz",
        "Messages:  16000",
        "Duration:  39.990",
        "scenario: synthetic-harmonic",
        "arm_plant_sim.link.length_m: [0.8, 0.6]",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let o = rodr_bag()
        .args(["info", "--json"])
        .arg(&p)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["messages"], 16000);
    assert_eq!(v["topics"].as_array().unwrap().len(), 4);

    let csv = d.path().join("csv");
    let o = rodr_bag()
        .arg("export")
        .arg(&p)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(csv.join("motor_voltages.csv").is_file());

    let fig = d.path().join("fig");
    let o = rodr_bag()
        .arg("plot")
        .arg(&p)
        .arg("-o")
        .arg(&fig)
        .args(["--link-lengths", "1,1", "-q"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(fig.join(bags::plot::FIG3).is_file());

    // Bad arguments: exit 2 from the parser; a bad value: exit 1 with the reason (before any
    // DDS participant is created).
    for sub in ["report", "play", "replay"] {
        let o = rodr_bag().arg(sub).arg(&p).arg("--x").output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{sub}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("--x"), "{sub}");
    }
    let o = rodr_bag().arg("record").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--output"));
    let o = rodr_bag()
        .args(["-q", "play"])
        .arg(&p)
        .args(["--rate", "0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "a bad value is a usage error");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--rate 0"));
    // The synthetic bag has no recorded parameters: report says so and still reports.
    let o = rodr_bag().args(["-q", "report"]).arg(&p).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("default parameters"));
    assert!(String::from_utf8_lossy(&o.stdout).contains("synthetic-harmonic"));
    let o = rodr_bag()
        .arg("info")
        .arg(d.path().join("absent.mcap"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("absent.mcap"));
}
