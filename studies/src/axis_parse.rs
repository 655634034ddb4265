//! One axis of the study file: a list (`[a, b]`), one value (`a`), or a range
//! (`{from, to, steps}` / `{from, to, step}`, `log: true` for geometric spacing with `steps`;
//! in Monte-Carlo mode `{from, to}` is drawn uniformly).

use crate::axis::{
    check_value, value_kind_name, AxisKey, AxisSpec, AxisValue, Mode, StudyError, ValueKind,
    MAX_RANGE_VALUES,
};
use serde_yaml::Value;

/// Parses the YAML value of axis `key`.
pub fn parse_axis(key: AxisKey, v: &Value, mode: Mode) -> Result<AxisSpec, StudyError> {
    let k = format!("axes.{}", key.name());
    match v {
        Value::Sequence(items) => {
            if items.is_empty() {
                return Err(StudyError::new(&k, "empty list"));
            }
            let values = items
                .iter()
                .enumerate()
                .map(|(i, item)| scalar(key, item).map_err(|e| at_index(e, i)))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(AxisSpec::List(values))
        }
        Value::Mapping(m) => range(key, m, mode),
        Value::Tagged(_) => Err(StudyError::new(&k, "YAML tags are not accepted")),
        other => Ok(AxisSpec::List(vec![scalar(key, other)?])),
    }
}

fn at_index(e: StudyError, i: usize) -> StudyError {
    StudyError::new(format!("{}[{i}]", e.key), e.message)
}

/// One scalar of the axis's type, checked.
fn scalar(key: AxisKey, v: &Value) -> Result<AxisValue, StudyError> {
    let k = format!("axes.{}", key.name());
    let wrong = || {
        StudyError::new(
            &k,
            format!("{}: expected {}", show(v), value_kind_name(key)),
        )
    };
    let value = match (key.kind(), v) {
        (ValueKind::Name, Value::String(s)) => AxisValue::Name(s.clone()),
        (ValueKind::Bool, Value::Bool(b)) => AxisValue::Bool(*b),
        (ValueKind::Int, Value::Number(n)) => AxisValue::Int(n.as_u64().ok_or_else(wrong)?),
        (ValueKind::Float, Value::Number(n)) => AxisValue::Float(n.as_f64().ok_or_else(wrong)?),
        _ => return Err(wrong()),
    };
    check_value(key, &value)?;
    Ok(value)
}

fn show(v: &Value) -> String {
    serde_yaml::to_string(v)
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "value".into())
}

/// The keys of a range mapping.
#[derive(Debug, Default)]
struct RangeKeys {
    from: Option<f64>,
    to: Option<f64>,
    steps: Option<u64>,
    step: Option<f64>,
    log: bool,
}

fn range_keys(key: AxisKey, m: &serde_yaml::Mapping) -> Result<RangeKeys, StudyError> {
    let k = format!("axes.{}", key.name());
    let mut r = RangeKeys::default();
    for (name, v) in m {
        let name = name.as_str().unwrap_or("?");
        let kk = format!("{k}.{name}");
        let num = || {
            v.as_f64()
                .ok_or_else(|| StudyError::new(&kk, format!("{}: expected a number", show(v))))
        };
        match name {
            "from" => r.from = Some(num()?),
            "to" => r.to = Some(num()?),
            "step" => r.step = Some(num()?),
            "steps" => {
                r.steps = Some(v.as_u64().ok_or_else(|| {
                    StudyError::new(&kk, format!("{}: expected an integer >= 1", show(v)))
                })?)
            }
            "log" => {
                r.log = v
                    .as_bool()
                    .ok_or_else(|| StudyError::new(&kk, "expected true or false"))?
            }
            _ => {
                return Err(StudyError::new(
                    &kk,
                    "unknown key (a range has from, to, steps or step, log)",
                ))
            }
        }
    }
    Ok(r)
}

