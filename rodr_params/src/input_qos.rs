//! The QoS of a node's input reader as parameters (the controller's `/joint_states`, the plant's
//! `/motor_voltages`): `qos.reliability` = `reliable` (default) | `best_effort` (a
//! `SensorDataQoS` driver), `qos.depth` = 1-10000 (default 10). The DDS profile made from them,
//! and the watch that warns about publishers the reader cannot match, are
//! `rodr_ros::input_qos`'s.

use crate::{ParamMap, ParamTable, ParamValue};

/// `reliable` | `best_effort`.
pub const RELIABILITY: &str = "qos.reliability";
/// Keep-last depth of the reader's history.
pub const DEPTH: &str = "qos.depth";
/// Largest `qos.depth`.
pub const MAX_DEPTH: i64 = 10_000;

/// The parameters (today's reader: reliable, keep last 10), fixed after start.
pub fn table() -> ParamTable {
    ParamTable::new()
        .fixed(
            RELIABILITY,
            ParamValue::String("reliable".into()),
            "",
            "the input reader's reliability: reliable | best_effort (for a SensorDataQoS \
             publisher, which a reliable reader never matches)",
        )
        .fixed(
            DEPTH,
            ParamValue::Integer(10),
            "",
            "the input reader's keep-last depth (1-10000)",
        )
}

/// The parameters with their defaults.
pub fn declared() -> Vec<(String, ParamValue)> {
    table().declared()
}

/// Checks one of the two parameters' values (`None`: not one of them).
pub fn check(name: &str, value: &ParamValue) -> Option<Result<(), String>> {
    let r = match (name, value) {
        (RELIABILITY, ParamValue::String(s)) if s == "reliable" || s == "best_effort" => Ok(()),
        (RELIABILITY, v) => Err(format!("{v:?}: \"reliable\" or \"best_effort\"")),
        (DEPTH, ParamValue::Integer(d)) if (1..=MAX_DEPTH).contains(d) => Ok(()),
        (DEPTH, v) => Err(format!("{v:?}: an integer 1-{MAX_DEPTH}")),
        _ => return None,
    };
    Some(r)
}

/// The input reader's QoS as the parameters ask for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputQos {
    /// Reliable (else best effort).
    pub reliable: bool,
    /// Keep-last depth.
    pub depth: usize,
}

/// The reader's QoS from the parameters (defaults where absent), or why a value is refused.
pub fn from_params(m: &ParamMap) -> Result<InputQos, String> {
    let defaults = declared();
    let get = |name: &str| -> Result<ParamValue, String> {
        let v = m
            .get(name)
            .or_else(|| defaults.iter().find(|(n, _)| n == name).map(|(_, v)| v))
            .cloned()
            .ok_or_else(|| format!("`{name}` missing"))?;
        match check(name, &v) {
            Some(Err(e)) => Err(format!("`{name}` {e}")),
            _ => Ok(v),
        }
    };
    let depth = match get(DEPTH)? {
        ParamValue::Integer(d) => d as usize,
        _ => 10,
    };
    let reliable = matches!(get(RELIABILITY)?, ParamValue::String(s) if s == "reliable");
    Ok(InputQos { reliable, depth })
}
