//! Real-time tracking measured from the ground truth: every joint state the plant published (its
//! true state at the instant of its stamp) against the desired path q_d at that same instant.
//!
//! The controller stamps each `/rodr_controller/reference` with the ROS-time instant its q_d, q̇_d
//! are evaluated for. q_d at a state's stamp is the cubic Hermite interpolation of the two
//! references around it (exact at a reference's own stamp, O(Δt⁴) between them), so a state the
//! controller did not answer is still measured, and a controller whose time runs off the plant's
//! shows as error instead of being hidden by pairing. States outside the references' span are
//! left out (before the controller's first answer, after its last).
//!
//! The voltage of a row is the newest command the recorder had received before the next joint
//! state (the command in force over the period that follows), or the previous row's.

use std::collections::{BTreeMap, VecDeque};

use nalgebra::Vector2;

use crate::recorded::{self, Recorded};
use crate::stream::RunMsg;

/// One sample of a real-time run: t from the first reference's stamp, q, q_d at the same
/// instant, the command in force.
pub type Row = (f64, Vector2<f64>, Vector2<f64>, Vector2<f64>);

/// A reference as the interpolation needs it.
#[derive(Debug, Clone, Copy)]
struct Knot {
    stamp_ns: i64,
    q_rad: [f64; 2],
    qdot_radps: [f64; 2],
}

/// Cubic Hermite interpolation of q between knots `a` and `b` at `t_ns` (a ≤ t ≤ b).
fn hermite(a: &Knot, b: &Knot, t_ns: i64) -> [f64; 2] {
    let h = (b.stamp_ns - a.stamp_ns) as f64 * 1e-9;
    if h <= 0.0 {
        return a.q_rad;
    }
    let s = (t_ns - a.stamp_ns) as f64 * 1e-9 / h;
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    std::array::from_fn(|j| {
        h00 * a.q_rad[j] + h10 * h * a.qdot_radps[j] + h01 * b.q_rad[j] + h11 * h * b.qdot_radps[j]
    })
}

/// The references sorted by stamp, one per stamp (the newest wins).
fn knots(rec: &Recorded, joint_names: &[String]) -> Vec<Knot> {
    let mut knots: Vec<Knot> = rec
        .references
        .iter()
        .filter_map(|r| recorded::extract(joint_names, &r.msg).ok())
        .map(|m| Knot {
            stamp_ns: m.stamp_ns,
            q_rad: m.q_rad,
            qdot_radps: m.qdot_radps,
        })
        .collect();
    knots.sort_by_key(|k| k.stamp_ns);
    knots.dedup_by_key(|k| k.stamp_ns);
    knots
}

/// q_d at `t_ns`, or None outside the knots' span.
fn desired_at(knots: &[Knot], t_ns: i64) -> Option<[f64; 2]> {
    let i = knots.partition_point(|k| k.stamp_ns <= t_ns);
    let a = knots.get(i.checked_sub(1)?)?;
    if a.stamp_ns == t_ns {
        return Some(a.q_rad);
    }
    let b = knots.get(i)?;
    Some(hermite(a, b, t_ns))
}

/// Rows of a real-time run (see the module doc); the number of joint states left out goes to
/// `left_out`.
pub fn realtime_rows(rec: &Recorded, joint_names: &[String], left_out: &mut u64) -> Vec<Row> {
    let knots = knots(rec, joint_names);
    let Some(origin) = knots.first().map(|k| k.stamp_ns) else {
        *left_out += rec.states.len() as u64;
        return Vec::new();
    };
    let mut rows = Vec::with_capacity(rec.states.len());
    let mut vi = 0usize;
    let mut v_in_force: Option<Vector2<f64>> = None;
    for (i, s) in rec.states.iter().enumerate() {
        let next_log = rec.states.get(i + 1).map_or(u64::MAX, |n| n.log_time_ns);
        while let Some(v) = rec.voltages.get(vi).filter(|v| v.log_time_ns < next_log) {
            if let [v1, v2] = v.msg.data[..] {
                v_in_force = Some(Vector2::new(v1, v2));
            }
            vi += 1;
        }
        let m = recorded::extract(joint_names, &s.msg).ok();
        let q_d = m.and_then(|m| desired_at(&knots, m.stamp_ns));
        match (m, q_d, v_in_force) {
            (Some(m), Some(q_d), Some(v)) => rows.push((
                (m.stamp_ns - origin) as f64 * 1e-9,
                Vector2::from(m.q_rad),
                Vector2::from(q_d),
                v,
            )),
            _ => *left_out += 1,
        }
    }
    rows
}

/// The command in force as voltages stream in (log-time order): after every voltage logged
/// before a given time.
#[derive(Debug, Clone, Copy, Default)]
struct InForce {
    tail_ns: u64,
    before_tail: Option<Vector2<f64>>,
    at_tail: Option<Vector2<f64>>,
}

impl InForce {
    fn push(&mut self, log_time_ns: u64, data: &[f64]) {
        if log_time_ns > self.tail_ns {
            self.before_tail = self.at_tail;
            self.tail_ns = log_time_ns;
        }
        if let [v1, v2] = data[..] {
            self.at_tail = Some(Vector2::new(v1, v2));
        }
    }

