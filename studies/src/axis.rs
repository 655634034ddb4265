//! The axes of a study: what each may vary ([`AxisKey`]), their values and specs, and the check
//! of one value; with [`StudyError`], the error that names the key it is about. `axis_parse`
//! reads them from YAML, `study_file` from the whole file.

use closed_loop::offline::SCENARIOS;
use rodr_controller::ControllerKind;
use std::fmt;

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
    LagModel,
    LqQPositionScale,
    DurationS,
    Seed,
}

impl AxisKey {
    pub const ALL: [AxisKey; 13] = [
        AxisKey::Controller,
        AxisKey::Scenario,
        AxisKey::PayloadKg,
        AxisKey::SigmaS,
        AxisKey::InductanceH,
        AxisKey::NominalScale,
        AxisKey::DisturbanceV,
        AxisKey::ActuationDelayS,
        AxisKey::CompensateDelay,
        AxisKey::LagModel,
        AxisKey::LqQPositionScale,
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
            AxisKey::LagModel => "lag_model",
            AxisKey::LqQPositionScale => "lq_q_position_scale",
            AxisKey::DurationS => "duration_s",
            AxisKey::Seed => "seed",
        }
    }

    pub(crate) fn kind(self) -> ValueKind {
        match self {
            AxisKey::Controller | AxisKey::Scenario | AxisKey::LagModel => ValueKind::Name,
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
            // 1e301, not its 302 digits
            AxisValue::Float(x) if x.abs() >= 1e15 => write!(f, "{x:e}"),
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
        (AxisKey::LagModel, AxisValue::Name(n)) => closed_loop::LagModel::parse(&k, n)
            .map(|_| ())
            .map_err(|_| StudyError::new(&k, format!("`{n}`: use none or armature"))),
        (_, AxisValue::Float(x)) if !x.is_finite() => bad("must be finite"),
        (AxisKey::SigmaS, AxisValue::Float(x)) if !(*x > 0.0 && *x <= 1.0) => {
            bad("σ must lie in (0, 1] s")
        }
        (
            AxisKey::InductanceH | AxisKey::NominalScale | AxisKey::LqQPositionScale,
            AxisValue::Float(x),
        ) if *x <= 0.0 => bad("must be > 0"),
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
