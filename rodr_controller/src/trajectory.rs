//! Desired trajectories q_d(t) with q̇_d and q̈_d (Assumption 1 asks for smooth, bounded ones):
//! - `harmonic`: q_i = offset + amplitude·cos(2π·f·t + phase); the default is eq. (57);
//! - `waypoints`: a periodic C2 cubic spline through points equally spaced over the period;
//! - a blend from one to another over `blend_s` with a quintic weight, so q_d, q̇_d, q̈_d stay continuous.

use crate::error::{invalid, ControllerError};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// The joint range a trajectory must stay in (parameters `joint_limits.*`), rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimits {
    pub lower_rad: [f64; 2],
    pub upper_rad: [f64; 2],
}

impl Default for JointLimits {
    /// ±π on both joints: admits the paper's path (|q_d| ≤ 1 rad) and its start q(0) = [0, π/2].
    fn default() -> Self {
        Self {
            lower_rad: [-std::f64::consts::PI; 2],
            upper_rad: [std::f64::consts::PI; 2],
        }
    }
}

/// Desired joint motion at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredState {
    pub q_rad: Vector2<f64>,
    pub qdot_radps: Vector2<f64>,
    pub qddot_radps2: Vector2<f64>,
}

/// What the user asks for (the `trajectory.*` parameters).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectorySpec {
    Harmonic {
        offset_rad: [f64; 2],
        amplitude_rad: [f64; 2],
        frequency_hz: [f64; 2],
        phase_rad: [f64; 2],
    },
    Waypoints {
        /// [q1_0, q2_0, q1_1, q2_1, ...], rad.
        waypoints_rad: Vec<f64>,
        period_s: f64,
    },
}

impl Default for TrajectorySpec {
    /// Eq. (57): q_d = [cos(0.1πt), cos(0.1πt)].
    fn default() -> Self {
        TrajectorySpec::Harmonic {
            offset_rad: [0.0, 0.0],
            amplitude_rad: [1.0, 1.0],
            frequency_hz: [0.05, 0.05],
            phase_rad: [0.0, 0.0],
        }
    }
}

fn all_finite(name: &str, v: &[f64]) -> Result<(), ControllerError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(invalid(name, format!("{x} is not finite"))),
        None => Ok(()),
    }
}

impl TrajectorySpec {
    /// Checks and builds the trajectory (the spline is solved here, not per sample).
    pub fn build(&self) -> Result<Trajectory, ControllerError> {
        match self {
            TrajectorySpec::Harmonic {
                offset_rad,
                amplitude_rad,
                frequency_hz,
                phase_rad,
            } => {
                all_finite("trajectory.offset_rad", offset_rad)?;
                all_finite("trajectory.amplitude_rad", amplitude_rad)?;
                all_finite("trajectory.phase_rad", phase_rad)?;
                if let Some(f) = frequency_hz.iter().find(|f| !(f.is_finite() && **f >= 0.0)) {
                    return Err(invalid(
                        "trajectory.frequency_hz",
                        format!("{f} must be finite and >= 0"),
                    ));
                }
                Ok(Trajectory::Harmonic(Harmonic {
                    offset_rad: (*offset_rad).into(),
                    amplitude_rad: (*amplitude_rad).into(),
                    omega_radps: Vector2::from(*frequency_hz) * TAU,
                    phase_rad: (*phase_rad).into(),
                }))
            }
            TrajectorySpec::Waypoints {
                waypoints_rad,
                period_s,
            } => Ok(Trajectory::Waypoints(PeriodicSpline::new(
                waypoints_rad,
                *period_s,
            )?)),
        }
    }

    /// The period the trajectory repeats with, s (∞ for a constant harmonic).
    pub fn period_s(&self) -> f64 {
        match self {
            TrajectorySpec::Harmonic { frequency_hz, .. } => {
                let f = frequency_hz[0].max(frequency_hz[1]);
                let f_min = frequency_hz
                    .iter()
                    .copied()
                    .filter(|f| *f > 0.0)
                    .fold(f, f64::min);
                if f_min > 0.0 {
                    1.0 / f_min
                } else {
                    f64::INFINITY
                }
            }
            TrajectorySpec::Waypoints { period_s, .. } => *period_s,
        }
    }
}

