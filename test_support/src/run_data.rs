//! The former in-memory plot data of a run (`load_run`): every joint state, reference and command
//! of the bag in memory, the oracle the streamed, thinned figure data (`bags::figures`) are
//! tested against.

use std::collections::HashMap;

use bags::error::{BagError, Result};
use bags::run::{
    end_point, link_lengths_from_metadata, run_channels, RunTopics, DEFAULT_LINK_LENGTHS,
};
use bags::Bag;
use msgs::{Float64MultiArray, JointState};

/// A joint-space sample: positions and velocities of the two joints, in the run's joint order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSample {
    /// Sample time (s): the header stamp, relative to the first state's stamp when stamps are
    /// wall-clock times (see [`RunData::time_origin_ns`]).
    pub t: f64,
    /// The header stamp (ns).
    pub stamp_ns: i64,
    /// Positions (rad).
    pub q: [f64; 2],
    /// Velocities (rad/s); NaN where the message has none.
    pub qdot: [f64; 2],
}

/// A state and the reference answered at the same stamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingSample {
    /// Sample time (s).
    pub t: f64,
    /// Measured joint positions q.
    pub q: [f64; 2],
    /// Desired joint positions q_d.
    pub q_d: [f64; 2],
    /// End point P(q), eq. (58).
    pub p: [f64; 2],
    /// Desired end point P_d = P(q_d).
    pub p_d: [f64; 2],
    /// |P_d − P| (m).
    pub error_norm: f64,
}

/// A commanded voltage vector.
#[derive(Clone, Debug, PartialEq)]
pub struct VoltageSample {
    /// Time (s) of the sample the command answers: the stamp of the latest state or reference
    /// logged before it (a Float64MultiArray has no stamp); the log time if there is none.
    pub t: f64,
    /// Log time (ns).
    pub log_time_ns: u64,
    /// Voltages (V), one per motor.
    pub v: Vec<f64>,
}

/// Everything the figures need from a bag.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RunData {
    /// Joint names, in the order of the arrays below.
    pub joint_names: Vec<String>,
    /// Link lengths used for eq. (58).
    pub link_lengths: [f64; 2],
    /// Stamp subtracted from every time (0 for simulation time).
    pub time_origin_ns: i64,
    /// Joint states in log order.
    pub states: Vec<JointSample>,
    /// References (q_d, q̇_d) in log order.
    pub references: Vec<JointSample>,
    /// States paired with the reference of the same stamp, by time; each stamp once.
    pub tracking: Vec<TrackingSample>,
    /// Commanded voltages in log order.
    pub voltages: Vec<VoltageSample>,
}

/// Stamps below this (about 3 years) are simulation time and are used as they are; larger ones
/// are wall-clock times and are shown relative to the first state.
const SIM_TIME_LIMIT_NS: i64 = 100_000_000 * 1_000_000_000;

/// Positions and velocities of `names` in `js`, by name; by index if `js` has no names.
fn pick(js: &JointState, names: &[String]) -> Option<([f64; 2], [f64; 2])> {
    let idx = match names {
        [a, b, ..] if !js.name.is_empty() => [js.index_of(a)?, js.index_of(b)?],
        _ => [0, 1],
    };
    let q = [*js.position.get(idx[0])?, *js.position.get(idx[1])?];
    let qd = [
        js.velocity.get(idx[0]).copied().unwrap_or(f64::NAN),
        js.velocity.get(idx[1]).copied().unwrap_or(f64::NAN),
    ];
    Some((q, qd))
}

/// Reads a run from a bag. `link_lengths` overrides the metadata; missing topics give empty
/// series, but a bag without joint states is an error.
pub fn load_run(bag: &Bag, topics: &RunTopics, link_lengths: Option<[f64; 2]>) -> Result<RunData> {
    let wanted = run_channels(bag, topics)?;
    let mut run = RunData {
        link_lengths: link_lengths
            .or_else(|| link_lengths_from_metadata(bag))
            .unwrap_or(DEFAULT_LINK_LENGTHS),
        ..RunData::default()
    };
    let bag_start = bag.start_time_ns().unwrap_or(0);
    let mut origin: Option<i64> = None;
    let mut last_stamp: Option<i64> = None;
    for m in bag.messages_on(&wanted)? {
        let m = m?;
        let topic: &str = &m.topic;
        if topic == topics.joint_states || topic == topics.reference {
            let js: JointState = m.decode()?;
            if run.joint_names.is_empty() && topic == topics.joint_states {
                if js.name.len() < 2 && js.position.len() < 2 {
                    return Err(BagError::MissingData(format!(
                        "{}: a two-link arm needs two joints, the message has {}",
                        topic,
                        js.position.len()
                    )));
                }
                run.joint_names = js.name.iter().take(2).cloned().collect();
            }
            let stamp = js.header.stamp.as_nanos();
            let o = *origin.get_or_insert(if stamp.abs() < SIM_TIME_LIMIT_NS {
                0
            } else {
                stamp
            });
            last_stamp = Some(stamp);
            let Some((q, qdot)) = pick(&js, &run.joint_names) else {
                continue;
            };
            let s = JointSample {
                t: (stamp - o) as f64 * 1e-9,
                stamp_ns: stamp,
                q,
                qdot,
            };
            if topic == topics.joint_states {
                run.states.push(s);
            } else {
                run.references.push(s);
            }
        } else {
            let v: Float64MultiArray = m.decode()?;
            let t = match (last_stamp, origin) {
                (Some(s), Some(o)) => (s - o) as f64 * 1e-9,
                _ => m.log_time_ns.saturating_sub(bag_start) as f64 * 1e-9,
            };
            run.voltages.push(VoltageSample {
                t,
                log_time_ns: m.log_time_ns,
                v: v.data,
            });
        }
    }
    run.time_origin_ns = origin.unwrap_or(0);
    let mut by_stamp: HashMap<i64, usize> = HashMap::with_capacity(run.references.len());
    for (i, r) in run.references.iter().enumerate() {
        by_stamp.entry(r.stamp_ns).or_insert(i);
    }
    for s in &run.states {
        if let Some(i) = by_stamp.remove(&s.stamp_ns) {
            let q_d = run.references[i].q;
            let p = end_point(s.q, run.link_lengths);
            let p_d = end_point(q_d, run.link_lengths);
            run.tracking.push(TrackingSample {
                t: s.t,
                q: s.q,
                q_d,
                p,
                p_d,
                error_norm: (p_d[0] - p[0]).hypot(p_d[1] - p[1]),
            });
        }
    }
    run.tracking.sort_by(|a, b| a.t.total_cmp(&b.t));
    Ok(run)
}