fn range(key: AxisKey, m: &serde_yaml::Mapping, mode: Mode) -> Result<AxisSpec, StudyError> {
    let k = format!("axes.{}", key.name());
    if !key.is_numeric() {
        return Err(StudyError::new(
            &k,
            "a range is only for numeric axes; give a list",
        ));
    }
    let r = range_keys(key, m)?;
    let from = r
        .from
        .ok_or_else(|| StudyError::new(format!("{k}.from"), "missing"))?;
    let to =
        r.to.ok_or_else(|| StudyError::new(format!("{k}.to"), "missing"))?;
    for (name, x) in [("from", from), ("to", to)] {
        if !x.is_finite() {
            return Err(StudyError::new(
                format!("{k}.{name}"),
                format!("{x}: must be finite"),
            ));
        }
    }
    if from > to {
        return Err(StudyError::new(&k, format!("from {from} > to {to}")));
    }
    match mode {
        Mode::MonteCarlo { .. } => uniform(key, &r, from, to),
        Mode::Grid => {
            let values = if key.kind() == ValueKind::Int {
                int_values(key, &r, from, to)?
            } else {
                float_values(key, &r, from, to)?
                    .into_iter()
                    .map(AxisValue::Float)
                    .collect()
            };
            for v in &values {
                check_value(key, v)?;
            }
            Ok(AxisSpec::List(values))
        }
    }
}

fn uniform(key: AxisKey, r: &RangeKeys, from: f64, to: f64) -> Result<AxisSpec, StudyError> {
    let k = format!("axes.{}", key.name());
    if r.steps.is_some() || r.step.is_some() || r.log {
        return Err(StudyError::new(
            &k,
            "steps, step and log are not used in mode: monte_carlo (a range is drawn uniformly)",
        ));
    }
    if key.kind() == ValueKind::Int {
        let (a, b) = (as_int(&k, "from", from)?, as_int(&k, "to", to)?);
        return Ok(AxisSpec::UniformInt { from: a, to: b });
    }
    check_value(key, &AxisValue::Float(from))?;
    check_value(key, &AxisValue::Float(to))?;
    Ok(AxisSpec::UniformFloat { from, to })
}

fn as_int(k: &str, name: &str, x: f64) -> Result<u64, StudyError> {
    if x >= 0.0 && x.fract() == 0.0 && x < 9.0e15 {
        Ok(x as u64)
    } else {
        Err(StudyError::new(
            format!("{k}.{name}"),
            format!("{x}: expected an integer >= 0"),
        ))
    }
}

fn int_values(
    key: AxisKey,
    r: &RangeKeys,
    from: f64,
    to: f64,
) -> Result<Vec<AxisValue>, StudyError> {
    let k = format!("axes.{}", key.name());
    if r.steps.is_some() || r.log {
        return Err(StudyError::new(
            &k,
            "an integer range takes from, to and an optional step (default 1)",
        ));
    }
    let (a, b) = (as_int(&k, "from", from)?, as_int(&k, "to", to)?);
    let step = match r.step {
        None => 1,
        Some(s) => as_int(&k, "step", s).and_then(|s| {
            if s == 0 {
                Err(StudyError::new(format!("{k}.step"), "must be >= 1"))
            } else {
                Ok(s)
            }
        })?,
    };
    let n = (b - a) / step + 1;
    if n > MAX_RANGE_VALUES as u64 {
        return Err(too_many(&k, n));
    }
    Ok((0..n).map(|i| AxisValue::Int(a + i * step)).collect())
}

fn too_many(k: &str, n: impl std::fmt::Display) -> StudyError {
    StudyError::new(
        k,
        format!("the range has {n} values, more than the {MAX_RANGE_VALUES} accepted"),
    )
}

fn float_values(key: AxisKey, r: &RangeKeys, from: f64, to: f64) -> Result<Vec<f64>, StudyError> {
    let k = format!("axes.{}", key.name());
    match (r.steps, r.step) {
        (Some(_), Some(_)) => Err(StudyError::new(&k, "give steps or step, not both")),
        (None, None) => Err(StudyError::new(&k, "a range needs steps: N or step: S")),
        (Some(n), None) => spaced(&k, from, to, n, r.log),
        (None, Some(s)) => {
            if r.log {
                return Err(StudyError::new(
                    format!("{k}.log"),
                    "log: true needs steps, not step",
                ));
            }
            stepped(&k, from, to, s)
        }
    }
}

