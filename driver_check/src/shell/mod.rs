//! The command's shell: arguments, the controller's parameters, output.

pub mod live;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use driver_check::excited::NominalJoint;
use rodr_controller::ControllerParams;
use rodr_ros::ParamValue;

/// The controller's parameters as the params file (or the defaults) sets them, checked as the
/// controller checks them.
pub struct Controller {
    pub values: BTreeMap<String, ParamValue>,
    pub params: ControllerParams,
}

impl Controller {
    pub fn load(file: Option<&Path>) -> Result<Controller, String> {
        let mut argv = vec!["--ros-args".to_owned()];
        if let Some(f) = file {
            if !f.is_file() {
                return Err(format!("--params-file {}: no such file", f.display()));
            }
            argv.extend(["--params-file".to_owned(), f.display().to_string()]);
        }
        let start = rodr_ros::NodeStart::prepare(
            "rodr_controller",
            rodr_controller::ros_params::declared(),
            |m, _, _| Ok(m.clone()),
            &argv,
        )
        .map_err(|e| format!("--params-file: {e}"))?;
        let values: BTreeMap<String, ParamValue> = start.params.into_iter().collect();
        let params = rodr_controller::ros_params::controller_params(&values)
            .map_err(|e| format!("--params-file: {e}"))?;
        Ok(Controller { values, params })
    }

    pub fn nominal(&self) -> [NominalJoint; 2] {
        let n = &self.params.nominal;
        [0, 1].map(|j| NominalJoint {
            resistance_ohm: n.resistance_ohm[j],
            torque_constant: n.torque_constant[j],
            back_emf: n.back_emf[j],
            rotor_inertia: n.rotor_inertia[j],
            rotor_damping: n.rotor_damping[j],
            gear_ratio: n.gear_ratio[j],
        })
    }

    pub fn reliability(&self) -> String {
        self.values
            .get("qos.reliability")
            .map_or_else(|| "reliable".to_owned(), |v| format!("qos.reliability {v}"))
    }
}

/// Where `--write-params` writes, checked before anything runs.
pub fn writable(path: &Option<PathBuf>) -> Result<(), String> {
    let Some(p) = path else { return Ok(()) };
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if dir.is_dir() {
        Ok(())
    } else {
        Err(format!(
            "--write-params {}: no directory {}",
            p.display(),
            dir.display()
        ))
    }
}
