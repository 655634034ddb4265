//! A synthetic run: harmonic reference (DESIGN.md trajectory defaults, eq. (57)), a state that
//! converges to it, voltages, clock; written with BagWriter, kept in memory for comparison.
#![allow(dead_code, clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::Path;

use bags::params::{self, ParamValue};
use bags::qos::default_offered_qos_yaml;
use bags::writer::{BagWriter, ChannelId, WriterOptions};
use msgs::{Clock, Float64MultiArray, Header, JointState, RosMessage, Time};

pub const SIGMA_NS: i64 = 10_000_000; // 10 ms
pub const WALL0: u64 = 1_700_000_000_000_000_000; // log times: a wall clock

#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    pub states: Vec<JointState>,
    pub refs: Vec<JointState>,
    pub volts: Vec<Float64MultiArray>,
    pub clocks: Vec<Clock>,
    /// (topic, log time, publish time) of every message, in write order.
    pub log: Vec<(String, u64, u64)>,
}

pub fn q_d(t: f64) -> [f64; 2] {
    [(2.0 * PI * 0.05 * t).cos(), (2.0 * PI * 0.05 * t).cos()]
}

pub fn qdot_d(t: f64) -> [f64; 2] {
    let w = 2.0 * PI * 0.05;
    [-w * (w * t).sin(), -w * (w * t).sin()]
}

/// Tracking error of the synthetic state: decays from [-1, 0.57] rad with 1 s time constant.
pub fn q_err(t: f64) -> [f64; 2] {
    let d = (-t).exp();
    [
        -d + 1e-5 * (7.0 * t).sin(),
        0.57 * d + 1e-5 * (5.0 * t).cos(),
    ]
}

pub fn names() -> Vec<String> {
    vec!["joint1".to_owned(), "joint2".to_owned()]
}

pub fn state(k: i64) -> JointState {
    let t = (k * SIGMA_NS) as f64 * 1e-9;
    let qd = q_d(t);
    let e = q_err(t);
    JointState {
        header: Header::new(Time::from_nanos(k * SIGMA_NS), ""),
        name: names(),
        position: vec![qd[0] + e[0], qd[1] + e[1]],
        velocity: vec![qdot_d(t)[0] - e[0], qdot_d(t)[1] - e[1]],
        effort: vec![0.1 * t.sin(), -0.2 * t.cos()],
    }
}

pub fn reference(k: i64) -> JointState {
    let t = (k * SIGMA_NS) as f64 * 1e-9;
    let qd = q_d(t);
    let v = qdot_d(t);
    JointState {
        header: Header::new(Time::from_nanos(k * SIGMA_NS), ""),
        name: names(),
        position: qd.to_vec(),
        velocity: v.to_vec(),
        effort: vec![],
    }
}

pub fn volts(k: i64) -> Float64MultiArray {
    let t = (k * SIGMA_NS) as f64 * 1e-9;
    Float64MultiArray::motor_voltages(&[12.0 * (0.3 * t).sin() + 1.0, -8.0 * (0.2 * t).cos()])
}

/// Metadata written into the synthetic bags.
pub fn run_metadata() -> BTreeMap<String, String> {
    bags::writer::metadata_map([
        ("scenario", "synthetic-harmonic"),
        ("seed", "0"),
        ("arm_plant_sim.link.length_m", "[0.8, 0.6]"),
    ])
}

/// Writes `n` samples (4 messages each) to `path`.
pub fn write_run(path: &Path, n: i64, opts: WriterOptions) -> Run {
    let mut w = BagWriter::create_with(path, opts).unwrap();
    let run = write_into(&mut w, n);
    w.finish().unwrap();
    run
}

pub fn write_into<W: std::io::Write + std::io::Seek>(w: &mut BagWriter<W>, n: i64) -> Run {
    let qos10 = default_offered_qos_yaml(10);
    let qos1 = default_offered_qos_yaml(1);
    let c_clock = w.add_channel_for::<Clock>("/clock", &qos1).unwrap();
    let c_js = w
        .add_channel_for::<JointState>("/joint_states", &qos10)
        .unwrap();
    let c_ref = w
        .add_channel(
            "/rodr_controller/reference",
            JointState::ROS_TYPE,
            "",
            &qos10,
        )
        .unwrap();
    let c_v = w
        .add_channel_for::<Float64MultiArray>("/motor_voltages", &qos10)
        .unwrap();
    w.add_metadata("rodr_run", run_metadata()).unwrap();
    let mut run = Run {
        states: vec![],
        refs: vec![],
        volts: vec![],
        clocks: vec![],
        log: vec![],
    };
    for k in 0..n {
        let base = WALL0 + (k * SIGMA_NS) as u64;
        let clock = Clock {
            clock: Time::from_nanos(k * SIGMA_NS),
        };
        let js = state(k);
        let r = reference(k);
        let v = volts(k);
        w.write(c_clock, base + 1_000, base, &clock).unwrap();
        w.write(c_js, base + 20_000, base + 10_000, &js).unwrap();
        w.write(c_ref, base + 150_000, base + 140_000, &r).unwrap();
        w.write(c_v, base + 160_000, base + 140_000, &v).unwrap();
        run.log.push(("/clock".into(), base + 1_000, base));
        run.log
            .push(("/joint_states".into(), base + 20_000, base + 10_000));
        run.log.push((
            "/rodr_controller/reference".into(),
            base + 150_000,
            base + 140_000,
        ));
        run.log
            .push(("/motor_voltages".into(), base + 160_000, base + 140_000));
        run.clocks.push(clock);
        run.states.push(js);
        run.refs.push(r);
        run.volts.push(v);
    }
    run
}

