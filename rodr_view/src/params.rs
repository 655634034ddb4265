//! The viewer's parameter panel ↔ the controller's ROS parameters: value conversions (pure) and
//! the hand-over of the server's requests to the DDS thread, which answers them with the
//! controller's own `get_parameters` / `set_parameters` services, so a value set from the viewer
//! meets the same validation as `ros2 param set`.

use std::sync::mpsc;

use foxglove::websocket::{
    AnyClient, GetParametersResponder, Parameter, ParameterHandler, ParameterType,
    ParameterValue as FxValue, SetParametersResponder,
};
use rodr_ros::ParamValue;

/// A ROS parameter as the viewer shows it.
pub fn to_viewer(name: &str, v: &ParamValue) -> Parameter {
    match v {
        ParamValue::Bool(b) => Parameter::bool(name, *b),
        ParamValue::Integer(i) => Parameter::integer(name, *i),
        ParamValue::Double(d) => Parameter::float64(name, *d),
        ParamValue::String(s) => Parameter::string(name, s.clone()),
        ParamValue::IntegerArray(a) => Parameter::integer_array(name, a.iter().copied()),
        ParamValue::DoubleArray(a) => Parameter::float64_array(name, a.iter().copied()),
        ParamValue::BoolArray(a) => Parameter {
            name: name.to_owned(),
            r#type: None,
            value: Some(FxValue::Array(
                a.iter().map(|&b| FxValue::Bool(b)).collect(),
            )),
        },
        ParamValue::StringArray(a) => Parameter {
            name: name.to_owned(),
            r#type: None,
            value: Some(FxValue::Array(
                a.iter().map(|s| FxValue::String(s.clone())).collect(),
            )),
        },
    }
}

/// A value the viewer sent, as the ROS type of the parameter's current value (`current`): a
/// whole number for a double is that double (JSON does not keep `1.0` apart from `1`). Anything
/// that does not fit is refused with the reason, before the controller is asked.
pub fn from_viewer(p: &Parameter, current: Option<&ParamValue>) -> Result<ParamValue, String> {
    let Some(v) = &p.value else {
        return Err(format!("{}: a parameter cannot be unset", p.name));
    };
    let float_hint = matches!(
        p.r#type,
        Some(ParameterType::Float64 | ParameterType::Float64Array)
    );
    let wants_double = float_hint
        || matches!(
            current,
            Some(ParamValue::Double(_) | ParamValue::DoubleArray(_))
        );
    let bad = |what: &str| format!("{}: {what}", p.name);
    Ok(match v {
        FxValue::Bool(b) => ParamValue::Bool(*b),
        FxValue::String(s) => ParamValue::String(s.clone()),
        FxValue::Float64(d) => ParamValue::Double(*d),
        FxValue::Integer(i) if wants_double => ParamValue::Double(*i as f64),
        FxValue::Integer(i) => ParamValue::Integer(*i),
        FxValue::Dict(_) => return Err(bad("a dictionary is not a ROS parameter value")),
        FxValue::Array(items) => array(items, current, wants_double).map_err(|e| bad(&e))?,
    })
}

fn array(
    items: &[FxValue],
    current: Option<&ParamValue>,
    wants_double: bool,
) -> Result<ParamValue, String> {
    let num = |x: &FxValue| match x {
        FxValue::Float64(d) => Some(*d),
        FxValue::Integer(i) => Some(*i as f64),
        _ => None,
    };
    if items.is_empty() {
        // An empty array keeps the type it has.
        return Ok(match current {
            Some(ParamValue::IntegerArray(_)) => ParamValue::IntegerArray(vec![]),
            Some(ParamValue::BoolArray(_)) => ParamValue::BoolArray(vec![]),
            Some(ParamValue::StringArray(_)) => ParamValue::StringArray(vec![]),
            _ => ParamValue::DoubleArray(vec![]),
        });
    }
    // The first element type that every item has, in this order.
    if let Some(b) = each(items, |x| match x {
        FxValue::Bool(b) => Some(*b),
        _ => None,
    }) {
        return Ok(ParamValue::BoolArray(b));
    }
    if let Some(s) = each(items, |x| match x {
        FxValue::String(s) => Some(s.clone()),
        _ => None,
    }) {
        return Ok(ParamValue::StringArray(s));
    }
    let ints = each(items, |x| match x {
        FxValue::Integer(i) => Some(*i),
        _ => None,
    });
    match (ints, each(items, num)) {
        (Some(i), _) if !wants_double => Ok(ParamValue::IntegerArray(i)),
        (_, Some(d)) => Ok(ParamValue::DoubleArray(d)),
        _ => Err("an array mixes types a ROS parameter cannot hold".to_owned()),
    }
}