fn spaced(k: &str, from: f64, to: f64, n: u64, log: bool) -> Result<Vec<f64>, StudyError> {
    if n == 0 {
        return Err(StudyError::new(format!("{k}.steps"), "must be >= 1"));
    }
    if n == 1 && from != to {
        return Err(StudyError::new(
            format!("{k}.steps"),
            "steps: 1 needs from == to (use steps >= 2)",
        ));
    }
    if n > MAX_RANGE_VALUES as u64 {
        return Err(too_many(k, n));
    }
    if log && from <= 0.0 {
        return Err(StudyError::new(
            format!("{k}.log"),
            "log: true needs from > 0",
        ));
    }
    let last = (n - 1).max(1) as f64;
    Ok((0..n)
        .map(|i| {
            let f = i as f64 / last;
            if i == n - 1 {
                to
            } else if log {
                // 12 significant digits: 0.002, not 0.0019999999999999996.
                let x = from * (to / from).powf(f);
                format!("{x:.11e}").parse().unwrap_or(x)
            } else {
                from + (to - from) * f
            }
        })
        .collect())
}

fn stepped(k: &str, from: f64, to: f64, step: f64) -> Result<Vec<f64>, StudyError> {
    if !(step.is_finite() && step > 0.0) {
        return Err(StudyError::new(
            format!("{k}.step"),
            format!("{step}: must be finite and > 0"),
        ));
    }
    // A tolerance of 1e-9 steps so that {from: 0, to: 1, step: 0.1} ends at 1.
    let n = ((to - from) / step + 1e-9).floor() + 1.0;
    if n > MAX_RANGE_VALUES as f64 {
        return Err(too_many(k, n));
    }
    Ok((0..n as u64).map(|i| from + i as f64 * step).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floats(yaml: &str, key: AxisKey) -> Vec<f64> {
        let v: Value = serde_yaml::from_str(yaml).expect("yaml");
        match parse_axis(key, &v, Mode::Grid).expect("a valid axis") {
            AxisSpec::List(l) => l.iter().filter_map(AxisValue::as_f64).collect(),
            other => panic!("not a list: {other:?}"),
        }
    }

    #[test]
    fn ranges_expand_as_documented() {
        let k = AxisKey::PayloadKg;
        assert_eq!(
            floats("{from: 0, to: 5, step: 1}", k),
            [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
        );
        let tenths = floats("{from: 0, to: 1, step: 0.1}", k);
        assert_eq!(tenths.len(), 11);
        assert!((tenths[10] - 1.0).abs() < 1e-12);
        assert_eq!(floats("{from: 1, to: 2, steps: 3}", k), [1.0, 1.5, 2.0]);
        let log = floats(
            "{from: 0.001, to: 0.1, steps: 3, log: true}",
            AxisKey::SigmaS,
        );
        assert_eq!(log.len(), 3);
        assert!((log[1] - 0.01).abs() < 1e-15);
        assert_eq!((log[0], log[2]), (0.001, 0.1));
        assert_eq!(floats("{from: 2, to: 2, steps: 1}", k), [2.0]);
        assert_eq!(floats("2.5", k), [2.5]);
        assert_eq!(floats("[3, 1]", k), [3.0, 1.0]);
    }

    #[test]
    fn integer_ranges_default_to_step_one() {
        let v: Value = serde_yaml::from_str("{from: 3, to: 9, step: 3}").expect("yaml");
        let got = parse_axis(AxisKey::Seed, &v, Mode::Grid).expect("valid");
        let want = [3, 6, 9].map(AxisValue::Int).to_vec();
        assert_eq!(got, AxisSpec::List(want));
        let v: Value = serde_yaml::from_str("{from: 0, to: 2}").expect("yaml");
        let got = parse_axis(AxisKey::Seed, &v, Mode::Grid).expect("valid");
        assert_eq!(got, AxisSpec::List([0, 1, 2].map(AxisValue::Int).to_vec()));
    }

    #[test]
    fn monte_carlo_ranges_are_uniform_specs() {
        let mc = Mode::MonteCarlo {
            draws: 3,
            draw_seed: 0,
        };
        let v: Value = serde_yaml::from_str("{from: 0.5, to: 2}").expect("yaml");
        assert_eq!(
            parse_axis(AxisKey::NominalScale, &v, mc),
            Ok(AxisSpec::UniformFloat { from: 0.5, to: 2.0 })
        );
        let v: Value = serde_yaml::from_str("{from: 0, to: 2}").expect("yaml");
        let e = parse_axis(AxisKey::NominalScale, &v, mc).expect_err("scale 0 refused");
        assert_eq!(e.key, "axes.nominal_scale");
    }
}