/// Small chunks, so a short bag has many.
pub fn small_chunks(compression: bags::Compression) -> WriterOptions {
    WriterOptions {
        compression,
        chunk_size: 4096,
        ..WriterOptions::default()
    }
}

/// For each complete chunk of an intact file (per the mcap crate's own summary reader):
/// (start offset, end offset, message count).
pub fn chunk_layout(bytes: &[u8]) -> Vec<(u64, u64, u64)> {
    let summary = mcap::read::Summary::read(bytes).unwrap().unwrap();
    let mut out = Vec::new();
    for ci in &summary.chunk_indexes {
        let n = summary.stream_chunk(bytes, ci).unwrap().count() as u64;
        out.push((
            ci.chunk_start_offset,
            ci.chunk_start_offset + ci.chunk_length,
            n,
        ));
    }
    out
}

/// A bag as a real-time recording starts: the controller's default parameters with
/// `use_sim_time` false, and the channels of `/joint_states`, `/motor_voltages` and the
/// controller's references, in that order.
pub fn real_time_writer(path: &Path) -> (BagWriter, ChannelId, ChannelId, ChannelId) {
    let mut w = BagWriter::create(path).unwrap();
    let js = w
        .add_channel_for::<JointState>("/joint_states", "[]")
        .unwrap();
    let v = w
        .add_channel_for::<Float64MultiArray>("/motor_voltages", "[]")
        .unwrap();
    let r = w
        .add_channel_for::<JointState>("/rodr_controller/reference", "[]")
        .unwrap();
    let mut cp = params::controller_defaults();
    cp.insert("use_sim_time".into(), ParamValue::Bool(false));
    w.add_metadata("rodr_controller.parameters", params::to_metadata(&cp))
        .unwrap();
    (w, js, v, r)
}

/// A real-time run written as the recorder writes it: `n` states 1 ms apart on wall-clock
/// stamps, each answered by a reference (stamped like the state) and a command, except where
/// `answer(k)` says no. Irregular on purpose, see `bags/tests/streaming.rs`.
pub fn real_time_bag(path: &Path, n: i64, answer: impl Fn(i64) -> bool, quirks: bool) {
    let (mut w, js, v, r) = real_time_writer(path);
    let t0: i64 = 1_750_000_000_000_000_000;
    let msg = |stamp: i64, q: [f64; 2], qd: [f64; 2]| JointState {
        header: Header::new(Time::from_nanos(stamp), ""),
        name: vec!["joint1".into(), "joint2".into()],
        position: q.to_vec(),
        velocity: qd.to_vec(),
        effort: vec![],
    };
    for k in 0..n {
        let t = k as f64 * 1e-3;
        let stamp = t0 + k * 1_000_000;
        let log = stamp as u64 + 40_000;
        let q = [(0.3 * t).cos() + 0.002 * (7.0 * t).sin(), (0.3 * t).sin()];
        let mut state = msg(stamp, q, [0.0, 0.0]);
        if quirks && k % 997 == 5 {
            state.name.pop(); // unusable: measured as left out
        }
        w.write(js, log, stamp as u64, &state).unwrap();
        if !answer(k) {
            continue;
        }
        let (q_d, qd_d) = (
            [(0.3 * t).cos(), (0.3 * t).sin()],
            [-0.3 * (0.3 * t).sin(), 0.0],
        );
        w.write(r, log + 300_000, log, &msg(stamp, q_d, qd_d))
            .unwrap();
        if quirks && k % 500 == 7 {
            // The same stamp again, different q_d: the first one counts.
            w.write(r, log + 310_000, log, &msg(stamp, [9.0, 9.0], qd_d))
                .unwrap();
        }
        let volts = [10.0 * (0.3 * t).sin(), -3.0 + (k % 40) as f64 * 0.1];
        let cmd = Float64MultiArray::motor_voltages(&volts);
        // Now and then logged at the very instant of the next state: not in force for this one.
        let at = if quirks && k % 250 == 3 {
            log + 1_000_000
        } else {
            log + 320_000
        };
        w.write(v, at, log, &cmd).unwrap();
        if quirks && k % 333 == 4 {
            let bad = Float64MultiArray::motor_voltages(&[1.0, 2.0, 3.0]); // ignored
            w.write(v, log + 330_000, log, &bad).unwrap();
        }
    }
    w.finish().unwrap();
}
