//! A ROS 2 parameter value ([`ParamValue`]) and its YAML mapping, as rcl types values of `-p
//! name:=value` and of params files: YAML 1.2 core-schema scalars (`1.5` and `.inf` double, `3`
//! integer, `true`/`false` bool, `[1.0, 2.0]` an array, anything else a string); an array of
//! integers and doubles mixed is a double array, `[]` an empty double array that
//! [`ParamValue::coerce_to`] turns into any declared array type. [`fmt::Display`] writes YAML
//! flow text that [`ParamValue::parse_value`] reads back to the same value.

use std::fmt;

use serde_yaml::Value;

/// A parameter value: the types ROS 2 parameters have (byte arrays left out).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `bool`
    Bool(bool),
    /// `int64`
    Integer(i64),
    /// `float64`
    Double(f64),
    /// `string`
    String(String),
    /// `bool[]`
    BoolArray(Vec<bool>),
    /// `int64[]`
    IntegerArray(Vec<i64>),
    /// `float64[]`
    DoubleArray(Vec<f64>),
    /// `string[]`
    StringArray(Vec<String>),
}

impl ParamValue {
    /// The ROS type name of the value (`double`, `double_array`, ...), as `ros2 param` prints it.
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::BoolArray(_) => "bool_array",
            ParamValue::IntegerArray(_) => "integer_array",
            ParamValue::DoubleArray(_) => "double_array",
            ParamValue::StringArray(_) => "string_array",
        }
    }

    /// A double, also from an integer (`-p sigma_s:=1` for a double parameter).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Double(d) => Some(*d),
            ParamValue::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// A double array, also from an integer array.
    pub fn as_f64_array(&self) -> Option<Vec<f64>> {
        match self {
            ParamValue::DoubleArray(v) => Some(v.clone()),
            ParamValue::IntegerArray(v) => Some(v.iter().map(|i| *i as f64).collect()),
            _ => None,
        }
    }

    /// An integer.
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            ParamValue::Integer(i) => Some(*i),
            _ => None,
        }
    }

    /// A bool.
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            ParamValue::Bool(b) => Some(*b),
            _ => None,
        }
    }

    /// A string.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            ParamValue::String(s) => Some(s),
            _ => None,
        }
    }

    /// A string array.
    pub fn as_string_array(&self) -> Option<&[String]> {
        match self {
            ParamValue::StringArray(v) => Some(v),
            _ => None,
        }
    }

    /// Is this an array with no elements (whatever its element type)?
    pub fn is_empty_array(&self) -> bool {
        match self {
            ParamValue::BoolArray(v) => v.is_empty(),
            ParamValue::IntegerArray(v) => v.is_empty(),
            ParamValue::DoubleArray(v) => v.is_empty(),
            ParamValue::StringArray(v) => v.is_empty(),
            _ => false,
        }
    }

    /// Converts `self` to the type of `declared`, where that loses nothing: integer to double,
    /// integer array to double array, an empty array to any array type, and the YAML 1.1 words
    /// `yes/no/on/off` (any case) to a bool. Same type: unchanged. Otherwise an error naming
    /// both types.
    pub fn coerce_to(&self, declared: &ParamValue) -> Result<ParamValue, String> {
        use ParamValue as P;
        if std::mem::discriminant(self) == std::mem::discriminant(declared) {
            return Ok(self.clone());
        }
        let coerced = match (self, declared) {
            (P::Integer(i), P::Double(_)) => Some(P::Double(*i as f64)),
            (P::IntegerArray(v), P::DoubleArray(_)) => {
                Some(P::DoubleArray(v.iter().map(|i| *i as f64).collect()))
            }
            (P::String(s), P::Bool(_)) => match s.to_ascii_lowercase().as_str() {
                "yes" | "on" => Some(P::Bool(true)),
                "no" | "off" => Some(P::Bool(false)),
                _ => None,
            },
            (v, d) if v.is_empty_array() => match d {
                P::BoolArray(_) => Some(P::BoolArray(vec![])),
                P::IntegerArray(_) => Some(P::IntegerArray(vec![])),
                P::DoubleArray(_) => Some(P::DoubleArray(vec![])),
                P::StringArray(_) => Some(P::StringArray(vec![])),
                _ => None,
            },
            _ => None,
        };
        coerced.ok_or_else(|| {
            format!(
                "expected a value of type {}, got the {} {}",
                declared.type_name(),
                self.type_name(),
                self
            )
        })
    }

    /// Types a YAML value as rcl does for parameters (see the module doc).
    pub fn from_yaml(v: &Value) -> Result<ParamValue, String> {
        match v {
            Value::Sequence(items) => {
                let scalars = items
                    .iter()
                    .map(|i| match i {
                        Value::Sequence(_) | Value::Mapping(_) => Err(
                            "nested arrays and maps inside an array are not parameter values"
                                .to_string(),
                        ),
                        other => scalar_from_yaml(other),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                array_from_scalars(scalars)
            }
            Value::Mapping(_) => Err("a map is not a parameter value (in a params file, nested \
                                      keys become dotted names)"
                .to_string()),
            other => scalar_from_yaml(other),
        }
    }

    /// Parses the text after `:=` of a `-p` rule.
    pub fn parse_value(text: &str) -> Result<ParamValue, String> {
        if text.trim().is_empty() {
            return Err("empty value (write '' for an empty string)".to_string());
        }
        // YAML's null words are plain text to rcl.
        if matches!(text.trim(), "~" | "null" | "Null" | "NULL") {
            return Ok(ParamValue::String(text.to_string()));
        }
        let v: Value = serde_yaml::from_str(text).map_err(|e| format!("not YAML: {e}"))?;
        ParamValue::from_yaml(&v)
    }
}

fn scalar_from_yaml(v: &Value) -> Result<ParamValue, String> {
    match v {
        Value::Bool(b) => Ok(ParamValue::Bool(*b)),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                Ok(ParamValue::Integer(i))
            } else if n.is_u64() {
                Err(format!("integer {n} does not fit in int64"))
            } else {
                n.as_f64()
                    .map(ParamValue::Double)
                    .ok_or_else(|| format!("number {n} is not representable"))
            }
        }
        Value::String(s) => Ok(ParamValue::String(s.clone())),
        Value::Null => Err("null/empty value".to_string()),
        Value::Tagged(t) => Err(format!("YAML tag {} is not supported", t.tag)),
        Value::Sequence(_) | Value::Mapping(_) => Err("not a scalar".to_string()),
    }
}

