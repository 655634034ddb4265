//! The run summary of DESIGN.md, computed in one place for the offline runner and `rodr-bag report`.
//!
//! Figures are taken at the N control samples k = 0..N-1 (the states the commands were computed
//! from, t_k = k·σ); P is the end point from forward kinematics with the plant's link lengths;
//! voltages are the commanded ones after the controller's clip.

use arm_plant_sim::kinematics;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::fmt;

/// |P_d − P| threshold for `settle_time_s`, m.
pub const SETTLE_THRESHOLD_M: f64 = 1e-3;
/// Start of the window for the x/y error maxima, s.
pub const AFTER_S: f64 = 10.0;
/// Voltage steps are counted for t > this, s.
pub const VOLTAGE_STEP_AFTER_S: f64 = 1.0;

/// What the run was; fixed fields of the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub scenario: String,
    pub controller: String,
    pub sigma_s: f64,
    pub seed: u64,
    pub disturbance: bool,
    /// Link lengths for the forward kinematics, m.
    pub link_length_m: [f64; 2],
    /// The controller's clip, V: samples at it count as saturated.
    pub voltage_limit_v: f64,
    /// Trajectory period for `max_error_norm_last_period_m`, s.
    pub period_s: f64,
}

/// The summary object, printed as one JSON line with `--json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub scenario: String,
    pub controller: String,
    pub sigma_s: f64,
    pub duration_s: f64,
    pub samples: u64,
    pub seed: u64,
    pub disturbance: bool,
    pub final_error_norm_m: f64,
    pub max_error_norm_last_period_m: f64,
    pub settle_time_s: Option<f64>,
    pub max_abs_error_x_after_10s_m: f64,
    pub max_abs_error_y_after_10s_m: f64,
    pub max_abs_voltage_v: [f64; 2],
    pub rms_voltage_step_v: [f64; 2],
    pub saturated_samples: u64,
    pub wall_time_s: f64,
    /// Extra: max |P_d − P| over the whole run, m.
    pub max_error_norm_m: f64,
    /// Extra: samples whose state, reference or voltage was not finite (should be 0).
    pub non_finite_samples: u64,
    /// Extra: trajectory period used for the last-period figure, s.
    pub period_s: f64,
    /// Extra: saturated samples after the first second (the start may saturate by design).
    #[serde(default)]
    pub saturated_samples_after_1s: u64,
    /// Extra: the RMS of |P_d − P| over the samples at t ≥ 10 s (beside the maxima there), m.
    #[serde(default)]
    pub rms_error_norm_after_10s_m: f64,
}

/// x ≥ threshold, with NaN counting as above (a NaN error is not settled).
fn at_or_above(x: f64, threshold: f64) -> bool {
    x >= threshold || x.is_nan()
}

#[derive(Debug, Clone, Copy)]
struct Row {
    t_s: f64,
    e: Vector2<f64>,
    v: Vector2<f64>,
}

/// Collects samples in time order and produces the [`RunSummary`].
#[derive(Debug, Clone)]
pub struct SummaryBuilder {
    info: RunInfo,
    rows: Vec<Row>,
    non_finite: u64,
}

impl SummaryBuilder {
    /// An empty builder.
    pub fn new(info: RunInfo) -> Self {
        Self {
            info,
            rows: Vec::new(),
            non_finite: 0,
        }
    }

    /// Reserves room for `n` samples.
    pub fn with_capacity(info: RunInfo, n: usize) -> Self {
        Self {
            info,
            rows: Vec::with_capacity(n),
            non_finite: 0,
        }
    }

    /// Adds control sample k: its time, measured q, desired q_d, and the commanded voltage.
    pub fn push(
        &mut self,
        t_s: f64,
        q_rad: &Vector2<f64>,
        q_d_rad: &Vector2<f64>,
        v: &Vector2<f64>,
    ) {
        let p = kinematics::forward(self.info.link_length_m, q_rad);
        let p_d = kinematics::forward(self.info.link_length_m, q_d_rad);
        self.push_error(t_s, &(p_d - p), v);
    }

    /// [`push`](Self::push) for a caller that has the end-point error P_d − P (eq. 58) already.
    pub fn push_error(&mut self, t_s: f64, error_m: &Vector2<f64>, v: &Vector2<f64>) {
        if !(error_m.iter().all(|x| x.is_finite()) && v.iter().all(|x| x.is_finite())) {
            self.non_finite += 1;
        }
        self.rows.push(Row {
            t_s,
            e: *error_m,
            v: *v,
        });
    }

