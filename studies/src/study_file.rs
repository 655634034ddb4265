//! The study file: YAML in, checked axes out. Every error names the key it is about
//! (`axes.sigma_s: empty list`); the caller prefixes the file name.

use closed_loop::offline::SCENARIOS;
use rodr_controller::ControllerKind;
use serde::Deserialize;
use serde_yaml::Value;
use std::fmt;

/// Largest number of runs a study may expand to.
pub const MAX_ROWS: usize = 1_000_000;
/// Largest number of values one range may expand to.
pub const MAX_RANGE_VALUES: usize = 100_000;
/// Longest run accepted, s.
pub const MAX_DURATION_S: f64 = 3600.0;

/// A problem with the study file, with the key it is about.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyError {
    pub key: String,
    pub message: String,
}

impl StudyError {
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for StudyError {}

/// The swept quantities, in the order the grid nests them (first = outermost, seed innermost).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AxisKey {
    Controller,
    Scenario,
    PayloadKg,
    SigmaS,
    InductanceH,
    NominalScale,
    DisturbanceV,
    ActuationDelayS,
    CompensateDelay,
    DurationS,
    Seed,
}

impl AxisKey {
    pub const ALL: [AxisKey; 11] = [
        AxisKey::Controller,
        AxisKey::Scenario,
        AxisKey::PayloadKg,
        AxisKey::SigmaS,
        AxisKey::InductanceH,
        AxisKey::NominalScale,
        AxisKey::DisturbanceV,
        AxisKey::ActuationDelayS,
        AxisKey::CompensateDelay,
        AxisKey::DurationS,
        AxisKey::Seed,
    ];

    /// The key in the study file (and the column name).
    pub fn name(self) -> &'static str {
        match self {
            AxisKey::Controller => "controller",
            AxisKey::Scenario => "scenario",
            AxisKey::PayloadKg => "payload_kg",
            AxisKey::SigmaS => "sigma_s",
            AxisKey::InductanceH => "inductance_h",
            AxisKey::NominalScale => "nominal_scale",
            AxisKey::DisturbanceV => "disturbance_v",
            AxisKey::ActuationDelayS => "actuation_delay_s",
            AxisKey::CompensateDelay => "compensate_delay",
            AxisKey::DurationS => "duration_s",
            AxisKey::Seed => "seed",
        }
    }

    pub(crate) fn kind(self) -> ValueKind {
        match self {
            AxisKey::Controller | AxisKey::Scenario => ValueKind::Name,
            AxisKey::CompensateDelay => ValueKind::Bool,
            AxisKey::Seed => ValueKind::Int,
            _ => ValueKind::Float,
        }
    }

    /// True for axes whose values are numbers (can be plotted on a numeric axis).
    pub fn is_numeric(self) -> bool {
        matches!(self.kind(), ValueKind::Float | ValueKind::Int)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ValueKind {
    Name,
    Bool,
    Int,
    Float,
}

/// One value of an axis.
#[derive(Debug, Clone, PartialEq)]
pub enum AxisValue {
    Name(String),
    Bool(bool),
    Int(u64),
    Float(f64),
}

impl AxisValue {
    /// The value as a number for plots and sorting (names and bools: None).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            AxisValue::Int(i) => Some(*i as f64),
            AxisValue::Float(x) => Some(*x),
            _ => None,
        }
    }
}

impl fmt::Display for AxisValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AxisValue::Name(s) => write!(f, "{s}"),
            AxisValue::Bool(b) => write!(f, "{b}"),
            AxisValue::Int(i) => write!(f, "{i}"),
            AxisValue::Float(x) => write!(f, "{x}"),
        }
    }
}

/// What an axis sweeps: listed values, or (Monte-Carlo mode) a uniform draw in [from, to].
#[derive(Debug, Clone, PartialEq)]
pub enum AxisSpec {
    List(Vec<AxisValue>),
    UniformFloat { from: f64, to: f64 },
    UniformInt { from: u64, to: u64 },
}

/// Grid (Cartesian product of the axes) or Monte-Carlo (ranges drawn, lists crossed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Grid,
    MonteCarlo { draws: u64, draw_seed: u64 },
}

/// A checked study.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    pub name: String,
    pub mode: Mode,
    /// The axes the file sets, in [`AxisKey::ALL`] order.
    pub axes: Vec<(AxisKey, AxisSpec)>,
    /// The fields of `controller.nominal` that `nominal_scale` multiplies (default: all six).
    pub nominal_fields: Vec<String>,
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

/// Checks one value of `key` (its type was checked by the parser); the error names the key.
pub(crate) fn check_value(key: AxisKey, v: &AxisValue) -> Result<(), StudyError> {
    let k = format!("axes.{}", key.name());
    let bad = |why: &str| Err(StudyError::new(&k, format!("{v}: {why}")));
    match (key, v) {
        (AxisKey::Controller, AxisValue::Name(n)) => ControllerKind::parse(n)
            .map(|_| ())
            .map_err(|_| StudyError::new(&k, format!("`{n}`: not rodr, rtomndr or pd"))),
        (AxisKey::Scenario, AxisValue::Name(n)) => {
            if SCENARIOS.contains(&n.as_str()) {
                Ok(())
            } else {
                bad(&format!(
                    "unknown scenario (known: {})",
                    SCENARIOS.join(", ")
                ))
            }
        }
        (_, AxisValue::Float(x)) if !x.is_finite() => bad("must be finite"),
        (AxisKey::SigmaS, AxisValue::Float(x)) if !(*x > 0.0 && *x <= 1.0) => {
            bad("σ must lie in (0, 1] s")
        }
        (AxisKey::InductanceH | AxisKey::NominalScale, AxisValue::Float(x)) if *x <= 0.0 => {
            bad("must be > 0")
        }
        (AxisKey::DurationS, AxisValue::Float(x)) if !(*x > 0.0 && *x <= MAX_DURATION_S) => {
            bad(&format!("must lie in (0, {MAX_DURATION_S}] s"))
        }
        (
            AxisKey::PayloadKg | AxisKey::DisturbanceV | AxisKey::ActuationDelayS,
            AxisValue::Float(x),
        ) if *x < 0.0 => bad("must be >= 0"),
        _ => Ok(()),
    }
}

pub(crate) fn value_kind_name(key: AxisKey) -> &'static str {
    match key.kind() {
        ValueKind::Name => "a name",
        ValueKind::Bool => "true or false",
        ValueKind::Int => "an integer >= 0",
        ValueKind::Float => "a number",
    }
}