    /// The command in force after every voltage logged strictly before `log_time_ns` (all seen so
    /// far are logged at or before it: the stream is in log-time order).
    fn before(&self, log_time_ns: u64) -> Option<Vector2<f64>> {
        if self.tail_ns < log_time_ns {
            self.at_tail
        } else {
            self.before_tail
        }
    }
}

/// A joint state waiting for its q_d (a reference after its stamp) and its command.
#[derive(Debug, Clone, Copy)]
struct Waiting {
    m: Option<recorded::Measured>,
    v: Option<Option<Vector2<f64>>>,
}

/// How far before the last measured state knots are kept (a later state stamped earlier still
/// finds its references), ns.
const KNOT_KEEP_NS: i64 = 1_000_000_000;

/// The real-time rows computed as the run streams in (see the module doc): the same rows as
/// [`realtime_rows`] with the references of a small window only. A state is measured once a
/// reference stamped after it has arrived, or once every recorded reference has.
#[derive(Debug, Clone)]
pub struct RealtimePairer {
    names: Vec<String>,
    knots: BTreeMap<i64, Knot>,
    origin: Option<i64>,
    newest_knot: Option<i64>,
    references_left: u64,
    waiting: VecDeque<Waiting>,
    in_force: InForce,
    left_out: u64,
    out_of_order: u64,
    peak_held: usize,
    tail: Option<UnansweredTail>,
}

/// The joint states stamped after the controller's last reference: the part of the run the
/// controller no longer answered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnansweredTail {
    /// The first reference's stamp (t = 0 of the rows), the last reference's and the last
    /// state's, ns.
    pub origin_ns: i64,
    pub last_reference_ns: i64,
    pub last_state_ns: i64,
    /// States stamped after the last reference.
    pub states: u64,
}

impl UnansweredTail {
    /// How long the plant ran on after the controller's last reference, s.
    pub fn span_s(&self) -> f64 {
        (self.last_state_ns - self.last_reference_ns) as f64 * 1e-9
    }

    /// A stamp as the rows' t, s.
    pub fn t_s(&self, stamp_ns: i64) -> f64 {
        (stamp_ns - self.origin_ns) as f64 * 1e-9
    }
}

impl RealtimePairer {
    /// For these joint names; `references` is how many references the bag holds.
    pub fn new(joint_names: &[String], references: u64) -> Self {
        RealtimePairer {
            names: joint_names.to_vec(),
            knots: BTreeMap::new(),
            origin: None,
            newest_knot: None,
            references_left: references,
            waiting: VecDeque::new(),
            in_force: InForce::default(),
            left_out: 0,
            out_of_order: 0,
            peak_held: 0,
            tail: None,
        }
    }

    /// Takes the next message of the run; rows that became complete go to `out`, in order.
    pub fn push(&mut self, msg: &RunMsg, out: &mut impl FnMut(Row)) {
        match msg {
            RunMsg::State(s) => {
                if let Some(prev) = self.waiting.back_mut().filter(|w| w.v.is_none()) {
                    prev.v = Some(self.in_force.before(s.log_time_ns));
                }
                let m = recorded::extract(&self.names, &s.msg).ok();
                self.waiting.push_back(Waiting { m, v: None });
            }
            RunMsg::Voltage(v) => self.in_force.push(v.log_time_ns, &v.msg.data),
            RunMsg::Reference(r) => {
                self.references_left = self.references_left.saturating_sub(1);
                if let Ok(m) = recorded::extract(&self.names, &r.msg) {
                    self.add_knot(m);
                }
            }
            RunMsg::Event(_) => {}
        }
        self.drain(false, out);
        let held = self.waiting.len() + self.knots.len();
        self.peak_held = self.peak_held.max(held);
    }

    /// The most states and references held at once (what the pairer's memory grows with).
    pub fn peak_held(&self) -> usize {
        self.peak_held
    }

    fn add_knot(&mut self, m: recorded::Measured) {
        let stamp = m.stamp_ns;
        if self.newest_knot.is_some_and(|n| stamp < n) {
            self.out_of_order += 1;
        }
        self.newest_knot = Some(self.newest_knot.map_or(stamp, |n| n.max(stamp)));
        self.origin = Some(self.origin.map_or(stamp, |o| o.min(stamp)));
        self.knots.entry(stamp).or_insert(Knot {
            stamp_ns: stamp,
            q_rad: m.q_rad,
            qdot_radps: m.qdot_radps,
        });
    }

    /// A live run has gone quiet (no message for a while; it may go on later): the waiting states
    /// that have a reference at or after their stamp are measured with the command in force now,
    /// as [`RealtimePairer::finish`] would; a state still without one keeps waiting (a lockstep
    /// run stalled before the controller's answer loses no row).
    pub fn flush_quiet(&mut self, out: &mut impl FnMut(Row)) {
        while let Some(w) = self.waiting.front().copied() {
            let answered = match w.m {
                None => true,
                Some(m) => self.newest_knot.is_some_and(|n| n >= m.stamp_ns),
            };
            if !answered {
                return;
            }
            self.waiting.pop_front();
            let v = w.v.unwrap_or(self.in_force.at_tail);
            self.measure(w.m, v, out);
        }
    }

