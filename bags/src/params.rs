//! The run's context in a bag: the two nodes' parameters as MCAP Metadata records, read back
//! into the libraries' parameters with the nodes' own mappings.
//!
//! `rodr-bag record` asks each node's parameter service (`list_parameters`, then
//! `get_parameters`) when the node appears and writes one record per node:
//! - `rodr_controller.parameters`, `arm_plant_sim.parameters` (the node's fully qualified name
//!   without the leading `/`, then `.parameters`): parameter name → value text, the YAML flow
//!   form of [`ParamValue`]'s `Display` (`0.001`, `[1.0, 1.0]`, `"harmonic"`, `true`, `0`),
//!   which [`ParamValue::parse_value`] reads back to the same type and bits;
//! - `<node>.parameters_fetch`: `node`, `requested_at_ns` (wall clock when the answered request
//!   was sent: parameter events published before it are already in the values),
//!   `received_at_ns`.
//! - `recording`: `start_time_ns`, `ros_domain_id`, `topics`, `parameter_nodes`, `scenario` (if
//!   given), `rodr_bag_version`.
//!
//! The node-parameter → library-parameter mappings are the nodes' own:
//! [`rodr_controller::ros_params`] and [`arm_plant_sim::ros_params`] (feature `node` of each
//! library), so a bag is read with exactly the rules the node applied when it started.

use std::collections::BTreeMap;

use arm_plant_sim::PlantParams;
use msgs::ParameterValueMsg;
use rodr_controller::{ControllerParams, TrajectorySpec};
pub use rodr_params::ParamValue;

use crate::error::{BagError, Result};
use crate::reader::Bag;

use arm_plant_sim::ros_params as plant_node;
use rodr_controller::ros_params as controller_node;

/// How the controller node applies accepted parameter updates (the node's own code).
pub(crate) use controller_node::{apply_change, changes_from_updates};

/// Parameter name → value.
pub type ParamMap = BTreeMap<String, ParamValue>;

/// The controller node's default fully qualified name.
pub const CONTROLLER_NODE: &str = "/rodr_controller";
/// The plant node's default fully qualified name.
pub const PLANT_NODE: &str = "/arm_plant_sim";
/// The Metadata record describing the recording.
pub const RECORDING: &str = "recording";
/// The Metadata record the recorder writes at the end: per topic `messages.<topic>`,
/// `lost.<topic>`, `before_first.<topic>`, and `errors`.
pub const RECORDING_END: &str = "recording_end";

/// `/rodr_controller` → `rodr_controller.parameters`.
pub fn record_name(node_fqn: &str) -> String {
    format!("{}.parameters", node_fqn.trim_start_matches('/'))
}

/// `/rodr_controller` → `rodr_controller.parameters_fetch`.
pub fn fetch_record_name(node_fqn: &str) -> String {
    format!("{}.parameters_fetch", node_fqn.trim_start_matches('/'))
}

/// The Metadata entries for `params`: name → value text.
pub fn to_metadata(params: &ParamMap) -> BTreeMap<String, String> {
    params
        .iter()
        .map(|(k, v)| (k.clone(), v.to_string()))
        .collect()
}

/// Parses a parameters record back (see the module doc); `record` names it in errors.
pub fn from_metadata(record: &str, entries: &BTreeMap<String, String>) -> Result<ParamMap> {
    entries
        .iter()
        .map(|(k, v)| {
            ParamValue::parse_value(v)
                .map(|p| (k.clone(), p))
                .map_err(|reason| BagError::Params {
                    record: record.to_owned(),
                    reason: format!("`{k}` = {v:?}: {reason}"),
                })
        })
        .collect()
}

/// The recorded parameters of node `node_fqn`, if the bag has them (as recorded: see
/// [`complete`] for names a newer node has).
pub fn recorded_params(bag: &Bag, node_fqn: &str) -> Result<Option<ParamMap>> {
    let name = record_name(node_fqn);
    bag.metadata_named(&name)
        .map(|entries| from_metadata(&name, entries))
        .transpose()
}

/// When the recorded parameters of `node_fqn` were requested (ns since the epoch), if known.
pub fn fetch_requested_at_ns(bag: &Bag, node_fqn: &str) -> Option<u64> {
    bag.metadata_named(&fetch_record_name(node_fqn))
        .and_then(|m| m.get("requested_at_ns"))
        .and_then(|v| v.parse().ok())
}

/// A value from a `/parameter_events` message (`None` for unset and byte arrays, which rodr's
/// nodes never declare).
pub fn from_msg(v: &ParameterValueMsg) -> Option<ParamValue> {
    Some(match v.r#type {
        ParameterValueMsg::PARAMETER_BOOL => ParamValue::Bool(v.bool_value),
        ParameterValueMsg::PARAMETER_INTEGER => ParamValue::Integer(v.integer_value),
        ParameterValueMsg::PARAMETER_DOUBLE => ParamValue::Double(v.double_value),
        ParameterValueMsg::PARAMETER_STRING => ParamValue::String(v.string_value.clone()),
        ParameterValueMsg::PARAMETER_BOOL_ARRAY => {
            ParamValue::BoolArray(v.bool_array_value.clone())
        }
        ParameterValueMsg::PARAMETER_INTEGER_ARRAY => {
            ParamValue::IntegerArray(v.integer_array_value.clone())
        }
        ParameterValueMsg::PARAMETER_DOUBLE_ARRAY => {
            ParamValue::DoubleArray(v.double_array_value.clone())
        }
        ParameterValueMsg::PARAMETER_STRING_ARRAY => {
            ParamValue::StringArray(v.string_array_value.clone())
        }
        _ => return None,
    })
}

fn params_error(node: &str, reason: String) -> BagError {
    BagError::Params {
        record: record_name(node),
        reason,
    }
}

