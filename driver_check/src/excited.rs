//! What an excitation ([`crate::exciter`]) says about a driver: per joint its actuation
//! contract and delay ([`crate::contract`]) and its motor response against the controller's
//! nominal model; the watchdog; each a [`Finding`].
//!
//! **The motor model as the law sees it.** The law's nominal model is the motors alone (eq.
//! 9-18); in joint coordinates it has an input gain b̂ = r̂K̂_m/(Ĵ_mR̂) (joint acceleration per
//! volt) and a steady-state speed per volt ĝ = r̂K̂_m/(R̂B̂_m + K̂_mK̂_b). The excitation measures
//! g and b = g/τ_m of the motor *with the arm it carries*, so b ≤ b̂ even for exact motor data:
//! J_eff = r̂K̂_m/(R̂ b) is the rotor inertia plus the arm's, reflected. The time-delay estimate
//! fails when Ĵ_m is too large against what it drives; the studies (docs/STUDIES.md,
//! "Nominal-model error", `nominal_scale.yaml`) found on the paper's arm that RODR holds for
//! Ĵ_m up to 0.95 × 1.78 J_m and breaks from 0.95 × 3.16 J_m, and on that arm this check
//! measures J_eff = 10.65 J_m (joint 1) and 10.24 J_m (joint 2) (`excite_lockstep.rs`): hence
//! the limits [`INERTIA_HOLDS`] (0.159) and [`INERTIA_BREAKS`] (0.282) on Ĵ_m/J_eff (the
//! stricter joint's) and [`INERTIA_LOW`] (0.052). They are the paper arm's; on another arm
//! they are the best evidence there is, not a proof. The check does
//! not replace the data-sheet values by fitted ones: it says which field looks wrong.
//!
//! **The armature.** The studies (docs/STUDIES.md, "Inductance") found the paper's RODR settles
//! for L/R below 0.86σ and chatters from 0.86σ on the paper's arm (told the armature's lag it held
//! to 1.25σ): τ_e is a warning from [`TAU_E_WARN`]σ, a failure from [`TAU_E_FAIL`]σ when the
//! data resolve it (a delay that wanders, as a Python driver's under load, can smear into a slow
//! fitted τ_e that a short one explains about as well: that is a warning, "unclear").

use serde::Serialize;

use crate::contract::{measure, JointResponse, LagDoubt, Mode};
use crate::exciter::{velocity_fault, Exciter, Phase, Row, Wiring};
use crate::fit::Trace;
use crate::limits::{self, LimitsMeasured};
use crate::{Finding, Verdict};

/// The studies' nominal Ĵ_m is 0.95 × scale × J_m; RODR held up to this scale...
const STUDY_HOLDS_SCALE: f64 = 1.78;
/// ...broke from this one...
const STUDY_BREAKS_SCALE: f64 = 3.16;
/// ...and degraded slowly below this one.
const STUDY_LOW_SCALE: f64 = 0.56;
/// J_eff/J_m this check measures on the paper's arm: joint 1 10.65, joint 2 10.24
/// (`excite_lockstep.rs`, a fixed 0.6 ms driver; the limits take the stricter joint: the larger
/// ratio for the upper, the smaller for the lower).
const PAPER_JEFF_OVER_JM: [f64; 2] = [10.65, 10.24];
/// Ĵ_m/J_eff up to which the studies saw RODR hold.
pub const INERTIA_HOLDS: f64 = 0.95 * STUDY_HOLDS_SCALE / PAPER_JEFF_OVER_JM[0];
/// Ĵ_m/J_eff from which the studies saw RODR break.
pub const INERTIA_BREAKS: f64 = 0.95 * STUDY_BREAKS_SCALE / PAPER_JEFF_OVER_JM[0];
/// Ĵ_m/J_eff below which the studies saw RODR degrade.
pub const INERTIA_LOW: f64 = 0.95 * STUDY_LOW_SCALE / PAPER_JEFF_OVER_JM[1];
/// τ_e/σ from which the armature is a warning...
pub const TAU_E_WARN: f64 = 0.75;
/// ...and a failure, where the fit is firm ([`JointResponse::lag_doubt`]; a warning where it
/// is not).
pub const TAU_E_FAIL: f64 = 1.0;
/// The contract's watchdog, s, and the most this check accepts, s.
pub const WATCHDOG_S: f64 = 0.1;
const WATCHDOG_MAX_S: f64 = 0.15;

