//! The `arm_plant_sim` node: a thin shell around [`ArmPlant`]. It plays the part a hardware driver
//! plays (ros2_control's hardware side): publishes `/joint_states`, takes `/motor_voltages`.
//! Lockstep (`use_sim_time:=true`): the plant owns time and publishes `/clock`. Real time: paced by
//! the wall clock, every command applied when the actuation contract says (`actuation.mode`),
//! 0 V after `command_timeout_s` without one (the watchdog a driver has).

mod answers;
mod lockstep;
pub use arm_plant_sim::ros_params as params;
mod realtime;

use arm_plant_sim::ArmPlant;
use msgs::{Clock, Float64MultiArray, Header, JointState, Time};
use rodr_ros::qos;
use rodr_ros::NodeError;

const NODE_NAME: &str = "arm_plant_sim";

/// `--help` up to the PARAMETERS section, which the parameter table writes.
const HELP_HEAD: &str = "\
arm_plant_sim: the electrically driven two-link elbow arm of the RODR paper (PM DC motors with
inductance, voltage limiter, random disturbance at the motor terminals, RK4), as a ROS 2 node that
stands where a hardware driver would.

USAGE
  arm_plant_sim [--ros-args [-p NAME:=VALUE]... [--params-file FILE]... [-r FROM:=TO]...]

TOPICS
  publishes   /joint_states    sensor_msgs/msg/JointState  name, position rad, velocity rad/s,
                               effort = motor torque at the joint K_m·I_a/r N·m; stamp = sample time
              /clock           rosgraph_msgs/msg/Clock     lockstep only: simulation time
  subscribes  /motor_voltages  std_msgs/msg/Float64MultiArray  [v1, v2] V in joint_names order;
                               reader qos.reliability reliable|best_effort, qos.depth 10

TIME
  use_sim_time:=true   lockstep: waits for the controller, then per sample k publishes /clock and
                       /joint_states at t_k = k·σ and waits for the one command answering it
                       (resends after lockstep_timeout_s); duration_s > 0 ends the run with status 0
  use_sim_time:=false  real time: integrates paced by the wall clock, publishes every σ, applies each
                       command as actuation.mode says, holds it while no new one comes, 0 V after
                       command_timeout_s without a command

ACTUATION (both modes; lockstep simulates the delay exactly as the offline runner does):
  the parameters actuation.* below; the driver contract in the README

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

/// The node's endpoints.
pub struct Io {
    pub states: ros2_client::Publisher<JointState>,
    pub clock: ros2_client::Publisher<Clock>,
    pub commands: ros2_client::Subscription<Float64MultiArray>,
}

/// The joint state message of the plant now.
pub fn joint_state(plant: &ArmPlant, stamp: Time, names: &[String]) -> JointState {
    let s = plant.state();
    let effort = plant.joint_effort_nm();
    JointState {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        name: names.to_vec(),
        position: vec![s.q_rad[0], s.q_rad[1]],
        velocity: vec![s.qdot_radps[0], s.qdot_radps[1]],
        effort: vec![effort[0], effort[1]],
    }
}

/// The two voltages of a command, or why they cannot be used.
pub fn command_voltages(msg: &Float64MultiArray) -> Result<[f64; 2], String> {
    match msg.data.as_slice() {
        [a, b] if a.is_finite() && b.is_finite() => Ok([*a, *b]),
        [_, _] => Err(format!("non-finite voltage in {:?}", msg.data)),
        other => Err(format!(
            "{} voltages, expected 2 (joint_names order)",
            other.len()
        )),
    }
}

pub fn main(argv: &[String]) -> i32 {
    rodr_ros::node_main(NODE_NAME, &help(), argv, run)
}

fn run(argv: &[String]) -> Result<(), NodeError> {
    let start =
        rodr_ros::NodeStart::prepare(NODE_NAME, params::declared(), params::check_change, argv)?;
    let start_map = &start.params;
    let (plant_params, settings) = params::plant_params(start_map)
        .map_err(|e| NodeError::Usage(format!("invalid parameters: {e}")))?;
    let plant = ArmPlant::new(plant_params).map_err(NodeError::usage)?;
    let rodr_ros::RunningNode {
        mut node,
        stop,
        input_qos: commands_qos,
        qos_watch: _qos_watch,
    } = start.launch(&settings.realtime, "/motor_voltages")?;
    let io = Io {
        states: node
            .publisher::<JointState>("/joint_states", &qos::joint_states_qos())
            .map_err(NodeError::runtime)?,
        clock: node
            .publisher::<Clock>("/clock", &qos::clock_qos())
            .map_err(NodeError::runtime)?,
        commands: node
            .subscription::<Float64MultiArray>("/motor_voltages", &commands_qos)
            .map_err(NodeError::runtime)?,
    };
    node.logger().info(&format!(
        "simulated arm up: σ = {} s, {} substeps, {} mode, disturbance ±{} V (seed {}), limit ±{} V, duration {}",
        plant_params.sigma_s,
        plant_params.integrator.substeps,
        if settings.use_sim_time { "lockstep" } else { "real-time" },
        plant_params.disturbance.amplitude_v,
        plant_params.disturbance.seed,
        plant_params.voltage_limit_v,
        if settings.duration_s > 0.0 { format!("{} s", settings.duration_s) } else { "forever".into() },
    ));
    let result = if settings.use_sim_time {
        lockstep::run(&mut node, io, plant, &settings, &stop)
    } else {
        realtime::run(&mut node, io, plant, &settings, stop.clone())
    };
    node.logger().info("shutting down");
    result.map_err(NodeError::Runtime)
}
