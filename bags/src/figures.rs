//! What the figures need from a run, read as a stream and thinned to what a figure can show:
//! memory depends on the figure's size, not the run's length.
//!
//! - Time series (figs. 3 and 4): [`Decimator`], min/max decimation into a fixed number of
//!   columns (at least one per pixel column of the figure) over a time range that doubles as the
//!   run goes on: each column keeps its first, lowest, highest and last point, so a spike
//!   anywhere stays visible and the line is drawn through the points in time order.
//! - The x-y path (fig. 2): [`PathThinner`], a point is kept only when it enters a grid cell
//!   (finer than a pixel) the path has not visited yet, and drawn as polylines through the kept
//!   points; a path that goes round the same loop every period keeps one loop's worth of
//!   points, and a path that leaves it shows where.
//!
//! The data are those of `test_support::run_data::load_run` (the former in-memory plot data): joint states and references from their
//! stamps (relative to the first when they are wall-clock times), states paired with the
//! reference of the same stamp (each stamp once), commands at the stamp of the latest state or
//! reference logged before them.

use std::collections::{HashMap, HashSet, VecDeque};

use msgs::{Float64MultiArray, JointState};

use crate::error::{BagError, Result};
use crate::reader::Bag;
use crate::run::{end_point, link_lengths_from_metadata, RunTopics, DEFAULT_LINK_LENGTHS};

/// Columns of a [`Decimator`]: more than the widest figure's plot area has pixels, after the
/// range doubled (at least half the columns are in use).
pub const COLUMNS: usize = 2048;

/// First, lowest, highest and last point of one column.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Column {
    first: (f64, f64),
    low: (f64, f64),
    high: (f64, f64),
    last: (f64, f64),
}

impl Column {
    fn new(p: (f64, f64)) -> Self {
        Column {
            first: p,
            low: p,
            high: p,
            last: p,
        }
    }

    fn add(&mut self, p: (f64, f64)) {
        if p.0 < self.first.0 {
            self.first = p;
        }
        if p.0 >= self.last.0 {
            self.last = p;
        }
        if p.1 < self.low.1 {
            self.low = p;
        }
        if p.1 > self.high.1 {
            self.high = p;
        }
    }

    fn merge(&mut self, o: &Column) {
        for p in [o.first, o.low, o.high, o.last] {
            self.add(p);
        }
    }
}

/// Min/max decimation of a time series (see the module doc).
#[derive(Debug, Clone, Default)]
pub struct Decimator {
    lo: f64,
    width: f64,
    columns: Vec<Option<Column>>,
    count: u64,
    y_range: Option<(f64, f64)>,
    t_range: Option<(f64, f64)>,
}

/// The first column width, s (doubled as needed).
const FIRST_WIDTH: f64 = 1e-6;

impl Decimator {
    /// An empty series.
    pub fn new() -> Self {
        Decimator::default()
    }

    /// Adds a point; non-finite ones are left out (a figure cannot draw them).
    pub fn push(&mut self, t: f64, y: f64) {
        if !(t.is_finite() && y.is_finite()) {
            return;
        }
        if self.columns.is_empty() {
            self.lo = t;
            self.width = FIRST_WIDTH;
            self.columns = vec![None; COLUMNS];
        }
        while t < self.lo {
            self.grow(true);
        }
        while t >= self.lo + COLUMNS as f64 * self.width {
            self.grow(false);
        }
        let i = (((t - self.lo) / self.width) as usize).min(COLUMNS - 1);
        match &mut self.columns[i] {
            Some(c) => c.add((t, y)),
            slot => *slot = Some(Column::new((t, y))),
        }
        self.count += 1;
        let (a, b) = self.y_range.unwrap_or((y, y));
        self.y_range = Some((a.min(y), b.max(y)));
        let (a, b) = self.t_range.unwrap_or((t, t));
        self.t_range = Some((a.min(t), b.max(t)));
    }

    /// Doubles the column width, the range growing to the left or to the right.
    fn grow(&mut self, left: bool) {
        let old = std::mem::replace(&mut self.columns, vec![None; COLUMNS]);
        let shift = if left { COLUMNS / 2 } else { 0 };
        if left {
            self.lo -= COLUMNS as f64 * self.width;
        }
        self.width *= 2.0;
        for (i, c) in old.into_iter().enumerate() {
            let Some(c) = c else { continue };
            match &mut self.columns[shift + i / 2] {
                Some(d) => d.merge(&c),
                slot => *slot = Some(c),
            }
        }
    }