/// The controller's library parameters from its node parameters (the node's mapping and
/// validation, `rodr_controller::ros_params`).
pub fn controller_params(map: &ParamMap) -> Result<ControllerParams> {
    controller_node::controller_params(map).map_err(|r| params_error(CONTROLLER_NODE, r))
}

/// The trajectory the controller's `trajectory.*` parameters describe.
pub fn trajectory_spec(map: &ParamMap) -> Result<TrajectorySpec> {
    controller_node::trajectory_spec(map).map_err(|r| params_error(CONTROLLER_NODE, r))
}

/// What a bag needs from the plant's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantRun {
    /// The simulated arm.
    pub params: PlantParams,
    /// `duration_s` (0 = forever).
    pub duration_s: f64,
    /// `use_sim_time` (lockstep).
    pub use_sim_time: bool,
}

/// The plant's library parameters and settings from its node parameters (the node's mapping,
/// `arm_plant_sim::ros_params`).
pub fn plant_params(map: &ParamMap) -> Result<PlantRun> {
    let (params, settings) =
        plant_node::plant_params(map).map_err(|r| params_error(PLANT_NODE, r))?;
    Ok(PlantRun {
        params,
        duration_s: settings.duration_s,
        use_sim_time: settings.use_sim_time,
    })
}

/// `recorded` completed with `defaults` for the names it lacks (a bag recorded by an older node
/// that did not have them yet); returns the map and the names filled in.
pub fn complete(recorded: &ParamMap, defaults: &ParamMap) -> (ParamMap, Vec<String>) {
    let mut m = recorded.clone();
    let mut filled = Vec::new();
    for (k, v) in defaults {
        if !m.contains_key(k) {
            m.insert(k.clone(), v.clone());
            filled.push(k.clone());
        }
    }
    (m, filled)
}

/// The controller node's declared parameters with their defaults (what an unchanged node runs with).
pub fn controller_defaults() -> ParamMap {
    let mut m: ParamMap = controller_node::declared().into_iter().collect();
    m.insert("use_sim_time".into(), ParamValue::Bool(false));
    m
}

/// The plant node's declared parameters with their defaults.
pub fn plant_defaults() -> ParamMap {
    let mut m: ParamMap = plant_node::declared().into_iter().collect();
    m.insert("use_sim_time".into(), ParamValue::Bool(false));
    m
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn metadata_text_round_trips_types_and_bits() {
        let mut m = controller_defaults();
        m.insert("odd".into(), ParamValue::Double(0.1 + 0.2));
        m.insert("tiny".into(), ParamValue::Double(1e-300));
        m.insert("big".into(), ParamValue::Double(1e8));
        m.insert("count".into(), ParamValue::Integer(-7));
        m.insert(
            "words".into(),
            ParamValue::StringArray(vec!["a \"b\"".into(), "1.5".into(), "true".into()]),
        );
        m.insert("flags".into(), ParamValue::BoolArray(vec![true, false]));
        m.insert("ints".into(), ParamValue::IntegerArray(vec![1, 2]));
        let text = to_metadata(&m);
        let back = from_metadata("x", &text).unwrap();
        assert_eq!(back.len(), m.len());
        for (k, v) in &m {
            let b = &back[k];
            assert_eq!(v.type_name(), b.type_name(), "{k}: {}", text[k]);
            if let (Some(x), Some(y)) = (v.as_f64_array(), b.as_f64_array()) {
                let xb: Vec<u64> = x.iter().map(|d| d.to_bits()).collect();
                let yb: Vec<u64> = y.iter().map(|d| d.to_bits()).collect();
                assert_eq!(xb, yb, "{k}");
            } else {
                assert_eq!(v, b, "{k}");
            }
        }
        assert_eq!(text["trajectory.kind"], "\"harmonic\"");
    }

    #[test]
    fn node_mappings_give_the_library_defaults() {
        assert_eq!(
            controller_params(&controller_defaults()).unwrap(),
            ControllerParams::default()
        );
        let p = plant_params(&plant_defaults()).unwrap();
        assert_eq!(p.params, PlantParams::default());
        assert!(!p.use_sim_time);
        let mut bad = controller_defaults();
        bad.insert("sigma_s".into(), ParamValue::Double(-1.0));
        let e = controller_params(&bad).unwrap_err().to_string();
        assert!(e.contains("rodr_controller.parameters"), "{e}");
    }

    #[test]
    fn missing_names_take_the_defaults() {
        let mut old = controller_defaults();
        old.remove("trajectory.blend_s");
        old.insert("sigma_s".into(), ParamValue::Double(0.002));
        let (m, filled) = complete(&old, &controller_defaults());
        assert_eq!(filled, vec!["trajectory.blend_s".to_string()]);
        assert_eq!(m["sigma_s"], ParamValue::Double(0.002));
        assert_eq!(controller_params(&m).unwrap().sigma_s, 0.002);
    }

    #[test]
    fn parameter_event_values() {
        assert_eq!(
            from_msg(&ParameterValueMsg::double(2.5)),
            Some(ParamValue::Double(2.5))
        );
        assert_eq!(
            from_msg(&ParameterValueMsg::double_array(vec![1.0, 2.0])),
            Some(ParamValue::DoubleArray(vec![1.0, 2.0]))
        );
        assert_eq!(
            from_msg(&ParameterValueMsg::string("waypoints")),
            Some(ParamValue::String("waypoints".into()))
        );
        assert_eq!(from_msg(&ParameterValueMsg::default()), None);
        assert_eq!(
            record_name("/rodr_controller"),
            "rodr_controller.parameters"
        );
        assert_eq!(record_name("/arm/ctl"), "arm/ctl.parameters");
    }
}
