//! Interop with readers and writers rodr did not write (docs/notes/mcap-rosbag2.md, "Readers to
//! test against"): Python `mcap` + `mcap-ros2-support` and `rosbags` from the workspace venv.
//!
//! The interpreter is `$RODR_PYTHON`, else `<workspace>/.venv/bin/python`; create the venv with
//! `.ci/setup_venv.sh`. A missing interpreter fails these tests (it does not skip them).
#![allow(clippy::unwrap_used)]

use test_support::synthetic_bag as common;

use std::path::{Path, PathBuf};
use std::process::Command;

use bags::reader::Bag;
use bags::split::{SplitPolicy, SplitWriter};
use bags::writer::WriterOptions;
use bags::Compression;
use msgs::{Float64MultiArray, JointState};
use serde_json::{json, Value};

fn python() -> PathBuf {
    let p = match std::env::var_os("RODR_PYTHON") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"),
    };
    assert!(
        p.exists(),
        "no Python interpreter at {} for the interop tests: run .ci/setup_venv.sh at the workspace \
         root (or set RODR_PYTHON to a python with mcap, mcap-ros2-support and rosbags)",
        p.display()
    );
    p
}

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/py")
        .join(name)
}

fn run_py(args: &[&std::ffi::OsStr]) -> String {
    let o = Command::new(python()).args(args).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "python {:?} failed:\n{}\n{}",
        args,
        out,
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

fn js_fields(m: &JointState) -> Value {
    json!({
        "sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec, "frame_id": m.header.frame_id,
        "name": m.name, "position": m.position, "velocity": m.velocity, "effort": m.effort,
    })
}

fn f64_fields(m: &Float64MultiArray) -> Value {
    json!({
        "dim": m.layout.dim.iter().map(|d| json!([d.label, d.size, d.stride])).collect::<Vec<_>>(),
        "data_offset": m.layout.data_offset,
        "data": m.data,
    })
}

/// What read_bag.py must find in a bag holding `run` (`n` samples) as common::write_run writes it.
fn expected_for(run: &common::Run, n: u64) -> Value {
    let mut messages = Vec::new();
    let (mut js, mut rf, mut v, mut ck) = (0, 0, 0, 0);
    for (topic, log, publ) in &run.log {
        let fields = match topic.as_str() {
            "/joint_states" => {
                js += 1;
                js_fields(&run.states[js - 1])
            }
            "/rodr_controller/reference" => {
                rf += 1;
                js_fields(&run.refs[rf - 1])
            }
            "/motor_voltages" => {
                v += 1;
                f64_fields(&run.volts[v - 1])
            }
            _ => {
                ck += 1;
                let c = run.clocks[ck - 1].clock;
                json!({"sec": c.sec, "nanosec": c.nanosec})
            }
        };
        messages
            .push(json!({"topic": topic, "log_time": log, "publish_time": publ, "fields": fields}));
    }
    json!({
        "topics": {
            "/clock": {"type": "rosgraph_msgs/msg/Clock", "count": n, "depth": 1},
            "/joint_states": {"type": "sensor_msgs/msg/JointState", "count": n, "depth": 10},
            "/rodr_controller/reference": {"type": "sensor_msgs/msg/JointState", "count": n, "depth": 10},
            "/motor_voltages": {"type": "std_msgs/msg/Float64MultiArray", "count": n, "depth": 10},
        },
        "metadata": {"rodr_run": common::run_metadata()},
        "messages": messages,
    })
}

/// Runs read_bag.py on `bag` against `expected`; its output.
fn read_with_python(bag: &Path, expected: &Value, scratch: &Path) -> String {
    let exp = scratch.join("expected.json");
    std::fs::write(&exp, serde_json::to_vec(expected).unwrap()).unwrap();
    run_py(&[
        script("read_bag.py").as_os_str(),
        bag.as_os_str(),
        exp.as_os_str(),
    ])
}

#[test]
fn python_readers_read_our_bags() {
    for comp in [Compression::Zstd, Compression::Lz4, Compression::None] {
        let d = tempfile::tempdir().unwrap();
        let bag = d.path().join("ours.mcap");
        let opts = WriterOptions {
            compression: comp,
            chunk_size: 16 * 1024,
            ..WriterOptions::default()
        };
        let run = common::write_run(&bag, 300, opts);
        let out = read_with_python(&bag, &expected_for(&run, 300), d.path());
        eprintln!("{comp:?}:\n{out}");
        assert!(out.trim_end().ends_with("OK"), "{comp:?}: {out}");
    }
}

/// A recording split by duration (`rodr-bag record --max-bag-duration`): the single file's
/// messages and metadata copied into a SplitWriter as the recorder writes them (flushed every
/// 400 messages), then read as one bag by mcap (file by file, in metadata.yaml's order) and
/// rosbags (the directory).
#[test]
fn python_readers_read_our_split_bags() {
    let d = tempfile::tempdir().unwrap();
    let single = d.path().join("single.mcap");
    let n = 2500;
    let run = common::write_run(&single, n as i64, WriterOptions::default());
    let b = Bag::open(&single).unwrap();
    let dir = d.path().join("split");
    // 2,500 samples 10 ms apart: 25 s, in files of 10 s.
    let policy = SplitPolicy::new(None, Some(10.0)).unwrap().unwrap();
    let mut w = SplitWriter::split(&dir, WriterOptions::default(), policy).unwrap();
    let ids: Vec<_> = b
        .channels()
        .iter()
        .map(|c| {
            let qos = c.offered_qos_profiles().unwrap();
            w.add_channel(&c.topic, &c.ros_type, &c.definition, qos)
                .unwrap()
        })
        .collect();
    for m in b.metadata() {
        w.add_metadata(&m.name, m.entries.clone()).unwrap();
    }
    for (i, m) in b.messages().enumerate() {
        let m = m.unwrap();
        w.write_raw(ids[m.channel], m.log_time_ns, m.publish_time_ns, &m.data)
            .unwrap();
        if i % 400 == 399 {
            w.flush().unwrap();
        }
    }
    assert_eq!(w.file_count(), 3);
    w.finish().unwrap();
    let out = read_with_python(&dir, &expected_for(&run, n), d.path());
    eprintln!("{out}");
    assert!(
        out.contains("in 3 file(s)") && out.trim_end().ends_with("OK"),
        "{out}"
    );
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|b| f64::from_bits(b.as_u64().unwrap()))
        .collect()
}

