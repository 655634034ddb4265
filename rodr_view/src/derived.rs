//! The derived channels a user plots: the end-point error and its parts, the path and q_d. Each
//! joint state is paired with the controller's reference at its stamp by
//! [`bags::ground_truth::RealtimePairer`], the pairing of `rodr-bag report` (in lockstep the
//! reference carries the state's stamp, so q_d is that reference exactly); the error is
//! P(q_d) − P(q) with P the plant's forward kinematics, as in the report's summary.

use arm_plant_sim::kinematics;
use bags::ground_truth::RealtimePairer;
use bags::stream::RunMsg;
use nalgebra::Vector2;
use serde::Serialize;

/// One paired sample, as the `/rodr_view/error` channel sends it (JSON).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorSample {
    /// Time since the first reference, s.
    pub t_s: f64,
    /// P(q_d) − P(q): x, y and the norm, m.
    pub e_x_m: f64,
    pub e_y_m: f64,
    pub norm_m: f64,
    /// log10 of the norm (the paper's figures plot the error on a log scale; a plot of this
    /// field is one in any viewer).
    pub log10_norm: f64,
    /// The end point P(q) and the desired P(q_d), m.
    pub p_m: [f64; 2],
    pub p_d_m: [f64; 2],
    /// The measured and desired joint positions, rad; the command in force, V.
    pub q_rad: [f64; 2],
    pub q_d_rad: [f64; 2],
    pub v_v: [f64; 2],
    /// The controller's voltage limit as [−limit, +limit], V (to plot beside the commands).
    pub voltage_limits_v: [f64; 2],
}

/// The JSON schema of [`ErrorSample`] (the channel's `jsonschema`).
pub const ERROR_SCHEMA: &str = r#"{"type":"object","properties":{"t_s":{"type":"number"},"e_x_m":{"type":"number"},"e_y_m":{"type":"number"},"norm_m":{"type":"number"},"log10_norm":{"type":"number"},"p_m":{"type":"array","items":{"type":"number"}},"p_d_m":{"type":"array","items":{"type":"number"}},"q_rad":{"type":"array","items":{"type":"number"}},"q_d_rad":{"type":"array","items":{"type":"number"}},"v_v":{"type":"array","items":{"type":"number"}},"voltage_limits_v":{"type":"array","items":{"type":"number"}}}}"#;

/// The pairing of a run as it streams in.
#[derive(Debug, Clone)]
pub struct Derived {
    pairer: RealtimePairer,
    joint_names: Vec<String>,
    link_length_m: [f64; 2],
    voltage_limit_v: f64,
}

impl Derived {
    /// For the controller's joint names and voltage limit and the plant's link lengths.
    pub fn new(joint_names: &[String], link_length_m: [f64; 2], voltage_limit_v: f64) -> Derived {
        Derived {
            // A live run never says how many references are still to come.
            pairer: RealtimePairer::new(joint_names, u64::MAX),
            joint_names: joint_names.to_vec(),
            link_length_m,
            voltage_limit_v,
        }
    }

    /// Forgets the run so far (a seek in a bag).
    pub fn reset(&mut self) {
        *self = Derived::new(&self.joint_names, self.link_length_m, self.voltage_limit_v);
    }

    /// The controller's limit changed (it may be lowered while running).
    pub fn set_voltage_limit(&mut self, v: f64) {
        self.voltage_limit_v = v;
    }

    /// A live run has gone quiet: the samples already answered go out with the command in force
    /// (see [`RealtimePairer::flush_quiet`]); the pairing goes on if the run does.
    pub fn flush_quiet(&mut self, out: &mut impl FnMut(ErrorSample)) {
        let (l, lim) = (self.link_length_m, self.voltage_limit_v);
        self.pairer.flush_quiet(&mut |(t, q, q_d, v)| {
            out(sample(l, lim, t, &q, &q_d, &v));
        });
    }

    /// A bag's end: the samples still waiting for a later message are completed with what is
    /// known, and the pairing starts afresh.
    pub fn finish(&mut self, out: &mut impl FnMut(ErrorSample)) {
        let (l, lim) = (self.link_length_m, self.voltage_limit_v);
        self.pairer.finish(&mut |(t, q, q_d, v)| {
            out(sample(l, lim, t, &q, &q_d, &v));
        });
        self.reset();
    }

