//! Lockstep bags written without DDS: the plant and the controller stepped in one process as the
//! node pair does (one answer per joint state, t_k = k·σ), the messages written as the recorder
//! writes them, with the parameters metadata `rodr-bag record` stores. Also a bag copier that
//! can alter messages (tampering).
#![allow(dead_code, clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::Path;

use arm_plant_sim::ArmPlant;
use bags::params::{self, ParamValue};
use bags::writer::{metadata_map, BagWriter};
use bags::Bag;
use closed_loop::offline::Scenario;
use msgs::{
    Clock, Float64MultiArray, Header, JointState, Parameter, ParameterEvent, ParameterValueMsg,
    RosMessage, Time,
};
use rodr_controller::{Sample, TrajectorySpec};

pub const WALL0: u64 = 1_800_000_000_000_000_000;
/// Wall time between two samples in the synthetic recording.
pub const WALL_STEP: u64 = 250_000;

/// A trajectory change made through the parameter service during the run.
#[derive(Clone, Debug)]
pub struct Change {
    /// The node applies it before computing this sample.
    pub before_sample: u64,
    /// The event is received this many samples before (negative: after) the application.
    pub event_lead_samples: i64,
    /// New amplitude (trajectory.amplitude_rad).
    pub amplitude: [f64; 2],
    /// Whether the event is written to the bag.
    pub record_event: bool,
}

#[derive(Clone, Debug, Default)]
pub struct Synth {
    pub changes: Vec<Change>,
    /// Samples whose joint state is sent twice (a lockstep resend).
    pub resend: Vec<u64>,
}

fn js(stamp_ns: i64, q: [f64; 2], qd: [f64; 2]) -> JointState {
    JointState {
        header: Header::new(Time::from_nanos(stamp_ns), ""),
        name: vec!["joint1".into(), "joint2".into()],
        position: q.to_vec(),
        velocity: qd.to_vec(),
        effort: vec![],
    }
}

/// The node parameters of `scenario` as the nodes would report them (lockstep).
pub fn node_params(scenario: &Scenario) -> (params::ParamMap, params::ParamMap) {
    let mut c = params::controller_defaults();
    c.insert("use_sim_time".into(), ParamValue::Bool(true));
    c.insert(
        "sigma_s".into(),
        ParamValue::Double(scenario.controller.sigma_s),
    );
    c.insert(
        "controller".into(),
        ParamValue::String(scenario.controller.controller.name().into()),
    );
    let mut p = params::plant_defaults();
    p.insert("use_sim_time".into(), ParamValue::Bool(true));
    p.insert("duration_s".into(), ParamValue::Double(scenario.duration_s));
    p.insert("sigma_s".into(), ParamValue::Double(scenario.plant.sigma_s));
    p.insert(
        "disturbance.seed".into(),
        ParamValue::Integer(scenario.plant.disturbance.seed as i64),
    );
    p.insert("wait_for_readers".into(), ParamValue::Integer(2));
    (c, p)
}

