//! The node's ROS parameters (DESIGN.md, node `rodr_controller`) and their mapping onto the
//! library's [`ControllerParams`]. Every check the library makes is the one the parameter
//! service answers with.

use crate::nominal_model::NominalMotorParams;
use crate::{
    ControlLaw, ControllerKind, ControllerParams, JointLimits, NominalLinks, PdGains,
    TrajectorySpec, UncertaintyFeedback,
};
use rodr_params::map::{f64_array as array, f64_of, get};
use rodr_params::{ParamTable, ParamValue};
use std::collections::BTreeMap;
use std::sync::OnceLock;

fn d2(v: [f64; 2]) -> ParamValue {
    ParamValue::DoubleArray(v.to_vec())
}

fn dbl(v: f64) -> ParamValue {
    ParamValue::Double(v)
}

fn text(v: &str) -> ParamValue {
    ParamValue::String(v.to_owned())
}

/// The node's parameter table: every parameter once, with its default (from the library's
/// defaults), unit, whether it is fixed after start (σ, the gains and the model define the
/// running controller) and its meaning. In the order `ros2 param list` shows them.
pub fn table() -> &'static ParamTable {
    static TABLE: OnceLock<ParamTable> = OnceLock::new();
    TABLE.get_or_init(build_table)
}

fn build_table() -> ParamTable {
    let p = ControllerParams::default();
    let n = NominalMotorParams::default();
    let TrajectorySpec::Harmonic {
        offset_rad,
        amplitude_rad,
        frequency_hz,
        phase_rad,
    } = TrajectorySpec::default()
    else {
        unreachable!("the default trajectory is harmonic")
    };
    ParamTable::new()
        .fixed("sigma_s", dbl(p.sigma_s), "s", "the sampling period σ: the driver publishes every σ")
        .fixed("lq.q_diag", ParamValue::DoubleArray(p.lq.q_diag.to_vec()), "", "Q of the LQ cost (eq. 30), its diagonal")
        .fixed("lq.r_diag", d2(p.lq.r_diag), "", "R of the LQ cost (eq. 30), its diagonal")
        .dynamic("voltage_limit_v", dbl(p.voltage_limit_v), "V", "the command is clipped to ±this (keep it below the driver's); may be lowered while running, not raised")
        .fixed("joint_names", ParamValue::StringArray(p.joint_names.clone()), "", "the joints in motor order: /joint_states are matched by name, voltages sent in this order")
        .fixed("nominal.resistance_ohm", d2(n.resistance_ohm), "Ω", "nominal armature resistance R (eq. 9): the law's model is the motors only")
        .fixed("nominal.torque_constant", d2(n.torque_constant), "N·m/A", "nominal torque constant K_m (eq. 9)")
        .fixed("nominal.back_emf", d2(n.back_emf), "V·s/rad", "nominal back-EMF constant K_b (eq. 9)")
        .fixed("nominal.rotor_inertia", d2(n.rotor_inertia), "kg·m²", "nominal rotor inertia J_m (eq. 9)")
        .fixed("nominal.rotor_damping", d2(n.rotor_damping), "N·m·s/rad", "nominal rotor damping B_m (eq. 9)")
        .fixed("nominal.gear_ratio", d2(n.gear_ratio), "", "nominal gear ratio r (eq. 9), motor to joint")
        .dynamic("trajectory.kind", text("harmonic"), "", "harmonic | waypoints; a change blends in over trajectory.blend_s")
        .dynamic("trajectory.offset_rad", d2(offset_rad), "rad", "harmonic: q = offset + amplitude·cos(2π f t + phase)")
        .dynamic("trajectory.amplitude_rad", d2(amplitude_rad), "rad", "harmonic: the amplitude")
        .dynamic("trajectory.frequency_hz", d2(frequency_hz), "Hz", "harmonic: the frequency (below 1/(2σ))")
        .dynamic("trajectory.phase_rad", d2(phase_rad), "rad", "harmonic: the phase")
        .dynamic("trajectory.waypoints_rad", ParamValue::DoubleArray(vec![]), "rad", "waypoints: pairs [q1, q2, ...], at least 3 points, a periodic C2 curve")
        .dynamic("trajectory.period_s", dbl(20.0), "s", "waypoints: the period of the curve")
        .dynamic("trajectory.blend_s", dbl(p.blend_s), "s", "a change of trajectory blends over this time")
        .dynamic("state_timeout_s", dbl(p.state_timeout_s), "s", "real time: 0 V while the newest joint state is older than this")
        .fixed("stop_zero_hold_s", dbl(p.stop_zero_hold_s), "s", "at stop, 0 V every σ for this long before the writer goes (reliable repair of a lost 0 V)")
        .fixed("uncertainty_feedback", text("applied"), "", "which U_{k-1} the time-delay estimate (eq. 24) uses: applied (after the clip) | unclipped")
        .fixed("actuation_delay_s", dbl(p.actuation_delay_s), "s", "the known sample-to-actuation delay d (0 ≤ d ≤ σ) the time-delay estimate accounts for: the driver's fixed delay, or σ for a next_tick driver")
        .fixed("lq.design", text("paper"), "", "paper | delay_augmented (the LQ gain on the model augmented with the previous command, for d near σ)")
        .fixed("joint_limits.lower_rad", d2(p.joint_limits.lower_rad), "rad", "a trajectory must stay above this (also at run time)")
        .fixed("joint_limits.upper_rad", d2(p.joint_limits.upper_rad), "rad", "a trajectory must stay below this (also at run time)")
        .fixed("controller", text("rodr"), "", "the law: rodr (the paper's) | rtomndr (section 6's comparison, docs/RTOMNDR.md) | pd (a model-free baseline)")
        .fixed("pd.kp", d2(p.pd.kp_v_per_rad), "V/rad", "pd: V = kp·e + kd·ė per joint")
        .fixed("pd.kd", d2(p.pd.kd_v_s_per_rad), "V·s/rad", "pd: the derivative gain")
        .fixed("rtomndr.link_mass_kg", d2(p.rtomndr_links.mass_kg), "kg", "rtomndr: the link masses of D̂(q), eq. (56)")
        .fixed("rtomndr.link_length_m", d2(p.rtomndr_links.length_m), "m", "rtomndr: the link lengths")
        .fixed("rtomndr.link_com_m", d2(p.rtomndr_links.com_m), "m", "rtomndr: the distances to the links' centres of mass")
        .fixed("rtomndr.link_inertia_kgm2", d2(p.rtomndr_links.inertia_kgm2), "kg·m²", "rtomndr: the links' inertias")
        .fixed("rtomndr.lag_s", dbl(p.rtomndr_lag_s), "s", "rtomndr: the command's lag the deadbeat and estimate know (≤ σ; 0 = the paper's law; docs/STUDIES.md gives the armature rule)")
        .extend(rodr_params::shared_groups())
}