/// The controller's nominal motor fields for one joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NominalJoint {
    pub resistance_ohm: f64,
    pub torque_constant: f64,
    pub back_emf: f64,
    pub rotor_inertia: f64,
    pub rotor_damping: f64,
    pub gear_ratio: f64,
}

impl NominalJoint {
    /// b̂, rad/s² per V.
    pub fn input_gain(&self) -> f64 {
        self.gear_ratio * self.torque_constant / (self.rotor_inertia * self.resistance_ohm)
    }

    /// ĝ, rad/s per V.
    pub fn speed_per_volt(&self) -> f64 {
        self.gear_ratio * self.torque_constant
            / (self.resistance_ohm * self.rotor_damping + self.torque_constant * self.back_emf)
    }
}

/// The motor model's comparison for one joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotorCheck {
    /// g / ĝ.
    pub speed_ratio: f64,
    /// J_eff, kg·m² (motor side).
    pub j_eff_kgm2: f64,
    /// Ĵ_m / J_eff.
    pub inertia_ratio: f64,
    pub tau_e_s: f64,
    /// Why the lags are no firm figure, if they are not ([`JointResponse::lag_doubt`]).
    pub lag_doubt: Option<LagDoubt>,
}

/// Everything measured by one excitation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Excited {
    pub joints: [Option<JointResponse>; 2],
    pub motors: [Option<MotorCheck>; 2],
    /// From the last command published to the driver's 0 V, s (`None`: not seen).
    pub watchdog_s: Option<f64>,
    /// The limits test per joint (with `--test-limits`).
    pub limits: [Option<LimitsMeasured>; 2],
    pub findings: Vec<Finding>,
}

fn trace_columns(rows: &[Row], joint: usize) -> [Vec<f64>; 5] {
    let mut c: [Vec<f64>; 5] = Default::default();
    let rows: Vec<&Row> = rows
        .iter()
        .filter(|r| r.phase == Phase::Excite(joint))
        .collect();
    let t0 = rows.first().map_or(0.0, |r| r.t_s);
    for r in rows {
        c[4].push(r.t_s - t0);
        c[0].push(r.qdot_radps[joint]);
        c[1].push(r.qdot_radps[1 - joint]);
        c[2].push(r.step.command_v.map_or(0.0, |v| v[joint]));
        c[3].push(r.step.offset_s);
    }
    c
}

/// One joint's contract and response from the excitation's log.
pub fn joint_response(ex: &Exciter, joint: usize) -> Option<JointResponse> {
    let [omega, other, u, offset, t] = trace_columns(ex.log(), joint);
    let trace = Trace {
        sigma_s: ex.settings().sigma_s,
        t_s: &t,
        omega: &omega,
        other_omega: &other,
        u: &u,
        offset_s: &offset,
    };
    measure(&trace, ex.settings().excite_v)
}

/// The motor comparison of a measured response against the nominal fields.
pub fn motor_check(r: &JointResponse, nominal: &NominalJoint) -> MotorCheck {
    let b = r.gain_radps_per_v / r.tau_m_s;
    let j_eff = nominal.gear_ratio * nominal.torque_constant / (nominal.resistance_ohm * b);
    MotorCheck {
        speed_ratio: r.gain_radps_per_v / nominal.speed_per_volt(),
        j_eff_kgm2: j_eff,
        inertia_ratio: nominal.rotor_inertia / j_eff,
        tau_e_s: r.tau_e_s,
        lag_doubt: r.lag_doubt(),
    }
}

