//! A ros2-client node with declared parameters, a running spinner and a logger.
//!
//! [`RosNode::new`] takes a [`NodeSpec`] (name, namespace, declared parameters with defaults,
//! a validator) and the parsed [`RosArgs`]:
//! 1. Each declared parameter takes its command-line / params-file value, converted to the
//!    declared type where that loses nothing ([`ParamValue::coerce_to`]: `-p sigma_s:=1` for a
//!    double is 1.0), and is checked by the validator. A value of the wrong type, one the
//!    validator refuses, or a `-p` for an undeclared name is an error naming the parameter and
//!    where its value came from: the node refuses to start (the binary exits non-zero).
//!    Undeclared names from a params file are ignored and listed in
//!    [`RosNode::ignored_params`] (a wildcard section may hold other nodes' parameters).
//!    `use_sim_time` is always declared (bool, default false), as ros2-client does.
//! 2. The node is created with `declare_parameter` for each, the validator (the parameter
//!    services call it on every remote set; a refusal goes back to the caller with its
//!    reason, and the node keeps its old value), and a set action that forwards accepted
//!    changes into a channel. The loop drains it between ticks with
//!    [`RosNode::poll_param_updates`] (never `node.get_parameter` per tick: it locks and
//!    clones). ros2-client itself refuses remote type changes (e.g. an integer for a double)
//!    before the validator runs.
//! 3. The spinner (parameter services, `/parameter_events`, graph events) runs on a
//!    background thread under `smol::block_on`; dropping the [`RosNode`] stops it, joins the
//!    thread and drops the node, so peers see the node leave.

use std::{
    collections::BTreeMap,
    sync::mpsc::{self, Receiver},
    thread::JoinHandle,
};

use msgs::RosMessage;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher,
    QosProfile, Subscription,
};
use rustdds::Topic;

use crate::{
    log::{parse_level, RosLogger},
    raw::{RawPublisher, RawSubscription},
    ros_args::{ParamOrigin, ParamValue, RosArgs},
    LogLevel, RosError,
};

/// A parameter validator: `Err(reason)` refuses the value.
pub type ParamValidator = dyn Fn(&str, &ParamValue) -> Result<(), String> + Send + Sync;

/// What a node is: default name and namespace, declared parameters with their defaults, and
/// the rule for valid values.
pub struct NodeSpec {
    /// Default node name (`-r __node:=` overrides).
    pub name: String,
    /// Default namespace, absolute (`-r __ns:=` overrides).
    pub namespace: String,
    /// Declared parameters and their default values (which fix their types).
    pub params: Vec<(String, ParamValue)>,
    /// Checks a value for a parameter, at startup and on every remote set.
    pub validator: Box<ParamValidator>,
}

impl std::fmt::Debug for NodeSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeSpec")
            .field("name", &self.name)
            .field("namespace", &self.namespace)
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

impl NodeSpec {
    /// A node named `name` in `/`, no parameters, every value accepted.
    pub fn new(name: &str) -> NodeSpec {
        NodeSpec {
            name: name.to_string(),
            namespace: "/".to_string(),
            params: Vec::new(),
            validator: Box::new(|_, _| Ok(())),
        }
    }

    /// Sets the default namespace.
    pub fn namespace(mut self, ns: &str) -> NodeSpec {
        self.namespace = ns.to_string();
        self
    }

    /// Declares a parameter with its default.
    pub fn param(mut self, name: &str, default: ParamValue) -> NodeSpec {
        self.params.push((name.to_string(), default));
        self
    }

    /// Sets the validator.
    pub fn validator(
        mut self,
        f: impl Fn(&str, &ParamValue) -> Result<(), String> + Send + Sync + 'static,
    ) -> NodeSpec {
        self.validator = Box::new(f);
        self
    }
}

/// The parameter values a node starts with.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedParams {
    /// Every declared parameter (plus `use_sim_time`) with its starting value, declared order.
    pub values: Vec<(String, ParamValue)>,
    /// Params-file entries for names the node does not declare.
    pub ignored: Vec<(String, ParamOrigin)>,
}

const USE_SIM_TIME: &str = "use_sim_time";

