//! Fitting the motor response of [`crate::response`] to one joint's excitation: the actuation
//! delay, the two lags and the gain, by least squares on the sampled velocity.
//!
//! The trace is cut into windows of [`WINDOW`] samples, each with its own initial state and
//! bias (gravity and disturbance change slowly, the paper's disturbance jumps every few
//! seconds); the gain is shared. For given (delay, τ_e, τ_m) the rest is linear and solved per
//! window (a 3 × 3 system), so the search is over three numbers only: a grid, then golden-section
//! refinement of each in turn. Windows that fit far worse than the others (a disturbance jump)
//! are dropped once and the fit repeated.
//!
//! Two timings are fitted and compared:
//! - [`Timing::Fixed`]: every command acts a fixed d after its sample (`fixed_delay`,
//!   `next_tick` with d = σ);
//! - [`Timing::Arrival`]: command k acts c + o_k after its sample, o_k the time the check
//!   waited before publishing it (`on_arrival`: the delay follows the publication).

use std::ops::Range;

use nalgebra::{Matrix4, Vector4};

use crate::response::{forced, Lags};

/// Samples of a window before its switch.
pub const BEFORE_SWITCH: usize = 3;
/// The shortest window.
const MIN_WINDOW: usize = 8;
/// The fewest windows a fit needs.
const MIN_WINDOWS: usize = 10;
/// Samples after a switch that [`switch_delays`] reads.
const SWITCH_SAMPLES: usize = 4;

/// One joint's excitation: the samples the check answered, in order.
#[derive(Debug, Clone, Copy)]
pub struct Trace<'a> {
    /// The driver's period (the scale of the search), s.
    pub sigma_s: f64,
    /// t_k, sample k's stamp from the trace's start, s.
    pub t_s: &'a [f64],
    /// ω_k, the joint's velocity at sample k, rad/s.
    pub omega: &'a [f64],
    /// The other joint's velocity at sample k, rad/s (its motion reaches this joint through
    /// the arm's inertia).
    pub other_omega: &'a [f64],
    /// u_k, the voltage sent in answer to sample k, V.
    pub u: &'a [f64],
    /// o_k, how long after sample k arrived the check published u_k, s.
    pub offset_s: &'a [f64],
}

/// How a command's delay is modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    Fixed,
    Arrival,
}

/// A fitted response.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub timing: Timing,
    /// d (Fixed) or c (Arrival), s.
    pub delay_s: f64,
    pub lags: Lags,
    /// g, rad/s per V.
    pub gain: f64,
    /// Residual sum of squares over the windows kept, (rad/s)².
    pub rss: f64,
    /// Samples in the windows kept.
    pub samples: usize,
    /// The windows kept.
    pub windows: Vec<Range<usize>>,
}

impl Fit {
    /// The residuals' RMS, rad/s.
    pub fn rms(&self) -> f64 {
        (self.rss / self.samples.max(1) as f64).sqrt()
    }

    /// Command k's delay under this fit, s.
    pub fn delay_of(&self, trace: &Trace, k: usize) -> f64 {
        match self.timing {
            Timing::Fixed => self.delay_s,
            Timing::Arrival => self.delay_s + trace.offset_s.get(k).copied().unwrap_or(0.0),
        }
    }
}

/// One window's sums for the variable projection.
struct WindowSums {
    gram: Matrix4<f64>,
    ly: Vector4<f64>,
    lu: Vector4<f64>,
    yy: f64,
    uy: f64,
    uu: f64,
}

impl WindowSums {
    fn new(lags: &Lags, t_s: &[f64], y: &[f64], yu: &[f64], other: &[f64]) -> Self {
        let mut s = WindowSums {
            gram: Matrix4::zeros(),
            ly: Vector4::zeros(),
            lu: Vector4::zeros(),
            yy: 0.0,
            uy: 0.0,
            uu: 0.0,
        };
        let o0 = other.first().copied().unwrap_or(0.0);
        let t0 = t_s.first().copied().unwrap_or(0.0);
        for (((&y, &u), &o), &tk) in y.iter().zip(yu).zip(other).zip(t_s) {
            let t = tk - t0;
            let w = lags.from_omega(t);
            let l = Vector4::new(lags.from_z(t), w, 1.0 - w, o - o0);
            s.gram += l * l.transpose();
            s.ly += l * y;
            s.lu += l * u;
            s.yy += y * y;
            s.uy += u * y;
            s.uu += u * u;
        }
        s
    }

    /// (yᵀPy, uᵀPy, uᵀPu) with P the projection off the window's own basis.
    fn projected(&self) -> Option<(f64, f64, f64)> {
        let ridge = Matrix4::identity() * (1e-12 * self.gram.trace());
        let g = (self.gram + ridge).try_inverse()?;
        let q = |a: &Vector4<f64>, b: &Vector4<f64>| (a.transpose() * g * b)[0];
        Some((
            self.yy - q(&self.ly, &self.ly),
            self.uy - q(&self.lu, &self.ly),
            self.uu - q(&self.lu, &self.lu),
        ))
    }