/// Writes the lockstep run of `scenario` (paper-sim1 defaults for the nodes' parameters) to
/// `path`; returns the commands in answer order.
pub fn write(path: &Path, scenario: &Scenario, synth: &Synth) -> Vec<[f64; 2]> {
    let mut w = BagWriter::create(path).unwrap();
    let qos10 = bags::qos::default_offered_qos_yaml(10);
    let c_clock = w
        .add_channel_for::<Clock>("/clock", &bags::qos::default_offered_qos_yaml(1))
        .unwrap();
    let c_js = w
        .add_channel_for::<JointState>("/joint_states", &qos10)
        .unwrap();
    let c_v = w
        .add_channel_for::<Float64MultiArray>("/motor_voltages", &qos10)
        .unwrap();
    let c_ref = w
        .add_channel(
            "/rodr_controller/reference",
            JointState::ROS_TYPE,
            "",
            &qos10,
        )
        .unwrap();
    let c_ev = w
        .add_channel_for::<ParameterEvent>("/parameter_events", &qos10)
        .unwrap();
    let (cp, pp) = node_params(scenario);
    w.add_metadata(
        params::RECORDING,
        metadata_map([("scenario", scenario.name.as_str())]),
    )
    .unwrap();
    w.add_metadata(
        &params::record_name(params::CONTROLLER_NODE),
        params::to_metadata(&cp),
    )
    .unwrap();
    w.add_metadata(
        &params::fetch_record_name(params::CONTROLLER_NODE),
        metadata_map([("requested_at_ns", (WALL0 - 1_000_000).to_string())]),
    )
    .unwrap();
    w.add_metadata(
        &params::record_name(params::PLANT_NODE),
        params::to_metadata(&pp),
    )
    .unwrap();

    let mut plant = ArmPlant::new(scenario.plant).unwrap();
    let mut ctl = rodr_controller::build(scenario.controller.clone()).unwrap();
    let mut ctl_params = cp.clone();
    let sigma = scenario.controller.sigma_s;
    let sigma_ns = (sigma * 1e9).round() as i64;
    let n = scenario.samples();
    // Events: (log time, event).
    let mut events: Vec<(u64, ParameterEvent)> = Vec::new();
    for c in &synth.changes {
        if !c.record_event {
            continue;
        }
        let at = (c.before_sample as i64 - c.event_lead_samples).max(0) as u64;
        events.push((
            WALL0 + at * WALL_STEP + 7,
            ParameterEvent {
                stamp: Time::ZERO,
                node: params::CONTROLLER_NODE.into(),
                new_parameters: vec![],
                changed_parameters: vec![Parameter {
                    name: "trajectory.amplitude_rad".into(),
                    value: ParameterValueMsg::double_array(c.amplitude.to_vec()),
                }],
                deleted_parameters: vec![],
            },
        ));
    }
    events.sort_by_key(|e| e.0);
    let mut ev = events.into_iter().peekable();
    let mut answers = Vec::new();
    for k in 0..n {
        let base = WALL0 + k * WALL_STEP;
        while let Some((t, _)) = ev.peek() {
            if *t > base {
                break;
            }
            let (t, e) = ev.next().unwrap();
            w.write(c_ev, t, t - 5, &e).unwrap();
        }
        for c in synth.changes.iter().filter(|c| c.before_sample == k) {
            ctl_params.insert(
                "trajectory.amplitude_rad".into(),
                ParamValue::DoubleArray(c.amplitude.to_vec()),
            );
            let spec: TrajectorySpec = params::trajectory_spec(&ctl_params).unwrap();
            ctl.set_trajectory(spec, (k as f64 - 1.0).max(0.0) * sigma)
                .unwrap();
        }
        let s = plant.state();
        let stamp = k as i64 * sigma_ns;
        let state = js(
            stamp,
            [s.q_rad[0], s.q_rad[1]],
            [s.qdot_radps[0], s.qdot_radps[1]],
        );
        let cmd = ctl
            .step(&Sample {
                t_s: k as f64 * sigma,
                q_rad: s.q_rad,
                qdot_radps: s.qdot_radps,
            })
            .unwrap();
        let v = Float64MultiArray::motor_voltages(&[cmd.voltage_v[0], cmd.voltage_v[1]]);
        let r = js(
            stamp,
            [cmd.desired.q_rad[0], cmd.desired.q_rad[1]],
            [cmd.desired.qdot_radps[0], cmd.desired.qdot_radps[1]],
        );
        let times = if synth.resend.contains(&k) { 2 } else { 1 };
        for i in 0..times {
            let b = base + i * 100_000;
            w.write(
                c_clock,
                b,
                b - 10,
                &Clock {
                    clock: Time::from_nanos(stamp),
                },
            )
            .unwrap();
            w.write(c_js, b + 10, b, &state).unwrap();
            w.write(c_v, b + 40_000, b + 30_000, &v).unwrap();
            w.write(c_ref, b + 41_000, b + 30_100, &r).unwrap();
            answers.push([cmd.voltage_v[0], cmd.voltage_v[1]]);
        }
        plant.advance(&cmd.voltage_v).unwrap();
    }
    w.finish().unwrap();
    answers
}

/// Copies a bag (channels, messages, metadata); `alter(topic, index on the topic, cdr)` may
/// change a message's bytes.
pub fn copy_bag(src: &Path, dst: &Path, mut alter: impl FnMut(&str, u64, Vec<u8>) -> Vec<u8>) {
    copy_bag_keeping(src, dst, |topic, i, data| Some(alter(topic, i, data)));
}

/// [`copy_bag`] with one more Metadata record.
pub fn copy_bag_adding(src: &Path, dst: &Path, name: &str, entries: BTreeMap<String, String>) {
    copy(src, dst, Some((name, entries)), |_, _, data| Some(data));
}

/// [`copy_bag`] where `alter` returning `None` leaves the message out (a lost message).
pub fn copy_bag_keeping(
    src: &Path,
    dst: &Path,
    alter: impl FnMut(&str, u64, Vec<u8>) -> Option<Vec<u8>>,
) {
    copy(src, dst, None, alter);
}

fn copy(
    src: &Path,
    dst: &Path,
    extra: Option<(&str, BTreeMap<String, String>)>,
    mut alter: impl FnMut(&str, u64, Vec<u8>) -> Option<Vec<u8>>,
) {
    let bag = Bag::open(src).unwrap();
    let mut w = BagWriter::create(dst).unwrap();
    let mut ids = Vec::new();
    for c in bag.channels() {
        ids.push(
            w.add_channel(
                &c.topic,
                &c.ros_type,
                &c.definition,
                c.offered_qos_profiles().unwrap_or("[]"),
            )
            .unwrap(),
        );
    }
    for m in bag.metadata() {
        w.add_metadata(&m.name, m.entries.clone()).unwrap();
    }
    if let Some((name, entries)) = extra {
        w.add_metadata(name, entries).unwrap();
    }
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for m in bag.messages() {
        let m = m.unwrap();
        let n = counts.entry(m.topic.to_string()).or_insert(0);
        let data = alter(&m.topic, *n, m.data.clone());
        *n += 1;
        if let Some(data) = data {
            w.write_raw(ids[m.channel], m.log_time_ns, m.publish_time_ns, &data)
                .unwrap();
        }
    }
    w.finish().unwrap();
}

/// `cdr` (a Float64MultiArray) with data[i] changed by one unit in the last place.
pub fn nudge_voltage(cdr: &[u8], i: usize) -> Vec<u8> {
    let mut v: Float64MultiArray = msgs::from_cdr(cdr).unwrap();
    v.data[i] = f64::from_bits(v.data[i].to_bits() + 1);
    msgs::to_cdr(&v).unwrap()
}