/// Declared parameters with their defaults, in the order `ros2 param list` shows them.
pub fn declared() -> Vec<(String, ParamValue)> {
    table().declared()
}

/// `name` as a double[2], or `default` when absent (bags recorded before the parameter existed).
fn array_or(
    m: &BTreeMap<String, ParamValue>,
    name: &str,
    default: [f64; 2],
) -> Result<[f64; 2], String> {
    match m.get(name) {
        None => Ok(default),
        Some(_) => array(m, name),
    }
}

/// The trajectory the `trajectory.*` parameters describe.
pub fn trajectory_spec(m: &BTreeMap<String, ParamValue>) -> Result<TrajectorySpec, String> {
    let kind = get(m, "trajectory.kind")?
        .as_str()
        .ok_or("`trajectory.kind` must be a string")?;
    match kind {
        "harmonic" => Ok(TrajectorySpec::Harmonic {
            offset_rad: array(m, "trajectory.offset_rad")?,
            amplitude_rad: array(m, "trajectory.amplitude_rad")?,
            frequency_hz: array(m, "trajectory.frequency_hz")?,
            phase_rad: array(m, "trajectory.phase_rad")?,
        }),
        "waypoints" => Ok(TrajectorySpec::Waypoints {
            waypoints_rad: get(m, "trajectory.waypoints_rad")?
                .as_f64_array()
                .ok_or("`trajectory.waypoints_rad` must be a double array")?,
            period_s: f64_of(m, "trajectory.period_s")?,
        }),
        other => Err(format!(
            "`trajectory.kind` is \"{other}\": use \"harmonic\" or \"waypoints\""
        )),
    }
}