    /// Takes the next message; the samples it completed go to `out`, in order.
    pub fn push(&mut self, msg: &RunMsg, out: &mut impl FnMut(ErrorSample)) {
        let (l, lim) = (self.link_length_m, self.voltage_limit_v);
        self.pairer.push(msg, &mut |(t, q, q_d, v)| {
            out(sample(l, lim, t, &q, &q_d, &v));
        });
    }
}

fn sample(
    l: [f64; 2],
    limit_v: f64,
    t_s: f64,
    q: &Vector2<f64>,
    q_d: &Vector2<f64>,
    v: &Vector2<f64>,
) -> ErrorSample {
    let p = kinematics::forward(l, q);
    let p_d = kinematics::forward(l, q_d);
    let e = p_d - p;
    ErrorSample {
        t_s,
        e_x_m: e[0],
        e_y_m: e[1],
        norm_m: e.norm(),
        log10_norm: e.norm().log10(),
        p_m: [p[0], p[1]],
        p_d_m: [p_d[0], p_d[1]],
        q_rad: [q[0], q[1]],
        q_d_rad: [q_d[0], q_d[1]],
        v_v: [v[0], v[1]],
        voltage_limits_v: [-limit_v, limit_v],
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use bags::stream::Logged;
    use msgs::{Float64MultiArray, Header, JointState, Time};

    fn js(stamp_ns: i64, q: [f64; 2]) -> JointState {
        JointState {
            header: Header::new(Time::from_nanos(stamp_ns), ""),
            name: vec!["joint1".into(), "joint2".into()],
            position: q.to_vec(),
            velocity: vec![0.0, 0.0],
            effort: vec![],
        }
    }

    fn at<T>(t: u64, msg: T) -> Logged<T> {
        Logged {
            log_time_ns: t,
            publish_time_ns: t,
            msg,
        }
    }

    /// Sample k of a lockstep run: the state, then the controller's reference and command.
    fn sample_k(d: &mut Derived, k: i64, answered: bool, out: &mut Vec<ErrorSample>) {
        let stamp = k * 1_000_000;
        let t = 10 * k as u64 + 1;
        let q = [0.1 * k as f64, 0.2];
        d.push(&RunMsg::State(at(t, js(stamp, q))), &mut |s| out.push(s));
        if answered {
            let r = js(stamp, [0.1 * k as f64 + 0.01, 0.2]);
            d.push(&RunMsg::Reference(at(t + 1, r)), &mut |s| out.push(s));
            let v = Float64MultiArray {
                data: vec![k as f64, -(k as f64)],
                ..Default::default()
            };
            d.push(&RunMsg::Voltage(at(t + 2, v)), &mut |s| out.push(s));
        }
    }

    #[test]
    fn a_quiet_run_sends_what_is_answered_and_keeps_what_is_not() {
        let names = ["joint1".to_owned(), "joint2".to_owned()];
        let mut d = Derived::new(&names, [1.0, 1.0], 40.0);
        let mut out = Vec::new();
        for k in 0..3 {
            sample_k(&mut d, k, true, &mut out);
        }
        // The last answered state waits for a later message.
        assert_eq!(out.len(), 2);
        sample_k(&mut d, 3, false, &mut out);
        d.flush_quiet(&mut |s| out.push(s));
        assert_eq!(out.len(), 3, "the answered states, not the stalled one");
        assert_eq!(out[2].v_v, [2.0, -2.0], "state 2 with its own command");
        // The answer to the stalled state comes later: the run goes on.
        let r = js(3_000_000, [0.31, 0.2]);
        d.push(&RunMsg::Reference(at(40, r)), &mut |s| out.push(s));
        d.flush_quiet(&mut |s| out.push(s));
        assert_eq!(out.len(), 4);
        assert!((out[3].q_d_rad[0] - 0.31).abs() < 1e-12);
        assert!((out[3].t_s - 0.003).abs() < 1e-12);
        assert!(out
            .iter()
            .all(|s| (s.norm_m - (s.e_x_m.hypot(s.e_y_m))).abs() < 1e-15));
        assert_eq!(out[0].voltage_limits_v, [-40.0, 40.0]);
    }
}
