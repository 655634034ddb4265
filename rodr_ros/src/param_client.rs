//! A client of another node's parameter services (`rcl_interfaces`, the Enhanced mapping that
//! ros2-client and `rmw_fastrtps_cpp` speak): [`ParamRead`] reads all of a node's parameters
//! once, `list_parameters` then `get_parameters`, each request sent again every [`RESEND`] until
//! answered (a request sent before the service matched is lost). Used by the recorder (the
//! run's parameters in the bag) and by the view (the viewer's parameter panel).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
};
use ros2_client::{Client, Message, Name, RmwRequestId, ServiceMapping, ServiceTypeName};

use crate::raw::unix_now_ns as now_ns;
use crate::{qos, ros_args, ParamValue, RosError, RosNode};

/// How often an unanswered read is sent again.
pub const RESEND: Duration = Duration::from_millis(500);

/// A client of service `svc` (type `rcl_interfaces/srv/TY`) of node `fqn`.
pub fn parameter_client<Q, P>(
    node: &mut RosNode,
    fqn: &str,
    svc: &str,
    ty: &str,
) -> Result<Client<Q, P>, RosError>
where
    Q: Message + Clone + 'static,
    P: Message + Clone + 'static,
{
    let name = Name::new(fqn, svc)
        .map_err(|e| RosError::Name(format!("`{fqn}` is not a fully qualified node name: {e}")))?;
    node.node_mut()
        .create_client::<Q, P>(
            ServiceMapping::Enhanced,
            &name,
            &ServiceTypeName::new("rcl_interfaces", ty),
            qos::joint_states_qos(),
            qos::joint_states_qos(),
        )
        .map_err(|e| RosError::Dds(format!("{svc} client for {fqn}: {e}")))
}

/// A node's parameters as read.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadParams {
    pub values: BTreeMap<String, ParamValue>,
    /// Names whose values have no [`ParamValue`] (unset, byte arrays).
    pub skipped: Vec<String>,
    /// When the answered `get_parameters` was sent and when its answer came, Unix ns.
    pub requested_at_ns: u64,
    pub received_at_ns: u64,
}

/// Reads all of one node's parameters (see the module doc).
pub struct ParamRead {
    node: String,
    list: Client<ListParametersRequest, ListParametersResponse>,
    get: Client<GetParametersRequest, GetParametersResponse>,
    names: Option<Vec<String>>,
    sent: Vec<(RmwRequestId, u64)>,
    last_send: Option<Instant>,
    done: bool,
}

impl std::fmt::Debug for ParamRead {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParamRead")
            .field("node", &self.node)
            .field("done", &self.done)
            .finish_non_exhaustive()
    }
}

impl ParamRead {
    /// The clients for node `fqn` (e.g. `/rodr_controller`).
    pub fn new(node: &mut RosNode, fqn: &str) -> Result<ParamRead, RosError> {
        Ok(ParamRead {
            node: fqn.to_owned(),
            list: parameter_client(node, fqn, "list_parameters", "ListParameters")?,
            get: parameter_client(node, fqn, "get_parameters", "GetParameters")?,
            names: None,
            sent: Vec::new(),
            last_send: None,
            done: false,
        })
    }

    /// The node's fully qualified name.
    pub fn node(&self) -> &str {
        &self.node
    }

    /// Whether the values came.
    pub fn done(&self) -> bool {
        self.done
    }

    /// Advances without blocking; `Some` once, when the values are in.
    pub fn poll(&mut self) -> Option<ReadParams> {
        if self.done {
            return None;
        }
        if self.names.is_none() {
            self.take_names();
        }
        if let Some(read) = self.take_values() {
            self.done = true;
            return Some(read);
        }
        self.send();
        None
    }

    fn take_names(&mut self) {
        while let Ok(Some((id, resp))) = self.list.receive_response() {
            if self.sent.iter().any(|(s, _)| *s == id) {
                self.names = Some(resp.result.names);
                self.sent.clear();
                self.last_send = None;
                return;
            }
        }
    }

    fn take_values(&mut self) -> Option<ReadParams> {
        let names = self.names.as_ref()?;
        while let Ok(Some((id, resp))) = self.get.receive_response() {
            let Some(&(_, at)) = self.sent.iter().find(|(s, _)| *s == id) else {
                continue;
            };
            if resp.values.len() != names.len() {
                continue;
            }
            let mut read = ReadParams {
                values: BTreeMap::new(),
                skipped: Vec::new(),
                requested_at_ns: at,
                received_at_ns: now_ns(),
            };
            for (n, v) in names.iter().zip(resp.values) {
                match ros_args::from_parameter_value(v.into()) {
                    Ok(v) => {
                        read.values.insert(n.clone(), v);
                    }
                    Err(_) => read.skipped.push(n.clone()),
                }
            }
            return Some(read);
        }
        None
    }

    fn send(&mut self) {
        if self.last_send.is_some_and(|t| t.elapsed() < RESEND) {
            return;
        }
        self.last_send = Some(Instant::now());
        let at = now_ns();
        let sent = match &self.names {
            None => self.list.send_request(ListParametersRequest {
                prefixes: vec![],
                depth: 0,
            }),
            Some(names) => self.get.send_request(GetParametersRequest {
                names: names.clone(),
            }),
        };
        if let Ok(id) = sent {
            self.sent.push((id, at));
        }
    }
}