/// The library's parameters from the node's, fully validated.
pub fn controller_params(m: &BTreeMap<String, ParamValue>) -> Result<ControllerParams, String> {
    let joint_names = get(m, "joint_names")?
        .as_string_array()
        .ok_or("`joint_names` must be a string array")?
        .to_vec();
    let feedback = match get(m, "uncertainty_feedback")?.as_str() {
        Some("applied") => UncertaintyFeedback::Applied,
        Some("unclipped") => UncertaintyFeedback::Unclipped,
        _ => return Err("`uncertainty_feedback` must be \"applied\" or \"unclipped\"".into()),
    };
    // Defaults for parameters absent from bags recorded before they existed.
    let d = ControllerParams::default();
    let p = ControllerParams {
        sigma_s: f64_of(m, "sigma_s")?,
        lq: crate::LqWeights {
            q_diag: array(m, "lq.q_diag")?,
            r_diag: array(m, "lq.r_diag")?,
        },
        voltage_limit_v: f64_of(m, "voltage_limit_v")?,
        joint_names,
        nominal: NominalMotorParams {
            resistance_ohm: array(m, "nominal.resistance_ohm")?,
            torque_constant: array(m, "nominal.torque_constant")?,
            back_emf: array(m, "nominal.back_emf")?,
            rotor_inertia: array(m, "nominal.rotor_inertia")?,
            rotor_damping: array(m, "nominal.rotor_damping")?,
            gear_ratio: array(m, "nominal.gear_ratio")?,
        },
        trajectory: trajectory_spec(m)?,
        blend_s: f64_of(m, "trajectory.blend_s")?,
        state_timeout_s: f64_of(m, "state_timeout_s")?,
        // Not a parameter of the law, and absent from bags recorded before it existed.
        stop_zero_hold_s: match m.get("stop_zero_hold_s") {
            Some(_) => f64_of(m, "stop_zero_hold_s")?,
            None => d.stop_zero_hold_s,
        },
        uncertainty_feedback: feedback,
        actuation_delay_s: f64_of(m, "actuation_delay_s")?,
        lq_design: match get(m, "lq.design")?.as_str() {
            Some("paper") => crate::LqDesign::Paper,
            Some("delay_augmented") => crate::LqDesign::DelayAugmented,
            _ => return Err("`lq.design` must be \"paper\" or \"delay_augmented\"".into()),
        },
        joint_limits: JointLimits {
            lower_rad: array_or(m, "joint_limits.lower_rad", d.joint_limits.lower_rad)?,
            upper_rad: array_or(m, "joint_limits.upper_rad", d.joint_limits.upper_rad)?,
        },
        controller: match m.get("controller") {
            None => ControllerKind::Rodr,
            Some(v) => ControllerKind::parse(v.as_str().ok_or("`controller` must be a string")?)
                .map_err(|e| e.to_string())?,
        },
        pd: PdGains {
            kp_v_per_rad: array_or(m, "pd.kp", d.pd.kp_v_per_rad)?,
            kd_v_s_per_rad: array_or(m, "pd.kd", d.pd.kd_v_s_per_rad)?,
        },
        rtomndr_links: NominalLinks {
            mass_kg: array_or(m, "rtomndr.link_mass_kg", d.rtomndr_links.mass_kg)?,
            length_m: array_or(m, "rtomndr.link_length_m", d.rtomndr_links.length_m)?,
            com_m: array_or(m, "rtomndr.link_com_m", d.rtomndr_links.com_m)?,
            inertia_kgm2: array_or(m, "rtomndr.link_inertia_kgm2", d.rtomndr_links.inertia_kgm2)?,
        },
        rtomndr_lag_s: match m.get("rtomndr.lag_s") {
            Some(_) => f64_of(m, "rtomndr.lag_s")?,
            None => d.rtomndr_lag_s,
        },
    };
    p.validate().map_err(|e| e.to_string())?;
    rodr_params::check_shared_groups(m)?;
    Ok(p)
}

