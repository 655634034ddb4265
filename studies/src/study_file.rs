//! The study file: YAML in, checked axes out. Every error names the key it is about
//! (`axes.sigma_s: empty list`); the caller prefixes the file name.

pub use crate::axis::{
    AxisKey, AxisSpec, AxisValue, Mode, StudyError, MAX_DURATION_S, MAX_RANGE_VALUES,
};
use serde::Deserialize;
use serde_yaml::Value;

/// Largest number of runs a study may expand to.
pub const MAX_ROWS: usize = 1_000_000;
/// A checked study.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    pub name: String,
    pub mode: Mode,
    /// The axes the file sets, in [`AxisKey::ALL`] order.
    pub axes: Vec<(AxisKey, AxisSpec)>,
    /// The fields of `controller.nominal` that `nominal_scale` multiplies (default: all six).
    pub nominal_fields: Vec<String>,
    /// When a run is `chattering`.
    pub chatter: ChatterRule,
}

pub use closed_loop::run_summary::ChatterRule;

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawChatter {
    saturated_fraction: Option<f64>,
    rms_voltage_step_v: Option<f64>,
}

fn parse_chatter(raw: Option<RawChatter>) -> Result<ChatterRule, StudyError> {
    let raw = raw.unwrap_or_default();
    let d = ChatterRule::default();
    let rule = ChatterRule {
        saturated_fraction: raw.saturated_fraction.unwrap_or(d.saturated_fraction),
        rms_voltage_step_v: raw.rms_voltage_step_v.unwrap_or(d.rms_voltage_step_v),
    };
    if !(0.0..=1.0).contains(&rule.saturated_fraction) {
        return Err(StudyError::new(
            "chatter.saturated_fraction",
            format!("{}: must lie in [0, 1]", rule.saturated_fraction),
        ));
    }
    if !(rule.rms_voltage_step_v.is_finite() && rule.rms_voltage_step_v > 0.0) {
        return Err(StudyError::new(
            "chatter.rms_voltage_step_v",
            format!("{}: must be a finite number > 0 V", rule.rms_voltage_step_v),
        ));
    }
    Ok(rule)
}

/// The fields of the nominal motor model (`rodr_controller::nominal_model::NominalMotorParams`).
pub const NOMINAL_FIELDS: [&str; 6] = [
    "resistance_ohm",
    "torque_constant",
    "back_emf",
    "rotor_inertia",
    "rotor_damping",
    "gear_ratio",
];

