//! ROS 2 glue shared by the rodr nodes (`rodr_controller`, `arm_plant_sim`) and `rodr-bag`,
//! on ros2-client 0.12.1 / RustDDS 0.15.1 (see DESIGN.md and `notes/ros2-client.md`).
//!
//! - [`ros_args`]: the `--ros-args` command line (`-p`, `--params-file`, `-r`, `--log-level`,
//!   `-e`), which ros2-client does not parse.
//! - [`context`]: the DDS context from `ROS_DOMAIN_ID`, `ROS_LOCALHOST_ONLY`,
//!   `ROS_AUTOMATIC_DISCOVERY_RANGE` (loopback only via RustDDS `with_only_networks`).
//! - [`security`]: SROS2 (`ROS_SECURITY_*`, `--enclave`) resolved as rcl does, and the
//!   enclave's files checked before RustDDS reads them.
//! - [`qos`]: the topic table's QoS profiles (reliable, non-blocking writers).
//! - [`error`]: the crate's one error type, [`RosError`].
//! - [`input_qos`]: a node's input-reader QoS as parameters, and a watch that warns about
//!   publishers it cannot match.
//! - [`shutdown`]: a flag set by SIGINT/SIGTERM.
//! - [`node`]: a node with declared, validated parameters, its spinner on a thread, and
//!   parameter changes delivered through a channel.
//! - [`log`](mod@log): stderr + `/rosout` logging, rate limiting.
//! - [`param_bridge`]: the parameter services in rmw_cyclonedds_cpp's request mapping too.
//! - [`raw`]: subscribing and publishing serialized CDR without decoding (recorder, player).
//!
//! A node's main, in outline:
//! ```no_run
//! use rodr_ros::{qos, ros_args, NodeSpec, ParamValue, RosNode};
//! # fn main() -> Result<(), rodr_ros::RosError> {
//! let argv: Vec<String> = std::env::args().skip(1).collect();
//! let args = ros_args::parse(&argv, "my_node")?;
//! let spec = NodeSpec::new("my_node")
//!     .param("sigma_s", ParamValue::Double(0.001))
//!     .validator(|name, v| match name {
//!         "sigma_s" if v.as_f64().is_none_or(|s| s <= 0.0) => Err("must be > 0".into()),
//!         _ => Ok(()),
//!     });
//! let stop = rodr_ros::install_shutdown_flag()?;
//! let ctx = rodr_ros::ros_context()?;
//! let mut node = RosNode::new(&ctx, spec, &args)?; // refuses bad -p values
//! let sigma = rodr_ros::param_map::f64_of(node.params(), "sigma_s"); // Result<f64, String>
//! let states = node.publisher::<msgs::JointState>("/joint_states", &qos::joint_states_qos())?;
//! while !stop.load(std::sync::atomic::Ordering::Relaxed) {
//!     for (name, value) in node.poll_param_updates() { /* apply */ }
//!     # break;
//! }
//! drop(states);
//! node.shutdown(); // stops the spinner, joins it, drops the node before the context
//! # let _ = sigma; Ok(()) }
//! ```
//!
//! # The DDS integration test
//!
//! `tests/dds_probe.rs` re-runs its own test binary as a child process (a node `probe`
//! publishing JointStates) and checks from the parent process: typed and raw reception
//! (byte-exact against `msgs::to_cdr`), a remap, an integer given for a double parameter,
//! the parameter service (validator refusal with its reason, type-change refusal, an
//! accepted change reaching the child's loop), a raw-published command reaching the child,
//! and that bad `-p` values / unknown flags stop the child at startup with exit code 2.
//! Two processes, because two ros2-client contexts in one process may not hear each other
//! (Atostek/ros2-client#39). It must run inside a network namespace with only loopback and
//! passes with a SKIP message elsewhere (it checks `/proc/net/dev`; `/sys/class/net` does not
//! follow `unshare -n`). Build outside, run inside:
//! ```text
//! cargo test --release -p rodr_ros --no-run
//! unshare -n sh -c 'ip link set lo up; ip link set lo multicast on; \
//!   ip route add 224.0.0.0/4 dev lo; cargo test --release --offline -p rodr_ros'
//! ```

pub mod background;
pub mod context;
pub mod error;
pub mod input_qos;
pub mod log;
pub mod node;
pub mod param_bridge;
pub mod param_client;
pub mod param_map;
pub mod qos;
pub mod raw;
pub mod readiness;
pub mod realtime;
pub mod renewable;
pub mod ros_args;
pub mod security;
pub mod shutdown;
pub mod stats;
pub mod summary;

pub use context::{
    context_secured, context_with, is_secured, ros_context, ros_context_for, DdsConfig,
    DiscoveryRange,
};
pub use error::RosError;
pub use log::{RateLimitedLog, RosLogger};
pub use node::{resolve_params, write_result, NodeSpec, ResolvedParams, RosNode};
pub use param_map::{node_main, AcceptedParams, NodeError, NodeStart, ParamMap, RunningNode};
pub use raw::{RawMessage, RawPublisher, RawSubscription};
pub use realtime::RealtimeSettings;
pub use renewable::RenewablePublisher;
pub use ros2_client::ros2::LogLevel;
pub use ros_args::{ParamOrigin, ParamValue, RosArgs, RosArgsError};
pub use shutdown::install_shutdown_flag;
pub use stats::{HistogramSummary, MicrosHistogram};