/// Step 1 of the module doc, without creating anything: the starting values, or the first
/// parameter that is refused.
pub fn resolve_params(spec: &NodeSpec, args: &RosArgs) -> Result<ResolvedParams, RosError> {
    let mut declared = spec.params.clone();
    if !declared.iter().any(|(n, _)| n == USE_SIM_TIME) {
        declared.push((USE_SIM_TIME.to_string(), ParamValue::Bool(false)));
    }
    let mut values = Vec::with_capacity(declared.len());
    for (name, default) in &declared {
        let (value, origin) = match args.params.get(name) {
            Some(v) => {
                let origin = args
                    .param_origins
                    .get(name)
                    .map_or_else(|| "the arguments".to_string(), ToString::to_string);
                let v = v.coerce_to(default).map_err(|reason| RosError::Parameter {
                    name: name.clone(),
                    origin: origin.clone(),
                    reason,
                })?;
                (v, origin)
            }
            None => (default.clone(), "its default".to_string()),
        };
        let check = if name == USE_SIM_TIME {
            Ok(()) // ros2-client's own rule: any bool; the type is already checked.
        } else {
            (spec.validator)(name, &value)
        };
        check.map_err(|reason| RosError::Parameter {
            name: name.clone(),
            origin,
            reason,
        })?;
        values.push((name.clone(), value));
    }
    let mut ignored = Vec::new();
    for name in args.params.keys() {
        if declared.iter().any(|(n, _)| n == name) {
            continue;
        }
        match args.param_origins.get(name) {
            Some(ParamOrigin::File(p)) => {
                ignored.push((name.clone(), ParamOrigin::File(p.clone())))
            }
            _ => {
                return Err(RosError::UndeclaredParameter {
                    name: name.clone(),
                    node: spec.name.clone(),
                    known: declared
                        .iter()
                        .map(|(n, _)| n.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })
            }
        }
    }
    Ok(ResolvedParams { values, ignored })
}

/// Splits `pkg/msg/Type` (or `pkg/Type`) into a ros2-client type name.
pub fn message_type_name(ros_type: &str) -> Result<MessageTypeName, RosError> {
    let bad = || RosError::Name(format!("'{ros_type}' is not a message type (pkg/msg/Type)"));
    let (pkg, rest) = ros_type.split_once('/').ok_or_else(bad)?;
    let name = rest.strip_prefix("msg/").unwrap_or(rest);
    if pkg.is_empty() || name.is_empty() || name.contains('/') {
        return Err(bad());
    }
    Ok(MessageTypeName::new(pkg, name))
}

/// A running node: see the module doc.
pub struct RosNode {
    // Field order matters: the bridge stops first, the node is dropped before the context.
    _param_bridge: Option<crate::param_bridge::ParamBridge>,
    node: Node,
    context: Context,
    args: RosArgs,
    params: BTreeMap<String, ParamValue>,
    updates: Receiver<(String, ParamValue)>,
    spinner: Option<JoinHandle<()>>,
    logger: RosLogger,
    ignored: Vec<(String, ParamOrigin)>,
}

impl std::fmt::Debug for RosNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosNode")
            .field("name", &self.node.fully_qualified_name())
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

impl RosNode {
    /// Creates the node (see the module doc). `args` must come from parsing with the spec's
    /// name and namespace (`ros_args::parse_ns(&argv, &spec.name, &spec.namespace)`).
    pub fn new(context: &Context, spec: NodeSpec, args: &RosArgs) -> Result<RosNode, RosError> {
        let default_ns = if args.default_namespace.is_empty() {
            "/"
        } else {
            &args.default_namespace
        };
        if args.default_node_name != spec.name || default_ns != spec.namespace {
            return Err(RosError::Name(format!(
                "the arguments were parsed for node {} in {default_ns}, the spec is {} in {}",
                args.default_node_name, spec.name, spec.namespace
            )));
        }
        let resolved = resolve_params(&spec, args)?;
        let name = args.effective_node_name().to_string();
        let node_name = NodeName::new(args.effective_namespace(), &name).map_err(|e| {
            RosError::Name(format!("node name {}: {e}", args.fully_qualified_name()))
        })?;

        let (tx, updates) = mpsc::channel();
        let validator = spec.validator;
        let mut opts = NodeOptions::new()
            .enable_rosout(args.rosout_logs.unwrap_or(true))
            .parameter_validator(Box::new(move |name: &str, value: &ParameterValue| {
                let v = crate::ros_args::from_parameter_value(value.clone())?;
                validator(name, &v)
            }))
            .parameter_set_action(Box::new(move |name: &str, value: &ParameterValue| {
                if let Ok(v) = crate::ros_args::from_parameter_value(value.clone()) {
                    // The receiver is gone only when the RosNode is being dropped.
                    let _ = tx.send((name.to_string(), v));
                }
                Ok(())
            }));
        for (n, v) in &resolved.values {
            opts = opts.declare_parameter(n, crate::ros_args::to_parameter_value(v.clone()));
        }
        let mut node = context
            .new_node(node_name, opts)
            .map_err(|e| RosError::Node(e.to_string()))?;
        // The set action also ran for the starting values: those are not updates.
        while updates.try_recv().is_ok() {}

        let spinner = node
            .spinner()
            .map_err(|e| RosError::Node(format!("cannot create the spinner: {e}")))?;
        let spin_logger = RosLogger::stderr_only(&name, LogLevel::Error);
        let handle = std::thread::Builder::new()
            .name(format!("spin-{name}"))
            .spawn(move || {
                if let Err(e) = smol::block_on(spinner.spin()) {
                    spin_logger.error(&format!("spinner stopped: {e}"));
                }
            })
            .map_err(RosError::Thread)?;

        let level = args
            .log_level
            .as_deref()
            .and_then(parse_level)
            .unwrap_or(LogLevel::Info);
        let logger = RosLogger::new(
            node.logging_handle(),
            &name,
            level,
            args.stdout_logs.unwrap_or(true),
        );
        // The parameter services in rmw_cyclonedds_cpp's mapping too (see `param_bridge`), but
        // not in a secured participant: the bridge reads the services' own request topics, and a
        // secured RustDDS 0.15.1 writer delivers nothing to a participant with two readers of its
        // topic (benches/secured_matching.rs), so no request of either mapping would arrive.
        let param_bridge = if crate::context::is_secured(context) {
            logger.info(
                "security: parameter services in rmw_fastrtps's mapping only (no Cyclone-mapping \
                 bridge in a secured participant)",
            );
            None
        } else {
            Some(crate::param_bridge::ParamBridge::start(
                context,
                &node.fully_qualified_name(),
                logger.clone(),
            )?)
        };
        Ok(RosNode {
            _param_bridge: param_bridge,
            node,
            context: context.clone(),
            args: args.clone(),
            params: resolved.values.into_iter().collect(),
            updates,
            spinner: Some(handle),
            logger,
            ignored: resolved.ignored,
        })
    }

    /// The ros2-client node.
    pub fn node(&self) -> &Node {
        &self.node
    }

    /// The ros2-client node, for creating endpoints.
    pub fn node_mut(&mut self) -> &mut Node {
        &mut self.node
    }

    /// The context the node lives in.
    pub fn context(&self) -> &Context {
        &self.context
    }

    /// The parsed arguments.
    pub fn args(&self) -> &RosArgs {
        &self.args
    }

    /// The node's logger.
    pub fn logger(&self) -> &RosLogger {
        &self.logger
    }

    /// Params-file entries the node does not declare (ignored).
    pub fn ignored_params(&self) -> &[(String, ParamOrigin)] {
        &self.ignored
    }

    /// All parameter values: the starting ones, updated by [`Self::poll_param_updates`].
    pub fn params(&self) -> &BTreeMap<String, ParamValue> {
        &self.params
    }

    /// One parameter value.
    pub fn param(&self, name: &str) -> Option<&ParamValue> {
        self.params.get(name)
    }

    /// Parameter changes accepted through the parameter services since the last call, in
    /// order (each already validated); [`Self::params`] reflects them afterwards. Never blocks.
    pub fn poll_param_updates(&mut self) -> Vec<(String, ParamValue)> {
        let changes: Vec<_> = self.updates.try_iter().collect();
        for (n, v) in &changes {
            self.params.insert(n.clone(), v.clone());
        }
        changes
    }

    /// The fully qualified name topic `name` resolves to after remapping.
    pub fn resolve_topic(&self, name: &str) -> String {
        self.args.remap_topic(name)
    }

    /// The DDS topic for `name` (remapped) with type `ros_type` (`pkg/msg/Type`).
    pub fn topic(
        &mut self,
        name: &str,
        ros_type: &str,
        qos: &QosProfile,
    ) -> Result<Topic, RosError> {
        let full = self.resolve_topic(name);
        let n = Name::parse(&full).map_err(|e| RosError::Name(format!("topic {full}: {e}")))?;
        self.node
            .create_topic(&n, message_type_name(ros_type)?, qos)
            .map_err(|e| RosError::Dds(format!("cannot create topic {full}: {e}")))
    }

    /// A publisher of `M` on `name` (remapped) with `qos` (also the writer's QoS: never the
    /// crate's best-effort default).
    pub fn publisher<M: msgs::Publishable>(
        &mut self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<Publisher<M>, RosError> {
        let topic = self.topic(name, M::TOPIC_TYPE, qos)?;
        self.node
            .create_publisher(&topic, Some(qos.clone()))
            .map_err(|e| RosError::Dds(format!("cannot create a publisher on {name}: {e}")))
    }

    /// A subscription to `M` on `name` (remapped) with `qos`.
    pub fn subscription<M: RosMessage>(
        &mut self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<Subscription<M>, RosError> {
        let topic = self.topic(name, M::ROS_TYPE, qos)?;
        self.node
            .create_subscription(&topic, Some(qos.clone()))
            .map_err(|e| RosError::Dds(format!("cannot create a subscription on {name}: {e}")))
    }

    /// Starts a [`crate::input_qos::QosWatch`] of `name` (remapped) for a reader requesting
    /// `qos`: it warns on this node's logger about each publisher the reader cannot match.
    pub fn watch_offered_qos(
        &self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<crate::input_qos::QosWatch, RosError> {
        let full = self.resolve_topic(name);
        crate::input_qos::QosWatch::start(
            self.context.domain_participant(),
            format!("rt{full}"),
            full,
            qos,
            self.logger.clone(),
        )
    }

    /// An undecoding subscription on `name` (remapped) of type `ros_type` (see [`crate::raw`]).
    pub fn raw_subscription(
        &mut self,
        name: &str,
        ros_type: &str,
        qos: &QosProfile,
    ) -> Result<RawSubscription, RosError> {
        let topic = self.topic(name, ros_type, qos)?;
        RawSubscription::new(&self.context, &topic, qos)
    }

    /// A publisher of serialized messages on `name` (remapped) of type `ros_type`.
    pub fn raw_publisher(
        &mut self,
        name: &str,
        ros_type: &str,
        qos: &QosProfile,
    ) -> Result<RawPublisher, RosError> {
        let topic = self.topic(name, ros_type, qos)?;
        RawPublisher::new(&self.context, &topic, qos)
    }

    /// Stops the spinner, joins its thread and drops the node (what dropping does too).
    pub fn shutdown(self) {}
}

impl Drop for RosNode {
    fn drop(&mut self) {
        self.node.stop_spinner();
        if let Some(h) = self.spinner.take() {
            let _ = h.join();
        }
    }
}

/// Maps a publish result: `WouldBlock` (reliable send window full, see [`crate::qos`]) becomes
/// [`RosError::WouldBlock`], so a loop can count it apart from real errors.
pub fn write_result<M>(r: ros2_client::WriteResult<(), M>) -> Result<(), RosError> {
    match r {
        Ok(()) => Ok(()),
        Err(ros2_client::WriteError::WouldBlock { .. }) => Err(RosError::WouldBlock),
        Err(e) => Err(RosError::Write(e.forget_data().to_string())),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::ros_args::parse;

    fn spec() -> NodeSpec {
        NodeSpec::new("ctl")
            .param("sigma_s", ParamValue::Double(0.001))
            .param("q", ParamValue::DoubleArray(vec![1.0, 1.0]))
            .param("names", ParamValue::StringArray(vec!["a".into()]))
            .validator(|name, v| match (name, v) {
                ("sigma_s", v) if v.as_f64().is_none_or(|s| s <= 0.0) => {
                    Err("must be > 0".to_string())
                }
                ("q", v) if v.as_f64_array().is_none_or(|a| a.len() != 2) => {
                    Err("needs 2 entries".to_string())
                }
                _ => Ok(()),
            })
    }

    fn resolve(argv: &[&str]) -> Result<ResolvedParams, RosError> {
        let argv: Vec<String> = argv.iter().map(|s| s.to_string()).collect();
        resolve_params(&spec(), &parse(&argv, "ctl").unwrap())
    }

    fn value(r: &ResolvedParams, name: &str) -> ParamValue {
        r.values.iter().find(|(n, _)| n == name).unwrap().1.clone()
    }

    #[test]
    fn defaults_and_use_sim_time() {
        let r = resolve(&[]).unwrap();
        assert_eq!(value(&r, "sigma_s"), ParamValue::Double(0.001));
        assert_eq!(value(&r, "use_sim_time"), ParamValue::Bool(false));
        assert_eq!(r.values.len(), 4);
        let r = resolve(&["--ros-args", "-p", "use_sim_time:=true"]).unwrap();
        assert_eq!(value(&r, "use_sim_time"), ParamValue::Bool(true));
    }

    #[test]
    fn overrides_are_coerced() {
        let r = resolve(&[
            "--ros-args",
            "-p",
            "sigma_s:=1",
            "-p",
            "q:=[1, 2]",
            "-p",
            "names:=[]",
        ])
        .unwrap();
        assert_eq!(value(&r, "sigma_s"), ParamValue::Double(1.0));
        assert_eq!(value(&r, "q"), ParamValue::DoubleArray(vec![1.0, 2.0]));
        assert_eq!(value(&r, "names"), ParamValue::StringArray(vec![]));
    }

    #[test]
    fn refused_values_name_the_parameter_and_origin() {
        let e = resolve(&["--ros-args", "-p", "sigma_s:=-1.0"]).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(&e, RosError::Parameter { name, .. } if name == "sigma_s"));
        assert!(
            msg.contains("must be > 0") && msg.contains("command line"),
            "{msg}"
        );
        let e = resolve(&["--ros-args", "-p", "q:=[1.0]"]).unwrap_err();
        assert!(e.to_string().contains("needs 2 entries"), "{e}");
        let e = resolve(&["--ros-args", "-p", "sigma_s:=fast"]).unwrap_err();
        assert!(
            e.to_string().contains("expected a value of type double"),
            "{e}"
        );
        let e = resolve(&["--ros-args", "-p", "use_sim_time:=3"]).unwrap_err();
        assert!(
            matches!(&e, RosError::Parameter { name, .. } if name == "use_sim_time"),
            "{e}"
        );
    }

    #[test]
    fn undeclared_cli_param_is_refused_file_param_ignored() {
        let e = resolve(&["--ros-args", "-p", "sigmas:=1.0"]).unwrap_err();
        assert!(matches!(&e, RosError::UndeclaredParameter { name, .. } if name == "sigmas"));
        assert!(e.to_string().contains("sigma_s"), "{e}");

        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.yaml");
        std::fs::write(
            &path,
            "/**:\n  ros__parameters:\n    plant_only: 1\n    sigma_s: 0.002\n",
        )
        .unwrap();
        let r = resolve(&["--ros-args", "--params-file", path.to_str().unwrap()]).unwrap();
        assert_eq!(value(&r, "sigma_s"), ParamValue::Double(0.002));
        assert_eq!(
            r.ignored,
            vec![("plant_only".to_string(), ParamOrigin::File(path.clone()))]
        );
        // A refused value from a file names the file.
        std::fs::write(&path, "ctl:\n  ros__parameters:\n    sigma_s: 0\n").unwrap();
        let e = resolve(&["--ros-args", "--params-file", path.to_str().unwrap()]).unwrap_err();
        assert!(e.to_string().contains("p.yaml"), "{e}");
    }

    #[test]
    fn type_names() {
        let t = message_type_name("sensor_msgs/msg/JointState").unwrap();
        assert_eq!(
            (t.package_name(), t.type_name()),
            ("sensor_msgs", "JointState")
        );
        let t = message_type_name("std_msgs/Float64MultiArray").unwrap();
        assert_eq!(t.type_name(), "Float64MultiArray");
        assert!(message_type_name("JointState").is_err());
        assert!(message_type_name("a/b/c/d").is_err());
    }
}