/// When the driver went to 0 V after the last command, from joint 1's response (the held
/// command carries the excitation's voltage on it), s after that command's sample: the first
/// silent sample whose acceleration jumps by a fifth of what dropping the held voltage would
/// (g·V/τ_m, from the fit) and beyond 5× the acceleration noise while the command was held.
pub fn watchdog(ex: &Exciter, response: &JointResponse) -> Option<f64> {
    let rows: Vec<&Row> = ex
        .log()
        .iter()
        .filter(|r| matches!(r.phase, Phase::WatchdogHold | Phase::Silence))
        .collect();
    let last = rows.iter().rposition(|r| r.step.command_v.is_some())?;
    let held = rows[last].step.command_v.map_or(0.0, |v| v[0]);
    let w: Vec<f64> = rows.iter().map(|r| r.qdot_radps[0]).collect();
    let jerk = |k: usize| (w[k + 1] - 2.0 * w[k] + w[k - 1]).abs();
    let s = ex.settings().sigma_s;
    let expected = (response.gain_radps_per_v * held / response.tau_m_s * s).abs();
    // One row per answered sample: the first jump's instant from its stamp.
    let mut quiet: Vec<f64> = (last.saturating_sub(100).max(1)..last).map(jerk).collect();
    quiet.sort_by(f64::total_cmp);
    let noise = quiet.get(quiet.len() * 9 / 10).copied().unwrap_or(0.0);
    let threshold = (0.2 * expected).max(5.0 * noise);
    (last + 1..w.len().saturating_sub(1))
        .find(|&k| jerk(k) > threshold)
        .map(|k| rows[k].t_s - rows[last].t_s)
}

fn ms(x: f64) -> String {
    format!("{:.3} ms", x * 1e3)
}

/// The paper's law on an `on_arrival` driver only if a command acts within this (README), s.
pub const ON_ARRIVAL_MAX_S: f64 = 0.00015;

fn contract_finding(j: usize, r: &JointResponse) -> Finding {
    let d = r.delays.map_or(String::new(), |d| {
        format!(
            "delay p50 {} / p99 {} / max {} over {} commands",
            ms(d.p50),
            ms(d.p99),
            ms(d.max),
            d.n
        )
    });
    let figure = format!(
        "joint {}: {}: {d}; one command resolved to ±{} (fit: fixed {:.3e}, arrival {:.3e})",
        j + 1,
        r.mode.name(),
        ms(r.resolution_s),
        r.rss_fixed,
        r.rss_arrival
    );
    let verdict = match r.mode {
        Mode::Unclear => Verdict::Warn,
        Mode::OnArrival if r.delay_s > ON_ARRIVAL_MAX_S => Verdict::Warn,
        _ => Verdict::Pass,
    };
    Finding::new("actuation", verdict, figure)
}

fn motor_findings(j: usize, m: &MotorCheck, sigma_s: f64) -> Vec<Finding> {
    let inertia = m.inertia_ratio;
    let lag_at_bound = m.lag_doubt == Some(LagDoubt::AtSearchBound);
    let (v, what) = if inertia >= INERTIA_BREAKS && lag_at_bound {
        (
            Verdict::Warn,
            "beyond the studies' break, but unclear: a lag sits on the fit's bound (J_eff comes from τ_m)",
        )
    } else if inertia >= INERTIA_BREAKS {
        (
            Verdict::Fail,
            "nominal.rotor_inertia is too large for what the motor drives: the studies' break",
        )
    } else if inertia > INERTIA_HOLDS {
        (
            Verdict::Warn,
            "nominal.rotor_inertia is beyond where the studies saw the law hold",
        )
    } else if inertia < INERTIA_LOW {
        (
            Verdict::Warn,
            "nominal.rotor_inertia is small: the studies saw the law degrade slowly below",
        )
    } else {
        (Verdict::Pass, "within the studies' window")
    };
    let inertia_f = Finding::new(
        "motor_inertia",
        v,
        format!(
            "joint {}: J_eff {:.3e} kg·m² (rotor and arm), nominal Ĵ_m/J_eff {:.3} (window {INERTIA_LOW:.3}-{INERTIA_HOLDS:.3}, break {INERTIA_BREAKS:.3}): {what}",
            j + 1,
            m.j_eff_kgm2,
            inertia
        ),
    );
    let speed_v = if (0.5..=2.0).contains(&m.speed_ratio) {
        Verdict::Pass
    } else {
        Verdict::Warn
    };
    let speed_f = Finding::new(
        "motor_speed",
        speed_v,
        format!(
            "joint {}: speed per volt {:.3} × the nominal model's (beyond 0.5-2: check back_emf, resistance_ohm, rotor_damping, gear_ratio)",
            j + 1,
            m.speed_ratio
        ),
    );
    let te = m.tau_e_s / sigma_s;
    let te_v = if te >= TAU_E_FAIL && m.lag_doubt.is_none() {
        Verdict::Fail
    } else if te >= TAU_E_WARN {
        Verdict::Warn
    } else {
        Verdict::Pass
    };
    let unresolved = match m.lag_doubt.filter(|_| te >= TAU_E_WARN) {
        None => String::new(),
        Some(LagDoubt::UnclearTiming) => {
            " (unclear: no timing fits clearly, so neither do the lags)".to_owned()
        }
        Some(LagDoubt::AtSearchBound) => {
            " (unclear: a lag sits on the fit's bound; the model does not fit this driver)"
                .to_owned()
        }
        Some(LagDoubt::ShortFitsAsWell(r)) => {
            format!(" (unclear: τ_e ≤ {TAU_E_WARN}σ fits nearly as well, residual ratio {r:.2})")
        }
    };
    let te_f = Finding::new(
        "armature",
        te_v,
        format!(
            "joint {}: electrical time constant {} = {te:.2}σ{unresolved} (the studies: the paper's RODR settles below 0.86σ)",
            j + 1,
            ms(m.tau_e_s)
        ),
    );
    vec![inertia_f, speed_f, te_f]
}