/// Points per period at which a whole period of a trajectory is checked (a spline may overshoot
/// its waypoints between them).
const PERIOD_CHECK_POINTS: usize = 4096;

/// The times at which a whole period is checked: `PERIOD_CHECK_POINTS + 1` instants over
/// [0, period_s] (only t = 0 for a constant trajectory, whose period is infinite).
pub fn period_check_times(period_s: f64) -> impl Iterator<Item = f64> {
    let span_s = if period_s.is_finite() { period_s } else { 0.0 };
    (0..=PERIOD_CHECK_POINTS).map(move |i| span_s * i as f64 / PERIOD_CHECK_POINTS as f64)
}

/// Refuses a trajectory a law sampled every σ cannot follow: a harmonic at or above the Nyquist
/// limit 1/(2σ) (the sampled reference is aliased), waypoints less than 2σ apart in time, or a
/// path that leaves the joint limits anywhere on its period.
pub fn check_followable(
    spec: &TrajectorySpec,
    built: &Trajectory,
    sigma_s: f64,
    limits: &JointLimits,
) -> Result<(), ControllerError> {
    let nyquist_hz = 0.5 / sigma_s;
    match spec {
        TrajectorySpec::Harmonic { frequency_hz, .. } => {
            if let Some(f) = frequency_hz.iter().find(|f| **f >= nyquist_hz) {
                return Err(invalid(
                    "trajectory.frequency_hz",
                    format!("{f} Hz is at or above the Nyquist limit 1/(2σ) = {nyquist_hz} Hz"),
                ));
            }
        }
        TrajectorySpec::Waypoints {
            waypoints_rad,
            period_s,
        } => {
            let spacing_s = period_s / (waypoints_rad.len() / 2).max(1) as f64;
            if spacing_s < 2.0 * sigma_s {
                return Err(invalid(
                    "trajectory.period_s",
                    format!(
                        "waypoints {spacing_s} s apart: at least 2σ = {} s needed",
                        2.0 * sigma_s
                    ),
                ));
            }
        }
    }
    check_range(built, spec.period_s(), limits)
}

