//! What the limits test ([`crate::exciter`], `--test-limits`) says about the driver's limiter
//! and its NaN handling: which voltage acted during the over-limit samples and during the NaN
//! samples, read from joint j's response with its fitted motor model ([`crate::response`]).
//!
//! Over the test's samples the velocity is the model's response to the commands sent, with the
//! over-limit samples acting as one unknown voltage U_over and the NaN samples as another,
//! U_nan, plus the window's own free response, bias and the other joint's coupling (as in
//! [`crate::fit`]). Both unknowns
//! enter linearly, so one least-squares solve gives them. A limiter clips U_over to
//! `voltage_limit_v`; the contract's NaN handling makes U_nan 0 V (a driver that holds the
//! previous command instead shows U_nan ≈ the level before).

use nalgebra::{SMatrix, SVector};
use serde::Serialize;

use crate::contract::JointResponse;
use crate::exciter::{Exciter, LimitsPart, LIMITS_OVER, LIMITS_SAMPLES};
use crate::response::{forced, Lags};
use crate::{Finding, Verdict};

/// Samples at the test's start left out (the free response's start-up).
const SKIP: usize = 5;

/// The voltages that acted, V.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LimitsMeasured {
    /// What was commanded over the limit, and what acted.
    pub over_commanded_v: f64,
    pub over_acted_v: f64,
    /// The level before the NaN samples, and what acted during them.
    pub level_v: f64,
    pub nan_acted_v: f64,
}

/// Joint `j`'s limits test, read with its fitted response; `None` when it did not run.
pub fn measure(ex: &Exciter, j: usize, r: &JointResponse) -> Option<LimitsMeasured> {
    let start = ex.limits_start(j)?;
    let rows = ex.log().get(start..start + LIMITS_SAMPLES)?;
    let t: Vec<f64> = rows.iter().map(|r| r.t_s - rows[0].t_s).collect();
    let part = |k: usize| LimitsPart::at(k);
    let sent = |k: usize| rows[k].step.command_v.map_or(0.0, |v| v[j]);
    let known: Vec<f64> = (0..rows.len())
        .map(|k| match part(k) {
            LimitsPart::Over | LimitsPart::NotANumber => 0.0,
            _ => sent(k),
        })
        .collect();
    let only = |p: LimitsPart| -> Vec<f64> {
        (0..rows.len())
            .map(|k| if part(k) == p { 1.0 } else { 0.0 })
            .collect()
    };
    let lags = Lags {
        tau_e_s: r.tau_e_s,
        tau_m_s: r.tau_m_s,
    };
    let d = |_: usize| r.delay_s;
    let g = r.gain_radps_per_v;
    let base = forced(&lags, &t, &known, d);
    let over = forced(&lags, &t, &only(LimitsPart::Over), d);
    let nan = forced(&lags, &t, &only(LimitsPart::NotANumber), d);
    let mut gram = SMatrix::<f64, 6, 6>::zeros();
    let mut rhs = SVector::<f64, 6>::zeros();
    let other0 = rows[SKIP].qdot_radps[1 - j];
    for k in SKIP..rows.len() {
        let tk = t[k] - t[SKIP];
        let w = lags.from_omega(tk);
        let o = rows[k].qdot_radps[1 - j] - other0;
        let x = SVector::<f64, 6>::from([lags.from_z(tk), w, 1.0 - w, o, g * over[k], g * nan[k]]);
        let y = rows[k].qdot_radps[j] - g * base[k];
        gram += x * x.transpose();
        rhs += x * y;
    }
    let theta = gram.try_inverse()? * rhs;
    let first = |p: LimitsPart| (0..rows.len()).find(|&k| part(k) == p);
    let over_k = first(LimitsPart::Over)?;
    let nan_k = first(LimitsPart::NotANumber)?;
    Some(LimitsMeasured {
        over_commanded_v: sent(over_k),
        over_acted_v: theta[4],
        level_v: sent(nan_k - 1),
        nan_acted_v: theta[5],
    })
}

/// The limiter's and the NaN handling's findings for joint `j`.
pub fn findings(j: usize, m: &LimitsMeasured, limit_v: f64) -> Vec<Finding> {
    let joint = j + 1;
    let over = format!(
        "joint {joint}: {:.1} V commanded ({LIMITS_OVER} × voltage_limit_v {limit_v} V), {:.1} V acted",
        m.over_commanded_v, m.over_acted_v
    );
    let limiter = if m.over_acted_v <= 1.1 * limit_v {
        Finding::new("limiter", Verdict::Pass, format!("{over}: clipped"))
    } else if m.over_acted_v >= 0.9 * m.over_commanded_v {
        Finding::new(
            "limiter",
            Verdict::Fail,
            format!("{over}: no limiter at voltage_limit_v (the driver must clip to the motors' rating)"),
        )
    } else {
        Finding::new(
            "limiter",
            Verdict::Warn,
            format!("{over}: clipped above voltage_limit_v"),
        )
    };
    let nan = format!(
        "joint {joint}: NaN sent inside a {:.2} V level, {:.2} V acted",
        m.level_v, m.nan_acted_v
    );
    let tolerance = 0.3 * m.level_v.abs();
    let nan_f = if m.nan_acted_v.abs() <= tolerance {
        Finding::new("nan_handling", Verdict::Pass, format!("{nan}: NaN is 0 V"))
    } else if (m.nan_acted_v - m.level_v).abs() <= tolerance {
        Finding::new(
            "nan_handling",
            Verdict::Warn,
            format!("{nan}: the driver kept the previous command (the contract: NaN is 0 V)"),
        )
    } else {
        Finding::new(
            "nan_handling",
            Verdict::Fail,
            format!("{nan}: neither 0 V nor the previous command"),
        )
    };
    vec![limiter, nan_f]
}