/// The parameter service's rule for a change while running: fixed names are refused; any other
/// change must leave the whole set valid (checked on a copy of the accepted values).
pub fn check_change(
    accepted: &BTreeMap<String, ParamValue>,
    name: &str,
    value: &ParamValue,
) -> Result<BTreeMap<String, ParamValue>, String> {
    if table().is_fixed(name) {
        return Err(format!(
            "`{name}` is fixed after start (σ, the gains and the nominal model define the running \
             controller); restart the node to change it"
        ));
    }
    if name == "voltage_limit_v" {
        if let (Some(new), Some(old)) = (
            value.as_f64(),
            accepted.get(name).and_then(ParamValue::as_f64),
        ) {
            if new > old {
                return Err(format!(
                    "`voltage_limit_v` may be lowered while running, not raised ({new} > {old} V); \
                     restart the node to raise it"
                ));
            }
        }
    }
    let mut candidate = accepted.clone();
    candidate.insert(name.to_string(), value.clone());
    if name == "trajectory.kind" && value.as_str() == Some("waypoints") {
        trajectory_spec(&candidate)
            .and_then(|s| s.build().map(|_| ()).map_err(|e| e.to_string()))
            .map_err(|e| {
                format!(
                    "{e} (set trajectory.waypoints_rad before trajectory.kind, or both at once)"
                )
            })?;
    }
    // A waypoint list for a kind not in use is stored, not checked against the kind in use.
    if name.starts_with("trajectory.waypoints") || name == "trajectory.period_s" {
        if let Some("harmonic") = candidate
            .get("trajectory.kind")
            .and_then(ParamValue::as_str)
        {
            let mut probe = candidate.clone();
            probe.insert(
                "trajectory.kind".into(),
                ParamValue::String("waypoints".into()),
            );
            if !value.is_empty_array() {
                trajectory_spec(&probe)?
                    .build()
                    .map_err(|e| e.to_string())?;
            }
            let mut check = candidate.clone();
            check.insert(
                "trajectory.kind".into(),
                ParamValue::String("harmonic".into()),
            );
            controller_params(&check)?;
            return Ok(candidate);
        }
    }
    controller_params(&candidate)?;
    Ok(candidate)
}

// Applying accepted updates to the running controller: the node's loops and `rodr-bag replay`
// (which compiles this file) use the same code, so a replay applies a change as the node did.

/// A change of the running controller, from an accepted parameter update.
#[derive(Debug, Clone, PartialEq)]
pub enum Change {
    /// The new spec and its trajectory, built where the change was read (a spline of many
    /// waypoints is not built in the control thread).
    Trajectory(TrajectorySpec, Box<crate::trajectory::Trajectory>),
    BlendS(f64),
    VoltageLimitV(f64),
    StateTimeoutS(f64),
}

/// The changes that accepted parameter updates (already in `params`) make.
pub fn changes_from_updates(
    params: &BTreeMap<String, ParamValue>,
    updates: &[(String, ParamValue)],
) -> Vec<Change> {
    let mut out = Vec::new();
    let mut trajectory = false;
    for (name, value) in updates {
        match name.as_str() {
            "trajectory.blend_s" => {
                if let Some(v) = value.as_f64() {
                    out.push(Change::BlendS(v))
                }
            }
            n if n.starts_with("trajectory.") => trajectory = true,
            "voltage_limit_v" => {
                if let Some(v) = value.as_f64() {
                    out.push(Change::VoltageLimitV(v))
                }
            }
            "state_timeout_s" => {
                if let Some(v) = value.as_f64() {
                    out.push(Change::StateTimeoutS(v))
                }
            }
            _ => {}
        }
    }
    if trajectory {
        if let Ok(spec) = trajectory_spec(params) {
            if let Ok(built) = spec.build() {
                out.push(Change::Trajectory(spec, Box::new(built)));
            }
        }
    }
    out
}