fn check_range(
    built: &Trajectory,
    period_s: f64,
    limits: &JointLimits,
) -> Result<(), ControllerError> {
    for t_s in period_check_times(period_s) {
        let q = built.sample(t_s).q_rad;
        for j in 0..2 {
            if q[j] < limits.lower_rad[j] || q[j] > limits.upper_rad[j] {
                return Err(invalid(
                    "trajectory",
                    format!(
                        "q{} = {:.4} rad at t = {t_s:.3} s leaves the joint limits [{}, {}] rad \
                         (joint_limits.lower_rad, joint_limits.upper_rad)",
                        j + 1,
                        q[j],
                        limits.lower_rad[j],
                        limits.upper_rad[j]
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// q = offset + amplitude·cos(ω t + phase).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    pub offset_rad: Vector2<f64>,
    pub amplitude_rad: Vector2<f64>,
    pub omega_radps: Vector2<f64>,
    pub phase_rad: Vector2<f64>,
}

impl Harmonic {
    /// q = 0 (a placeholder while a trajectory is moved).
    pub fn zero() -> Self {
        Harmonic {
            offset_rad: Vector2::zeros(),
            amplitude_rad: Vector2::zeros(),
            omega_radps: Vector2::zeros(),
            phase_rad: Vector2::zeros(),
        }
    }

    fn sample(&self, t_s: f64) -> DesiredState {
        let mut d = DesiredState {
            q_rad: Vector2::zeros(),
            qdot_radps: Vector2::zeros(),
            qddot_radps2: Vector2::zeros(),
        };
        for i in 0..2 {
            let w = self.omega_radps[i];
            let a = self.amplitude_rad[i];
            let (s, c) = (w * t_s + self.phase_rad[i]).sin_cos();
            d.q_rad[i] = self.offset_rad[i] + a * c;
            d.qdot_radps[i] = -a * w * s;
            d.qddot_radps2[i] = -a * w * w * c;
        }
        d
    }
}

/// A periodic cubic spline per joint through N ≥ 3 points at t_j = j·T/N (C2, also across the period).
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicSpline {
    period_s: f64,
    h_s: f64,
    /// Knot values y_j, per joint.
    y: [Vec<f64>; 2],
    /// Second derivatives at the knots, per joint.
    m: [Vec<f64>; 2],
}

/// Smallest number of waypoints.
pub const MIN_WAYPOINTS: usize = 3;
/// Largest number of waypoints.
pub const MAX_WAYPOINTS: usize = 100_000;

impl PeriodicSpline {
    /// Solves the cyclic tridiagonal system M_{j-1} + 4M_j + M_{j+1} = 6(y_{j+1} − 2y_j + y_{j-1})/h².
    pub fn new(waypoints_rad: &[f64], period_s: f64) -> Result<Self, ControllerError> {
        if !waypoints_rad.len().is_multiple_of(2) {
            return Err(invalid(
                "trajectory.waypoints_rad",
                format!(
                    "{} values: give pairs [q1, q2, q1, q2, ...]",
                    waypoints_rad.len()
                ),
            ));
        }
        let n = waypoints_rad.len() / 2;
        if !(MIN_WAYPOINTS..=MAX_WAYPOINTS).contains(&n) {
            return Err(invalid(
                "trajectory.waypoints_rad",
                format!("{n} waypoints: need {MIN_WAYPOINTS} to {MAX_WAYPOINTS}"),
            ));
        }
        all_finite("trajectory.waypoints_rad", waypoints_rad)?;
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(invalid(
                "trajectory.period_s",
                format!("{period_s} must be finite and > 0"),
            ));
        }
        let h = period_s / n as f64;
        let y: [Vec<f64>; 2] = [
            waypoints_rad.iter().step_by(2).copied().collect(),
            waypoints_rad.iter().skip(1).step_by(2).copied().collect(),
        ];
        let m = [
            cyclic_second_derivatives(&y[0], h),
            cyclic_second_derivatives(&y[1], h),
        ];
        Ok(Self {
            period_s,
            h_s: h,
            y,
            m,
        })
    }

    fn sample(&self, t_s: f64) -> DesiredState {
        let n = self.y[0].len();
        let t = t_s.rem_euclid(self.period_s);
        let h = self.h_s;
        let j = ((t / h).floor() as usize).min(n - 1);
        let tau = (t - j as f64 * h).clamp(0.0, h);
        let j1 = (j + 1) % n;
        let mut d = DesiredState {
            q_rad: Vector2::zeros(),
            qdot_radps: Vector2::zeros(),
            qddot_radps2: Vector2::zeros(),
        };
        for i in 0..2 {
            let (y0, y1) = (self.y[i][j], self.y[i][j1]);
            let (m0, m1) = (self.m[i][j], self.m[i][j1]);
            let u = h - tau;
            let c0 = y0 / h - m0 * h / 6.0;
            let c1 = y1 / h - m1 * h / 6.0;
            d.q_rad[i] =
                m0 * u * u * u / (6.0 * h) + m1 * tau * tau * tau / (6.0 * h) + c0 * u + c1 * tau;
            d.qdot_radps[i] = -m0 * u * u / (2.0 * h) + m1 * tau * tau / (2.0 * h) - c0 + c1;
            d.qddot_radps2[i] = (m0 * u + m1 * tau) / h;
        }
        d
    }
}

/// Second derivatives of the periodic interpolating cubic spline with uniform spacing h, by the
/// Sherman–Morrison form of the cyclic Thomas algorithm (O(N)).
fn cyclic_second_derivatives(y: &[f64], h: f64) -> Vec<f64> {
    let n = y.len();
    let rhs: Vec<f64> = (0..n)
        .map(|j| {
            let prev = y[(j + n - 1) % n];
            let next = y[(j + 1) % n];
            6.0 * (next - 2.0 * y[j] + prev) / (h * h)
        })
        .collect();
    // Matrix: diagonal 4, off-diagonals 1, corners 1. Write it as T + u vᵀ with
    // u = [γ, 0, ..., 0, 1], v = [1, 0, ..., 0, 1/γ], γ = -4 (T's first and last diagonals adjusted).
    let gamma = -4.0;
    let mut diag = vec![4.0; n];
    diag[0] -= gamma;
    diag[n - 1] -= 1.0 / gamma;
    let x = thomas(&diag, &rhs);
    let mut u = vec![0.0; n];
    u[0] = gamma;
    u[n - 1] = 1.0;
    let z = thomas(&diag, &u);
    let fact = (x[0] + x[n - 1] / gamma) / (1.0 + z[0] + z[n - 1] / gamma);
    x.iter().zip(&z).map(|(xi, zi)| xi - fact * zi).collect()
}

/// Solves a tridiagonal system with unit off-diagonals.
fn thomas(diag: &[f64], rhs: &[f64]) -> Vec<f64> {
    let n = diag.len();
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    c[0] = 1.0 / diag[0];
    d[0] = rhs[0] / diag[0];
    for i in 1..n {
        let denom = diag[i] - c[i - 1];
        c[i] = 1.0 / denom;
        d[i] = (rhs[i] - d[i - 1]) / denom;
    }
    let mut x = vec![0.0; n];
    x[n - 1] = d[n - 1];
    for i in (0..n - 1).rev() {
        x[i] = d[i] - c[i] * x[i + 1];
    }
    x
}

/// A trajectory ready to be sampled.
#[derive(Debug, Clone, PartialEq)]
pub enum Trajectory {
    Harmonic(Harmonic),
    Waypoints(PeriodicSpline),
    /// From one trajectory to another over [start_s, start_s + duration_s].
    Blend(Box<Blend>),
}

/// A blend between two trajectories.
#[derive(Debug, Clone, PartialEq)]
pub struct Blend {
    pub from: Trajectory,
    pub to: Trajectory,
    pub start_s: f64,
    pub duration_s: f64,
}

/// Blends under way at once (a change during a blend blends from the blend); more are refused.
pub const MAX_BLEND_DEPTH: usize = 16;

impl Trajectory {
    /// Blends nested in this one (0 for a plain trajectory).
    pub fn depth(&self) -> usize {
        match self {
            Trajectory::Blend(b) => 1 + b.from.depth().max(b.to.depth()),
            _ => 0,
        }
    }

    /// Replaces every blend finished by `t_s` with its target: for t ≥ its end a blend is its
    /// target exactly, so nothing changes but the work per sample.
    pub fn collapse_finished(&mut self, t_s: f64) {
        if let Trajectory::Blend(b) = self {
            if t_s >= b.start_s + b.duration_s {
                let to = std::mem::replace(&mut b.to, Trajectory::Harmonic(Harmonic::zero()));
                *self = to;
                self.collapse_finished(t_s);
            } else {
                b.from.collapse_finished(t_s);
                b.to.collapse_finished(t_s);
            }
        }
    }

    /// q_d, q̇_d, q̈_d at t.
    pub fn sample(&self, t_s: f64) -> DesiredState {
        match self {
            Trajectory::Harmonic(h) => h.sample(t_s),
            Trajectory::Waypoints(s) => s.sample(t_s),
            Trajectory::Blend(b) => b.sample(t_s),
        }
    }
}

impl Blend {
    /// Quintic weight s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ with s', s'' zero at both ends:
    /// q = (1−s)q_a + s q_b, q̇ = (1−s)q̇_a + s q̇_b + ṡ Δq, q̈ = (1−s)q̈_a + s q̈_b + 2ṡ Δq̇ + s̈ Δq.
    fn sample(&self, t_s: f64) -> DesiredState {
        let a = self.from.sample(t_s);
        let b = self.to.sample(t_s);
        let tau = ((t_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        if tau >= 1.0 {
            return b;
        }
        if tau <= 0.0 {
            return a;
        }
        let t2 = tau * tau;
        let t3 = t2 * tau;
        let s = 10.0 * t3 - 15.0 * t3 * tau + 6.0 * t3 * t2;
        let ds = (30.0 * t2 - 60.0 * t3 + 30.0 * t2 * t2) / self.duration_s;
        let dds = (60.0 * tau - 180.0 * t2 + 120.0 * t3) / (self.duration_s * self.duration_s);
        let dq = b.q_rad - a.q_rad;
        let dqd = b.qdot_radps - a.qdot_radps;
        DesiredState {
            q_rad: a.q_rad * (1.0 - s) + b.q_rad * s,
            qdot_radps: a.qdot_radps * (1.0 - s) + b.qdot_radps * s + dq * ds,
            qddot_radps2: a.qddot_radps2 * (1.0 - s)
                + b.qddot_radps2 * s
                + dqd * (2.0 * ds)
                + dq * dds,
        }
    }
}

/// The controller's reference: a trajectory that can be changed at run time through a blend.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceGenerator {
    trajectory: Trajectory,
    spec: TrajectorySpec,
}

impl ReferenceGenerator {
    /// A generator following `spec` from t = 0.
    pub fn new(spec: TrajectorySpec) -> Result<Self, ControllerError> {
        Ok(Self {
            trajectory: spec.build()?,
            spec,
        })
    }

    /// The spec followed (the target, if a blend is under way).
    pub fn spec(&self) -> &TrajectorySpec {
        &self.spec
    }

    /// Switches to `spec`, blending from what is followed now (a blend included) over
    /// [t_now_s, t_now_s + blend_s]. `blend_s` = 0 switches at once (not smooth).
    pub fn set(
        &mut self,
        spec: TrajectorySpec,
        t_now_s: f64,
        blend_s: f64,
    ) -> Result<(), ControllerError> {
        let to = spec.build()?;
        self.set_built(spec, to, t_now_s, blend_s)
    }

    /// As [`set`](Self::set) with the target already built from `spec`.
    pub fn set_built(
        &mut self,
        spec: TrajectorySpec,
        to: Trajectory,
        t_now_s: f64,
        blend_s: f64,
    ) -> Result<(), ControllerError> {
        if !(blend_s.is_finite() && blend_s >= 0.0) {
            return Err(invalid(
                "trajectory.blend_s",
                format!("{blend_s} must be finite and >= 0"),
            ));
        }
        self.trajectory.collapse_finished(t_now_s);
        if blend_s > 0.0 && self.trajectory.depth() >= MAX_BLEND_DEPTH {
            return Err(invalid(
                "trajectory",
                format!(
                    "{MAX_BLEND_DEPTH} blends are still under way (changes come faster than \
                     trajectory.blend_s = {blend_s} s): wait for one to finish"
                ),
            ));
        }
        let from = std::mem::replace(&mut self.trajectory, Trajectory::Harmonic(Harmonic::zero()));
        self.trajectory = if blend_s > 0.0 {
            Trajectory::Blend(Box::new(Blend {
                from,
                to,
                start_s: t_now_s,
                duration_s: blend_s,
            }))
        } else {
            to
        };
        self.spec = spec;
        Ok(())
    }

    /// q_d, q̇_d, q̈_d at t. A finished blend is collapsed into its target (no work per sample after).
    pub fn sample(&mut self, t_s: f64) -> DesiredState {
        if let Trajectory::Blend(b) = &mut self.trajectory {
            if t_s >= b.start_s + b.duration_s {
                let to = std::mem::replace(&mut b.to, Trajectory::Harmonic(Harmonic::zero()));
                self.trajectory = to;
            }
        }
        self.trajectory.sample(t_s)
    }

    /// Blends under way (nested ones included).
    pub fn blend_depth(&self) -> usize {
        self.trajectory.depth()
    }

    /// True while a blend is under way.
    pub fn is_blending(&self) -> bool {
        matches!(self.trajectory, Trajectory::Blend(_))
    }
}
