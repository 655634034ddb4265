//! The plant node's ROS parameters (DESIGN.md, node `arm_plant_sim`) and their mapping onto
//! [`PlantParams`].

use crate::kinematics::ElbowBranch;
use crate::PlantParams;
use rodr_params::{ParamTable, ParamValue};
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// Node-level settings beside the physics.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSettings {
    pub joint_names: Vec<String>,
    pub command_timeout_s: f64,
    pub lockstep_timeout_s: f64,
    /// 0 = forever.
    pub duration_s: f64,
    /// Lockstep: wait this long after both endpoints matched before sample 0, s.
    pub lockstep_grace_s: f64,
    /// Lockstep: readers of /joint_states to wait for before sample 0 (2 with a recorder).
    pub wait_for_readers: u32,
    /// If set, every applied command is written here as `k,v1,v2` (lockstep) or `t_s,v1,v2`.
    pub command_log_path: String,
    pub use_sim_time: bool,
    /// When a command acts (the actuation contract), in both modes.
    pub actuation: crate::actuation::ActuationMode,
    /// Real time: each arriving command is held back by an extra delay drawn uniformly from
    /// this range (an emulated network), s.
    pub extra_delay_s: [f64; 2],
    /// Real-time scheduling of the simulation thread.
    pub realtime: rodr_params::realtime::RealtimeSettings,
    /// Real time: hold the arm (publish its state, integrate nothing, the disturbance's clock
    /// stopped) until the first command arrives, as a driver whose brakes release when the
    /// controller is up. The run's t = 0 is then the controller's first answer, as in lockstep.
    pub hold_until_first_command: bool,
}

fn d2(v: [f64; 2]) -> ParamValue {
    ParamValue::DoubleArray(v.to_vec())
}

fn dbl(v: f64) -> ParamValue {
    ParamValue::Double(v)
}

/// The node's parameter table: every parameter once, with its default (from the library's
/// defaults), unit, whether it is fixed after start (all but the two timeouts: the simulated
/// arm is built from them) and its meaning. In the order `ros2 param list` shows them.
pub fn table() -> &'static ParamTable {
    static TABLE: OnceLock<ParamTable> = OnceLock::new();
    TABLE.get_or_init(build_table)
}