    /// The points to draw, in time order.
    pub fn points(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        for c in self.columns.iter().flatten() {
            let mut pts = [c.first, c.low, c.high, c.last];
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            for p in pts {
                if out.last() != Some(&p) {
                    out.push(p);
                }
            }
        }
        out
    }

    /// Points pushed (finite ones).
    pub fn len(&self) -> u64 {
        self.count
    }

    /// True if no point was pushed.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Lowest and highest value pushed.
    pub fn y_range(&self) -> Option<(f64, f64)> {
        self.y_range
    }

    /// Earliest and latest time pushed.
    pub fn t_range(&self) -> Option<(f64, f64)> {
        self.t_range
    }
}

/// Cells across the path's bounding box (a figure of 800 pixels: below a pixel each).
pub const PATH_CELLS: f64 = 1024.0;

/// Thinning of an x-y path (see the module doc).
#[derive(Debug, Clone, Default)]
pub struct PathThinner {
    cell: f64,
    seen: HashSet<(i64, i64)>,
    runs: Vec<Vec<(f64, f64)>>,
    previous: Option<(f64, f64)>,
    previous_kept: bool,
    current: Option<(i64, i64)>,
    bbox: Option<(f64, f64, f64, f64)>,
    count: u64,
}

impl PathThinner {
    /// An empty path.
    pub fn new() -> Self {
        PathThinner {
            cell: 1e-9,
            ..PathThinner::default()
        }
    }

    /// Adds the next point of the path; non-finite ones are left out.
    pub fn push(&mut self, x: f64, y: f64) {
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        self.count += 1;
        let (x0, x1, y0, y1) = self.bbox.unwrap_or((x, x, y, y));
        let bbox = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        self.bbox = Some(bbox);
        let span = (bbox.1 - bbox.0).max(bbox.3 - bbox.2);
        if span > self.cell * PATH_CELLS {
            while span > self.cell * PATH_CELLS {
                self.cell *= 2.0;
            }
            self.seen.clear(); // coarser cells: every cell is new again
            self.current = None;
        }
        let cell = (
            (x / self.cell).floor() as i64,
            (y / self.cell).floor() as i64,
        );
        if self.current == Some(cell) {
            // Still in the cell of the point before: nothing new (a run goes on from there).
            self.previous = Some((x, y));
            return;
        }
        self.current = Some(cell);
        if self.seen.insert(cell) {
            if !self.previous_kept {
                self.runs.push(self.previous.into_iter().collect());
            }
            if let Some(run) = self.runs.last_mut() {
                run.push((x, y));
            }
            self.previous_kept = true;
        } else {
            self.previous_kept = false;
        }
        self.previous = Some((x, y));
    }

    /// The pieces of path to draw, each a polyline in time order.
    pub fn runs(&self) -> &[Vec<(f64, f64)>] {
        &self.runs
    }

    /// Points kept.
    pub fn kept(&self) -> usize {
        self.runs.iter().map(Vec::len).sum()
    }

    /// Points pushed (finite ones).
    pub fn len(&self) -> u64 {
        self.count
    }

    /// True if no point was pushed.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// (x0, x1, y0, y1) of every point pushed.
    pub fn bbox(&self) -> Option<(f64, f64, f64, f64)> {
        self.bbox
    }
}

/// Stamps below this (about 3 years) are simulation time and are used as they are; larger ones
/// are wall-clock times and are shown relative to the first state.
const SIM_TIME_LIMIT_NS: i64 = 100_000_000 * 1_000_000_000;

/// How long (receive time) a state waits for the reference of its stamp, and a reference for
/// its state, ns.
const PAIR_WINDOW_NS: u64 = 10_000_000_000;

/// States and references waiting for their partner of the same stamp, for [`PAIR_WINDOW_NS`].
#[derive(Debug, Clone, Default)]
struct StampPairs {
    states: HashMap<i64, (f64, [f64; 2])>,
    references: HashMap<i64, [f64; 2]>,
    references_seen: HashSet<i64>,
    expiry: VecDeque<(u64, i64)>,
}

impl StampPairs {
    fn expire(&mut self, now_ns: u64) {
        while let Some(&(t, stamp)) = self.expiry.front() {
            if t.saturating_add(PAIR_WINDOW_NS) >= now_ns {
                break;
            }
            self.expiry.pop_front();
            self.states.remove(&stamp);
            self.references.remove(&stamp);
            self.references_seen.remove(&stamp);
        }
    }

