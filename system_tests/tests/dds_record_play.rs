//! `rodr-bag record` and `play` over DDS, with the node pair and the Python (Cyclone DDS) peer as
//! processes. Inside the loopback-only network namespace only (they skip elsewhere, and fail
//! with RODR_DDS_TESTS=required). Build the nodes first:
//! ```text
//! cargo build --release -p rodr_controller -p arm_plant_sim
//! cargo test --release -p bags --no-run
//! .ci/netns.sh cargo test --release --offline -p bags --test dds_record_play -- --nocapture
//! ```
#![allow(clippy::unwrap_used)]

use test_support::bag_tools as support;
use test_support::lockstep_bag as lockstep;
use test_support::synthetic_bag as common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use bags::writer::WriterOptions;
use bags::Bag;
use closed_loop::offline;
use closed_loop::run_summary::RunSummary;
use msgs::{Clock, Float64MultiArray, JointState, Log, ParameterEvent};
use serde_json::{json, Value};
use support::*;

/// The plain form read_bag.py compares (its `as_plain`).
fn plain(ros_type: &str, m: &bags::BagMessage) -> Value {
    match ros_type {
        "sensor_msgs/msg/JointState" => {
            let j: JointState = m.decode().unwrap();
            json!({"sec": j.header.stamp.sec, "nanosec": j.header.stamp.nanosec,
                   "frame_id": j.header.frame_id, "name": j.name, "position": j.position,
                   "velocity": j.velocity, "effort": j.effort})
        }
        "std_msgs/msg/Float64MultiArray" => {
            let v: Float64MultiArray = m.decode().unwrap();
            json!({"dim": v.layout.dim.iter().map(|d| json!([d.label, d.size, d.stride])).collect::<Vec<_>>(),
                   "data_offset": v.layout.data_offset, "data": v.data})
        }
        "rosgraph_msgs/msg/Clock" => {
            let c: Clock = m.decode().unwrap();
            json!({"sec": c.clock.sec, "nanosec": c.clock.nanosec})
        }
        "rcl_interfaces/msg/Log" => {
            let l: Log = m.decode().unwrap();
            json!({"sec": l.stamp.sec, "nanosec": l.stamp.nanosec, "level": l.level,
                   "name": l.name, "msg": l.msg})
        }
        "rcl_interfaces/msg/ParameterEvent" => {
            let e: ParameterEvent = m.decode().unwrap();
            json!({"node": e.node,
                   "changed": e.changed_parameters.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
                   "new": e.new_parameters.iter().map(|p| p.name.clone()).collect::<Vec<_>>()})
        }
        other => panic!("unexpected type {other}"),
    }
}

/// Runs bags/tests/py/read_bag.py (three independent Python readers) on `bag`, against what our reader
/// reads from it.
fn python_readers_agree(bag_path: &Path, dir: &Path) {
    let bag = Bag::open(bag_path).unwrap();
    let mut topics = serde_json::Map::new();
    for c in bag.channels() {
        let yaml: serde_yaml::Value =
            serde_yaml::from_str(c.offered_qos_profiles().unwrap()).unwrap();
        let p = &yaml[0];
        topics.insert(
            c.topic.clone(),
            json!({"type": c.ros_type, "count": c.message_count,
                   "depth": p["depth"].as_u64().unwrap(),
                   "durability": p["durability"].as_str().unwrap()}),
        );
    }
    let messages: Vec<Value> = bag
        .messages()
        .map(|m| {
            let m = m.unwrap();
            json!({"topic": &*m.topic, "log_time": m.log_time_ns, "publish_time": m.publish_time_ns,
                   "fields": plain(&m.ros_type, &m)})
        })
        .collect();
    let metadata: BTreeMap<&str, &BTreeMap<String, String>> = bag
        .metadata()
        .iter()
        .map(|m| (m.name.as_str(), &m.entries))
        .collect();
    let expected = dir.join("expected.json");
    std::fs::write(
        &expected,
        serde_json::to_string(
            &json!({"topics": topics, "messages": messages, "metadata": metadata}),
        )
        .unwrap(),
    )
    .unwrap();
    let o = Command::new(python())
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../bags/tests/py/read_bag.py"))
        .arg(bag_path)
        .arg(&expected)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "read_bag.py failed:\n{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("OK"), "{out}");
}