fn build_table() -> ParamTable {
    let p = PlantParams::default();
    ParamTable::new()
        .fixed("sigma_s", dbl(p.sigma_s), "s", "the period σ: a joint state every σ")
        .fixed("link.mass_kg", d2(p.link.mass_kg), "kg", "the link masses (Table 1)")
        .fixed("link.length_m", d2(p.link.length_m), "m", "the link lengths (Table 1)")
        .fixed("link.com_m", d2(p.link.com_m), "m", "the distances to the links' centres of mass (Table 1)")
        .fixed("link.inertia_kgm2", d2(p.link.inertia_kgm2), "kg·m²", "the links' inertias about their centres of mass (Table 1)")
        .fixed("gravity_mps2", dbl(p.gravity_mps2), "m/s²", "gravity, acting in the arm's plane")
        .fixed("motor.back_emf", d2(p.motor.back_emf), "V·s/rad", "the motors' back-EMF constant K_b (Table 2)")
        .fixed("motor.rotor_inertia", d2(p.motor.rotor_inertia), "kg·m²", "the rotor inertia J_m (Table 2)")
        .fixed("motor.rotor_damping", d2(p.motor.rotor_damping), "N·m·s/rad", "the rotor damping B_m (Table 2)")
        .fixed("motor.gear_ratio", d2(p.motor.gear_ratio), "", "the gear ratio r, motor to joint (Table 2)")
        .fixed("motor.resistance_ohm", d2(p.motor.resistance_ohm), "Ω", "the armature resistance R (Table 2)")
        .fixed("motor.inductance_h", d2(p.motor.inductance_h), "H", "the armature inductance L (Table 2)")
        .fixed("motor.torque_constant", d2(p.motor.torque_constant), "N·m/A", "the torque constant K_m (Table 2)")
        .fixed("voltage_limit_v", dbl(p.voltage_limit_v), "V", "the limiter at the motor terminals (Assumption 3)")
        .fixed("disturbance.amplitude_v", dbl(p.disturbance.amplitude_v), "V", "the random disturbance at the motor terminals is uniform in ±this (eq. 6)")
        .fixed("disturbance.hold_s", dbl(p.disturbance.hold_s), "s", "each disturbance value is held this long")
        .fixed("disturbance.seed", ParamValue::Integer(p.disturbance.seed as i64), "", "the disturbance's seed (platform independent)")
        .fixed("initial.end_point_m", ParamValue::DoubleArray(vec![1.0, 1.0]), "m", "the end point at t = 0, P(0)")
        .fixed("initial.positions_rad", ParamValue::DoubleArray(vec![]), "rad", "the joint positions at t = 0 (take precedence over initial.end_point_m when set)")
        .fixed("initial.velocities_radps", d2(p.initial.velocities_radps), "rad/s", "the joint velocities at t = 0")
        .fixed("initial.elbow", ParamValue::String("q2_positive".into()), "", "q2_positive | q2_negative: the elbow branch of P(0)'s inverse kinematics")
        .fixed("integrator.substeps", ParamValue::Integer(i64::from(p.integrator.substeps)), "", "the input's grid: a period is this many equal substeps (actuation instants fall on it)")
        .fixed("integrator.steps_per_time_constant", dbl(p.integrator.steps_per_time_constant), "", "RK4 steps per armature time constant L/R")
        .fixed("joint_names", ParamValue::StringArray(vec!["joint1".into(), "joint2".into()]), "", "the joint names the joint states carry")
        .dynamic("command_timeout_s", dbl(0.1), "s", "real time: 0 V after this long without a command (the driver's watchdog)")
        .dynamic("lockstep_timeout_s", dbl(1.0), "s", "lockstep: a joint state is sent again after this long without its answer")
        .fixed("lockstep_grace_s", dbl(0.5), "s", "lockstep: wait this long after both endpoints matched before sample 0")
        .fixed("wait_for_readers", ParamValue::Integer(1), "", "lockstep: /joint_states readers to wait for before sample 0 (2 with a recorder)")
        .fixed("duration_s", dbl(0.0), "s", "end the run (status 0) after this simulated time; 0 = forever")
        .fixed("command_log_path", ParamValue::String(String::new()), "", "if set, every applied command is written here as k,v1,v2 (lockstep) or t_s,v1,v2")
        .fixed("hold_until_first_command", ParamValue::Bool(false), "", "real time: hold the arm at its initial state (publishing it, the disturbance's clock stopped) until the first command arrives; duration_s counts from then")
        .fixed("actuation.mode", ParamValue::String("on_arrival".into()), "", "when a command acts: on_arrival | next_tick (at the next sample instant, a delay of σ) | fixed_delay (actuation.delay_s after the sample; late ones on arrival)")
        .fixed("actuation.delay_s", dbl(0.0), "s", "fixed_delay's delay d, 0 ≤ d ≤ σ")
        .fixed("actuation.extra_delay_s", ParamValue::DoubleArray(vec![0.0, 0.0]), "s", "real time: hold each arriving command a further delay drawn uniformly from [min, max] (an emulated network; seeded by disturbance.seed)")
        .extend(rodr_params::shared_groups())
}

/// Declared parameters and defaults.
pub fn declared() -> Vec<(String, ParamValue)> {
    table().declared()
}

/// The actuation contract and the emulated extra delay.
fn actuation(
    m: &BTreeMap<String, ParamValue>,
    sigma_s: f64,
) -> Result<(crate::actuation::ActuationMode, [f64; 2]), String> {
    let mode = get(m, "actuation.mode")?
        .as_str()
        .ok_or("`actuation.mode` must be a string")?;
    let mode =
        crate::actuation::ActuationMode::parse(mode, f64_of(m, "actuation.delay_s")?, sigma_s)
            .map_err(|e| e.to_string())?;
    let extra = array2(m, "actuation.extra_delay_s")?;
    if !(extra
        .iter()
        .all(|x| x.is_finite() && (0.0..=1.0).contains(x))
        && extra[0] <= extra[1])
    {
        return Err(format!(
            "`actuation.extra_delay_s` = {extra:?} must be [min, max] with 0 <= min <= max <= 1 s"
        ));
    }
    rodr_params::check_shared_groups(m)?;
    Ok((mode, extra))
}

use rodr_params::map::{f64_array, f64_of, f64_vec as vec_of, get};

fn array2(m: &BTreeMap<String, ParamValue>, name: &str) -> Result<[f64; 2], String> {
    f64_array::<2>(m, name)
}

