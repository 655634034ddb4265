//! Which actuation contract a driver follows (README, "When a command acts"), and its delay,
//! from one joint's excitation.
//!
//! Both timings of [`crate::fit`] are fitted. A delay that follows the check's publication wait
//! is `on_arrival`; one that does not is `fixed_delay` d, or `next_tick` when d is σ (within
//! [`NEXT_TICK_TOLERANCE`]). The delay's distribution comes from each voltage switch alone
//! ([`crate::fit::switch_delays`]), measured from the sample the command answered, with the
//! wait taken out for `on_arrival` (the controller publishes as soon as it has computed).

use serde::Serialize;

use crate::excited::{TAU_E_FAIL, TAU_E_WARN};
use crate::fit::{fit, lags_at_bound, rss_with_tau_e_at_most, switch_delays, Fit, Timing, Trace};
use crate::stats::Spread;

/// A fixed delay this close to σ (× σ) is `next_tick`.
pub const NEXT_TICK_TOLERANCE: f64 = 0.1;
/// One timing must fit this much better (residual sum of squares ratio) to be chosen; the same
/// ratio tells a resolved τ_e from one a shorter τ_e explains about as well.
pub const CLEARLY_BETTER: f64 = 0.8;

/// The actuation contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    OnArrival,
    NextTick,
    FixedDelay,
    /// Neither timing fits clearly better.
    Unclear,
}

impl Mode {
    /// The simulator's `actuation.mode` name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::OnArrival => "on_arrival",
            Mode::NextTick => "next_tick",
            Mode::FixedDelay => "fixed_delay",
            Mode::Unclear => "unclear",
        }
    }
}

/// One joint's measured contract and motor response.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointResponse {
    pub mode: Mode,
    /// The fitted delay (d, or c for `on_arrival`), s.
    pub delay_s: f64,
    /// The per-command delays, s.
    pub delays: Option<Spread>,
    /// One command's estimate's scatter about the fit (1.4826 × MAD), s: the method's
    /// resolution for a single command.
    pub resolution_s: f64,
    /// Residual sum of squares of the fixed and of the arrival timing.
    pub rss_fixed: f64,
    pub rss_arrival: f64,
    /// g, rad/s per V.
    pub gain_radps_per_v: f64,
    pub tau_e_s: f64,
    pub tau_m_s: f64,
    /// The fit's residual RMS, rad/s.
    pub rms_radps: f64,
    /// Where τ_e is [`TAU_E_FAIL`]σ or more: the residual sum of squares of the chosen timing's
    /// best fit with τ_e held at or below [`TAU_E_WARN`]σ.
    pub rss_short_tau_e: Option<f64>,
    /// Whether τ_e or τ_m sits on the fit's search bound.
    pub lags_at_bound: bool,
}

/// Why the fitted lags (τ_e above all) are no firm figure. The delay and τ_e trade off along a narrow valley, and
/// a delay that wanders from command to command (a driver whose loop wakes late) smears the
/// response into slow lags.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LagDoubt {
    /// Neither timing fits clearly better: the lags are no firmer than the timing.
    UnclearTiming,
    /// A lag sits on the fit's search bound: the data wanted it beyond.
    AtSearchBound,
    /// A τ_e at or below [`TAU_E_WARN`]σ fits within [`CLEARLY_BETTER`] as well (the ratio of
    /// the residual sums of squares, fitted over short).
    ShortFitsAsWell(f64),
}

impl JointResponse {
    /// The chosen timing's residual sum of squares.
    pub fn rss(&self) -> f64 {
        match self.mode {
            Mode::OnArrival => self.rss_arrival,
            _ => self.rss_fixed,
        }
    }

    /// Why the fitted lags are no firm figure, if they are not.
    pub fn lag_doubt(&self) -> Option<LagDoubt> {
        if self.mode == Mode::Unclear {
            return Some(LagDoubt::UnclearTiming);
        }
        if self.lags_at_bound {
            return Some(LagDoubt::AtSearchBound);
        }
        let ratio = self.rss() / self.rss_short_tau_e?;
        (ratio >= CLEARLY_BETTER).then_some(LagDoubt::ShortFitsAsWell(ratio))
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The contract and response of one joint's trace; `None` when it cannot be fitted.
pub fn measure(trace: &Trace, excite_v: f64) -> Option<JointResponse> {
    let fixed = fit(trace, Timing::Fixed)?;
    let arrival = fit(trace, Timing::Arrival)?;
    let (chosen, mode) = if arrival.rss < CLEARLY_BETTER * fixed.rss {
        (&arrival, Mode::OnArrival)
    } else if fixed.rss < CLEARLY_BETTER * arrival.rss {
        let next = (fixed.delay_s - trace.sigma_s).abs() <= NEXT_TICK_TOLERANCE * trace.sigma_s;
        (
            &fixed,
            if next {
                Mode::NextTick
            } else {
                Mode::FixedDelay
            },
        )
    } else {
        (&fixed, Mode::Unclear)
    };
    Some(response(trace, chosen, mode, &fixed, &arrival, excite_v))
}

fn response(
    trace: &Trace,
    chosen: &Fit,
    mode: Mode,
    fixed: &Fit,
    arrival: &Fit,
    excite_v: f64,
) -> JointResponse {
    let switches = switch_delays(trace, chosen, excite_v);
    let own: Vec<f64> = switches
        .iter()
        .map(|s| match chosen.timing {
            Timing::Fixed => s.delay_s,
            Timing::Arrival => s.delay_s - s.offset_s,
        })
        .collect();
    let scatter: Vec<f64> = switches
        .iter()
        .map(|s| (s.delay_s - chosen.delay_of(trace, s.sample)).abs())
        .collect();
    let rss_short_tau_e = (chosen.lags.tau_e_s >= TAU_E_FAIL * trace.sigma_s)
        .then(|| rss_with_tau_e_at_most(trace, chosen, TAU_E_WARN * trace.sigma_s))
        .flatten();
    JointResponse {
        mode,
        delay_s: chosen.delay_s,
        delays: Spread::of(&own),
        resolution_s: 1.4826 * median(scatter),
        rss_fixed: fixed.rss,
        rss_arrival: arrival.rss,
        gain_radps_per_v: chosen.gain,
        tau_e_s: chosen.lags.tau_e_s,
        tau_m_s: chosen.lags.tau_m_s,
        rms_radps: chosen.rms(),
        rss_short_tau_e,
        lags_at_bound: lags_at_bound(&chosen.lags, trace.sigma_s),
    }
}