    /// A state at `t`: its q_d if its reference came already.
    fn state(&mut self, log_ns: u64, stamp: i64, t: f64, q: [f64; 2]) -> Option<[f64; 2]> {
        self.expire(log_ns);
        if let Some(q_d) = self.references.remove(&stamp) {
            return Some(q_d);
        }
        if !self.references_seen.contains(&stamp) && !self.states.contains_key(&stamp) {
            self.states.insert(stamp, (t, q));
            self.expiry.push_back((log_ns, stamp));
        }
        None
    }

    /// A reference: the state waiting for it (t, q), if any. Only a stamp's first reference
    /// counts.
    fn reference(&mut self, log_ns: u64, stamp: i64, q_d: [f64; 2]) -> Option<(f64, [f64; 2])> {
        self.expire(log_ns);
        if !self.references_seen.insert(stamp) {
            return None;
        }
        self.expiry.push_back((log_ns, stamp));
        if let Some(s) = self.states.remove(&stamp) {
            return Some(s);
        }
        self.references.insert(stamp, q_d);
        None
    }
}

/// Everything the figures draw, thinned (see the module doc).
#[derive(Debug, Clone, Default)]
pub struct RunFigures {
    /// Link lengths used for eq. (58).
    pub link_lengths: [f64; 2],
    /// Joint names, from the first joint state.
    pub joint_names: Vec<String>,
    /// The end point of the first joint state.
    pub start: Option<(f64, f64)>,
    /// End-point path P of the joint states.
    pub actual: PathThinner,
    /// Desired path P_d of the references.
    pub desired: PathThinner,
    /// |P_d − P| of states paired with the reference of the same stamp, over time.
    pub error: Decimator,
    /// The smallest positive |P_d − P| (the log scale's floor).
    pub error_min_positive: Option<f64>,
    /// One series per motor voltage.
    pub voltages: Vec<Decimator>,
    /// Commands read.
    pub commands: u64,
    origin: Option<i64>,
    last_stamp: Option<i64>,
    pairs: StampPairs,
}

/// Positions of `names` in `js`, by name; by index if `js` has no names.
fn pick(js: &JointState, names: &[String]) -> Option<[f64; 2]> {
    let idx = match names {
        [a, b, ..] if !js.name.is_empty() => [js.index_of(a)?, js.index_of(b)?],
        _ => [0, 1],
    };
    Some([*js.position.get(idx[0])?, *js.position.get(idx[1])?])
}

impl RunFigures {
    /// Reads `bag` once, as a stream. `link_lengths` overrides the metadata; missing topics give
    /// empty figures, but a bag without joint states is an error.
    pub fn read(bag: &Bag, topics: &RunTopics, link_lengths: Option<[f64; 2]>) -> Result<Self> {
        let wanted = crate::run::run_channels(bag, topics)?;
        let mut f = RunFigures {
            link_lengths: link_lengths
                .or_else(|| link_lengths_from_metadata(bag))
                .unwrap_or(DEFAULT_LINK_LENGTHS),
            actual: PathThinner::new(),
            desired: PathThinner::new(),
            ..RunFigures::default()
        };
        let bag_start = bag.start_time_ns().unwrap_or(0);
        for m in bag.messages_on(&wanted)? {
            let m = m?;
            let topic: &str = &m.topic;
            if topic == topics.joint_states || topic == topics.reference {
                let state = topic == topics.joint_states;
                f.joint_state(m.log_time_ns, &m.decode()?, state, topic)?;
            } else {
                f.command(m.log_time_ns.saturating_sub(bag_start), &m.decode()?);
            }
        }
        Ok(f)
    }

    fn joint_state(
        &mut self,
        log_ns: u64,
        js: &JointState,
        state: bool,
        topic: &str,
    ) -> Result<()> {
        if self.joint_names.is_empty() && state {
            if js.name.len() < 2 && js.position.len() < 2 {
                return Err(BagError::MissingData(format!(
                    "{topic}: a two-link arm needs two joints, the message has {}",
                    js.position.len()
                )));
            }
            self.joint_names = js.name.iter().take(2).cloned().collect();
        }
        let stamp = js.header.stamp.as_nanos();
        let origin = *self
            .origin
            .get_or_insert(if stamp.abs() < SIM_TIME_LIMIT_NS {
                0
            } else {
                stamp
            });
        self.last_stamp = Some(stamp);
        let Some(q) = pick(js, &self.joint_names) else {
            return Ok(());
        };
        let t = (stamp - origin) as f64 * 1e-9;
        let p = end_point(q, self.link_lengths);
        if state {
            self.start.get_or_insert((p[0], p[1]));
            self.actual.push(p[0], p[1]);
            if let Some(q_d) = self.pairs.state(log_ns, stamp, t, q) {
                self.tracking(t, q, q_d);
            }
        } else {
            self.desired.push(p[0], p[1]);
            if let Some((t_state, q_state)) = self.pairs.reference(log_ns, stamp, q) {
                self.tracking(t_state, q_state, q);
            }
        }
        Ok(())
    }