fn optional2(m: &BTreeMap<String, ParamValue>, name: &str) -> Result<Option<[f64; 2]>, String> {
    let v = vec_of(m, name)?;
    match v.len() {
        0 => Ok(None),
        2 => Ok(Some([v[0], v[1]])),
        n => Err(format!("`{name}` must have 2 values (or none), got {n}")),
    }
}

/// A timeout in (0, 3600] s (bounded so that durations built from it cannot overflow).
fn positive(m: &BTreeMap<String, ParamValue>, name: &str) -> Result<f64, String> {
    let v = f64_of(m, name)?;
    if v.is_finite() && v > 0.0 && v <= 3600.0 {
        Ok(v)
    } else {
        Err(format!("`{name}` = {v} must be in (0, 3600] s"))
    }
}

/// The physics and the node settings from the node's parameters, fully validated.
pub fn plant_params(
    m: &BTreeMap<String, ParamValue>,
) -> Result<(PlantParams, NodeSettings), String> {
    use crate::arm_dynamics::LinkParams;
    use crate::dc_motor::MotorParams;
    use crate::disturbance::DisturbanceParams;
    use crate::params::{InitialParams, IntegratorParams};
    let seed = get(m, "disturbance.seed")?
        .as_i64()
        .ok_or("`disturbance.seed` must be an integer")?;
    let substeps = get(m, "integrator.substeps")?
        .as_i64()
        .ok_or("`integrator.substeps` must be an integer")?;
    let p = PlantParams {
        sigma_s: f64_of(m, "sigma_s")?,
        link: LinkParams {
            mass_kg: array2(m, "link.mass_kg")?,
            length_m: array2(m, "link.length_m")?,
            com_m: array2(m, "link.com_m")?,
            inertia_kgm2: array2(m, "link.inertia_kgm2")?,
        },
        gravity_mps2: f64_of(m, "gravity_mps2")?,
        motor: MotorParams {
            back_emf: array2(m, "motor.back_emf")?,
            rotor_inertia: array2(m, "motor.rotor_inertia")?,
            rotor_damping: array2(m, "motor.rotor_damping")?,
            gear_ratio: array2(m, "motor.gear_ratio")?,
            resistance_ohm: array2(m, "motor.resistance_ohm")?,
            inductance_h: array2(m, "motor.inductance_h")?,
            torque_constant: array2(m, "motor.torque_constant")?,
        },
        voltage_limit_v: f64_of(m, "voltage_limit_v")?,
        disturbance: DisturbanceParams {
            amplitude_v: f64_of(m, "disturbance.amplitude_v")?,
            hold_s: f64_of(m, "disturbance.hold_s")?,
            seed: u64::try_from(seed)
                .map_err(|_| format!("`disturbance.seed` = {seed} must be >= 0"))?,
        },
        initial: InitialParams {
            positions_rad: optional2(m, "initial.positions_rad")?,
            end_point_m: optional2(m, "initial.end_point_m")?,
            velocities_radps: array2(m, "initial.velocities_radps")?,
            elbow: match get(m, "initial.elbow")?.as_str() {
                Some("q2_positive") => ElbowBranch::Q2Positive,
                Some("q2_negative") => ElbowBranch::Q2Negative,
                _ => {
                    return Err("`initial.elbow` must be \"q2_positive\" or \"q2_negative\"".into())
                }
            },
        },
        integrator: IntegratorParams {
            substeps: u32::try_from(substeps)
                .ok()
                .filter(|s| (1..=10_000).contains(s))
                .ok_or_else(|| {
                    format!("`integrator.substeps` = {substeps} must be in 1..=10000")
                })?,
            steps_per_time_constant: f64_of(m, "integrator.steps_per_time_constant")?,
        },
    };
    p.validate().map_err(|e| e.to_string())?;
    crate::ArmPlant::new(p).map_err(|e| e.to_string())?;
    let joint_names = get(m, "joint_names")?
        .as_string_array()
        .ok_or("`joint_names` must be a string array")?
        .to_vec();
    if joint_names.len() != 2 || joint_names[0].is_empty() || joint_names[0] == joint_names[1] {
        return Err(format!(
            "`joint_names` must be 2 distinct non-empty names, got {joint_names:?}"
        ));
    }
    let duration_s = f64_of(m, "duration_s")?;
    if !(duration_s.is_finite() && duration_s >= 0.0) {
        return Err(format!(
            "`duration_s` = {duration_s} must be finite and >= 0 (0 = forever)"
        ));
    }
    let grace = f64_of(m, "lockstep_grace_s")?;
    if !(grace.is_finite() && (0.0..=3600.0).contains(&grace)) {
        return Err(format!(
            "`lockstep_grace_s` = {grace} must be in [0, 3600] s"
        ));
    }
    if p.sigma_s > 1.0 {
        return Err(format!("`sigma_s` = {} must be at most 1 s", p.sigma_s));
    }
    let readers = get(m, "wait_for_readers")?
        .as_i64()
        .ok_or("`wait_for_readers` must be an integer")?;
    let wait_for_readers = u32::try_from(readers)
        .ok()
        .filter(|r| (1..=100).contains(r))
        .ok_or_else(|| format!("`wait_for_readers` = {readers} must be in 1..=100"))?;
    let (actuation, extra_delay_s) = actuation(m, p.sigma_s)?;
    if let crate::actuation::ActuationMode::FixedDelay { delay_s } = actuation {
        crate::actuation::delay_substeps(delay_s, p.sigma_s, p.integrator.substeps)
            .map_err(|e| e.to_string())?;
    }
    let settings = NodeSettings {
        joint_names,
        command_timeout_s: positive(m, "command_timeout_s")?,
        lockstep_timeout_s: positive(m, "lockstep_timeout_s")?,
        duration_s,
        lockstep_grace_s: grace,
        wait_for_readers,
        command_log_path: get(m, "command_log_path")?
            .as_str()
            .unwrap_or_default()
            .to_string(),
        use_sim_time: get(m, "use_sim_time")
            .ok()
            .and_then(ParamValue::as_bool)
            .unwrap_or(false),
        actuation,
        extra_delay_s,
        realtime: rodr_params::realtime::RealtimeSettings::from_params(m),
        hold_until_first_command: get(m, "hold_until_first_command")?
            .as_bool()
            .ok_or("`hold_until_first_command` must be true or false")?,
    };
    Ok((p, settings))
}