    /// The local parameters (z0·g… as one, ω0, b) for gain `gain`.
    fn local(&self, gain: f64) -> Vector4<f64> {
        let ridge = Matrix4::identity() * (1e-12 * self.gram.trace());
        (self.gram + ridge)
            .try_inverse()
            .map_or_else(Vector4::zeros, |g| g * (self.ly - self.lu * gain))
    }
}

struct Eval {
    gain: f64,
    rss: f64,
    per_window: Vec<(usize, f64)>,
}

fn evaluate(
    trace: &Trace,
    timing: Timing,
    p: f64,
    lags: &Lags,
    windows: &[Range<usize>],
) -> Option<Eval> {
    if !(lags.tau_e_s > 0.0 && lags.tau_m_s > lags.tau_e_s * 1.2) {
        return None;
    }
    let yu = forced(lags, trace.t_s, trace.u, |k| match timing {
        Timing::Fixed => p,
        Timing::Arrival => p + trace.offset_s.get(k).copied().unwrap_or(0.0),
    });
    let mut proj = Vec::with_capacity(windows.len());
    let (mut py, mut pu) = (0.0, 0.0);
    for (i, w) in windows.iter().enumerate() {
        let (y, u) = (&trace.omega[w.clone()], &yu[w.clone()]);
        let other = &trace.other_omega[w.clone()];
        let s = WindowSums::new(lags, &trace.t_s[w.clone()], y, u, other);
        let (yy, uy, uu) = s.projected()?;
        py += uy;
        pu += uu;
        proj.push((i, yy, uy, uu));
    }
    if pu <= 0.0 {
        return None;
    }
    let gain = py / pu;
    let per_window: Vec<(usize, f64)> = proj
        .iter()
        .map(|&(w, yy, uy, uu)| (w, (yy - 2.0 * gain * uy + gain * gain * uu).max(0.0)))
        .collect();
    let rss = per_window.iter().map(|x| x.1).sum();
    Some(Eval {
        gain,
        rss,
        per_window,
    })
}

/// The residual sum of squares of `trace` for one (timing, delay, lags), over all windows.
pub fn cost(trace: &Trace, timing: Timing, delay_s: f64, lags: &Lags) -> Option<(f64, f64)> {
    let all = windows(trace);
    evaluate(trace, timing, delay_s, lags, &all).map(|e| (e.rss, e.gain))
}

/// The windows: one per voltage switch (a change of at least half the largest change), from
/// [`BEFORE_SWITCH`] samples before it to [`BEFORE_SWITCH`] after the next one.
pub fn windows(trace: &Trace) -> Vec<Range<usize>> {
    let n = trace.omega.len().min(trace.u.len()).min(trace.t_s.len());
    let step = |k: usize| (trace.u[k] - trace.u[k - 1]).abs();
    let largest = (1..n).map(step).fold(0.0, f64::max);
    let switches: Vec<usize> = (1..n)
        .filter(|&k| largest > 0.0 && step(k) >= 0.5 * largest)
        .collect();
    switches
        .windows(2)
        .map(|w| w[0].saturating_sub(BEFORE_SWITCH)..(w[1] + BEFORE_SWITCH).min(n))
        .filter(|r| r.len() >= MIN_WINDOW)
        .collect()
}

/// The search box: (delay or c, τ_e, τ_m) as multiples of σ.
#[derive(Debug, Clone, Copy)]
struct SearchBox {
    delay_max: f64,
    tau_e: (f64, f64),
    tau_m: (f64, f64),
}

/// The box of every fit.
const BOX: SearchBox = SearchBox {
    delay_max: 1.5,
    tau_e: (0.02, 4.0),
    tau_m: (2.0, 1000.0),
};

fn log_grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
}

/// The share of windows the search's cost leaves out (the worst fitting).
const TRIMMED: f64 = 0.1;

/// The residual sum of squares without the [`TRIMMED`] share of windows that fit worst per
/// sample: a disturbance jump inside a window fits no lags, and left in it would pull the
/// search into a wrong minimum (two slow lags that smear the jump).
fn trimmed(e: &Eval, windows: &[Range<usize>]) -> f64 {
    let mut per: Vec<(f64, f64)> = e
        .per_window
        .iter()
        .map(|&(w, rss)| (rss / windows[w].len().max(1) as f64, rss))
        .collect();
    per.sort_by(|a, b| a.0.total_cmp(&b.0));
    let keep = per.len() - (TRIMMED * per.len() as f64).floor() as usize;
    per[..keep].iter().map(|x| x.1).sum()
}