    /// Samples pushed so far.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True if no sample was pushed.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The summary; `wall_time_s` is whatever the caller measured.
    pub fn finish(&self, wall_time_s: f64) -> RunSummary {
        let info = &self.info;
        let n = self.rows.len();
        let duration_s = n as f64 * info.sigma_s;
        let t_end = self.rows.last().map_or(0.0, |r| r.t_s);
        let last_period_start = t_end - info.period_s;
        let mut max_last = 0.0_f64;
        let mut max_all = 0.0_f64;
        let mut max_x = 0.0_f64;
        let mut max_y = 0.0_f64;
        let (mut sq_after, mut n_after) = (0.0_f64, 0u64);
        let mut max_v = [0.0_f64; 2];
        let mut step_sq = [0.0_f64; 2];
        let mut step_n = 0u64;
        let mut saturated = 0u64;
        let mut saturated_after_1s = 0u64;
        let mut settle: Option<f64> = Some(0.0);
        let mut prev_v: Option<Vector2<f64>> = None;
        for r in &self.rows {
            let norm = r.e.norm();
            max_all = max_all.max(norm);
            if r.t_s > last_period_start {
                max_last = max_last.max(norm);
            }
            if r.t_s >= AFTER_S {
                max_x = max_x.max(r.e[0].abs());
                max_y = max_y.max(r.e[1].abs());
                sq_after += norm * norm;
                n_after += 1;
            }
            if at_or_above(norm, SETTLE_THRESHOLD_M) {
                settle = Some(r.t_s);
            }
            let mut sat = false;
            for (max, v) in max_v.iter_mut().zip(r.v.iter()) {
                *max = max.max(v.abs());
                sat |= at_or_above(v.abs(), info.voltage_limit_v);
            }
            if sat {
                saturated += 1;
                if r.t_s > VOLTAGE_STEP_AFTER_S {
                    saturated_after_1s += 1;
                }
            }
            if let Some(p) = prev_v {
                if r.t_s > VOLTAGE_STEP_AFTER_S {
                    let d = r.v - p;
                    step_sq[0] += d[0] * d[0];
                    step_sq[1] += d[1] * d[1];
                    step_n += 1;
                }
            }
            prev_v = Some(r.v);
        }
        let final_norm = self.rows.last().map_or(f64::NAN, |r| r.e.norm());
        if let Some(last) = self.rows.last() {
            if at_or_above(last.e.norm(), SETTLE_THRESHOLD_M) {
                settle = None;
            }
        }
        let rms = |s: f64| {
            if step_n == 0 {
                0.0
            } else {
                (s / step_n as f64).sqrt()
            }
        };
        RunSummary {
            scenario: info.scenario.clone(),
            controller: info.controller.clone(),
            sigma_s: info.sigma_s,
            duration_s,
            samples: n as u64,
            seed: info.seed,
            disturbance: info.disturbance,
            final_error_norm_m: final_norm,
            max_error_norm_last_period_m: max_last,
            settle_time_s: settle,
            max_abs_error_x_after_10s_m: max_x,
            max_abs_error_y_after_10s_m: max_y,
            max_abs_voltage_v: max_v,
            rms_voltage_step_v: [rms(step_sq[0]), rms(step_sq[1])],
            saturated_samples: saturated,
            wall_time_s,
            max_error_norm_m: max_all,
            non_finite_samples: self.non_finite,
            period_s: info.period_s,
            saturated_samples_after_1s: saturated_after_1s,
            rms_error_norm_after_10s_m: rms_of(sq_after, n_after),
        }
    }
}

/// A run chatters (a study's status `chattering`, whatever its error) when, after the first
/// second, more than `saturated_fraction` of its samples hit the voltage limit, or the RMS
/// voltage step of a joint exceeds `rms_voltage_step_v`. Measured across the shipped studies
/// (docs/STUDIES.md): every run of RODR or RTOMNDR that settles without either steps under
/// 3.3 V; the chattering ones step 8.6-76 V, most of their samples at the limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChatterRule {
    pub saturated_fraction: f64,
    pub rms_voltage_step_v: f64,
}

impl Default for ChatterRule {
    fn default() -> Self {
        ChatterRule {
            saturated_fraction: 0.01,
            rms_voltage_step_v: 5.0,
        }
    }
}

