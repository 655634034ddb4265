//! Reading typed values out of a node's parameter map, and the validator pattern both nodes use:
//! start-up values are checked as a whole set by the node, later changes one by one against a copy
//! of the accepted set.

use crate::{NodeSpec, ParamValue};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

pub use rodr_params::map::{f64_array, f64_of, f64_vec, get, ParamMap};

/// The accepted parameter set, shared between a node's validator and its start-up code.
#[derive(Debug, Clone, Default)]
pub struct AcceptedParams {
    values: Arc<Mutex<ParamMap>>,
    started: Arc<AtomicBool>,
}

impl AcceptedParams {
    /// Declares `declared` on `spec` and installs a validator that, once [`Self::start`] was
    /// called, checks each change with `check(accepted, name, value)` (which returns the new
    /// accepted set or the reason for a refusal). Before that every value passes: the node checks
    /// its whole starting set itself.
    pub fn install(
        mut spec: NodeSpec,
        declared: Vec<(String, ParamValue)>,
        check: impl Fn(&ParamMap, &str, &ParamValue) -> Result<ParamMap, String> + Send + Sync + 'static,
    ) -> (NodeSpec, AcceptedParams) {
        for (name, value) in declared {
            spec = spec.param(&name, value);
        }
        let accepted = AcceptedParams::default();
        let a = accepted.clone();
        let spec = spec.validator(move |name, value| {
            if !a.started.load(Ordering::Acquire) {
                return Ok(());
            }
            let mut values = a
                .values
                .lock()
                .map_err(|_| "internal: parameter lock poisoned".to_string())?;
            let candidate = check(&values, name, value)?;
            *values = candidate;
            Ok(())
        });
        (spec, accepted)
    }

    /// From now on changes are checked against `values`.
    pub fn start(&self, values: &ParamMap) {
        if let Ok(mut v) = self.values.lock() {
            *v = values.clone();
        }
        self.started.store(true, Ordering::Release);
    }
}

/// A node's start, up to its DDS entities: the parsed arguments, the spec with its validator, and
/// the starting parameter values (checked by the node as a whole set before anything is created).
/// Errors are [`NodeError`]s: usage (exit 2) for bad arguments, parameters or keystores, runtime (1)
/// otherwise.
#[derive(Debug)]
pub struct NodeStart {
    pub args: crate::RosArgs,
    /// The starting values of every declared parameter.
    pub params: ParamMap,
    spec: NodeSpec,
    accepted: AcceptedParams,
}

impl NodeStart {
    /// Parses `argv` (without the program name) for node `name` and resolves its parameters.
    pub fn prepare(
        name: &str,
        declared: Vec<(String, ParamValue)>,
        check: impl Fn(&ParamMap, &str, &ParamValue) -> Result<ParamMap, String> + Send + Sync + 'static,
        argv: &[String],
    ) -> Result<NodeStart, NodeError> {
        let args = crate::ros_args::parse(argv, name).map_err(NodeError::usage)?;
        // The nodes take no arguments of their own: anything outside `--ros-args` is a mistake
        // (a misspelt subcommand or flag), not something to ignore while a node starts.
        if let Some(unknown) = args.rest.first() {
            return Err(NodeError::Usage(format!(
                "unknown argument `{unknown}`: {name} takes only `--ros-args ...` (see `{name} --help`)"
            )));
        }
        let (spec, accepted) = AcceptedParams::install(NodeSpec::new(name), declared, check);
        let resolved = crate::resolve_params(&spec, &args).map_err(NodeError::usage)?;
        Ok(NodeStart {
            args,
            params: resolved.values.into_iter().collect(),
            spec,
            accepted,
        })
    }

    /// Installs the SIGINT/SIGTERM flag, creates the DDS context and the node, and from then on
    /// checks parameter changes against the accepted set. Warns about ignored params-file entries.
    pub fn create(self) -> Result<(crate::RosNode, Arc<AtomicBool>), NodeError> {
        let stop = crate::install_shutdown_flag().map_err(NodeError::runtime)?;
        let ctx = crate::ros_context_for(&self.spec.name, self.args.enclave.as_deref())
            .map_err(NodeError::usage)?;
        let node = crate::RosNode::new(&ctx, self.spec, &self.args).map_err(NodeError::usage)?;
        self.accepted.start(node.params());
        for (name, origin) in node.ignored_params() {
            node.logger().warn(&format!(
                "ignoring `{name}` from {origin}: not a parameter of this node"
            ));
        }
        Ok((node, stop))
    }
}

/// A node that runs: its handle, the stop flag (SIGINT/SIGTERM), its input reader's QoS and the
/// watch that warns about publishers that reader cannot match.
#[derive(Debug)]
pub struct RunningNode {
    pub node: crate::RosNode,
    pub stop: Arc<AtomicBool>,
    pub input_qos: ros2_client::QosProfile,
    pub qos_watch: crate::input_qos::QosWatch,
}

impl NodeStart {
    /// The start sequence every node shares: the input reader's QoS from the parameters
    /// (`qos.*`), real-time scheduling applied to the process before any DDS thread exists (so
    /// that they inherit it), the node created ([`NodeStart::create`]), what the scheduling did
    /// logged, and a watch on `input_topic`'s publishers.
    pub fn launch(
        self,
        realtime: &crate::RealtimeSettings,
        input_topic: &str,
    ) -> Result<RunningNode, NodeError> {
        let input_qos = crate::input_qos::reader_qos(&self.params).map_err(NodeError::Usage)?;
        let scheduling = crate::realtime::ApplyRealtime::apply_to_process(realtime);
        let (node, stop) = self.create()?;
        for r in scheduling {
            match r {
                Ok(done) => node.logger().info(&format!("real time: {done}")),
                Err(warning) => node.logger().warn(&warning),
            }
        }
        let qos_watch = node
            .watch_offered_qos(input_topic, &input_qos)
            .map_err(NodeError::runtime)?;
        Ok(RunningNode {
            node,
            stop,
            input_qos,
            qos_watch,
        })
    }
}

/// Why a node did not run, and so its exit status.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NodeError {
    /// What the user gave cannot be used (arguments, parameters, a keystore): exit 2, before
    /// anything moves.
    #[error("{0}")]
    Usage(String),
    /// Something failed while starting or running: exit 1.
    #[error("{0}")]
    Runtime(String),
}

impl NodeError {
    /// A usage error from any error.
    pub fn usage(e: impl std::fmt::Display) -> Self {
        NodeError::Usage(e.to_string())
    }

    /// A runtime error from any error.
    pub fn runtime(e: impl std::fmt::Display) -> Self {
        NodeError::Runtime(e.to_string())
    }

    /// The process's exit status: 2 for usage, 1 for runtime.
    pub fn exit_status(&self) -> i32 {
        match self {
            NodeError::Usage(_) => 2,
            NodeError::Runtime(_) => 1,
        }
    }
}

/// A node binary's main: `--help` prints `help`; otherwise `run(argv)`, whose error is printed
/// in ROS's log format and becomes the exit status.
pub fn node_main(
    name: &str,
    help: &str,
    argv: &[String],
    run: impl FnOnce(&[String]) -> Result<(), NodeError>,
) -> i32 {
    if argv.first().is_some_and(|a| a == "--help" || a == "-h") {
        print!("{help}");
        return 0;
    }
    match run(argv) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("[ERROR] [{name}]: {e}");
            e.exit_status()
        }
    }
}
