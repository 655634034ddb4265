//! The `rodr_controller` node: a thin shell around a control law ([`rodr_controller::law`]).
//!
//! Subscribes `/joint_states`, publishes `/motor_voltages` and `/rodr_controller/reference`
//! (DESIGN.md). Lockstep (`use_sim_time:=true`): every joint state is answered with exactly one
//! command; a repeated stamp gets the byte-identical command again. Real time: a control thread on
//! absolute deadlines every σ uses the newest joint state, and commands 0 V while it is stale.

mod lockstep;
pub use rodr_controller::ros_params as params;
mod realtime;

pub use params::{apply_change, changes_from_updates, Change};

use msgs::{JointState, JointState2, MotorVoltages2, Time};
use rodr_controller::{Command, ControllerParams};
use rodr_ros::NodeError;
use rodr_ros::{qos, ParamValue};
use std::sync::Arc;

const NODE_NAME: &str = "rodr_controller";

/// `--help` up to the PARAMETERS section, which the parameter table writes.
const HELP_HEAD: &str = "\
rodr_controller: the Robust Optimal Discrete Repetitive (RODR) controller node for a two-joint
electrically driven arm (voltage control: the command is motor voltages). The law is chosen by
the parameter `controller`: rodr (the paper's, default), rtomndr (section 6's comparison law,
reconstructed: docs/RTOMNDR.md) or pd (a model-free baseline).

USAGE
  rodr_controller [--ros-args [-p NAME:=VALUE]... [--params-file FILE]... [-r FROM:=TO]...]
  (the closed loop with the simulated arm in one process: rodr-offline --scenario paper-sim1 [...])

TOPICS (remap with -r /joint_states:=/my_arm/joint_states)
  subscribes  /joint_states               sensor_msgs/msg/JointState   reliable, keep last 10
              (qos.reliability best_effort for a SensorDataQoS driver; a publisher the
              reader cannot match is warned about, naming the policy)
              joints are matched by name (parameter joint_names); position rad, velocity rad/s
  publishes   /motor_voltages             std_msgs/msg/Float64MultiArray  [v1, v2] V, joint-name order
              /rodr_controller/reference  sensor_msgs/msg/JointState   q_d, q̇_d, stamped like the state

TIME
  use_sim_time:=true   lockstep with a simulator: one command per joint state, t_k = round(stamp/σ)·σ
  use_sim_time:=false  real time (hardware): one command per new joint state, as soon as it arrives,
                       at t = stamp − the first stamp (repeats not stepped, gaps bridged); 0 V every
                       σ while the newest state is older than state_timeout_s

";

/// The end of `--help`, after the generated PARAMETERS section.
const HELP_TAIL: &str = "
ENVIRONMENT
  ROS_DOMAIN_ID; ROS_LOCALHOST_ONLY=1 or ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keep DDS on loopback.
";

/// `--help`: the fixed text with the PARAMETERS section of the node's parameter table.
pub fn help() -> String {
    format!("{HELP_HEAD}{}{HELP_TAIL}", params::table().help())
}

pub use rodr_controller::lockstep_rules::{JointMap, MeasuredState};

/// Picks the controller's joints out of a `/joint_states` message, or says why it cannot be used.
pub fn measured(map: &JointMap, msg: &JointState) -> Result<MeasuredState, String> {
    map.extract(
        &msg.name,
        &msg.position,
        &msg.velocity,
        msg.header.stamp.as_nanos(),
    )
}

/// At stop: 0 V every `sigma` for `hold_s` (at least once), through `publish`, so a 0 V lost on
/// the way is repaired (reliable QoS, writer still alive) or superseded before the writer goes.
/// ros2-client 0.12's `Publisher` cannot wait for acknowledgements, so the hold is timed; returns
/// how many 0 V were refused.
pub fn hold_zero_voltage(
    mut publish: impl FnMut(MotorVoltages2) -> bool,
    sigma: std::time::Duration,
    hold_s: f64,
) -> u64 {
    let end = std::time::Instant::now() + std::time::Duration::from_secs_f64(hold_s.max(0.0));
    let mut refused = 0;
    loop {
        if !publish(MotorVoltages2([0.0, 0.0])) {
            refused += 1;
        }
        if std::time::Instant::now() + sigma > end {
            return refused;
        }
        std::thread::sleep(sigma);
    }
}