    fn tracking(&mut self, t: f64, q: [f64; 2], q_d: [f64; 2]) {
        let (p, p_d) = (
            end_point(q, self.link_lengths),
            end_point(q_d, self.link_lengths),
        );
        let e = (p_d[0] - p[0]).hypot(p_d[1] - p[1]);
        if e > 0.0 && e.is_finite() {
            self.error_min_positive = Some(self.error_min_positive.map_or(e, |m| m.min(e)));
        }
        self.error.push(t, e);
    }

    fn command(&mut self, since_start_ns: u64, v: &Float64MultiArray) {
        let t = match (self.last_stamp, self.origin) {
            (Some(s), Some(o)) => (s - o) as f64 * 1e-9,
            _ => since_start_ns as f64 * 1e-9,
        };
        if self.voltages.len() < v.data.len() {
            self.voltages.resize_with(v.data.len(), Decimator::new);
        }
        for (d, x) in self.voltages.iter_mut().zip(&v.data) {
            d.push(t, *x);
        }
        self.commands += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_a_spike_and_a_bounded_number_of_points() {
        let mut d = Decimator::new();
        let n = 2_000_000u64;
        for k in 0..n {
            let t = k as f64 * 1e-3;
            let y = if k == 1_234_567 { 5.0 } else { (t * 0.3).sin() };
            d.push(t, y);
        }
        let pts = d.points();
        assert!(pts.len() <= 4 * COLUMNS, "{}", pts.len());
        assert!(pts.len() >= COLUMNS, "at least one point per column in use");
        assert!(pts.contains(&(1234.567, 5.0)), "the spike is drawn");
        assert!(pts.windows(2).all(|w| w[0].0 <= w[1].0), "in time order");
        let (lo, hi) = d.y_range().unwrap_or_default();
        assert!((lo + 1.0).abs() < 1e-6 && hi == 5.0, "{lo} {hi}");
        assert_eq!(d.t_range(), Some((0.0, (n - 1) as f64 * 1e-3)));
        assert_eq!(pts[0], (0.0, 0.0));
    }

    #[test]
    fn decimation_grows_to_the_left_too() {
        let mut d = Decimator::new();
        for t in [10.0, 9.0, -5.0, 3.0, 100.0, f64::NAN] {
            d.push(t, t);
        }
        assert_eq!(d.len(), 5);
        let ts: Vec<f64> = d.points().iter().map(|p| p.0).collect();
        assert_eq!(ts, vec![-5.0, 3.0, 9.0, 10.0, 100.0]);
    }

    fn circles(loops: u64, excursion: Option<u64>) -> PathThinner {
        let mut p = PathThinner::new();
        for k in 0..loops * 20_000 {
            let a = k as f64 / 20_000.0 * std::f64::consts::TAU;
            let r = if Some(k) == excursion { 1.5 } else { 1.0 };
            p.push(r * a.cos(), r * a.sin());
        }
        p
    }

    #[test]
    fn a_path_round_the_same_loop_keeps_one_loop_and_an_excursion() {
        let (ten, hundred) = (circles(10, None), circles(100, None));
        assert_eq!(hundred.len(), 2_000_000);
        // A circle 512 to 1024 cells wide passes a few thousand of them (counted again at each
        // coarsening while the first loop widens the box), once.
        assert!(ten.kept() < 16_000, "{}", ten.kept());
        assert_eq!(ten.kept(), hundred.kept(), "more loops keep no more points");
        let p = circles(100, Some(1_500_010));
        let far = p.runs().iter().flatten().any(|&(x, y)| x.hypot(y) > 1.4);
        assert!(far, "the excursion is drawn");
        assert!(p.kept() < 2 * 16_000, "{}", p.kept());
    }
}
