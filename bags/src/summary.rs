//! The run summary of DESIGN.md in one pass with bounded state: the figures of
//! [`closed_loop::run_summary::SummaryBuilder`] (the offline runner's code, which keeps every
//! sample), computed as samples arrive. Maxima, counts, the settle time and the RMS voltage step
//! are running values; the last-period maximum keeps a window of the last trajectory period
//! only, as a monotone queue (a sample whose error a later one equals or exceeds can never be the
//! maximum of a window that ends later). The period may shrink at the end (it is capped at the
//! run's duration, known only then): any period up to the one given at the start is exact.
//!
//! Exactness assumes sample times that do not go back (lockstep: k increases; real time: the
//! plant's stamps in receive order); samples that do are counted ([`StreamingSummary::times_went_back`]).

use std::collections::VecDeque;

use arm_plant_sim::kinematics;
use closed_loop::run_summary::{
    RunInfo, RunSummary, AFTER_S, SETTLE_THRESHOLD_M, VOLTAGE_STEP_AFTER_S,
};
use nalgebra::Vector2;

/// x ≥ threshold, with NaN counting as above (as the summary builder counts it).
fn at_or_above(x: f64, threshold: f64) -> bool {
    x >= threshold || x.is_nan()
}

/// Running voltage figures.
#[derive(Debug, Clone, Default)]
struct Voltages {
    max: [f64; 2],
    step_sq: [f64; 2],
    step_n: u64,
    saturated: u64,
    saturated_after_1s: u64,
    prev: Option<Vector2<f64>>,
}

impl Voltages {
    fn push(&mut self, t_s: f64, v: &Vector2<f64>, limit_v: f64) {
        let mut sat = false;
        for (max, v) in self.max.iter_mut().zip(v.iter()) {
            *max = max.max(v.abs());
            sat |= at_or_above(v.abs(), limit_v);
        }
        if sat {
            self.saturated += 1;
            if t_s > VOLTAGE_STEP_AFTER_S {
                self.saturated_after_1s += 1;
            }
        }
        if let Some(p) = self.prev {
            if t_s > VOLTAGE_STEP_AFTER_S {
                let d = v - p;
                self.step_sq[0] += d[0] * d[0];
                self.step_sq[1] += d[1] * d[1];
                self.step_n += 1;
            }
        }
        self.prev = Some(*v);
    }

    fn rms(&self) -> [f64; 2] {
        let rms = |s: f64| {
            if self.step_n == 0 {
                0.0
            } else {
                (s / self.step_n as f64).sqrt()
            }
        };
        [rms(self.step_sq[0]), rms(self.step_sq[1])]
    }
}

/// The window of the last period: (t, |e|) with errors decreasing from front to back.
#[derive(Debug, Clone, Default)]
struct LastPeriod {
    queue: VecDeque<(f64, f64)>,
    peak_len: usize,
}

impl LastPeriod {
    fn push(&mut self, t_s: f64, norm: f64, max_period_s: f64) {
        if !norm.is_nan() {
            while self.queue.back().is_some_and(|&(_, n)| n <= norm) {
                self.queue.pop_back();
            }
            self.queue.push_back((t_s, norm));
        }
        while self
            .queue
            .front()
            .is_some_and(|&(t, _)| t <= t_s - max_period_s)
        {
            self.queue.pop_front();
        }
        self.peak_len = self.peak_len.max(self.queue.len());
    }

    /// max |e| over samples with t > `after_s` (0 if none).
    fn max_after(&self, after_s: f64) -> f64 {
        self.queue
            .iter()
            .filter(|&&(t, _)| t > after_s)
            .fold(0.0_f64, |m, &(_, n)| m.max(n))
    }
}

/// The summary computed sample by sample (see the module doc).
#[derive(Debug, Clone)]
pub struct StreamingSummary {
    info: RunInfo,
    n: u64,
    non_finite: u64,
    max_all: f64,
    max_x: f64,
    max_y: f64,
    /// Σ|e|² and the count over t ≥ 10 s.
    sq_after: f64,
    n_after: u64,
    last_above: Option<f64>,
    last: Option<(f64, f64)>,
    voltages: Voltages,
    window: LastPeriod,
    went_back: u64,
}

impl StreamingSummary {
    /// An empty summary; `info.period_s` is the longest last period [`Self::finish`] may ask for.
    pub fn new(info: RunInfo) -> Self {
        StreamingSummary {
            info,
            n: 0,
            non_finite: 0,
            max_all: 0.0,
            max_x: 0.0,
            max_y: 0.0,
            sq_after: 0.0,
            n_after: 0,
            last_above: None,
            last: None,
            voltages: Voltages::default(),
            window: LastPeriod::default(),
            went_back: 0,
        }
    }

    /// Adds control sample k: its time, measured q, desired q_d, and the commanded voltage.
    pub fn push(&mut self, t_s: f64, q: &Vector2<f64>, q_d: &Vector2<f64>, v: &Vector2<f64>) {
        let l = self.info.link_length_m;
        let e = kinematics::forward(l, q_d) - kinematics::forward(l, q);
        if !(e.iter().all(|x| x.is_finite()) && v.iter().all(|x| x.is_finite())) {
            self.non_finite += 1;
        }
        if self.last.is_some_and(|(t, _)| t_s < t) {
            self.went_back += 1;
        }
        let norm = e.norm();
        self.n += 1;
        self.max_all = self.max_all.max(norm);
        if t_s >= AFTER_S {
            self.max_x = self.max_x.max(e[0].abs());
            self.max_y = self.max_y.max(e[1].abs());
            self.sq_after += norm * norm;
            self.n_after += 1;
        }
        if at_or_above(norm, SETTLE_THRESHOLD_M) {
            self.last_above = Some(t_s);
        }
        self.voltages.push(t_s, v, self.info.voltage_limit_v);
        self.window.push(t_s, norm, self.info.period_s);
        self.last = Some((t_s, norm));
    }