/// The rule for a change while running.
pub fn check_change(
    accepted: &BTreeMap<String, ParamValue>,
    name: &str,
    value: &ParamValue,
) -> Result<BTreeMap<String, ParamValue>, String> {
    if table().is_fixed(name) {
        return Err(format!(
            "`{name}` is fixed after start (the simulated arm is built from it); restart the node to change it"
        ));
    }
    let mut candidate = accepted.clone();
    candidate.insert(name.to_string(), value.clone());
    plant_params(&candidate)?;
    Ok(candidate)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn defaults() -> BTreeMap<String, ParamValue> {
        let mut m: BTreeMap<String, ParamValue> = declared().into_iter().collect();
        m.insert("use_sim_time".into(), ParamValue::Bool(false));
        m
    }

    #[test]
    fn defaults_are_the_library_defaults() {
        let (p, s) = plant_params(&defaults()).unwrap();
        assert_eq!(p, PlantParams::default());
        assert_eq!(s.duration_s, 0.0);
    }

    #[test]
    fn bad_values_are_refused_with_a_reason() {
        let mut m = defaults();
        m.insert(
            "motor.resistance_ohm".into(),
            ParamValue::DoubleArray(vec![-1.0, 1.6]),
        );
        assert!(plant_params(&m)
            .unwrap_err()
            .contains("motor.resistance_ohm"));
        let mut m = defaults();
        m.insert(
            "initial.end_point_m".into(),
            ParamValue::DoubleArray(vec![5.0, 0.0]),
        );
        assert!(plant_params(&m).unwrap_err().contains("out of reach"));
        let mut m = defaults();
        m.insert("disturbance.seed".into(), ParamValue::Integer(-3));
        assert!(plant_params(&m).is_err());
        let e = check_change(
            &defaults(),
            "link.mass_kg",
            &ParamValue::DoubleArray(vec![1.0, 1.0]),
        )
        .unwrap_err();
        assert!(e.contains("fixed after start"));
        assert!(check_change(&defaults(), "command_timeout_s", &ParamValue::Double(0.2)).is_ok());
        assert!(check_change(&defaults(), "command_timeout_s", &ParamValue::Double(0.0)).is_err());
    }
}