fn parse_nominal_fields(v: Option<Vec<String>>) -> Result<Vec<String>, StudyError> {
    let Some(v) = v else {
        return Ok(NOMINAL_FIELDS.iter().map(|s| s.to_string()).collect());
    };
    if v.is_empty() {
        return Err(StudyError::new("nominal_fields", "empty list"));
    }
    for (i, f) in v.iter().enumerate() {
        if !NOMINAL_FIELDS.contains(&f.as_str()) {
            return Err(StudyError::new(
                format!("nominal_fields[{i}]"),
                format!("`{f}`: not one of {}", NOMINAL_FIELDS.join(", ")),
            ));
        }
        if v[..i].contains(f) {
            return Err(StudyError::new(
                format!("nominal_fields[{i}]"),
                format!("`{f}` twice"),
            ));
        }
    }
    Ok(v)
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStudy {
    #[serde(default)]
    name: Option<String>,
    /// Free text for the reader; not used.
    #[serde(default, rename = "description")]
    _description: Option<String>,
    #[serde(default)]
    mode: Option<String>,
    #[serde(default)]
    draws: Option<u64>,
    #[serde(default)]
    draw_seed: Option<u64>,
    #[serde(default)]
    nominal_fields: Option<Vec<String>>,
    #[serde(default)]
    chatter: Option<RawChatter>,
    axes: RawAxes,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAxes {
    controller: Option<Value>,
    scenario: Option<Value>,
    payload_kg: Option<Value>,
    sigma_s: Option<Value>,
    inductance_h: Option<Value>,
    nominal_scale: Option<Value>,
    disturbance_v: Option<Value>,
    actuation_delay_s: Option<Value>,
    compensate_delay: Option<Value>,
    lag_model: Option<Value>,
    lq_q_position_scale: Option<Value>,
    duration_s: Option<Value>,
    seed: Option<Value>,
}

impl RawAxes {
    fn take(&mut self, key: AxisKey) -> Option<Value> {
        match key {
            AxisKey::Controller => self.controller.take(),
            AxisKey::Scenario => self.scenario.take(),
            AxisKey::PayloadKg => self.payload_kg.take(),
            AxisKey::SigmaS => self.sigma_s.take(),
            AxisKey::InductanceH => self.inductance_h.take(),
            AxisKey::NominalScale => self.nominal_scale.take(),
            AxisKey::DisturbanceV => self.disturbance_v.take(),
            AxisKey::ActuationDelayS => self.actuation_delay_s.take(),
            AxisKey::CompensateDelay => self.compensate_delay.take(),
            AxisKey::LagModel => self.lag_model.take(),
            AxisKey::LqQPositionScale => self.lq_q_position_scale.take(),
            AxisKey::DurationS => self.duration_s.take(),
            AxisKey::Seed => self.seed.take(),
        }
    }
}

/// Parses and checks a study file's text; `default_name` names a study without `name:`.
pub fn parse(text: &str, default_name: &str) -> Result<Study, StudyError> {
    let raw: RawStudy =
        serde_yaml::from_str(text).map_err(|e| StudyError::new("", e.to_string()))?;
    let mode = parse_mode(&raw)?;
    let nominal_fields = parse_nominal_fields(raw.nominal_fields)?;
    let chatter = parse_chatter(raw.chatter)?;
    let mut axes_raw = raw.axes;
    let mut axes = Vec::new();
    for key in AxisKey::ALL {
        if let Some(v) = axes_raw.take(key) {
            let spec = crate::axis_parse::parse_axis(key, &v, mode)?;
            axes.push((key, spec));
        }
    }
    check_row_count(&axes, mode)?;
    Ok(Study {
        name: raw.name.unwrap_or_else(|| default_name.into()),
        mode,
        axes,
        nominal_fields,
        chatter,
    })
}

fn parse_mode(raw: &RawStudy) -> Result<Mode, StudyError> {
    match raw.mode.as_deref().unwrap_or("grid") {
        "grid" => {
            if raw.draws.is_some() {
                return Err(StudyError::new("draws", "only for mode: monte_carlo"));
            }
            if raw.draw_seed.is_some() {
                return Err(StudyError::new("draw_seed", "only for mode: monte_carlo"));
            }
            Ok(Mode::Grid)
        }
        "monte_carlo" => match raw.draws {
            Some(0) => Err(StudyError::new("draws", "must be >= 1")),
            Some(draws) => Ok(Mode::MonteCarlo {
                draws,
                draw_seed: raw.draw_seed.unwrap_or(0),
            }),
            None => Err(StudyError::new("draws", "mode: monte_carlo needs draws: N")),
        },
        other => Err(StudyError::new(
            "mode",
            format!("`{other}`: use grid or monte_carlo"),
        )),
    }
}

/// Number of runs the axes expand to (saturating).
pub fn row_count(axes: &[(AxisKey, AxisSpec)], mode: Mode) -> usize {
    let lists = axes
        .iter()
        .filter_map(|(_, s)| match s {
            AxisSpec::List(v) => Some(v.len()),
            _ => None,
        })
        .fold(1usize, |a, n| a.saturating_mul(n));
    match mode {
        Mode::Grid => lists,
        Mode::MonteCarlo { draws, .. } => {
            lists.saturating_mul(usize::try_from(draws).unwrap_or(usize::MAX))
        }
    }
}

fn check_row_count(axes: &[(AxisKey, AxisSpec)], mode: Mode) -> Result<(), StudyError> {
    let n = row_count(axes, mode);
    if n > MAX_ROWS {
        return Err(StudyError::new(
            "axes",
            format!("the study expands to {n} runs, more than the {MAX_ROWS} accepted"),
        ));
    }
    Ok(())
}