fn array_from_scalars(items: Vec<ParamValue>) -> Result<ParamValue, String> {
    use ParamValue as P;
    if items.is_empty() {
        return Ok(P::DoubleArray(vec![]));
    }
    if items.iter().all(|i| matches!(i, P::Integer(_))) {
        return Ok(P::IntegerArray(
            items.iter().filter_map(P::as_i64).collect(),
        ));
    }
    if items
        .iter()
        .all(|i| matches!(i, P::Integer(_) | P::Double(_)))
    {
        return Ok(P::DoubleArray(items.iter().filter_map(P::as_f64).collect()));
    }
    if items.iter().all(|i| matches!(i, P::Bool(_))) {
        return Ok(P::BoolArray(items.iter().filter_map(P::as_bool).collect()));
    }
    if items.iter().all(|i| matches!(i, P::String(_))) {
        return Ok(P::StringArray(
            items
                .into_iter()
                .filter_map(|i| match i {
                    P::String(s) => Some(s),
                    _ => None,
                })
                .collect(),
        ));
    }
    Err("array elements must all have one type (bool, number or string)".to_string())
}

/// YAML flow text of the value, which [`ParamValue::parse_value`] reads back to the same value.
impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn dbl(d: f64) -> String {
            if d.is_nan() {
                ".nan".into()
            } else if d.is_infinite() {
                if d > 0.0 { ".inf" } else { "-.inf" }.into()
            } else {
                // `{:?}` keeps a '.' or an exponent, so the text stays a double.
                let s = format!("{d:?}");
                if s.contains(['.', 'e']) {
                    s
                } else {
                    format!("{s}.0")
                }
            }
        }
        fn string(s: &str) -> String {
            let mut out = String::from("\"");
            for c in s.chars() {
                match c {
                    '"' => out.push_str("\\\""),
                    '\\' => out.push_str("\\\\"),
                    '\n' => out.push_str("\\n"),
                    '\t' => out.push_str("\\t"),
                    c if c.is_control() => out.push_str(&format!("\\u{:04x}", c as u32)),
                    c => out.push(c),
                }
            }
            out.push('"');
            out
        }
        fn list<T>(v: &[T], g: impl Fn(&T) -> String) -> String {
            format!("[{}]", v.iter().map(g).collect::<Vec<_>>().join(", "))
        }
        let text = match self {
            ParamValue::Bool(b) => b.to_string(),
            ParamValue::Integer(i) => i.to_string(),
            ParamValue::Double(d) => dbl(*d),
            ParamValue::String(s) => string(s),
            ParamValue::BoolArray(v) => list(v, bool::to_string),
            ParamValue::IntegerArray(v) => list(v, i64::to_string),
            ParamValue::DoubleArray(v) => list(v, |d| dbl(*d)),
            ParamValue::StringArray(v) => list(v, |s| string(s)),
        };
        f.write_str(&text)
    }
}