    /// Samples pushed so far.
    pub fn len(&self) -> u64 {
        self.n
    }

    /// True if no sample was pushed.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Samples whose time was before the previous sample's.
    pub fn times_went_back(&self) -> u64 {
        self.went_back
    }

    /// The most samples the last-period window held at once.
    pub fn window_peak_len(&self) -> usize {
        self.window.peak_len
    }

    /// The summary, with `period_s` (at most the one given at the start) for the last-period
    /// figure; `wall_time_s` is whatever the caller measured.
    pub fn finish(&self, wall_time_s: f64, period_s: f64) -> RunSummary {
        let info = &self.info;
        let (t_end, final_norm) = self.last.unwrap_or((0.0, f64::NAN));
        let settle = match self.last {
            Some((_, norm)) if at_or_above(norm, SETTLE_THRESHOLD_M) => None,
            _ => Some(self.last_above.unwrap_or(0.0)),
        };
        RunSummary {
            scenario: info.scenario.clone(),
            controller: info.controller.clone(),
            sigma_s: info.sigma_s,
            duration_s: self.n as f64 * info.sigma_s,
            samples: self.n,
            seed: info.seed,
            disturbance: info.disturbance,
            final_error_norm_m: final_norm,
            max_error_norm_last_period_m: self.window.max_after(t_end - period_s),
            settle_time_s: settle,
            max_abs_error_x_after_10s_m: self.max_x,
            max_abs_error_y_after_10s_m: self.max_y,
            max_abs_voltage_v: self.voltages.max,
            rms_voltage_step_v: self.voltages.rms(),
            saturated_samples: self.voltages.saturated,
            wall_time_s,
            max_error_norm_m: self.max_all,
            non_finite_samples: self.non_finite,
            period_s,
            saturated_samples_after_1s: self.voltages.saturated_after_1s,
            rms_error_norm_after_10s_m: closed_loop::run_summary::rms_of(
                self.sq_after,
                self.n_after,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use closed_loop::run_summary::SummaryBuilder;

    fn info(period_s: f64) -> RunInfo {
        RunInfo {
            scenario: "x".into(),
            controller: "rodr".into(),
            sigma_s: 0.01,
            seed: 3,
            disturbance: true,
            link_length_m: [1.0, 0.7],
            voltage_limit_v: 40.0,
            period_s,
        }
    }

    /// A deterministic pseudo-random sequence in [0, 1).
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    type Row = (f64, Vector2<f64>, Vector2<f64>, Vector2<f64>);

    /// Errors that decay and spike, voltages that saturate now and then, a NaN or two.
    fn rows(n: usize, seed: u64) -> Vec<Row> {
        let mut s = seed;
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                let size = 0.05 * (-t / 3.0).exp() + 1e-4 * lcg(&mut s);
                let spike = if lcg(&mut s) < 0.002 { 0.01 } else { 0.0 };
                let q = Vector2::new(lcg(&mut s), lcg(&mut s));
                let mut q_d = q + Vector2::new(size + spike, -size);
                if k == n / 3 {
                    q_d[0] = f64::NAN;
                }
                let v = Vector2::new(80.0 * lcg(&mut s) - 40.0, 50.0 * lcg(&mut s) - 25.0);
                (t, q, q_d, v)
            })
            .collect()
    }

    fn both(rows: &[Row], period_s: f64, final_period_s: f64) -> (RunSummary, RunSummary) {
        let mut want_info = info(period_s);
        want_info.period_s = final_period_s;
        let mut b = SummaryBuilder::new(want_info);
        let mut s = StreamingSummary::new(info(period_s));
        for (t, q, q_d, v) in rows {
            b.push(*t, q, q_d, v);
            s.push(*t, q, q_d, v);
        }
        (s.finish(1.5, final_period_s), b.finish(1.5))
    }

    fn same(a: &RunSummary, b: &RunSummary) -> bool {
        // Bit for bit (NaN included): through the JSON text of every figure.
        format!("{a:?}") == format!("{b:?}")
    }

    #[test]
    fn equals_the_summary_builder_bit_for_bit() {
        for (n, seed) in [(0, 1), (1, 2), (5, 3), (4000, 4), (4001, 5)] {
            let r = rows(n, seed);
            for (p, fin) in [(20.0, 20.0), (20.0, 7.5), (0.5, 0.5), (100.0, 40.0)] {
                let (got, want) = both(&r, p, fin);
                assert!(
                    same(&got, &want),
                    "n {n} period {p}/{fin}:\n{got:?}\n{want:?}"
                );
            }
        }
    }

    #[test]
    fn the_window_stays_small_and_a_spike_in_the_last_period_counts() {
        let mut r = rows(20_000, 9);
        // A spike 0.2 s before the end: in every last period of 0.5 s or more.
        let k = r.len() - 20;
        r[k].2[0] += 0.3;
        let (got, want) = both(&r, 0.5, 0.5);
        assert!(same(&got, &want));
        let mut s = StreamingSummary::new(info(0.5));
        for (t, q, q_d, v) in &r {
            s.push(*t, q, q_d, v);
        }
        assert!(s.window_peak_len() <= 51, "{}", s.window_peak_len());
        assert_eq!(s.times_went_back(), 0);
    }
}