fn search(
    trace: &Trace,
    timing: Timing,
    windows: &[Range<usize>],
    start: Option<[f64; 3]>,
    bounds: SearchBox,
) -> [f64; 3] {
    let s = trace.sigma_s;
    let SearchBox {
        delay_max,
        tau_e,
        tau_m,
    } = bounds;
    let cost = |x: [f64; 3]| {
        let lags = Lags {
            tau_e_s: x[1],
            tau_m_s: x[2],
        };
        evaluate(trace, timing, x[0], &lags, windows)
            .map_or(f64::INFINITY, |e| trimmed(&e, windows))
    };
    let mut best = start.unwrap_or([0.0, s, 10.0 * s]);
    if start.is_none() {
        let mut best_cost = f64::INFINITY;
        for i in 0..=30 {
            let p = delay_max * s * f64::from(i) / 30.0;
            for te in log_grid(tau_e.0 * s, tau_e.1 * s, 8) {
                for tm in log_grid(tau_m.0 * s, tau_m.1 * s, 8) {
                    let c = cost([p, te, tm]);
                    if c < best_cost {
                        (best, best_cost) = ([p, te, tm], c);
                    }
                }
            }
        }
    }
    // Refinement: Nelder-Mead in (d/σ, ln τ_e, ln τ_m): the delay and τ_e trade off along a
    // narrow valley that a search along one coordinate at a time does not follow.
    let to = |x: [f64; 3]| [x[0] / s, x[1].ln(), x[2].ln()];
    // The box holds in the refinement too: the cascade is symmetric in its two lags, and a
    // slow "τ_e" would be the mechanical lag's twin.
    let from = |y: [f64; 3]| {
        [
            (y[0] * s).clamp(0.0, delay_max * s),
            y[1].exp().clamp(tau_e.0 * s, tau_e.1 * s),
            y[2].exp().clamp(tau_m.0 * s, tau_m.1 * s),
        ]
    };
    from(nelder_mead(to(best), [0.05, 0.3, 0.3], |y| cost(from(y))))
}