fn rodr_bag_cmd(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(rodr_bag()).args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_recorded_lockstep_run_is_complete_reports_like_offline_and_replays_exactly() {
    if !dds_allowed("a_recorded_lockstep_run_is_complete_reports_like_offline_and_replays_exactly")
    {
        return;
    }
    let dir = scratch("record-lockstep");
    let bag = dir.join("run.mcap");
    let bag_s = bag.to_str().unwrap();
    let domain = 91;
    // Start order (record's doc): recorder, controller, then the plant waiting for its readers.
    // A second recorder beside the first splits the same run into files of 64 KiB.
    let mut rec = start_recorder(&bag, &["--scenario", "paper-sim1"], domain, &dir);
    let split = dir.join("split");
    let split_s = split.to_str().unwrap();
    let mut rec2 = Proc::spawn(
        "recorder-split",
        &rodr_bag(),
        &[
            "--quiet",
            "record",
            "-o",
            split_s,
            "--scenario",
            "paper-sim1",
            "--max-bag-size",
            "65536",
        ],
        domain,
        &dir,
    );
    let mut ctl = Proc::spawn(
        "controller",
        &bin("rodr_controller"),
        &["--ros-args", "-p", "use_sim_time:=true"],
        domain,
        &dir,
    );
    wait_recorder_matched(&rec, Duration::from_secs(60));
    wait_recorder_matched(&rec2, Duration::from_secs(60));
    let cpu0 = rec.cpu_s().unwrap();
    let mut plant = Proc::spawn(
        "plant",
        &bin("arm_plant_sim"),
        &[
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            "duration_s:=10.0",
            "-p",
            "wait_for_readers:=3",
        ],
        domain,
        &dir,
    );
    let status = plant.wait(Duration::from_secs(300));
    assert!(status.success(), "plant failed: {}", plant.stderr());
    let cpu1 = rec.cpu_s().unwrap();
    let stats = plant.last_json();
    assert_eq!(stats["samples"], 10_000, "{stats}");
    assert!(
        ctl.interrupt(Duration::from_secs(30)).success(),
        "{}",
        ctl.stderr()
    );
    std::thread::sleep(Duration::from_millis(300));
    for r in [&mut rec, &mut rec2] {
        assert!(
            r.interrupt(Duration::from_secs(30)).success(),
            "{}",
            r.stderr()
        );
    }
    let summary = rec.last_json();
    let split_summary = rec2.last_json();
    let wall = stats["wall_time_s"].as_f64().unwrap();
    eprintln!(
        "recorded {} messages of a lockstep run at {} samples/s; recorder CPU {:.2} s over the \
         plant's {:.2} s ({:.0} % of a core); summary {summary}",
        summary["messages"],
        stats["samples_per_s"],
        cpu1 - cpu0,
        wall,
        100.0 * (cpu1 - cpu0) / wall
    );

    // Exactly one state and one command per sample (and the controller's 0 V when it stops, if
    // it arrived before the controller left), nothing lost, both nodes' parameters.
    for t in ["/joint_states", "/rodr_controller/reference", "/clock"] {
        assert_eq!(summary["topics"][t], 10_000, "{t}: {summary}");
    }
    let commands = summary["topics"]["/motor_voltages"].as_u64().unwrap();
    assert!(commands == 10_000 || commands == 10_001, "{summary}");
    assert_eq!(summary["lost"], json!({}), "{summary}");
    assert_eq!(summary["errors"], 0);
    // In the order the nodes answered.
    let mut fetched: Vec<&str> = summary["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    fetched.sort_unstable();
    assert_eq!(fetched, ["/arm_plant_sim", "/rodr_controller"], "{summary}");
    let b = Bag::open(&bag).unwrap();
    assert!(b.is_complete());
    assert_eq!(b.channel("/joint_states").unwrap().1.message_count, 10_000);
    let plant_params = b.metadata_named("arm_plant_sim.parameters").unwrap();
    assert_eq!(plant_params["disturbance.seed"], "0");
    assert_eq!(plant_params["duration_s"], "10.0");
    assert_eq!(
        b.metadata_named("rodr_controller.parameters").unwrap()["use_sim_time"],
        "true"
    );
    assert_eq!(
        b.metadata_named("recording").unwrap()["scenario"],
        "paper-sim1"
    );
    if commands == 10_001 {
        let v = b
            .read_topic::<Float64MultiArray>("/motor_voltages")
            .unwrap();
        assert_eq!(v[10_000].1.data, [0.0, 0.0], "the stop command");
    }
    // The stamps are the samples, in order.
    let states = b.read_topic::<JointState>("/joint_states").unwrap();
    for (k, (_, s)) in states.iter().enumerate() {
        assert_eq!(s.header.stamp.as_nanos(), k as i64 * 1_000_000);
    }
    drop(states);

    python_readers_agree(&bag, &dir);

    // report = the offline runner's summary of the same scenario, seed and duration.
    let (code, out, err) = rodr_bag_cmd(&["--quiet", "report", "--json", bag_s]);
    assert_eq!(code, 0, "{err}");
    let mut got: RunSummary = serde_json::from_str(out.trim()).unwrap();
    let mut want = offline::run(
        &offline::scenario("paper-sim1").unwrap().with_duration(10.0),
        |_| {},
    )
    .unwrap();
    got.wall_time_s = 0.0;
    want.wall_time_s = 0.0;
    assert_eq!(got, want);

    // replay: exact; a bag with one voltage changed: that sample.
    let (code, out, err) = rodr_bag_cmd(&["--quiet", "replay", bag_s]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.starts_with("exact match over 10000 samples"), "{out}");
    let bad = dir.join("tampered.mcap");
    lockstep::copy_bag(&bag, &bad, |topic, i, data| {
        if topic == "/motor_voltages" && i == 5000 {
            lockstep::nudge_voltage(&data, 0)
        } else {
            data
        }
    });
    let (code, out, _) = rodr_bag_cmd(&["--quiet", "replay", bad.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.starts_with("divergence at sample 5000 (answer 5000"),
        "{out}"
    );

    // The split recording: the same messages in several files, the same report, an exact replay.
    assert_eq!(
        split_summary["topics"], summary["topics"],
        "{split_summary}"
    );
    assert_eq!(split_summary["lost"], json!({}), "{split_summary}");
    let files = split_summary["files"].as_u64().unwrap();
    let b = Bag::open(&split).unwrap();
    assert!(
        files >= 3 && b.files().len() as u64 == files,
        "{split_summary}"
    );
    assert!(
        rec2.stderr().contains("split: now writing "),
        "{}",
        rec2.stderr()
    );
    let (code, out, err) = rodr_bag_cmd(&["--quiet", "report", "--json", split_s]);
    assert_eq!(code, 0, "{err}");
    let mut split_report: RunSummary = serde_json::from_str(out.trim()).unwrap();
    split_report.wall_time_s = 0.0;
    assert_eq!(split_report, want);
    let (code, out, err) = rodr_bag_cmd(&["--quiet", "replay", split_s]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.starts_with("exact match over 10000 samples"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn echo(name: &str, topic: &str, ros_type: &str, count: usize, domain: u32, dir: &Path) -> Proc {
    let script = root().join("interop/echo.py");
    let count = count.to_string();
    Proc::spawn(
        name,
        &python(),
        &[
            script.to_str().unwrap(),
            "--topic",
            topic,
            "--type",
            ros_type,
            "--count",
            &count,
            "--timeout",
            "120",
            "--wait-publisher",
            "60",
            // A deep reader history: a reliable keep-last-10 reader loses samples when Python
            // takes them late (a loaded machine), though DDS acknowledged them.
            "--qos-depth",
            "5000",
        ],
        domain,
        dir,
    )
}

fn lines(p: &Proc) -> Vec<Value> {
    p.stdout()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// `rodr-bag play` of `/joint_states` and `/motor_voltages` once one reader has matched, run to
/// its successful end.
fn play_states_and_voltages(bag: &Path, extra: &[&str], domain: u32, dir: &Path) -> Proc {
    let mut args = vec![
        "--quiet",
        "play",
        bag.to_str().unwrap(),
        "--topics",
        "/joint_states",
        "/motor_voltages",
        "--wait-for-readers",
        "1",
        "--wait-timeout",
        "60",
    ];
    args.extend_from_slice(extra);
    let mut play = Proc::spawn("play", &rodr_bag(), &args, domain, dir);
    assert!(
        play.wait(Duration::from_secs(120)).success(),
        "{}",
        play.stderr()
    );
    play
}

#[test]
fn play_at_double_rate_takes_half_the_time_in_order_and_complete() {
    if !dds_allowed("play_at_double_rate_takes_half_the_time_in_order_and_complete") {
        return;
    }
    let dir = scratch("play-rate");
    let bag = dir.join("ten-seconds.mcap");
    // 1001 samples 10 ms apart: 10 s of log time.
    let run = common::write_run(&bag, 1001, WriterOptions::default());
    let domain = 92;
    let mut e_js = echo(
        "echo-js",
        "/joint_states",
        "sensor_msgs/msg/JointState",
        1001,
        domain,
        &dir,
    );
    let mut e_v = echo(
        "echo-v",
        "/motor_voltages",
        "std_msgs/msg/Float64MultiArray",
        1001,
        domain,
        &dir,
    );
    let play = play_states_and_voltages(&bag, &["--rate", "2"], domain, &dir);
    let s = play.last_json();
    eprintln!("play: {s}");
    assert_eq!(s["published"]["/joint_states"], 1001);
    assert_eq!(s["published"]["/motor_voltages"], 1001);
    assert_eq!(s["failed"], 0);
    assert_eq!(s["acknowledged"], true);
    let (wall, span) = (
        s["wall_s"].as_f64().unwrap(),
        s["bag_span_s"].as_f64().unwrap(),
    );
    assert!((span - 10.0).abs() < 0.01, "{span}");
    let ratio = wall / span;
    assert!(
        (0.35..=0.75).contains(&ratio),
        "played {span} s of bag in {wall} s"
    );

    assert!(
        e_js.wait(Duration::from_secs(60)).success(),
        "{}",
        e_js.stderr()
    );
    assert!(
        e_v.wait(Duration::from_secs(60)).success(),
        "{}",
        e_v.stderr()
    );
    let js = lines(&e_js);
    let v = lines(&e_v);
    assert_eq!((js.len(), v.len()), (1001, 1001));
    for (k, m) in js.iter().enumerate() {
        let want = &run.states[k];
        assert_eq!(m["header"]["stamp"]["sec"], want.header.stamp.sec, "#{k}");
        assert_eq!(
            m["header"]["stamp"]["nanosec"], want.header.stamp.nanosec,
            "#{k}"
        );
        assert_eq!(m["position"], json!(want.position), "#{k}");
    }
    for (k, m) in v.iter().enumerate() {
        assert_eq!(m["data"], json!(run.volts[k].data), "#{k}");
    }
    // The receiver saw the same pace.
    let t = |m: &Value| m["_recv_time"].as_f64().unwrap();
    let seen = t(&js[1000]) - t(&js[0]);
    assert!(
        (3.5..=7.5).contains(&seen),
        "received 10 s of bag over {seen} s"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn play_remaps_and_publishes_the_bag_clock() {
    if !dds_allowed("play_remaps_and_publishes_the_bag_clock") {
        return;
    }
    let dir = scratch("play-clock");
    let bag = dir.join("two-seconds.mcap");
    common::write_run(&bag, 201, WriterOptions::default());
    let domain = 93;
    let mut e_js = echo(
        "echo-js",
        "/arm/joint_states",
        "sensor_msgs/msg/JointState",
        201,
        domain,
        &dir,
    );
    let mut e_c = echo(
        "echo-clock",
        "/clock",
        "rosgraph_msgs/msg/Clock",
        30,
        domain,
        &dir,
    );
    let mut play = Proc::spawn(
        "play",
        &rodr_bag(),
        &[
            "--quiet",
            "play",
            bag.to_str().unwrap(),
            "--clock",
            "50",
            "-r",
            "/joint_states:=/arm/joint_states",
            "--topics",
            "/joint_states",
            "--wait-for-readers",
            "1",
        ],
        domain,
        &dir,
    );
    assert!(
        play.wait(Duration::from_secs(120)).success(),
        "{}",
        play.stderr()
    );
    let s = play.last_json();
    assert_eq!(s["published"]["/arm/joint_states"], 201, "{s}");
    let ticks = s["clock_published"].as_u64().unwrap();
    assert!(
        (90..=102).contains(&ticks),
        "{ticks} clock ticks over 2 s at 50 Hz"
    );
    assert!(
        e_js.wait(Duration::from_secs(60)).success(),
        "{}",
        e_js.stderr()
    );
    assert!(
        e_c.wait(Duration::from_secs(60)).success(),
        "{}",
        e_c.stderr()
    );
    assert_eq!(lines(&e_js).len(), 201);
    let clocks: Vec<i64> = lines(&e_c)
        .iter()
        .map(|m| {
            m["clock"]["sec"].as_i64().unwrap() * 1_000_000_000
                + m["clock"]["nanosec"].as_i64().unwrap()
        })
        .collect();
    let start = (common::WALL0 + 20_000) as i64; // the first /joint_states log time
    for w in clocks.windows(2) {
        assert!(w[1] > w[0], "clock goes forward: {clocks:?}");
    }
    for c in &clocks {
        assert!(
            *c >= start && *c <= start + 2_100_000_000,
            "clock {c} outside the bag"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_recorder_leaves_its_flushed_chunks_readable() {
    if !dds_allowed("a_killed_recorder_leaves_its_flushed_chunks_readable") {
        return;
    }
    let dir = scratch("record-kill");
    let bag = dir.join("killed.mcap");
    let domain = 94;
    let mut rec = start_recorder(&bag, &[], domain, &dir);
    let _ctl = Proc::spawn(
        "controller",
        &bin("rodr_controller"),
        &["--ros-args", "-p", "use_sim_time:=true"],
        domain,
        &dir,
    );
    let mut plant = Proc::spawn(
        "plant",
        &bin("arm_plant_sim"),
        &[
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            "duration_s:=600.0",
            "-p",
            "wait_for_readers:=2",
        ],
        domain,
        &dir,
    );
    // Let the run go for a while (the file is flushed every second), then SIGKILL the recorder.
    assert!(wait_until(Duration::from_secs(60), || plant
        .stderr()
        .contains("starting at sample 0")));
    std::thread::sleep(Duration::from_millis(3500));
    rec.kill();
    plant.kill();
    let b = Bag::open_recover(&bag).unwrap();
    assert!(
        !b.is_complete(),
        "a killed recorder cannot have written the summary"
    );
    let states = b.read_topic::<JointState>("/joint_states").unwrap();
    assert!(states.len() > 1000, "{} states readable", states.len());
    for (k, (_, s)) in states.iter().enumerate() {
        assert_eq!(
            s.header.stamp.as_nanos(),
            k as i64 * 1_000_000,
            "state #{k}"
        );
    }
    assert!(b.metadata_named("arm_plant_sim.parameters").is_some());
    assert!(Bag::open(&bag).is_err(), "a strict open reports the damage");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_played_bag_is_read_by_ros2_rclpy_with_default_qos() {
    if !dds_allowed("a_played_bag_is_read_by_ros2_rclpy_with_default_qos") {
        return;
    }
    let dir = scratch("play-rclpy");
    let bag = dir.join("ten-seconds.mcap");
    let run = common::write_run(&bag, 1001, WriterOptions::default());
    let domain = 164;
    // ROS 2 Jazzy rclpy on rmw_fastrtps_cpp, subscribed with `ros2 topic echo`'s QoS (reliable,
    // volatile) but a queue for the whole bag: with keep last 10 a Python starved for 100 ms on a
    // loaded machine drops a sample on its own side (a CI run lost #874 of 1,001 so).
    let script = root().join("interop/rclpy_peer.py");
    let rclpy_echo = |name: &str, topic: &str, ty: &str| {
        Proc::spawn(
            name,
            &python(),
            &[
                script.to_str().unwrap(),
                "echo",
                topic,
                ty,
                "--count",
                "1001",
                "--depth",
                "2000",
            ],
            domain,
            &dir,
        )
    };
    let mut e_js = rclpy_echo("rclpy-js", "/joint_states", "sensor_msgs/msg/JointState");
    let mut e_v = rclpy_echo(
        "rclpy-v",
        "/motor_voltages",
        "std_msgs/msg/Float64MultiArray",
    );
    play_states_and_voltages(&bag, &[], domain, &dir);
    for e in [&mut e_js, &mut e_v] {
        assert!(e.wait(Duration::from_secs(60)).success(), "{}", e.stderr());
    }
    let js = lines(&e_js);
    let v = lines(&e_v);
    assert_eq!((js.len(), v.len()), (1001, 1001));
    for (k, m) in js.iter().enumerate() {
        let want = &run.states[k];
        assert_eq!(m["stamp_ns"], want.header.stamp.as_nanos(), "#{k}");
        assert_eq!(m["name"], json!(want.name), "#{k}");
        assert_eq!(m["position"], json!(want.position), "#{k}");
        assert_eq!(m["velocity"], json!(want.velocity), "#{k}");
    }
    for (k, m) in v.iter().enumerate() {
        assert_eq!(m["data"], json!(run.volts[k].data), "#{k}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
