//! The listening half of the driver check: what a hardware driver's `/joint_states` say about it
//! against the driver contract (README, "Putting it on your robot"), from the samples alone. Pure:
//! the caller records each sample with the time this host's clock read when it arrived, and
//! passes them in; nothing here reads a clock or the network.
//!
//! - [`names`]: the controller's `joint_names` against the message's (missing, extra, order);
//! - [`timing`]: the sample period and its jitter, from the stamps and from the arrivals,
//!   against σ, and the stamps against this host's clock (the controller compares them with its
//!   own: a driver stamping with another clock makes every state look stale or from the future);
//! - [`values`]: non-finite or missing positions and velocities, and the velocity against the
//!   derivative of the position (catches degrees for radians, a sign flip, a velocity taken from
//!   the other joint).
//!
//! Every check gives a [`Finding`] with a [`Verdict`] and the measured figure.

pub mod contract;
pub mod excited;
pub mod exciter;
pub mod fit;
pub mod limits;
pub mod names;
pub mod params_file;
pub mod response;
pub mod stats;
pub mod timing;
pub mod values;

use serde::Serialize;

/// How a check came out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// As the contract requires.
    Pass,
    /// Works, but not as well as it could (the figure says what).
    Warn,
    /// The controller cannot work with this (or not safely).
    Fail,
}

impl Verdict {
    /// `pass`, `warn` or `fail`, as `--json` writes it.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Warn => "warn",
            Verdict::Fail => "fail",
        }
    }
}

/// One check's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// The check, e.g. `joint_names`, `period`, `stamp_offset`, `velocity_scale`.
    pub check: &'static str,
    /// Its verdict.
    pub verdict: Verdict,
    /// The measured figure and what it means, in words.
    pub detail: String,
}

impl Finding {
    pub fn new(check: &'static str, verdict: Verdict, detail: String) -> Self {
        Finding {
            check,
            verdict,
            detail,
        }
    }
}

/// One `/joint_states` sample as the driver sent it, with the host time it arrived at.
#[derive(Debug, Clone, PartialEq)]
pub struct Received {
    /// `header.stamp`, ns.
    pub stamp_ns: i64,
    /// This host's clock (ROS time, the clock the controller reads) when it arrived, ns.
    pub arrival_ns: i64,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
}

/// All the listening checks on `samples` for a controller with these `joint_names` and σ.
pub fn listen_findings(samples: &[Received], joint_names: &[String], sigma_s: f64) -> Vec<Finding> {
    let Some(first) = samples.first() else {
        return vec![Finding::new(
            "samples",
            Verdict::Fail,
            "no joint state received".to_owned(),
        )];
    };
    let mut out = vec![names::check(joint_names, &first.name)];
    out.extend(timing::check(samples, sigma_s));
    out.extend(values::check(samples, joint_names));
    out
}

/// The worst verdict of `findings` (a pass when there are none).
pub fn overall(findings: &[Finding]) -> Verdict {
    findings
        .iter()
        .map(|f| f.verdict)
        .max()
        .unwrap_or(Verdict::Pass)
}

/// The exit status of the check: 0 all pass, 1 a warning, 2 a failure.
pub fn exit_status(findings: &[Finding]) -> i32 {
    match overall(findings) {
        Verdict::Pass => 0,
        Verdict::Warn => 1,
        Verdict::Fail => 2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(names: &[&str], stamp_offset_ns: i64) -> Vec<Received> {
        (0..1000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                Received {
                    stamp_ns: 5_000_000_000 + k * 1_000_000 + stamp_offset_ns,
                    arrival_ns: 5_000_000_000 + k * 1_000_000 + 150_000,
                    name: names.iter().map(|n| n.to_string()).collect(),
                    position: vec![t.sin(), 0.5 * t.cos()],
                    velocity: vec![t.cos(), -0.5 * t.sin()],
                }
            })
            .collect()
    }

    #[test]
    fn the_listening_checks_together_and_the_exit_status() {
        let joints = vec!["joint1".to_string(), "joint2".to_string()];
        let good = listen_findings(&run(&["joint1", "joint2"], 0), &joints, 0.001);
        assert_eq!(overall(&good), Verdict::Pass, "{good:?}");
        assert_eq!(exit_status(&good), 0);
        let checks: Vec<&str> = good.iter().map(|f| f.check).collect();
        assert_eq!(
            checks,
            [
                "joint_names",
                "period",
                "arrivals",
                "stamps_monotonic",
                "stamp_offset",
                "values",
                "velocity",
                "velocity"
            ]
        );
        let swapped = listen_findings(&run(&["joint1", "gripper"], 0), &joints, 0.001);
        assert_eq!(exit_status(&swapped), 2, "{swapped:?}");
        let other_clock =
            listen_findings(&run(&["joint1", "joint2"], -3_000_000_000), &joints, 0.001);
        assert_eq!(exit_status(&other_clock), 2, "{other_clock:?}");
        let none = listen_findings(&[], &joints, 0.001);
        assert_eq!((none.len(), exit_status(&none)), (1, 2));
        let json = serde_json::to_string(&good[0]).unwrap_or_default();
        assert!(json.contains("\"verdict\":\"pass\""), "{json}");
        for v in [Verdict::Pass, Verdict::Warn, Verdict::Fail] {
            let as_json = serde_json::to_value(v).unwrap_or_default();
            assert_eq!(as_json.as_str(), Some(v.name()));
        }
    }
}