/// The minimum of `f` from `x0` with initial steps `step` (Nelder-Mead, standard coefficients).
fn nelder_mead(x0: [f64; 3], step: [f64; 3], f: impl Fn([f64; 3]) -> f64) -> [f64; 3] {
    let mut simplex: Vec<([f64; 3], f64)> = (0..4)
        .map(|i| {
            let mut x = x0;
            if i > 0 {
                x[i - 1] += step[i - 1];
            }
            (x, f(x))
        })
        .collect();
    let along = |a: [f64; 3], b: [f64; 3], t: f64| [0, 1, 2].map(|i| a[i] + t * (b[i] - a[i]));
    for _ in 0..400 {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let c = [0, 1, 2].map(|i| simplex[..3].iter().map(|p| p.0[i]).sum::<f64>() / 3.0);
        let worst = simplex[3];
        let r = along(c, worst.0, -1.0);
        let fr = f(r);
        if fr < simplex[0].1 {
            let e = along(c, worst.0, -2.0);
            let fe = f(e);
            simplex[3] = if fe < fr { (e, fe) } else { (r, fr) };
        } else if fr < simplex[2].1 {
            simplex[3] = (r, fr);
        } else {
            let k = along(c, worst.0, 0.5);
            let fk = f(k);
            if fk < worst.1 {
                simplex[3] = (k, fk);
            } else {
                let b = simplex[0].0;
                for p in simplex.iter_mut().skip(1) {
                    p.0 = along(b, p.0, 0.5);
                    p.1 = f(p.0);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0].0
}

/// The best fit of `trace` under `timing`, or `None` when it has too few samples or no
/// excitation to fit.
pub fn fit(trace: &Trace, timing: Timing) -> Option<Fit> {
    let all = windows(trace);
    if all.len() < MIN_WINDOWS {
        return None;
    }
    let first = search(trace, timing, &all, None, BOX);
    let lags = |x: [f64; 3]| Lags {
        tau_e_s: x[1],
        tau_m_s: x[2],
    };
    let e = evaluate(trace, timing, first[0], &lags(first), &all)?;
    let per_sample = |i: usize, rss: f64| rss / all[i].len() as f64;
    let mut per: Vec<f64> = e.per_window.iter().map(|x| per_sample(x.0, x.1)).collect();
    per.sort_by(f64::total_cmp);
    let median = per[per.len() / 2];
    let kept: Vec<Range<usize>> = e
        .per_window
        .iter()
        .filter(|x| per_sample(x.0, x.1) <= 10.0 * median)
        .map(|x| all[x.0].clone())
        .collect();
    let x = if kept.len() < all.len() {
        search(trace, timing, &kept, Some(first), BOX)
    } else {
        first
    };
    let e = evaluate(trace, timing, x[0], &lags(x), &kept)?;
    let samples = kept.iter().map(Range::len).sum();
    Some(Fit {
        timing,
        delay_s: x[0],
        lags: lags(x),
        gain: e.gain,
        rss: e.rss,
        samples,
        windows: kept,
    })
}

/// Whether τ_e or τ_m lies within 1 % of the search box's bounds (σ = `sigma_s`).
pub fn lags_at_bound(lags: &Lags, sigma_s: f64) -> bool {
    let near = |x: f64, (lo, hi): (f64, f64)| x <= 1.01 * lo * sigma_s || x >= 0.99 * hi * sigma_s;
    near(lags.tau_e_s, BOX.tau_e) || near(lags.tau_m_s, BOX.tau_m)
}

/// The residual sum of squares of the best fit of `fit`'s timing over its kept windows with τ_e
/// held at or below `tau_e_max_s` (the delay and τ_m free), or `None` when nothing fits. The
/// delay and τ_e trade off along a narrow valley, and a driver whose delay wanders can smear
/// into a slow "τ_e": this says whether a short τ_e explains the data about as well.
pub fn rss_with_tau_e_at_most(trace: &Trace, fit: &Fit, tau_e_max_s: f64) -> Option<f64> {
    let hi = (tau_e_max_s / trace.sigma_s).clamp(BOX.tau_e.0, BOX.tau_e.1);
    let bounds = SearchBox {
        tau_e: (BOX.tau_e.0, hi),
        ..BOX
    };
    let x = search(trace, fit.timing, &fit.windows, None, bounds);
    let lags = Lags {
        tau_e_s: x[1],
        tau_m_s: x[2],
    };
    evaluate(trace, fit.timing, x[0], &lags, &fit.windows).map(|e| e.rss)
}

/// The fitted model's velocity at each sample of the kept windows (NaN elsewhere).
pub fn predicted(trace: &Trace, fit: &Fit) -> Vec<f64> {
    let n = trace.omega.len();
    let yu = forced(&fit.lags, trace.t_s, trace.u, |k| fit.delay_of(trace, k));
    let mut out = vec![f64::NAN; n];
    for w in &fit.windows {
        let u: Vec<f64> = yu[w.clone()].iter().map(|x| x * fit.gain).collect();
        let other = &trace.other_omega[w.clone()];
        let t_w = &trace.t_s[w.clone()];
        let s = WindowSums::new(&fit.lags, t_w, &trace.omega[w.clone()], &u, other);
        let theta = s.local(1.0);
        for (j, k) in w.clone().enumerate() {
            let t = t_w[j] - t_w[0];
            let o = fit.lags.from_omega(t);
            out[k] = u[j]
                + theta[0] * fit.lags.from_z(t)
                + theta[1] * o
                + theta[2] * (1.0 - o)
                + theta[3] * (other[j] - other[0]);
        }
    }
    out
}

/// One command's own delay, from the samples just after it changed the voltage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchDelay {
    /// The sample the command answered.
    pub sample: usize,
    /// How long after that sample arrived the check published it, s.
    pub offset_s: f64,
    /// From the sample to the moment it acted, s.
    pub delay_s: f64,
}

/// The delay of every command that changed the voltage by at least `min_step_v`: the fit's
/// residuals over the next samples, explained by moving that one command's action.
pub fn switch_delays(trace: &Trace, fit: &Fit, min_step_v: f64) -> Vec<SwitchDelay> {
    let pred = predicted(trace, fit);
    let s = trace.sigma_s;
    let mut out = Vec::new();
    for k in 1..trace.u.len().saturating_sub(SWITCH_SAMPLES + 1) {
        let du = trace.u[k] - trace.u[k - 1];
        if du.abs() < min_step_v || pred[k + 1..=k + SWITCH_SAMPLES].iter().any(|p| p.is_nan()) {
            continue;
        }
        let d = fit.delay_of(trace, k);
        let r: Vec<f64> = (1..=SWITCH_SAMPLES)
            .map(|j| trace.omega[k + j] - pred[k + j])
            .collect();
        let cost = |delta: f64| -> f64 {
            r.iter()
                .enumerate()
                .map(|(i, r)| {
                    let t = trace.t_s[k + i + 1] - trace.t_s[k];
                    let moved = fit.lags.step(t - d - delta) - fit.lags.step(t - d);
                    (r - fit.gain * du * moved).powi(2)
                })
                .sum()
        };
        let delta = (0..=600)
            .map(|i| -d + BOX.delay_max * s * f64::from(i) / 600.0)
            .min_by(|a, b| cost(*a).total_cmp(&cost(*b)))
            .unwrap_or(0.0);
        out.push(SwitchDelay {
            sample: k,
            offset_s: trace.offset_s.get(k).copied().unwrap_or(0.0),
            delay_s: d + delta,
        });
    }
    out
}
