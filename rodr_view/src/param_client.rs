//! The controller's parameters as the view keeps them: read once at the start
//! ([`rodr_ros::param_client::ParamRead`]), kept up to date from `/parameter_events`, and set
//! through `set_parameters`, whose answer carries the node's validator's verdict.

use std::collections::BTreeMap;

use rodr_ros::param_client::{parameter_client, ParamRead};
use rodr_ros::{ros_args, ParamValue, RosNode};
use ros2_client::rcl_interfaces::{SetParametersRequest, SetParametersResponse};
use ros2_client::{Client, RmwRequestId};

use crate::error::ViewError;

/// A `set_parameters` verdict: the parameter's name and, when refused, the node's reason.
pub type Verdict = (String, Result<(), String>);

/// The parameters of one node.
pub struct NodeParams {
    read: ParamRead,
    set: Client<SetParametersRequest, SetParametersResponse>,
    values: Option<BTreeMap<String, ParamValue>>,
    sets: Vec<(RmwRequestId, Vec<String>, u64)>,
}

impl std::fmt::Debug for NodeParams {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeParams")
            .field("node", &self.read.node())
            .field("read", &self.values.is_some())
            .finish_non_exhaustive()
    }
}

impl NodeParams {
    /// The clients of node `fqn` (e.g. `/rodr_controller`).
    pub fn new(node: &mut RosNode, fqn: &str) -> Result<NodeParams, ViewError> {
        Ok(NodeParams {
            read: ParamRead::new(node, fqn)?,
            set: parameter_client(node, fqn, "set_parameters", "SetParameters")?,
            values: None,
            sets: Vec::new(),
        })
    }

    /// The node's fully qualified name.
    pub fn node(&self) -> &str {
        self.read.node()
    }

    /// The values, once read.
    pub fn values(&self) -> Option<&BTreeMap<String, ParamValue>> {
        self.values.as_ref()
    }

    /// Advances the first read without blocking; `true` when it completed in this call.
    pub fn poll_read(&mut self) -> bool {
        match self.read.poll() {
            Some(r) => {
                self.values = Some(r.values);
                true
            }
            None => false,
        }
    }

    /// A change the node announced on `/parameter_events`.
    pub fn note_change(&mut self, name: &str, v: ParamValue) {
        if let Some(values) = &mut self.values {
            values.insert(name.to_owned(), v);
        }
    }

    /// Asks the node to set `params`; `tag` comes back with the verdicts.
    pub fn request_set(
        &mut self,
        params: Vec<(String, ParamValue)>,
        tag: u64,
    ) -> Result<(), String> {
        let names = params.iter().map(|(n, _)| n.clone()).collect();
        let parameter = params
            .into_iter()
            .map(|(name, v)| {
                ros2_client::parameters::Parameter {
                    name,
                    value: ros_args::to_parameter_value(v),
                }
                .into()
            })
            .collect();
        let id = self
            .set
            .send_request(SetParametersRequest { parameter })
            .map_err(|e| format!("set_parameters of {}: {e}", self.node()))?;
        self.sets.push((id, names, tag));
        Ok(())
    }

    /// The verdicts of the sets answered since the last call, with their tags.
    pub fn poll_sets(&mut self) -> Vec<(u64, Vec<Verdict>)> {
        let mut out = Vec::new();
        while let Ok(Some((id, resp))) = self.set.receive_response() {
            let Some(i) = self.sets.iter().position(|(s, _, _)| *s == id) else {
                continue;
            };
            let (_, names, tag) = self.sets.swap_remove(i);
            let mut results = resp.results.into_iter();
            let verdicts = names
                .into_iter()
                .map(|n| match results.next() {
                    Some(r) if r.successful => (n, Ok(())),
                    Some(r) => (n, Err(r.reason)),
                    None => (n, Err("the node gave no verdict".to_owned())),
                })
                .collect();
            out.push((tag, verdicts));
        }
        out
    }
}