/// Applies a change at controller time `t_now_s`; returns a line for the log.
pub fn apply_change(
    ctl: &mut dyn ControlLaw,
    change: &Change,
    t_now_s: f64,
    state_timeout_s: &mut f64,
) -> String {
    let r = match change {
        Change::Trajectory(spec, built) => ctl
            .set_built_trajectory(spec.clone(), (**built).clone(), t_now_s)
            .map(|_| {
                let line = format!(
                    "new trajectory from t = {t_now_s:.3} s, blending over {} s",
                    ctl.params().blend_s
                );
                match ctl.params().nominal_voltage_warning(built) {
                    Some(w) => format!("{line}; warning: {w}"),
                    None => line,
                }
            }),
        Change::BlendS(b) => ctl
            .set_blend_s(*b)
            .map(|_| format!("trajectory.blend_s = {b}")),
        Change::VoltageLimitV(v) => ctl
            .set_voltage_limit_v(*v)
            .map(|_| format!("voltage_limit_v = {v}")),
        Change::StateTimeoutS(s) => {
            *state_timeout_s = *s;
            Ok(format!("state_timeout_s = {s}"))
        }
    };
    r.unwrap_or_else(|e| format!("change not applied: {e}"))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn defaults() -> BTreeMap<String, ParamValue> {
        declared().into_iter().collect()
    }

    #[test]
    fn defaults_are_the_library_defaults() {
        assert_eq!(
            controller_params(&defaults()).unwrap(),
            ControllerParams::default()
        );
    }

    #[test]
    fn changes_are_checked_on_the_whole_set() {
        let m = defaults();
        assert!(check_change(
            &m,
            "trajectory.amplitude_rad",
            &ParamValue::DoubleArray(vec![0.5, 0.5])
        )
        .is_ok());
        let e = check_change(
            &m,
            "trajectory.amplitude_rad",
            &ParamValue::DoubleArray(vec![0.5]),
        )
        .unwrap_err();
        assert!(e.contains("2 values"), "{e}");
        let e = check_change(&m, "sigma_s", &ParamValue::Double(0.002)).unwrap_err();
        assert!(e.contains("fixed after start"), "{e}");
        assert!(check_change(&m, "voltage_limit_v", &ParamValue::Double(24.0)).is_ok());
        let e = check_change(&m, "voltage_limit_v", &ParamValue::Double(400.0)).unwrap_err();
        assert!(e.contains("not raised"), "{e}");
        let e = check_change(&m, "voltage_limit_v", &ParamValue::Double(-1.0)).unwrap_err();
        assert!(e.contains("voltage_limit_v"), "{e}");
        let e = check_change(
            &m,
            "trajectory.kind",
            &ParamValue::String("waypoints".into()),
        )
        .unwrap_err();
        assert!(e.contains("waypoints"), "{e}");
        let e = check_change(
            &m,
            "trajectory.waypoints_rad",
            &ParamValue::DoubleArray(vec![0.0, 1.0, 2.0, 3.0]),
        )
        .unwrap_err();
        assert!(e.contains("2 waypoints"), "{e}");
        let m2 = check_change(
            &m,
            "trajectory.waypoints_rad",
            &ParamValue::DoubleArray(vec![0.0, 1.0, 0.5, 0.5, 1.0, 0.0]),
        )
        .unwrap();
        let m3 = check_change(
            &m2,
            "trajectory.kind",
            &ParamValue::String("waypoints".into()),
        )
        .unwrap();
        assert!(matches!(
            trajectory_spec(&m3).unwrap(),
            TrajectorySpec::Waypoints { .. }
        ));
        let e =
            check_change(&m, "trajectory.kind", &ParamValue::String("spiral".into())).unwrap_err();
        assert!(e.contains("harmonic"), "{e}");
    }
}
