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
use rodr_ros::realtime::ApplyRealtime;
use rodr_ros::{qos, ParamValue};
use std::sync::Arc;

const NODE_NAME: &str = "rodr_controller";

pub const HELP: &str = "\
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

PARAMETERS (ros2 param list/get/set; fixed after start: sigma_s, lq.*, nominal.*, joint_names,
            uncertainty_feedback, actuation_delay_s, stop_zero_hold_s, controller, pd.*,
            rtomndr.*, realtime.*, qos.*, use_sim_time)
  sigma_s                   double    0.001   sampling period σ, s
  lq.q_diag, lq.r_diag      double[]  [1e8]*4, [1, 1]   Q and R of the LQ cost (eq. 30)
  voltage_limit_v           double    40      the command is clipped to ±this
  joint_names               string[]  [joint1, joint2]
  nominal.resistance_ohm, nominal.torque_constant, nominal.back_emf, nominal.rotor_inertia,
  nominal.rotor_damping, nominal.gear_ratio   double[2]   nominal motor model (eq. 9), 0.95 × real
  trajectory.kind           string    harmonic  harmonic | waypoints (changes blend in smoothly)
  trajectory.offset_rad, trajectory.amplitude_rad, trajectory.frequency_hz, trajectory.phase_rad
                            double[2] harmonic: q = offset + amplitude·cos(2π f t + phase)
  trajectory.waypoints_rad  double[]  pairs [q1, q2, ...], at least 3 points, periodic C2 curve
  trajectory.period_s       double    20      period of the waypoint curve, s
  trajectory.blend_s        double    2       a change of trajectory blends over this time, s
  state_timeout_s           double    0.05    real time: older joint states command 0 V
  stop_zero_hold_s          double    0.3     at stop, 0 V every σ for this long before the
                                              writer goes (reliable repair of a lost 0 V)
  uncertainty_feedback      string    applied   which U_{k-1} the time-delay estimate uses
  actuation_delay_s         double    0       known sample-to-actuation delay d (0 ≤ d ≤ σ) that the
                                              time-delay estimate accounts for (real time): the
                                              driver's fixed delay, or σ for a next_tick driver
  lq.design                 string    paper   paper | delay_augmented (the LQ gain on the model
                                              augmented with the previous command, for d near σ)
  joint_limits.lower_rad, joint_limits.upper_rad
                            double[2] [-π, -π], [π, π]   a trajectory must stay inside (also
                                              at run time); frequencies ≥ 1/(2σ) are refused
  controller                string    rodr    rodr | rtomndr | pd
  pd.kp, pd.kd              double[2] [500, 500], [10, 10]   pd: V = kp·e + kd·ė per joint
  rtomndr.link_mass_kg, rtomndr.link_length_m, rtomndr.link_com_m, rtomndr.link_inertia_kgm2
                            double[2] 0.95 × Table 1   rtomndr: the link data of D̂(q), eq. (56)
  rtomndr.lag_s             double    0.00045 rtomndr: the command's lag the deadbeat knows (≤ σ)
  realtime.priority         int       0       SCHED_FIFO 1-99 for every thread (0 = off)
  realtime.cpu              int       -1      pin the control thread to this CPU (-1 = any)
  realtime.lock_memory      bool      false   mlockall
  realtime.spin_us          int       0       busy-wait this long before a sample is due
  realtime.malloc_arenas    int       1       glibc malloc arenas at most (0 = glibc's default)
  qos.reliability           string    reliable  /joint_states reader: reliable | best_effort
  qos.depth                 int       10      /joint_states reader: keep-last depth (1-10000)
  use_sim_time              bool      false

ENVIRONMENT
  ROS_DOMAIN_ID; ROS_LOCALHOST_ONLY=1 or ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keep DDS on loopback.
";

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
    rodr_ros::node_main(NODE_NAME, HELP, argv, run)
}

fn run(argv: &[String]) -> Result<(), (i32, String)> {
    let start =
        rodr_ros::NodeStart::prepare(NODE_NAME, params::declared(), params::check_change, argv)?;
    let start_map = &start.params;
    let controller_params: ControllerParams = params::controller_params(start_map)
        .map_err(|e| (2, format!("invalid parameters: {e}")))?;
    let use_sim_time = start_map
        .get("use_sim_time")
        .and_then(ParamValue::as_bool)
        .unwrap_or(false);
    let sched = rodr_ros::RealtimeSettings::from_params(start_map);
    let states_qos = rodr_ros::input_qos::reader_qos(start_map).map_err(|e| (2, e))?;

    // Real-time scheduling before any DDS thread exists, so that they inherit it.
    let scheduling = sched.apply_to_process();
    let (mut node, stop) = start.create()?;
    for r in scheduling {
        match r {
            Ok(done) => node.logger().info(&format!("real time: {done}")),
            Err(warning) => node.logger().warn(&warning),
        }
    }
    let _qos_watch = node
        .watch_offered_qos("/joint_states", &states_qos)
        .map_err(|e| (1, e.to_string()))?;
    let io = Io {
        states: node
            .subscription::<JointState>("/joint_states", &states_qos)
            .map_err(|e| (1, e.to_string()))?,
        voltages: node
            .publisher::<MotorVoltages2>("/motor_voltages", &qos::motor_voltages_qos())
            .map_err(|e| (1, e.to_string()))?,
        reference: node
            .publisher::<JointState2>("/rodr_controller/reference", &qos::reference_qos())
            .map_err(|e| (1, e.to_string()))?,
    };
    let controller =
        rodr_controller::build(controller_params.clone()).map_err(|e| (2, e.to_string()))?;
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
        lockstep::run(&mut node, io, controller, &stop)
    } else {
        realtime::run(&mut node, io, controller, stop.clone(), sched)
    };
    node.logger().info("shutting down");
    result.map_err(|e| (1, e))
}