fn watchdog_finding(w: Option<f64>) -> Finding {
    match w {
        Some(t) if t <= WATCHDOG_MAX_S => Finding::new(
            "watchdog",
            Verdict::Pass,
            format!(
                "0 V {} after the last command (contract ~{WATCHDOG_S} s)",
                ms(t)
            ),
        ),
        Some(t) => Finding::new(
            "watchdog",
            Verdict::Warn,
            format!(
                "0 V only {} after the last command (contract ~{WATCHDOG_S} s)",
                ms(t)
            ),
        ),
        None => Finding::new(
            "watchdog",
            Verdict::Fail,
            "the driver kept the last command while none came (no watchdog within the silence)"
                .to_owned(),
        ),
    }
}

/// The probes' velocity finding: the reported velocity against the position's change.
fn probe_velocity_finding(scale: [f64; 2]) -> Finding {
    match velocity_fault(scale) {
        Some(why) => Finding::new("velocity", Verdict::Fail, why),
        None => Finding::new(
            "velocity",
            Verdict::Pass,
            format!(
                "over the probes ∫q̇dt ÷ Δq = {:.3} (joint 1), {:.3} (joint 2)",
                scale[0], scale[1]
            ),
        ),
    }
}

/// The probes' finding ([`crate::exciter`]): the response matrix, and what is wrong with it.
fn wiring_finding(w: &Wiring) -> Finding {
    match w.fault() {
        Some(why) => Finding::new("wiring", Verdict::Fail, why),
        None => Finding::new(
            "wiring",
            Verdict::Pass,
            format!(
                "each joint's command moves it forward: {} > 0",
                w.describe()
            ),
        ),
    }
}

/// Samples skipped above this fraction are a warning.
const SKIPPED_WARN: f64 = 0.01;

/// How many samples the check answered during the excitation and how many it skipped (a stamp
/// gap of more than 1.5σ: the sample was superseded before the check read it, as it would be
/// for a controller on this host). The fit works from the stamps, so a gap shifts nothing; many
/// say the host is too loaded for σ.
fn samples_finding(ex: &Exciter) -> Finding {
    let s = ex.settings().sigma_s;
    let t: Vec<f64> = ex
        .log()
        .iter()
        .filter(|r| r.phase != Phase::Settle)
        .map(|r| r.t_s)
        .collect();
    let skipped: usize = t
        .windows(2)
        .map(|w| ((w[1] - w[0]) / s).round() as i64 - 1)
        .filter(|&m| m > 0)
        .map(|m| m as usize)
        .sum();
    let share = skipped as f64 / (t.len() + skipped).max(1) as f64;
    let verdict = if share > SKIPPED_WARN {
        Verdict::Warn
    } else {
        Verdict::Pass
    };
    let loaded = if verdict == Verdict::Warn {
        "; this many say the check's host is too loaded for σ, which blurs the contract: run the check on SCHED_FIFO (--realtime-priority) or on a quieter host"
    } else {
        ""
    };
    Finding::new(
        "samples",
        verdict,
        format!(
            "answered {} samples, skipped {skipped} ({:.1} %): the fit takes each sample's stamp{loaded}",
            t.len(),
            100.0 * share
        ),
    )
}