/// The command's `/motor_voltages` (no heap allocation: [`MotorVoltages2`]).
pub fn voltage_message(cmd: &Command) -> MotorVoltages2 {
    MotorVoltages2([cmd.voltage_v[0], cmd.voltage_v[1]])
}

/// The command's `/rodr_controller/reference`: q_d and q̇_d stamped `stamp` (no heap
/// allocation: [`JointState2`] shares the names).
pub fn reference_message(cmd: &Command, stamp: Time, names: &Arc<[String]>) -> JointState2 {
    JointState2 {
        stamp,
        names: Arc::clone(names),
        position: [cmd.desired.q_rad[0], cmd.desired.q_rad[1]],
        velocity: [cmd.desired.qdot_radps[0], cmd.desired.qdot_radps[1]],
    }
}

/// What the node's loops share.
pub struct Io {
    pub states: ros2_client::Subscription<JointState>,
    pub voltages: ros2_client::Publisher<MotorVoltages2>,
    pub reference: ros2_client::Publisher<JointState2>,
}

/// The node's entry point; `argv` without the program name. Returns the exit status.
pub fn main(argv: &[String]) -> i32 {
    rodr_ros::node_main(NODE_NAME, &help(), argv, run)
}

fn run(argv: &[String]) -> Result<(), NodeError> {
    let start =
        rodr_ros::NodeStart::prepare(NODE_NAME, params::declared(), params::check_change, argv)?;
    let start_map = &start.params;
    let controller_params: ControllerParams = params::controller_params(start_map)
        .map_err(|e| NodeError::Usage(format!("invalid parameters: {e}")))?;
    let use_sim_time = start_map
        .get("use_sim_time")
        .and_then(ParamValue::as_bool)
        .unwrap_or(false);
    let sched = rodr_ros::RealtimeSettings::from_params(start_map);
    let rodr_ros::RunningNode {
        mut node,
        stop,
        input_qos: states_qos,
        qos_watch: _qos_watch,
    } = start.launch(&sched, "/joint_states")?;
    let io = Io {
        states: node
            .subscription::<JointState>("/joint_states", &states_qos)
            .map_err(NodeError::runtime)?,
        voltages: node
            .publisher::<MotorVoltages2>("/motor_voltages", &qos::motor_voltages_qos())
            .map_err(NodeError::runtime)?,
        reference: node
            .publisher::<JointState2>("/rodr_controller/reference", &qos::reference_qos())
            .map_err(NodeError::runtime)?,
    };
    let controller = rodr_controller::build(controller_params.clone()).map_err(NodeError::usage)?;
    if let Ok(built) = controller_params.trajectory.build() {
        if let Some(w) = controller_params.nominal_voltage_warning(&built) {
            node.logger().warn(&w);
        }
    }
    node.logger().info(&format!(
        "{} controller up: σ = {} s, {} mode, joints {:?}, limit ±{} V; subscribing {}, publishing {}",
        controller_params.controller.name().to_uppercase(),
        controller_params.sigma_s,
        if use_sim_time { "lockstep (use_sim_time)" } else { "real-time" },
        controller_params.joint_names,
        controller_params.voltage_limit_v,
        node.resolve_topic("/joint_states"),
        node.resolve_topic("/motor_voltages"),
    ));
    let result = if use_sim_time {
        lockstep::run(&mut node, io, controller, &stop, sched.spin())
    } else {
        realtime::run(&mut node, io, controller, stop.clone(), sched)
    };
    node.logger().info("shutting down");
    result.map_err(NodeError::Runtime)
}