    /// Measures the waiting states whose inputs are all known (`end`: the stream is over).
    fn drain(&mut self, end: bool, out: &mut impl FnMut(Row)) {
        let no_more_knots = end || self.references_left == 0;
        while let Some(w) = self.waiting.front().copied() {
            let v = match (w.v, end) {
                (Some(v), _) => v,
                (None, true) => self.in_force.at_tail,
                (None, false) => return,
            };
            let decided = match w.m {
                None => true,
                Some(m) => no_more_knots || self.newest_knot.is_some_and(|n| n > m.stamp_ns),
            };
            if !decided {
                return;
            }
            self.waiting.pop_front();
            self.measure(w.m, v, out);
        }
    }

    fn measure(
        &mut self,
        m: Option<recorded::Measured>,
        v: Option<Vector2<f64>>,
        out: &mut impl FnMut(Row),
    ) {
        let q_d = m.and_then(|m| self.desired_at(m.stamp_ns));
        match (m, q_d, v, self.origin) {
            (Some(m), Some(q_d), Some(v), Some(origin)) => {
                out((
                    (m.stamp_ns - origin) as f64 * 1e-9,
                    Vector2::from(m.q_rad),
                    Vector2::from(q_d),
                    v,
                ));
                self.forget_knots_before(m.stamp_ns - KNOT_KEEP_NS);
            }
            _ => {
                self.left_out += 1;
                self.note_tail(m);
            }
        }
    }

    /// A state left out for lying after the newest reference joins the unanswered tail.
    fn note_tail(&mut self, m: Option<recorded::Measured>) {
        let (Some(m), Some(last_ref)) = (m, self.newest_knot) else {
            return;
        };
        if m.stamp_ns <= last_ref {
            return;
        }
        let origin_ns = self.origin.unwrap_or(last_ref);
        let t = self.tail.get_or_insert(UnansweredTail {
            origin_ns,
            last_reference_ns: last_ref,
            last_state_ns: m.stamp_ns,
            states: 0,
        });
        t.states += 1;
        t.last_state_ns = t.last_state_ns.max(m.stamp_ns);
    }

    /// The states after the controller's last reference, if any.
    pub fn unanswered_tail(&self) -> Option<UnansweredTail> {
        self.tail
    }

    fn desired_at(&self, t_ns: i64) -> Option<[f64; 2]> {
        let (_, a) = self.knots.range(..=t_ns).next_back()?;
        if a.stamp_ns == t_ns {
            return Some(a.q_rad);
        }
        let (_, b) = self.knots.range(t_ns + 1..).next()?;
        Some(hermite(a, b, t_ns))
    }

    /// Drops knots before the last one at or before `t_ns` (kept: it brackets later states).
    fn forget_knots_before(&mut self, t_ns: i64) {
        let Some((&keep, _)) = self.knots.range(..=t_ns).next_back() else {
            return;
        };
        if self.knots.len() > 64 && self.knots.first_key_value().is_some_and(|(&k, _)| k < keep) {
            self.knots = self.knots.split_off(&keep);
        }
    }

    /// The rows still waiting, at the end of the stream.
    pub fn finish(&mut self, out: &mut impl FnMut(Row)) {
        self.drain(true, out);
    }

    /// Joint states left out (see [`realtime_rows`]).
    pub fn left_out(&self) -> u64 {
        self.left_out
    }

    /// References that arrived stamped before an earlier-arrived one: the window assumes they
    /// come in stamp order (the controller stamps them so), so such a bag may differ from
    /// [`realtime_rows`].
    pub fn out_of_order(&self) -> u64 {
        self.out_of_order
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn knot(t_s: f64, f: impl Fn(f64) -> (f64, f64)) -> Knot {
        let (q, qd) = f(t_s);
        Knot {
            stamp_ns: (t_s * 1e9).round() as i64,
            q_rad: [q, -q],
            qdot_radps: [qd, -qd],
        }
    }

    #[test]
    fn hermite_is_exact_at_knots_and_close_between() {
        let path = |t: f64| ((2.0 * t).sin(), 2.0 * (2.0 * t).cos());
        let knots: Vec<Knot> = (0..100).map(|i| knot(i as f64 * 1e-3, path)).collect();
        assert_eq!(desired_at(&knots, knots[7].stamp_ns), Some(knots[7].q_rad));
        let t = 0.0305;
        let q = desired_at(&knots, (t * 1e9) as i64).expect("inside the span");
        assert!(
            (q[0] - path(t).0).abs() < 1e-12,
            "{} vs {}",
            q[0],
            path(t).0
        );
        assert!((q[1] + path(t).0).abs() < 1e-12);
        assert_eq!(desired_at(&knots, -1), None);
        assert_eq!(desired_at(&knots, knots[99].stamp_ns + 1), None);
    }
}