/// The limits test's findings (when it ran): per joint from its fitted response; an abort
/// during it means a command the driver should have clipped or zeroed reached the motor.
fn limits_findings(
    ex: &Exciter,
    joints: &[Option<JointResponse>; 2],
    findings: &mut Vec<Finding>,
) -> [Option<LimitsMeasured>; 2] {
    let mut out = [None, None];
    if ex.limits_start(0).is_none() {
        return out;
    }
    let aborted_in_limits = ex.phase() == Phase::Aborted
        && ex
            .log()
            .iter()
            .rev()
            .find(|r| r.phase != Phase::Aborted)
            .is_some_and(|r| matches!(r.phase, Phase::Limits(_)));
    if aborted_in_limits {
        findings.push(Finding::new(
            "limiter",
            Verdict::Fail,
            "the arm crossed an abort limit during the limits test: an over-limit or NaN command reached the motor".to_owned(),
        ));
        return out;
    }
    let limit_v = ex.settings().voltage_limit_v;
    for (j, r) in joints.iter().enumerate() {
        if let Some(m) = r.as_ref().and_then(|r| limits::measure(ex, j, r)) {
            findings.extend(limits::findings(j, &m, limit_v));
            out[j] = Some(m);
        }
    }
    out
}

/// Everything an excitation measured, against the nominal fields of both joints.
pub fn analyse(ex: &Exciter, nominal: &[NominalJoint; 2]) -> Excited {
    let s = ex.settings().sigma_s;
    let mut findings = Vec::new();
    if let Some(why) = ex.abort_reason() {
        findings.push(Finding::new(
            "excitation",
            Verdict::Fail,
            format!("aborted: {why}"),
        ));
    }
    let (_, did_not_rest) = ex.posture();
    if did_not_rest {
        findings.push(Finding::new(
            "rest",
            Verdict::Warn,
            format!(
                "the arm did not come to rest at 0 V within {} s (gravity?): excited around where it was",
                ex.settings().rest_timeout_s
            ),
        ));
    }
    findings.push(samples_finding(ex));
    if let Some(a) = ex.velocity_scale() {
        findings.push(probe_velocity_finding(a));
    }
    if let Some(w) = ex.wiring() {
        findings.push(wiring_finding(&w));
    }
    let joints = [joint_response(ex, 0), joint_response(ex, 1)];
    let mut motors = [None, None];
    for (j, r) in joints.iter().enumerate() {
        match r {
            Some(r) => {
                findings.push(contract_finding(j, r));
                let m = motor_check(r, &nominal[j]);
                findings.extend(motor_findings(j, &m, s));
                motors[j] = Some(m);
            }
            None if ex.abort_reason().is_none() => findings.push(Finding::new(
                "actuation",
                Verdict::Fail,
                format!("joint {}: the response could not be fitted", j + 1),
            )),
            None => {}
        }
    }
    let watchdog_s = match (&joints[0], ex.phase()) {
        (Some(r), Phase::Done) => watchdog(ex, r),
        _ => None,
    };
    if ex.phase() == Phase::Done {
        findings.push(watchdog_finding(watchdog_s));
    }
    if let (Some(a), Some(b)) = (&joints[0], &joints[1]) {
        if a.mode != b.mode {
            findings.push(Finding::new(
                "actuation",
                Verdict::Warn,
                format!(
                    "the joints disagree: {} and {}",
                    a.mode.name(),
                    b.mode.name()
                ),
            ));
        }
    }
    let limits = limits_findings(ex, &joints, &mut findings);
    Excited {
        joints,
        motors,
        watchdog_s,
        limits,
        findings,
    }
}