fn check_against(bag: &Bag, expected: &[Value]) {
    assert_eq!(bag.message_count(), expected.len() as u64);
    let mut n = 0;
    for (m, e) in bag.messages().zip(expected) {
        let m = m.unwrap();
        let f = &e["fields"];
        assert_eq!(&*m.topic, e["topic"].as_str().unwrap());
        assert_eq!(m.log_time_ns, e["log_time"].as_u64().unwrap());
        match &*m.topic {
            "/joint_states" => {
                let js: JointState = m.decode().unwrap();
                assert_eq!(i64::from(js.header.stamp.sec), f["sec"].as_i64().unwrap());
                assert_eq!(
                    u64::from(js.header.stamp.nanosec),
                    f["nanosec"].as_u64().unwrap()
                );
                assert_eq!(js.header.frame_id, f["frame_id"].as_str().unwrap());
                let names: Vec<String> = serde_json::from_value(f["name"].clone()).unwrap();
                assert_eq!(js.name, names);
                assert_eq!(js.position, f64s(&f["position"]));
                assert_eq!(js.velocity, f64s(&f["velocity"]));
                assert_eq!(js.effort, f64s(&f["effort"]));
            }
            "/motor_voltages" => {
                let a: Float64MultiArray = m.decode().unwrap();
                assert_eq!(a.data, f64s(&f["data"]));
                assert_eq!(a.layout.dim.len(), 1);
                assert_eq!(a.layout.dim[0].label, "motor");
                assert_eq!(a.layout.dim[0].size, 2);
            }
            t => panic!("unexpected topic {t}"),
        }
        n += 1;
    }
    assert_eq!(n, expected.len());
}

#[test]
fn we_read_bags_python_wrote() {
    let d = tempfile::tempdir().unwrap();
    let out = run_py(&[script("write_bag.py").as_os_str(), d.path().as_os_str()]);
    assert!(out.contains("OK"), "{out}");
    let expected: Value =
        serde_json::from_slice(&std::fs::read(d.path().join("expected.json")).unwrap()).unwrap();

    // rosbag2 directory (rosbags writer, version 9, MCAP storage).
    let dir = d.path().join("rosbag2_dir");
    assert!(dir.join("metadata.yaml").is_file());
    let bag = Bag::open(&dir).unwrap();
    assert_eq!(bag.rosbag2_version(), Some(9));
    assert_eq!(bag.files().len(), 1);
    assert_eq!(bag.files()[0].profile.as_deref(), Some("ros2"));
    let (_, c) = bag.channel("/joint_states").unwrap();
    assert_eq!(c.ros_type, "sensor_msgs/msg/JointState");
    assert!(c.is_known_type());
    check_against(&bag, expected["rosbag2_dir"].as_array().unwrap());
    // The metadata.yaml path itself opens the directory too.
    let bag2 = Bag::open(dir.join("metadata.yaml")).unwrap();
    assert_eq!(bag2.message_count(), bag.message_count());

    // Bare file (mcap_ros2 writer).
    let bare = Bag::open(d.path().join("bare.mcap")).unwrap();
    check_against(&bare, expected["bare"].as_array().unwrap());
    let meta = bare.metadata_named("rodr_test").unwrap();
    assert_eq!(meta.get("writer").map(String::as_str), Some("mcap_ros2"));
    assert_eq!(meta.get("n").map(String::as_str), Some("250"));

    // The offline tools work on them.
    let text = bags::info::BagInfo::of(&bag).to_text();
    assert!(text.contains("rosbag2:   metadata version 9"), "{text}");
    let csv = d.path().join("csv");
    bags::export::export_csv(&bare, &csv, &mut |_, _| {}).unwrap();
    let js = std::fs::read_to_string(csv.join("joint_states.csv")).unwrap();
    assert_eq!(js.lines().count(), 251);
}