impl ChatterRule {
    /// Why `summary`'s run chatters under this rule, if it does.
    pub fn why(&self, summary: &RunSummary) -> Option<String> {
        let after_1s = summary
            .samples
            .saturating_sub((1.0 / summary.sigma_s).round() as u64)
            .max(1);
        let saturated = summary.saturated_samples_after_1s as f64 / after_1s as f64;
        let step = summary.rms_voltage_step_v[0].max(summary.rms_voltage_step_v[1]);
        if saturated > self.saturated_fraction {
            Some(format!(
                "{} of {after_1s} samples after 1 s saturated (above {} of them); RMS voltage step {step:.3} V",
                summary.saturated_samples_after_1s, self.saturated_fraction
            ))
        } else if step > self.rms_voltage_step_v {
            Some(format!(
                "RMS voltage step {step:.3} V (above {} V)",
                self.rms_voltage_step_v
            ))
        } else {
            None
        }
    }

    /// How a finished run ended under this rule, and why when not `Ok`: a non-finite run
    /// diverged; else a chattering run chatters, settled or not; else it settled or not.
    pub fn classify(&self, summary: &RunSummary) -> (RunStatus, Option<String>) {
        if summary.non_finite_samples > 0 || !summary.max_error_norm_m.is_finite() {
            let why = format!("{} non-finite samples", summary.non_finite_samples);
            (RunStatus::Diverged, Some(why))
        } else if let Some(why) = self.why(summary) {
            (RunStatus::Chattering, Some(why))
        } else if summary.settle_time_s.is_none() {
            let why = format!(
                "|e| = {:.3e} m >= 1 mm at the end",
                summary.final_error_norm_m
            );
            (RunStatus::NotSettled, Some(why))
        } else {
            (RunStatus::Ok, None)
        }
    }
}

/// How a finished run ended ([`ChatterRule::classify`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    Ok,
    NotSettled,
    Chattering,
    Diverged,
}

impl RunStatus {
    /// `ok`, `not settled`, `chattering` or `diverged`.
    pub fn name(self) -> &'static str {
        match self {
            RunStatus::Ok => "ok",
            RunStatus::NotSettled => "not settled",
            RunStatus::Chattering => "chattering",
            RunStatus::Diverged => "diverged",
        }
    }
}

/// √(sum / n), 0 for no sample.
pub fn rms_of(sum_sq: f64, n: u64) -> f64 {
    if n == 0 {
        0.0
    } else {
        (sum_sq / n as f64).sqrt()
    }
}

impl fmt::Display for RunSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let settle = match self.settle_time_s {
            Some(t) => format!("{t:.3} s"),
            None => "not settled (still above 1 mm at the end)".to_string(),
        };
        writeln!(
            f,
            "scenario {} · controller {} · σ = {} s · {} samples ({} s) · seed {} · disturbance {}",
            self.scenario,
            self.controller,
            self.sigma_s,
            self.samples,
            self.duration_s,
            self.seed,
            if self.disturbance { "on" } else { "off" }
        )?;
        writeln!(
            f,
            "  end-point error at the end      {:.3e} m",
            self.final_error_norm_m
        )?;
        writeln!(
            f,
            "  max error, last period ({} s)  {:.3e} m",
            self.period_s, self.max_error_norm_last_period_m
        )?;
        writeln!(f, "  settled (|e| < 1 mm) after      {settle}")?;
        writeln!(
            f,
            "  max |e_x|, |e_y| after 10 s     {:.3e} m, {:.3e} m",
            self.max_abs_error_x_after_10s_m, self.max_abs_error_y_after_10s_m
        )?;
        writeln!(
            f,
            "  RMS |e| after 10 s              {:.3e} m",
            self.rms_error_norm_after_10s_m
        )?;
        writeln!(
            f,
            "  max |V|                         {:.2} V, {:.2} V",
            self.max_abs_voltage_v[0], self.max_abs_voltage_v[1]
        )?;
        writeln!(
            f,
            "  RMS voltage step (t > 1 s)      {:.4} V, {:.4} V",
            self.rms_voltage_step_v[0], self.rms_voltage_step_v[1]
        )?;
        writeln!(
            f,
            "  saturated samples               {} ({} after 1 s)",
            self.saturated_samples, self.saturated_samples_after_1s
        )?;
        write!(
            f,
            "  wall time                       {:.3} s",
            self.wall_time_s
        )
    }
}