/// `f` of every item, if it has a value for each.
fn each<T>(items: &[FxValue], f: impl Fn(&FxValue) -> Option<T>) -> Option<Vec<T>> {
    items.iter().map(f).collect()
}

/// A request of the viewer's, handed to the DDS thread with the responder that answers it.
#[derive(Debug)]
pub enum ParamRequest {
    /// Read these parameters (all of them when empty).
    Get {
        names: Vec<String>,
        responder: GetParametersResponder,
    },
    /// Set these; the answer is every named parameter's value afterwards.
    Set {
        params: Vec<Parameter>,
        responder: SetParametersResponder,
    },
}

/// The server's parameter handler: passes each request on and returns at once (the server's
/// runtime never waits for DDS).
#[derive(Debug)]
pub struct Handoff {
    tx: std::sync::Mutex<mpsc::Sender<ParamRequest>>,
}

impl Handoff {
    /// A handler and the receiving end the DDS thread polls.
    pub fn new() -> (Handoff, mpsc::Receiver<ParamRequest>) {
        let (tx, rx) = mpsc::channel();
        (
            Handoff {
                tx: std::sync::Mutex::new(tx),
            },
            rx,
        )
    }

    fn send(&self, r: ParamRequest) {
        // A request sent after the DDS thread ended is dropped with its responder, which tells
        // the client that no answer comes.
        if let Ok(tx) = self.tx.lock() {
            let _ = tx.send(r);
        }
    }
}

impl ParameterHandler for Handoff {
    fn get(
        &self,
        _client: AnyClient,
        names: Vec<String>,
        _request_id: Option<String>,
        responder: GetParametersResponder,
    ) {
        self.send(ParamRequest::Get { names, responder });
    }

    fn set(
        &self,
        _client: AnyClient,
        params: Vec<Parameter>,
        _request_id: Option<String>,
        responder: SetParametersResponder,
    ) {
        self.send(ParamRequest::Set { params, responder });
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn round_trip(v: ParamValue) {
        let p = to_viewer("x", &v);
        // What the client sends back is the JSON it was shown.
        let json = serde_json::to_string(&p).unwrap();
        let back: Parameter = serde_json::from_str(&json).unwrap();
        assert_eq!(from_viewer(&back, Some(&v)).unwrap(), v, "{json}");
    }

    #[test]
    fn every_ros_type_survives_the_viewer() {
        round_trip(ParamValue::Bool(true));
        round_trip(ParamValue::Integer(-3));
        round_trip(ParamValue::Double(2.0));
        round_trip(ParamValue::Double(0.05));
        round_trip(ParamValue::String("harmonic".into()));
        round_trip(ParamValue::DoubleArray(vec![1.0, 0.5]));
        round_trip(ParamValue::IntegerArray(vec![1, 2]));
        round_trip(ParamValue::BoolArray(vec![true, false]));
        round_trip(ParamValue::StringArray(vec![
            "joint1".into(),
            "joint2".into(),
        ]));
    }

    #[test]
    fn whole_numbers_for_a_double_stay_doubles() {
        let p: Parameter =
            serde_json::from_str(r#"{"name":"trajectory.amplitude_rad","value":[1,2]}"#).unwrap();
        let cur = ParamValue::DoubleArray(vec![1.0, 1.0]);
        assert_eq!(
            from_viewer(&p, Some(&cur)).unwrap(),
            ParamValue::DoubleArray(vec![1.0, 2.0])
        );
        let p: Parameter = serde_json::from_str(r#"{"name":"sigma_s","value":1}"#).unwrap();
        assert_eq!(
            from_viewer(&p, Some(&ParamValue::Double(0.001))).unwrap(),
            ParamValue::Double(1.0)
        );
    }

    #[test]
    fn what_no_ros_parameter_holds_is_refused_with_the_name() {
        // The SDK's own parsing refuses numbers mixed with others; a bool and a string pass it.
        let p = Parameter {
            name: "a".into(),
            r#type: None,
            value: Some(FxValue::Array(vec![
                FxValue::Bool(true),
                FxValue::String("x".into()),
            ])),
        };
        assert!(from_viewer(&p, None).unwrap_err().starts_with("a: "));
        let p: Parameter = serde_json::from_str(r#"{"name":"b","value":{"k":1}}"#).unwrap();
        assert!(from_viewer(&p, None).is_err());
        let p: Parameter = serde_json::from_str(r#"{"name":"c"}"#).unwrap();
        assert!(from_viewer(&p, None).unwrap_err().contains("unset"));
    }
}
