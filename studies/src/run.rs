//! From a [`Point`] to a [`Scenario`], and the runs themselves (in parallel, order kept).

use crate::grid::Point;
use crate::payload::with_payload;
use crate::study_file::{AxisKey, AxisValue, ChatterRule, Study, StudyError};
use closed_loop::offline::{self, Scenario};
use closed_loop::run_summary::RunSummary;
use closed_loop::{ClosedLoopError, LagModel};
use rodr_controller::{ControllerError, ControllerKind};
use serde::Serialize;

/// The parameters a run used, every axis resolved (defaults: the base scenario's).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Resolved {
    pub controller: String,
    pub scenario: String,
    pub payload_kg: f64,
    pub sigma_s: f64,
    pub inductance_h: f64,
    pub nominal_scale: f64,
    /// The nominal fields `nominal_scale` multiplies, `+`-joined (`all`: the six).
    pub nominal_fields: String,
    pub disturbance_v: f64,
    pub actuation_delay_s: f64,
    pub compensate_delay: bool,
    /// The lag every law was told: `none` or `armature` (closed_loop::LagModel).
    pub lag_model: String,
    /// The lag λ that told, s (RODR's `actuation_delay_s`, RTOMNDR's `rtomndr.lag_s`).
    pub known_lag_s: f64,
    pub lq_q_position_scale: f64,
    pub duration_s: f64,
    pub seed: u64,
}

/// A run ready to go.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub point: Point,
    /// When the run counts as `chattering`.
    pub chatter: ChatterRule,
    /// The line this run belongs to in tables and plots: the controller, plus the value of any
    /// swept non-numeric axis (`rodr compensate_delay=true`).
    pub group: String,
    pub resolved: Resolved,
    pub scenario: Scenario,
}

fn float(p: &Point, key: AxisKey) -> Option<f64> {
    p.get(key).and_then(AxisValue::as_f64)
}

fn name(p: &Point, key: AxisKey) -> Option<&str> {
    match p.get(key) {
        Some(AxisValue::Name(s)) => Some(s),
        _ => None,
    }
}

/// Multiplies the named fields of the controller's nominal motor model by `k`.
fn scale_nominal(s: &mut Scenario, k: f64, fields: &[String]) {
    let n = &mut s.controller.nominal;
    for (name, field) in [
        ("resistance_ohm", &mut n.resistance_ohm),
        ("torque_constant", &mut n.torque_constant),
        ("back_emf", &mut n.back_emf),
        ("rotor_inertia", &mut n.rotor_inertia),
        ("rotor_damping", &mut n.rotor_damping),
        ("gear_ratio", &mut n.gear_ratio),
    ] {
        if fields.iter().any(|f| f == name) {
            field.iter_mut().for_each(|x| *x *= k);
        }
    }
}

/// The scenario of one point: the base scenario with the point's axes applied.
fn scenario_of(p: &Point, nominal_fields: &[String]) -> Result<Scenario, String> {
    let base = name(p, AxisKey::Scenario).unwrap_or("paper-sim1");
    let mut s = offline::scenario(base).map_err(|e| e.to_string())?;
    if let Some(c) = name(p, AxisKey::Controller) {
        s.controller.controller = ControllerKind::parse(c).map_err(|e| e.to_string())?;
    }
    if let Some(x) = float(p, AxisKey::SigmaS) {
        s = s.with_sigma(x);
    }
    if let Some(AxisValue::Int(seed)) = p.get(AxisKey::Seed) {
        s = s.with_seed(*seed);
    }
    if let Some(x) = float(p, AxisKey::DurationS) {
        s = s.with_duration(x);
    }
    if let Some(x) = float(p, AxisKey::InductanceH) {
        s.plant.motor.inductance_h = [x, x];
    }
    if let Some(x) = float(p, AxisKey::PayloadKg) {
        s.plant.link = with_payload(s.plant.link, x);
    }
    if let Some(x) = float(p, AxisKey::NominalScale) {
        scale_nominal(&mut s, x, nominal_fields);
    }
    if let Some(x) = float(p, AxisKey::DisturbanceV) {
        s.plant.disturbance.amplitude_v = x;
    }
    let delay = float(p, AxisKey::ActuationDelayS).unwrap_or(0.0);
    s = s.with_actuation_delay(delay);
    let known_delay = match p.get(AxisKey::CompensateDelay) {
        Some(AxisValue::Bool(true)) => delay,
        _ => 0.0,
    };
    s = s.with_lag_model(lag_model(p), known_delay);
    if let Some(k) = float(p, AxisKey::LqQPositionScale) {
        s = s.with_q_position_scale(k);
    }
    Ok(s)
}

/// The point's lag model (checked when the file was read; `none` when the axis is not set).
fn lag_model(p: &Point) -> LagModel {
    name(p, AxisKey::LagModel)
        .and_then(|n| LagModel::parse("lag_model", n).ok())
        .unwrap_or_default()
}

fn resolve(p: &Point, s: &Scenario, nominal_fields: &[String]) -> Resolved {
    Resolved {
        controller: s.controller.controller.name().into(),
        scenario: s.name.clone(),
        payload_kg: float(p, AxisKey::PayloadKg).unwrap_or(0.0),
        sigma_s: s.controller.sigma_s,
        inductance_h: s.plant.motor.inductance_h[0],
        nominal_scale: float(p, AxisKey::NominalScale).unwrap_or(1.0),
        nominal_fields: if nominal_fields.len() == crate::study_file::NOMINAL_FIELDS.len() {
            "all".into()
        } else {
            nominal_fields.join("+")
        },
        disturbance_v: s.plant.disturbance.amplitude_v,
        actuation_delay_s: s.actuation_delay_s,
        compensate_delay: matches!(p.get(AxisKey::CompensateDelay), Some(AxisValue::Bool(true))),
        lag_model: lag_model(p).name().into(),
        known_lag_s: s.controller.rtomndr_lag_s,
        lq_q_position_scale: float(p, AxisKey::LqQPositionScale).unwrap_or(1.0),
        duration_s: s.duration_s,
        seed: s.plant.disturbance.seed,
    }
}

/// Checks the point's scenario against the run-time rules and the crates' own parameter
/// validation; the error names the row and the key.
fn check(s: &Scenario) -> Result<(), String> {
    if s.actuation_delay_s > s.controller.sigma_s {
        return Err(format!(
            "axes.actuation_delay_s: {} is more than sigma_s = {} (0 <= delay <= σ)",
            s.actuation_delay_s, s.controller.sigma_s
        ));
    }
    arm_plant_sim::actuation::delay_substeps(
        s.actuation_delay_s,
        s.controller.sigma_s,
        s.plant.integrator.substeps,
    )
    .map_err(|e| format!("axes.actuation_delay_s: {e}"))?;
    if s.samples() == 0 {
        return Err(format!(
            "axes.duration_s: {} s is less than one sample of σ = {} s",
            s.duration_s, s.controller.sigma_s
        ));
    }
    if s.samples() > offline::MAX_SAMPLES {
        return Err("axes.duration_s: too many samples (duration / σ)".into());
    }
    s.controller
        .validate()
        .map_err(|e| format!("controller parameters: {e}"))?;
    s.plant
        .validate()
        .map_err(|e| format!("plant parameters: {e}"))?;
    Ok(())
}

/// The jobs of every point, checked before anything runs.
pub fn jobs(points: Vec<Point>, study: &Study) -> Result<Vec<Job>, StudyError> {
    let nominal_fields = &study.nominal_fields;
    let categorical: Vec<AxisKey> = crate::grid::swept_axes(study)
        .into_iter()
        .filter(|k| !k.is_numeric() && *k != AxisKey::Controller)
        .collect();
    points
        .into_iter()
        .map(|p| {
            let row = |e: String| StudyError::new(format!("row {} ({})", p.index, p.describe()), e);
            let scenario = scenario_of(&p, nominal_fields).map_err(row)?;
            check(&scenario).map_err(row)?;
            let mut group = scenario.controller.controller.name().to_string();
            for k in &categorical {
                if let Some(v) = p.get(*k) {
                    group.push_str(&format!(" {}={v}", k.name()));
                }
            }
            Ok(Job {
                chatter: study.chatter,
                group,
                resolved: resolve(&p, &scenario, nominal_fields),
                point: p,
                scenario,
            })
        })
        .collect()
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Ran to the end and the error was below 1 mm at the end (settle_time_s is set).
    Ok,
    /// Ran to the end, finite, but |e| ≥ 1 mm at the end (settle_time_s is None).
    NotSettled,
    /// Ran to the end, finite, but the voltage chattered or saturated after the first second
    /// ([`ChatterRule`]), settled or not: not a run to call fine.
    Chattering,
    /// The state, error or voltage stopped being finite.
    Diverged,
    /// The runner refused or failed (an error or a panic).
    Failed,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::NotSettled => "not_settled",
            Status::Chattering => "chattering",
            Status::Diverged => "diverged",
            Status::Failed => "failed",
        }
    }
}

/// The result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub status: Status,
    pub reason: Option<String>,
    pub summary: Option<RunSummary>,
}

fn classify(summary: RunSummary, rule: &ChatterRule) -> Outcome {
    use closed_loop::run_summary::RunStatus;
    let (status, reason) = rule.classify(&summary);
    let status = match status {
        RunStatus::Ok => Status::Ok,
        RunStatus::NotSettled => Status::NotSettled,
        RunStatus::Chattering => Status::Chattering,
        RunStatus::Diverged => Status::Diverged,
    };
    Outcome {
        status,
        reason,
        summary: Some(summary),
    }
}

fn from_error(e: ClosedLoopError) -> Outcome {
    let diverged = matches!(
        e,
        ClosedLoopError::Controller(ControllerError::NonFiniteSample { .. })
    ) || matches!(&e, ClosedLoopError::Plant(m) if m.contains("non-finite"));
    Outcome {
        status: if diverged {
            Status::Diverged
        } else {
            Status::Failed
        },
        reason: Some(e.to_string()),
        summary: None,
    }
}

/// Runs one job: never panics, never keeps per-sample records (the callback is a no-op).
pub fn run_one(job: &Job) -> Outcome {
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        offline::run(&job.scenario, |_| {})
    }));
    match result {
        Ok(Ok(summary)) => classify(summary, &job.chatter),
        Ok(Err(e)) => from_error(e),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Outcome {
                status: Status::Failed,
                reason: Some(format!("panic: {msg}")),
                summary: None,
            }
        }
    }
}

/// Runs every job on `threads` threads (0 = all cores); `tick` is called after each run.
/// The outcomes are in job order whatever the thread count.
pub fn run_all(
    jobs: &[Job],
    threads: usize,
    tick: impl Fn() + Sync,
) -> Result<Vec<Outcome>, String> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start the thread pool: {e}"))?;
    Ok(pool.install(|| {
        jobs.par_iter()
            .map(|j| {
                let o = run_one(j);
                tick();
                o
            })
            .collect()
    }))
}
